"""Kill and resume: ``last.ckpt`` is the latest completed epoch, and a run killed with SIGKILL
continues from it with no epoch or step redone, ending where an uninterrupted run ends."""

import csv
import json
import os
import signal
import subprocess
import sys
import time

import pytest
import torch
from training_fixtures import REPO, compose_cfg, ggcnn_schedule

from pegg.training.run import train

EPOCHS = 4
STEPS_PER_EPOCH = 3
KILL_AFTER_EPOCH = 1


@pytest.fixture(scope="module")
def jacquard_root(small_jacquard_root):
    return small_jacquard_root


def schedule(root, out, *extra):
    """GG-CNN, fp32, EPOCHS epochs of STEPS_PER_EPOCH steps; no test pass."""
    return ggcnn_schedule(root, out, STEPS_PER_EPOCH, f"trainer.max_epochs={EPOCHS}", *extra)


def checkpoint_state(path):
    return torch.load(path, map_location="cpu", weights_only=True)


def logged_epochs(run_dir):
    """The epochs of the rows with a training step loss in ``csv/metrics.csv``."""
    with open(run_dir / "csv" / "metrics.csv") as f:
        return sorted({int(r["epoch"]) for r in csv.DictReader(f) if r.get("train/loss_step")})


def kill_after_epoch(overrides, run_dir, epoch, timeout=120.0):
    """Run ``train.py`` and SIGKILL it as soon as ``last.ckpt`` holds ``epoch``; returns the
    epoch the file holds after the kill."""
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen(
        [sys.executable, str(REPO / "train.py"), *overrides, f"hydra.run.dir={run_dir}"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    last = run_dir / "checkpoints" / "last.ckpt"
    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if last.is_file() and checkpoint_state(last)["epoch"] >= epoch:
                proc.send_signal(signal.SIGKILL)
                break
            time.sleep(0.05)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL, f"not killed (rc {proc.returncode}): {proc.stderr}"
    return checkpoint_state(last)["epoch"]


def test_last_checkpoint_is_every_epoch_and_a_killed_run_resumes_without_redoing(
    jacquard_root, tmp_path
):
    whole_dir, killed_dir, resumed_dir = tmp_path / "whole", tmp_path / "killed", tmp_path / "res"
    train(compose_cfg("train", schedule(jacquard_root, whole_dir)))
    whole = checkpoint_state(whole_dir / "checkpoints" / "last.ckpt")
    assert (whole["epoch"], whole["global_step"]) == (EPOCHS - 1, EPOCHS * STEPS_PER_EPOCH)
    result = json.loads((whole_dir / "result.json").read_text())
    assert result["status"] == "ok"
    assert result["last_checkpoint"] == str(whole_dir / "checkpoints" / "last.ckpt")
    assert result["best_checkpoint"] == str(whole_dir / "checkpoints" / "best.ckpt")

    killed_at = kill_after_epoch(schedule(jacquard_root, None), killed_dir, KILL_AFTER_EPOCH)
    assert KILL_AFTER_EPOCH <= killed_at < EPOCHS - 1
    killed = checkpoint_state(killed_dir / "checkpoints" / "last.ckpt")
    assert killed["global_step"] == (killed_at + 1) * STEPS_PER_EPOCH  # a completed epoch

    last = killed_dir / "checkpoints" / "last.ckpt"
    train(compose_cfg("train", schedule(jacquard_root, resumed_dir, f"ckpt_path={last}")))
    resumed = checkpoint_state(resumed_dir / "checkpoints" / "last.ckpt")
    assert (resumed["epoch"], resumed["global_step"]) == (whole["epoch"], whole["global_step"])
    # the resumed process trained only the epochs the killed one had not completed
    assert logged_epochs(resumed_dir) == list(range(killed_at + 1, EPOCHS))
    optimizer = resumed["optimizer_states"][0]["state"]
    assert int(next(iter(optimizer.values()))["step"]) == EPOCHS * STEPS_PER_EPOCH
    for name, weight in whole["state_dict"].items():  # same data order, same Adam state
        torch.testing.assert_close(resumed["state_dict"][name], weight, rtol=1e-4, atol=1e-5)


def test_resuming_in_place_continues_the_run_folder_and_its_metrics(jacquard_root, tmp_path):
    train(compose_cfg("train", schedule(jacquard_root, tmp_path, "trainer.max_epochs=2")))
    last = tmp_path / "checkpoints" / "last.ckpt"
    resumed = schedule(jacquard_root, tmp_path, "trainer.max_epochs=3", f"ckpt_path={last}")
    train(compose_cfg("train", resumed))
    assert checkpoint_state(last)["global_step"] == 3 * STEPS_PER_EPOCH
    assert logged_epochs(tmp_path) == [0, 1, 2]  # the first two epochs' rows kept
    result = json.loads((tmp_path / "result.json").read_text())
    assert result["best_checkpoint"] == str(tmp_path / "checkpoints" / "best.ckpt")
