"""What a refused, interrupted or killed command leaves behind: nothing, or nothing the next
start does not clean. Real processes, real signals, real files and a real read-only mount."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from datasets_fixtures import make_jacquard
from test_export import write_checkpoint
from training_fixtures import REPO, compose_cfg, ggcnn_schedule

from pegg.inference.files.staging import STAGING_OWNER
from pegg.training.run import train

PREDICT = "import sys; from pegg.cli.predict import main; sys.exit(main(sys.argv[1:]))"
# as a user runs them: one line, no traceback (the suite's conftest asks for tracebacks)
ENV = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"} | {"OMP_NUM_THREADS": "1"}


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    """A tiny network and a folder of 60 RGB-D frames: long enough to stop mid-way."""
    root = tmp_path_factory.mktemp("frames")
    model = root / "tiny.ckpt"
    write_checkpoint(model, name="ggcnn2", modality="rgbd", size=96)
    folder = root / "scenes"
    folder.mkdir()
    rng = np.random.default_rng(0)
    for i in range(60):
        rgb = rng.integers(0, 256, (96, 128, 3), dtype=np.uint8)
        cv2.imwrite(str(folder / f"s{i:03d}.png"), rgb)
        np.save(folder / f"s{i:03d}_depth.npy", np.full((96, 128), 0.5, np.float32))
    return model, folder


def default_sigint() -> None:
    """In the child before it starts: SIGINT as at a terminal. A suite started in the background
    (``cmd &``, nohup) ignores SIGINT, the child would inherit that, and Python then installs no
    Ctrl-C handler."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start_predict(model, folder, out):
    return subprocess.Popen(
        [sys.executable, "-c", PREDICT, str(model), str(folder), "--out", str(out), "--quiet"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
        preexec_fn=default_sigint,
    )


def staging_folders(out: Path) -> list[Path]:
    return sorted(out.parent.glob(f".{out.name}.*"))


def stop_mid_way(proc, out, sig, timeout=240.0):
    """Send ``sig`` once the staging folder holds a few frames' results; returns stderr."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        staged = staging_folders(out)
        if staged and len(list(staged[0].glob("*.json"))) >= 3:
            proc.send_signal(sig)
            break
        time.sleep(0.02)
    _, err = proc.communicate(timeout=60)
    return err


def test_sigterm_removes_the_staging_folder_and_says_so_in_one_line(frames, tmp_path):
    model, folder = frames
    out = tmp_path / "predictions"
    proc = start_predict(model, folder, out)
    err = stop_mid_way(proc, out, signal.SIGTERM)
    assert proc.returncode == 128 + signal.SIGTERM, err[-2000:]
    assert err.strip().splitlines()[-1] == "pegg: interrupted: stopped by SIGTERM"
    assert "Traceback" not in err
    assert staging_folders(out) == [] and not out.exists()  # nothing written, nothing left


def test_sigint_is_one_line_and_leaves_nothing(frames, tmp_path):
    model, folder = frames
    out = tmp_path / "predictions"
    proc = start_predict(model, folder, out)
    err = stop_mid_way(proc, out, signal.SIGINT)
    assert proc.returncode == 130, err[-2000:]
    assert err.strip().splitlines()[-1] == "pegg: interrupted: stopped by SIGINT (Ctrl-C)"
    assert staging_folders(out) == [] and not out.exists()


def test_a_killed_runs_staging_folder_is_removed_by_the_next_start(frames, tmp_path):
    model, folder = frames
    out = tmp_path / "predictions"
    proc = start_predict(model, folder, out)
    stop_mid_way(proc, out, signal.SIGKILL)
    assert proc.returncode == -signal.SIGKILL
    [left] = staging_folders(out)  # SIGKILL runs no clean-up: the folder stays
    assert (left / STAGING_OWNER).read_text().strip() == str(proc.pid)
    # a live process's staging folder beside it is not touched
    alive = tmp_path / f".{out.name}.live"
    alive.mkdir()
    (alive / STAGING_OWNER).write_text(f"{os.getpid()}\n")

    rerun = start_predict(model, folder, out)
    _, err = rerun.communicate(timeout=600)
    assert rerun.returncode == 0, err[-2000:]
    assert staging_folders(out) == [alive]
    assert len(list(out.glob("*.json"))) == 60 and not (out / STAGING_OWNER).exists()


def test_a_resumed_run_removes_a_killed_checkpoint_writes_temporary_file(tmp_path):
    root = tmp_path / "jacquard"
    make_jacquard(root, count=6, size=96)
    run = tmp_path / "run"
    train(compose_cfg("train", ggcnn_schedule(root, run, 2, "trainer.max_epochs=1")))
    last = run / "checkpoints" / "last.ckpt"
    # what a kill during the next checkpoint write leaves: a part of a file under the temp name
    partial = run / "checkpoints" / ".last.ckpt.k1ll3d.tmp.ckpt"
    partial.write_bytes(last.read_bytes()[:1000])
    resumed = ggcnn_schedule(root, run, 2, "trainer.max_epochs=2", f"ckpt_path={last}")
    train(compose_cfg("train", resumed))
    assert not partial.exists()
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == ["best.ckpt", "last.ckpt"]


def run_train(*overrides, cwd=REPO):
    return subprocess.run(
        [sys.executable, str(REPO / "train.py"), *overrides],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=ENV,
        timeout=300,
    )


@pytest.fixture
def read_only(tmpfs):
    done = subprocess.run(["mount", "-o", "remount,ro", str(tmpfs)], capture_output=True)
    if done.returncode != 0:
        pytest.skip(f"cannot remount read-only: {done.stderr!r}")
    return tmpfs


def test_a_run_folder_on_a_read_only_filesystem_is_one_line(read_only):
    done = run_train(f"hydra.run.dir={read_only}/run")
    assert done.returncode == 2, done.stderr[-2000:]
    assert done.stderr.strip() == (
        f"pegg: configuration error: hydra.run.dir: '{read_only}/run' cannot be written "
        f"({read_only} is on a read-only filesystem), expected a folder this user can write "
        "(e.g. hydra.run.dir=runs/<name>)"
    )
    assert list(read_only.iterdir()) == []


def test_the_default_run_folder_under_a_read_only_working_folder_is_one_line(read_only):
    done = run_train(cwd=read_only)
    assert done.returncode == 2, done.stderr[-2000:]
    [line] = done.stderr.strip().splitlines()
    assert line.startswith("pegg: configuration error: hydra.run.dir: ")
    assert "is on a read-only filesystem" in line


@pytest.mark.parametrize(
    "command, seed", [("train.py", "-1"), ("train.py", "4294967296"), ("eval.py", "-1")]
)
def test_a_seed_numpy_cannot_take_is_refused_before_any_work(tmp_path, command, seed):
    run = tmp_path / "run"
    done = subprocess.run(
        [sys.executable, str(REPO / command), f"seed={seed}", f"hydra.run.dir={run}"],
        capture_output=True,
        text=True,
        env=ENV,
        timeout=300,
    )
    assert done.returncode == 2, done.stderr[-2000:]
    assert done.stderr.strip() == (
        f"pegg: configuration error: seed: {seed}, "
        "expected a whole number from 0 to 4294967295 (2**32 - 1)"
    )
    assert not run.exists()


def test_bad_training_images_leave_no_run_folder(tmp_path):
    root = tmp_path / "jacquard"
    make_jacquard(root, count=6, size=96)
    for image in root.rglob("*_RGB.png"):
        image.write_bytes(b"garbage!")
    run = tmp_path / "run"
    done = run_train(
        "data=jacquard",
        f"data.root={root}",
        "data.input_size=64",
        "data.num_workers=0",
        f"hydra.run.dir={run}",
    )
    assert done.returncode == 2
    [line] = done.stderr.strip().splitlines()
    assert line.startswith(f"pegg: data error: {root}") and "not a PNG file" in line
    assert not run.exists()


@pytest.mark.parametrize("seed", [-1, 2**32, 1.5, "abc", True])
@pytest.mark.parametrize("config", ["train", "eval", "prepare"])
def test_every_command_refuses_a_seed_outside_numpys_range(config, seed):
    from pegg.errors import ConfigError
    from pegg.training.config_checks import (
        check_eval_values,
        check_prepare_values,
        check_train_values,
    )

    check = {"train": check_train_values, "eval": check_eval_values}.get(config)
    cfg = compose_cfg(config, [f"seed={seed}"])
    with pytest.raises(ConfigError, match=r"^seed: .*expected a whole number from 0 to 4294967295"):
        (check or check_prepare_values)(cfg)
    cfg = compose_cfg(config, ["seed=4294967295"])
    (check or check_prepare_values)(cfg)  # the largest seed is fine
