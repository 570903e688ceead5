"""Nothing lost when the disk fills, a process is killed mid-write or two runs collide: real
files, a real small filesystem (a tmpfs, skipped where it cannot be mounted), real SIGKILLs and
real training processes."""

import errno
import io
import json
import os
import signal
import subprocess
import sys
import time

import pytest
import torch
from fault_fixtures import small_filesystem
from training_fixtures import REPO, ggcnn_schedule

from pegg import atomic
from pegg.inference.files.staging import staged_folder
from pegg.training.checkpoint import AtomicCheckpointIO, save_checkpoint
from pegg.training.module import GraspModule
from pegg.training.run_lock import LOCK_FILE, RunFolderBusy, claimed_run_folder, lock_holder

TESTS = REPO / "tests"


@pytest.fixture
def umask_022():
    old = os.umask(0o022)
    yield
    os.umask(old)


def io_bytes(obj):
    """The size of ``torch.save(obj)`` in bytes."""
    buffer = io.BytesIO()
    torch.save(obj, buffer)
    return buffer.getbuffer().nbytes


def without_full_errors():
    return {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}


def run_train(*args, **env):
    """``train.py`` in a subprocess: (status, stderr lines that are not blank)."""
    proc = subprocess.run(
        [sys.executable, "-W", "ignore", str(REPO / "train.py"), *args],
        capture_output=True,
        text=True,
        env={**without_full_errors(), "OMP_NUM_THREADS": "1", **env},
        timeout=300,
    )
    return proc.returncode, [line for line in proc.stderr.splitlines() if line.strip()]


# --- the writer --------------------------------------------------------------------------------


@pytest.mark.parametrize(("umask", "mode"), [(0o022, 0o644), (0o077, 0o600)])
def test_a_replaced_file_gets_the_umask_mode_and_leaves_no_temporary(tmp_path, umask, mode):
    old = os.umask(umask)
    try:
        atomic.write_json(tmp_path / "result.json", {"status": "ok"})
    finally:
        os.umask(old)
    assert json.loads((tmp_path / "result.json").read_text()) == {"status": "ok"}
    assert (tmp_path / "result.json").stat().st_mode & 0o777 == mode
    assert [p.name for p in tmp_path.iterdir()] == ["result.json"]


def test_an_error_while_writing_keeps_the_previous_copy(tmp_path):
    path = tmp_path / "summary.json"
    atomic.write_text(path, "old")
    with pytest.raises(RuntimeError, match="half way"):
        with atomic.replacing(path) as f:
            f.write("new, partial")
            raise RuntimeError("half way")
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]


def test_a_full_disk_is_a_user_error_naming_the_folder_and_the_bytes(tmp_path):
    error = atomic.disk_full_error(tmp_path, "last.ckpt", 1_234_567)
    assert isinstance(error, OSError)
    assert error.report().startswith(
        f"pegg: disk full: {tmp_path}: no space left to write last.ckpt, which needs "
        "1,234,567 bytes (1.23 MB), "
    )
    wrapped = RuntimeError("save failed")
    wrapped.__cause__ = OSError(errno.ENOSPC, "No space left on device")
    assert atomic.is_disk_full(wrapped)
    assert not atomic.is_disk_full(OSError(errno.EACCES, "Permission denied"))


def test_imported_checkpoints_and_new_output_folders_follow_the_umask(tmp_path, umask_022):
    ckpt = save_checkpoint(
        GraspModule({"name": "ggcnn"}, modality="d", input_size=32), tmp_path / "a.ckpt"
    )
    assert ckpt.stat().st_mode & 0o777 == 0o644
    with staged_folder(tmp_path / "export", ["model.json"]) as staging:
        (staging / "model.json").write_text("{}")
    assert (tmp_path / "export").stat().st_mode & 0o777 == 0o755
    assert (tmp_path / "export" / "model.json").stat().st_mode & 0o777 == 0o644


# --- a full disk -------------------------------------------------------------------------------


def test_a_full_disk_keeps_the_previous_checkpoint_whole(tmp_path):
    with small_filesystem(tmp_path / "small", 512) as small:
        path = small / "checkpoints" / "last.ckpt"
        writer = AtomicCheckpointIO()
        writer.save_checkpoint({"epoch": 0, "w": torch.zeros(10_000)}, path)  # 40 kB
        big = {"epoch": 1, "w": torch.ones(200_000)}  # 800 kB
        with pytest.raises(atomic.DiskFull) as caught:
            writer.save_checkpoint(big, path)
        assert torch.load(path, weights_only=True)["epoch"] == 0
        assert sorted(p.name for p in path.parent.iterdir()) == ["last.ckpt"]
        buffer = io_bytes(big)
        assert caught.value.report().startswith(
            f"pegg: disk full: {path.parent}: no space left to write last.ckpt, which needs "
            f"{buffer:,} bytes ({buffer / 1e6:.3g} MB), "
        )


def test_a_full_disk_while_streaming_a_file_or_staging_a_folder_keeps_the_old_outputs(tmp_path):
    with small_filesystem(tmp_path / "small", 64) as small:
        atomic.write_text(small / "results.csv", "old\n")
        with pytest.raises(atomic.DiskFull, match=r"which needs at least [\d,]+ bytes") as caught:
            with atomic.replacing(small / "results.csv") as f:
                for _ in range(1000):
                    f.write("x" * 1000)
        assert caught.value.report().startswith(f"pegg: disk full: {small}: ")
        assert (small / "results.csv").read_text() == "old\n"
        with pytest.raises(atomic.DiskFull, match=r"no space left to write predictions, "):
            with staged_folder(small / "predictions", ["grasps.csv"]) as staging:
                (staging / "grasps.csv").write_bytes(bytes(1_000_000))
        assert sorted(p.name for p in small.iterdir()) == ["results.csv"]


def test_a_training_whose_disk_fills_after_epoch_0_keeps_its_checkpoint_and_says_one_line(
    small_jacquard_root, tmp_path
):
    """The run folder is a 16 MiB filesystem that a callback fills when epoch 1 starts: epoch 1's
    ``last.ckpt`` cannot be written, epoch 0's stays loadable, the error is one line."""
    with small_filesystem(tmp_path / "run", 16 * 1024) as run:
        overrides = ggcnn_schedule(
            small_jacquard_root,
            None,
            2,
            "trainer.max_epochs=2",
            "+callbacks.fill._target_=fault_fixtures.FillDisk",
            f"+callbacks.fill.folder={run}",
        )
        status, lines = run_train(
            *overrides,
            f"hydra.run.dir={run}",
            PYTHONPATH=os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]),
        )
        assert status == 2, "\n".join(lines)
        assert [line for line in lines if line.startswith("pegg:")] == lines[-1:]
        assert lines[-1].startswith(
            f"pegg: disk full: {run / 'checkpoints'}: no space left to write "
        )
        assert " bytes (" in lines[-1] and not any("Traceback" in line for line in lines)
        last = torch.load(run / "checkpoints" / "last.ckpt", weights_only=True)
        assert last["epoch"] == 0 and last["global_step"] == 2
        assert not list((run / "checkpoints").glob(".*"))  # no temporary left
        if (run / "result.json").exists():  # never a partial one
            json.loads((run / "result.json").read_text())


# --- a kill during a write ---------------------------------------------------------------------

WRITER = """
import sys, torch
from pegg.training.checkpoint import AtomicCheckpointIO
io = AtomicCheckpointIO()
for generation in range(1, 10**6):
    state = {"generation": generation, "w": torch.full((1_000_000,), generation)}
    io.save_checkpoint(state, sys.argv[1])
    print(generation, flush=True)
"""


def test_a_kill_during_checkpoint_writes_leaves_the_old_or_the_new_copy_whole(tmp_path):
    """``$TMPDIR`` on another filesystem (where Lightning's own writer stages its file) and a
    4 MB checkpoint rewritten in a loop (fsyncs included), killed with SIGKILL mid-loop."""
    path = tmp_path / "checkpoints" / "last.ckpt"
    with small_filesystem(tmp_path / "tmpdir", 64 * 1024) as tmpdir:
        proc = subprocess.Popen(
            [sys.executable, "-c", WRITER, str(path)],
            stdout=subprocess.PIPE,
            text=True,
            env={**os.environ, "TMPDIR": str(tmpdir), "OMP_NUM_THREADS": "1"},
        )
        assert proc.stdout.readline().strip() == "1"  # complete copies written
        assert proc.stdout.readline().strip() == "2"
        time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        assert proc.returncode == -signal.SIGKILL
        state = torch.load(path, weights_only=True)
        assert state["generation"] >= 2
        assert torch.equal(state["w"], torch.full((1_000_000,), state["generation"]))
        assert not list(tmpdir.iterdir())  # nothing was staged in $TMPDIR


# --- two runs into one folder ------------------------------------------------------------------

HOLDER = """
import sys, time
from pegg.training.run_lock import claimed_run_folder
with claimed_run_folder(sys.argv[1]):
    print("held", flush=True)
    time.sleep(120)
"""


def hold_lock(folder):
    proc = subprocess.Popen(
        [sys.executable, "-c", HOLDER, str(folder)], stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_a_held_run_folder_is_refused_naming_the_holder_and_its_kill_releases_it(tmp_path):
    run = tmp_path / "run"
    holder = hold_lock(run)
    try:
        assert lock_holder(run / LOCK_FILE) == holder.pid
        before = {p.name: p.stat().st_mtime_ns for p in run.iterdir()}
        with pytest.raises(RunFolderBusy) as caught:
            with claimed_run_folder(run):
                pass
        assert f"is in use by a running run (process {holder.pid}, " in caught.value.report()
        assert {p.name: p.stat().st_mtime_ns for p in run.iterdir()} == before
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(timeout=30)
    with claimed_run_folder(run):  # the kernel dropped the dead process's lock
        assert lock_holder(run / LOCK_FILE) == os.getpid()


def test_a_stale_lock_file_of_a_dead_process_does_not_block(tmp_path):
    dead = subprocess.Popen(["true"])
    dead.wait()
    (tmp_path / LOCK_FILE).write_text(f"{dead.pid}\n")
    with claimed_run_folder(tmp_path) as folder:
        assert folder == tmp_path
        assert lock_holder(tmp_path / LOCK_FILE) == os.getpid()
        with claimed_run_folder(tmp_path):  # re-entrant within the process
            pass
    with claimed_run_folder(tmp_path):  # released after the outer block
        pass


@pytest.mark.slow
def test_a_second_training_into_a_running_runs_folder_is_refused_naming_the_first(
    small_jacquard_root, tmp_path
):
    run = tmp_path / "run"
    overrides = ggcnn_schedule(small_jacquard_root, None, 3, "trainer.max_epochs=1000")
    first = subprocess.Popen(
        [sys.executable, str(REPO / "train.py"), *overrides, f"hydra.run.dir={run}"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
    )
    try:
        deadline = time.monotonic() + 120
        while lock_holder(run / LOCK_FILE, wait_s=0) != first.pid:
            assert first.poll() is None and time.monotonic() < deadline, "first run not started"
            time.sleep(0.2)
        status, lines = run_train(*overrides, "seed=4321", f"hydra.run.dir={run}")
        assert first.poll() is None, "the first run ended before the second started"
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait(timeout=30)
    assert status == 2
    assert lines == [
        f"pegg: configuration error: hydra.run.dir='{run}' is in use by a running run "
        f"(process {first.pid}, lock {run / LOCK_FILE}); two runs never share a folder: wait "
        "for it to end or choose a new folder"
    ]
    assert "seed=4321" not in (run / ".hydra" / "overrides.yaml").read_text()
