"""``python -m pegg.sim``'s flags (issues 13, 21): bad values are refused before any work with one
``pegg: configuration error`` line naming the flag (exit status 2), and a run never overwrites an
earlier run's ``trials.csv``."""

from __future__ import annotations

import re
import time

import pytest
import torch

from pegg.cli.sim import fresh_run_folder, main, parse_args

CONFIG = "pegg: configuration error: "


def one_line_exit(command, capsys, monkeypatch, argv: list[str]) -> str:
    """The one stderr line ``command(argv)`` ends with (exit status 2), as a user sees it."""
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    with pytest.raises(SystemExit) as exit_:
        command(argv)
    assert exit_.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


def _refusal(capsys, monkeypatch, argv: list[str]) -> str:
    return one_line_exit(main, capsys, monkeypatch, argv)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--size", "0"], "--size 0: expected a whole number >= 32 (the camera image's side in"),
        (["--size", "31"], "--size 31: expected a whole number >= 32"),
        (["--objects", "0"], "--objects 0: expected a whole number >= 1 (objects in a clutter"),
        (["--trials", "0"], "--trials 0: expected a whole number >= 1 (trials to run)"),
        (["--threads", "0"], "--threads 0: expected a whole number >= 1 (CPU threads)"),
        (["--seed", "-5"], "--seed -5: expected a whole number >= 0 (the trials' random seed)"),
        (["--seed", "abc"], "--seed: invalid int value: 'abc' (see python -m pegg.sim --help)"),
        (["--scenario", "x"], "--scenario: invalid choice: 'x'"),
        (["--device", "banana"], "--device 'banana' is not a torch device; expected e.g. cpu"),
    ],
)
def test_bad_flags_are_one_line_naming_the_flag(capsys, monkeypatch, tmp_path, argv, message):
    monkeypatch.chdir(tmp_path)
    assert _refusal(capsys, monkeypatch, argv).startswith(CONFIG + message)
    assert list(tmp_path.iterdir()) == []  # nothing written


@pytest.mark.parametrize("under", [False, True])
def test_an_out_that_is_a_file_is_one_line_and_the_file_is_kept(
    capsys, monkeypatch, tmp_path, under
):
    file = tmp_path / "notes.txt"
    file.write_text("mine\n")
    out = file / "run" if under else file
    where = f"lies under {file}, a file" if under else "is a file"
    assert _refusal(capsys, monkeypatch, ["--out", str(out)]) == (
        f"{CONFIG}--out {out}: {where}, expected a folder (a new or an empty one)"
    )
    assert file.read_text() == "mine\n" and sorted(tmp_path.iterdir()) == [file]


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has CUDA")
def test_cuda_without_cuda_is_one_clear_line(capsys, monkeypatch):
    line = _refusal(capsys, monkeypatch, ["--device", "cuda"])
    assert re.fullmatch(
        r"pegg: configuration error: --device cuda: CUDA is not available here "
        r"\((torch is built without CUDA|no GPU visible)\); use --device cpu",
        line,
    )


def test_an_out_folder_with_trials_is_refused_unless_overwrite(tmp_path, capsys, monkeypatch):
    (tmp_path / "trials.csv").write_text("trial\n0\n")
    line = _refusal(capsys, monkeypatch, ["--out", str(tmp_path)])
    assert line == (
        f"{CONFIG}--out {tmp_path} already holds trials.csv from an earlier "
        "run; choose another folder, leave --out out (a new folder per run) or pass --overwrite"
    )
    assert parse_args(["--out", str(tmp_path), "--overwrite"]).overwrite
    assert (tmp_path / "trials.csv").read_text() == "trial\n0\n"


def test_fresh_run_folders_differ_within_one_second(tmp_path):
    stamp = time.strftime("%Y-%m-%d_%H-%M-%S")
    first, second = fresh_run_folder(tmp_path), fresh_run_folder(tmp_path)
    assert first != second and first.is_dir() and second.is_dir()
    if first.name == stamp:  # the clock did not tick between the two
        assert second.name == f"{stamp}-2"


def test_two_runs_without_out_keep_both_results(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = ["--scenario", "static", "--trials", "1", "--size", "64"]
    assert main(argv) == 0
    (first,) = (tmp_path / "logs" / "sim" / "static").glob("*/trials.csv")
    results = first.read_text()
    assert main(argv) == 0
    runs = sorted((tmp_path / "logs" / "sim" / "static").glob("*/trials.csv"))
    assert len(runs) == 2 and first in runs
    assert first.read_text() == results
