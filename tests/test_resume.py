"""Kill and resume: ``last.ckpt`` is the latest completed epoch, and a run killed with SIGKILL
continues from it with no epoch or step redone, ending where an uninterrupted run ends.

The uninterrupted, the killed and the resumed runs are compared weight by weight, so all three run
as ``train.py`` processes with one thread each and deterministic kernels: CPU kernels reduce in an
order that depends on the thread count, and two processes with different counts (or the test
process, whose count depends on the machine) may differ by more than rounding."""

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


# One thread for every kernel library, in every run that is compared.
ONE_THREAD = {name: "1" for name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")}


def train_process(overrides, run_dir) -> subprocess.Popen:
    """``train.py`` with ``overrides`` into ``run_dir``, one thread, deterministic kernels."""
    return subprocess.Popen(
        [
            sys.executable,
            str(REPO / "train.py"),
            *overrides,
            "trainer.deterministic=true",
            f"hydra.run.dir={run_dir}",
        ],
        env={**os.environ, **ONE_THREAD},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def train_to_end(overrides, run_dir, timeout=300.0) -> None:
    proc = train_process(overrides, run_dir)
    _, err = proc.communicate(timeout=timeout)
    assert proc.returncode == 0, f"train.py failed (rc {proc.returncode}): {err[-2000:]}"


def kill_after_epoch(overrides, run_dir, epoch, timeout=300.0):
    """Run ``train.py`` and SIGKILL it as soon as ``last.ckpt`` holds ``epoch``; returns the
    epoch the file holds after the kill."""
    proc = train_process(overrides, run_dir)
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
    train_to_end(schedule(jacquard_root, None), whole_dir)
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
    train_to_end(schedule(jacquard_root, None, f"ckpt_path={last}"), resumed_dir)
    resumed = checkpoint_state(resumed_dir / "checkpoints" / "last.ckpt")
    assert (resumed["epoch"], resumed["global_step"]) == (whole["epoch"], whole["global_step"])
    # the resumed process trained only the epochs the killed one had not completed
    assert logged_epochs(resumed_dir) == list(range(killed_at + 1, EPOCHS))
    optimizer = resumed["optimizer_states"][0]["state"]
    assert int(next(iter(optimizer.values()))["step"]) == EPOCHS * STEPS_PER_EPOCH
    # same data order, same Adam state, same kernels and thread count: the same weights
    for name, weight in whole["state_dict"].items():
        torch.testing.assert_close(resumed["state_dict"][name], weight, rtol=1e-5, atol=1e-6)


def test_resuming_in_place_continues_the_run_folder_and_its_metrics(jacquard_root, tmp_path):
    train(compose_cfg("train", schedule(jacquard_root, tmp_path, "trainer.max_epochs=2")))
    last = tmp_path / "checkpoints" / "last.ckpt"
    resumed = schedule(jacquard_root, tmp_path, "trainer.max_epochs=3", f"ckpt_path={last}")
    train(compose_cfg("train", resumed))
    assert checkpoint_state(last)["global_step"] == 3 * STEPS_PER_EPOCH
    assert logged_epochs(tmp_path) == [0, 1, 2]  # the first two epochs' rows kept
    result = json.loads((tmp_path / "result.json").read_text())
    assert result["best_checkpoint"] == str(tmp_path / "checkpoints" / "best.ckpt")
