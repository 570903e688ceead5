"""``python -m pegg.sim``'s flags (issue 13): bad values are refused before any work, naming the
flag (argparse, exit status 2), and a run never overwrites an earlier run's ``trials.csv``."""

from __future__ import annotations

import re
import time

import pytest
import torch

from pegg.cli.sim import fresh_run_folder, main, parse_args


def _refusal(capsys, argv: list[str]) -> str:
    with pytest.raises(SystemExit) as exit_:
        parse_args(argv)
    assert exit_.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines[0].startswith("usage: python -m pegg.sim")
    return lines[-1]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--size", "0"], "--size must be at least 32; got 0"),
        (["--size", "31"], "--size must be at least 32; got 31"),
        (["--objects", "0"], "--objects must be at least 1; got 0"),
        (["--trials", "0"], "--trials must be at least 1; got 0"),
        (["--threads", "0"], "--threads must be at least 1; got 0"),
        (["--device", "banana"], "--device 'banana' is not a torch device; expected e.g. cpu"),
    ],
)
def test_bad_flags_are_refused_naming_the_flag(capsys, argv, message):
    assert _refusal(capsys, argv).startswith(f"python -m pegg.sim: error: {message}")


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has CUDA")
def test_cuda_without_cuda_is_one_clear_line(capsys):
    line = _refusal(capsys, ["--device", "cuda"])
    assert re.fullmatch(
        r"python -m pegg\.sim: error: --device cuda: CUDA is not available here "
        r"\((torch is built without CUDA|no GPU visible)\); use --device cpu",
        line,
    )


def test_an_out_folder_with_trials_is_refused_unless_overwrite(tmp_path, capsys):
    (tmp_path / "trials.csv").write_text("trial\n0\n")
    line = _refusal(capsys, ["--out", str(tmp_path)])
    assert line == (
        f"python -m pegg.sim: error: --out {tmp_path} already holds trials.csv from an earlier "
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
