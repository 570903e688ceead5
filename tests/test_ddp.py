"""``trainer=ddp_cpu``: two processes over gloo on the CPU, no SyncBatchNorm; the rectangle metric
and the validation loss under DDP equal the single-process values on the same images."""

import json
import os
import subprocess
import sys

import pytest
from datasets_fixtures import make_jacquard
from training_fixtures import REPO, compose_cfg, tiny

from pegg.training.run import fit


def test_ddp_cpu_is_two_gloo_processes_without_sync_batchnorm():
    trainer = compose_cfg("train", ["trainer=ddp_cpu"]).trainer
    assert (trainer.accelerator, trainer.devices, trainer.sync_batchnorm) == ("cpu", 2, False)
    assert trainer.strategy.process_group_backend == "gloo"


def validate(ckpt, root, trainer, out):
    proc = subprocess.run(
        [sys.executable, "-W", "ignore", str(REPO / "tests" / "ddp_validate.py"), ckpt, root]
        + [trainer, str(out)],
        capture_output=True,
        text=True,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_two_processes_score_the_validation_set_as_one_does(tmp_path):
    """Six held-out images (an even count: DistributedSampler pads a set to a multiple of the
    number of processes by repeating images, which would count them twice)."""
    root = tmp_path / "jacquard"
    make_jacquard(root, count=12, size=96)
    overrides = ["model=ggcnn", "test=false", "data.train_fraction=0.5", "trainer.max_epochs=2"]
    ckpt = fit(compose_cfg("train", tiny(root, tmp_path / "run", *overrides)))["last_checkpoint"]

    one = validate(ckpt, str(root), "cpu", tmp_path / "one")
    two = validate(ckpt, str(root), "ddp_cpu", tmp_path / "two")
    assert (one["world_size"], two["world_size"]) == (1, 2)
    assert one["val_images"] == two["val_images"] == 6
    assert one["total"] == two["total"] == 6  # every image scored once, none twice
    assert one["correct"] == two["correct"]
    assert one["val/acc"] == two["val/acc"] == one["correct"] / 6
    assert two["val/loss"] == pytest.approx(one["val/loss"], rel=1e-5)
