"""Issue 21, items 7 and 8: what comes before the ``pegg:`` line. Python warnings raised before a
user error are dropped (shown when the command succeeds), log lines that compiled libraries
write to file descriptor 2 are held and dropped on failure, pictures are written whole, and the
simulator's bad flags are one line, as a user sees them at the real entry points."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from pathlib import Path

import cv2
import numpy as np
import pytest
from fault_fixtures import small_filesystem

from pegg.atomic import DiskFull
from pegg.errors import ConfigError, one_line_errors
from pegg.native_stderr import held_native_stderr
from pegg.viz import save_png

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def one_line(monkeypatch):
    """Errors as the user sees them: one line, not the traceback the test suite asks for."""
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)


def run_entry_point(args: list[str], cwd: Path) -> tuple[int, list[str]]:
    """Run ``python *args`` as a user would (warnings on, no ``HYDRA_FULL_ERROR``): its exit
    status and its non-empty stderr lines."""
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    proc = subprocess.run(
        [sys.executable, *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        env={**env, "OMP_NUM_THREADS": "1", "PYTHONWARNINGS": "default"},
        timeout=300,
    )
    return proc.returncode, [line for line in proc.stderr.splitlines() if line.strip()]


# --- Python warnings (item 8) -----------------------------------------------------------------


@one_line_errors
def _warns_then(outcome: str) -> int:
    warnings.warn("torch says: something is deprecated", UserWarning, stacklevel=1)
    if outcome == "user error":
        raise ConfigError("--flag 3: expected at most 2")
    if outcome == "bug":
        raise RuntimeError("a bug")
    return 0


def test_a_warning_before_a_user_error_is_dropped_leaving_one_line(capsys, one_line):
    with pytest.raises(SystemExit) as caught:
        _warns_then("user error")
    assert caught.value.code == 2
    assert capsys.readouterr().err == "pegg: configuration error: --flag 3: expected at most 2\n"


def test_a_warning_of_a_command_that_succeeds_is_shown(one_line):
    with pytest.warns(UserWarning, match="something is deprecated"):
        assert _warns_then("success") == 0


def test_a_bug_keeps_its_warnings_and_its_traceback(one_line):
    with pytest.warns(UserWarning, match="something is deprecated"):
        with pytest.raises(RuntimeError, match="a bug"):
            _warns_then("bug")


# --- log lines of compiled code on file descriptor 2 (item 8) ---------------------------------


def test_native_log_lines_of_a_failed_call_are_dropped(capfd):
    with pytest.raises(RuntimeError, match="cannot read"):
        with held_native_stderr():
            os.write(2, b"E0000 frontend.cc:417] Error parsing model.xml\n")
            raise RuntimeError("cannot read")
    assert capfd.readouterr().err == ""


def test_native_log_lines_of_a_call_that_succeeds_are_shown_less_the_noise(capfd):
    with held_native_stderr():
        os.write(2, b"pybullet build time: Jan 29 2025 23:17:20\n")
        os.write(2, b"[ WARNING ] the CPU lacks AVX512\n")
        os.write(
            2,
            b"WARNING: All log messages before absl::InitializeLog() is called are written to "
            b"STDERR\n",
        )
    assert capfd.readouterr().err == "[ WARNING ] the CPU lacks AVX512\n"


def test_the_simulator_is_one_line_without_pybullets_build_banner(tmp_path):
    status, lines = run_entry_point(["-m", "pegg.sim", "--seed", "-5"], tmp_path)
    assert status == 2
    assert lines == [
        "pegg: configuration error: --seed -5: expected a whole number >= 0 (the trials' "
        "random seed)"
    ]
    assert list(tmp_path.iterdir()) == []


# --- pictures written whole; a full disk is one line -------------------------------------------


def test_a_picture_on_a_full_disk_is_disk_full_and_the_old_picture_is_kept(tmp_path):
    with small_filesystem(tmp_path / "small", 64) as small:
        old = save_png(np.zeros((8, 8, 3), np.uint8), small / "episode.png")
        noise = np.random.default_rng(0).integers(0, 256, (300, 400, 3), dtype=np.uint8)
        with pytest.raises(DiskFull, match=f"^{small}: no space left to write episode.png, "):
            save_png(noise, old)
        assert (cv2.imread(str(old)) == 0).all() and cv2.imread(str(old)).shape == (8, 8, 3)
        assert sorted(p.name for p in small.iterdir()) == ["episode.png"]


def test_predict_after_a_scale_warning_on_a_full_disk_is_one_line(tmp_path):
    from test_export import write_checkpoint

    write_checkpoint(tmp_path / "net.ckpt", name="ggcnn2", size=96)
    frames = tmp_path / "frames"
    frames.mkdir()
    rng = np.random.default_rng(0)
    cv2.imwrite(str(frames / "a.png"), rng.integers(0, 256, (480, 640, 3), dtype=np.uint8))
    np.save(frames / "a_depth.npy", np.full((480, 640), 0.6, np.float32))
    predict = "from pegg.cli.predict import main; main()"
    with small_filesystem(tmp_path / "small", 64) as small:
        args = ["-c", predict, "net.ckpt", "frames", "--out", str(small / "out"), "--quiet"]
        status, lines = run_entry_point(args, tmp_path)  # no intrinsics: a ScaleWarning first
        assert status == 2 and len(lines) == 1, lines
        assert lines[0].startswith(f"pegg: disk full: {small}: no space left to write out, ")
        assert list(small.iterdir()) == []


# --- export / predict output folders on other filesystems ---------------------------------------


def test_an_out_linking_to_another_filesystem_is_filled_without_crossing_it(tmp_path):
    from pegg.inference.files.staging import staged_folder

    with small_filesystem(tmp_path / "other", 256) as other:
        (other / "models").mkdir()
        link = tmp_path / "out"
        link.symlink_to(other / "models")
        with staged_folder(link, ["model.json"]) as staging:
            (staging / "model.json").write_text("{}\n")
        assert (other / "models" / "model.json").read_text() == "{}\n"
        assert sorted(p.name for p in (other / "models").iterdir()) == ["model.json"]


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux's /proc")
def test_an_out_where_no_folder_can_be_made_is_one_input_error():
    from pegg.inference.errors import InputError
    from pegg.inference.files.staging import staged_folder

    with pytest.raises(
        InputError, match=r"^--out /proc/pegg-out: cannot be written .*; choose another folder"
    ):
        with staged_folder(Path("/proc/pegg-out"), ["model.json"]):
            pass
