"""Specification of the closed-loop table writer (``python -m pegg.sim.table``), on fake trials."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
from test_sim_cli import one_line_exit

from pegg.cli.sim_table import main
from pegg.sim.table import PAPER, cell_path, read_cells, table_markdown, write_report

FIELDS = ["trial", "scenario", "objects", "attempts", "cleared", "success", "outcomes"]


def _cell(out: Path, network: str, noise: str, scenario: str, trials: list[tuple[int, int]]):
    """A fake cell file: one row per trial, ``(attempts, cleared)``."""
    path = cell_path(out, network, noise, scenario)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=FIELDS)
        writer.writeheader()
        for i, (attempts, cleared) in enumerate(trials):
            writer.writerow(
                {
                    "trial": i,
                    "scenario": scenario,
                    "objects": "duck",
                    "attempts": attempts,
                    "cleared": cleared,
                    "success": cleared == 1,
                    "outcomes": "lifted",
                }
            )


@pytest.fixture
def out(tmp_path) -> Path:
    _cell(tmp_path, "sim_pegg_rgbd", "off", "static", [(1, 1)] * 9 + [(1, 0)])
    _cell(tmp_path, "sim_pegg_rgbd", "off", "dynamic", [(1, 1)] * 3 + [(1, 0)])
    _cell(tmp_path, "sim_pegg_rgbd", "off", "clutter", [(6, 5), (7, 4)])
    _cell(tmp_path, "oracle", "on", "static", [(1, 1), (1, 1)])
    return tmp_path


def test_cells_count_attempts_and_lifts(out):
    cells = {(c.network, c.noise, c.scenario): c for c in read_cells(out)}
    clutter = cells["sim_pegg_rgbd", "off", "clutter"]
    assert (clutter.trials, clutter.attempts, clutter.lifted) == (2, 13, 9)
    assert cells["sim_pegg_rgbd", "off", "static"].rate == pytest.approx(0.9)


def test_table_rows_give_rates_counts_and_overall(out):
    text = table_markdown(read_cells(out))
    lines = text.splitlines()
    assert lines[0] == "| network | depth noise | static % | dynamic % | clutter % | overall % |"
    pegg = next(line for line in lines if line.startswith("| PEGG-Net RGB-D | off |"))
    # 9/10, 3/4, 9/13 (2 scenes); overall (9 + 3 + 9) / (10 + 4 + 13) = 77.8 %
    assert pegg == (
        "| PEGG-Net RGB-D | off | 90.0 (9/10) | 75.0 (3/4) | 69.2 (9/13, 2 scenes) | 77.8 |"
    )
    oracle = next(line for line in lines if line.startswith("| oracle"))
    assert (
        oracle == "| oracle (antipodal labeller) | on | 100.0 (2/2) | not run | not run | 100.0 |"
    )
    assert "| PEGG-Net RGB-D | on |" not in text  # no cell with noise on: no row


def test_the_paper_row_closes_the_table(out):
    last = table_markdown(read_cells(out)).splitlines()[-1]
    assert last.startswith("| paper: PEGG-Net RGB-D, real robot")
    assert "96.4 / 93.1 / 87.0 | 92.8 / 90.0 / 85.0 | 89.7 / 86.1 / 90.1 | 90.2 |" in last
    assert PAPER["overall"] == (90.2,)


def test_report_writes_markdown_and_chart(out):
    md, png = write_report(out, "seed 0")
    assert md.read_text().count("| PEGG-Net RGB-D |") == 1
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_report_only_rebuilds_from_the_cells(out, capsys):
    assert main(["--report-only", "--out", str(out), "--networks", "oracle"]) == 0
    assert "90.0 (9/10)" in capsys.readouterr().out
    assert (out / "results.md").is_file()


def test_report_without_cells_says_what_to_run(tmp_path):
    with pytest.raises(FileNotFoundError, match="no cell files"):
        write_report(tmp_path)


def _one_line(capsys, monkeypatch, argv: list[str]) -> str:
    return one_line_exit(main, capsys, monkeypatch, argv)


def test_an_unknown_network_is_refused_listing_the_choices(capsys, monkeypatch):
    line = _one_line(capsys, monkeypatch, ["--networks", "nope", "--report-only"])
    assert line.startswith(
        "pegg: configuration error: --networks: nope not shipped; expected oracle or one of"
    )


def test_no_network_is_one_line(tmp_path, capsys, monkeypatch):
    line = _one_line(capsys, monkeypatch, ["--networks", ",", "--out", str(tmp_path)])
    assert line.startswith(
        "pegg: configuration error: --networks: no network given; expected oracle or"
    )
    assert list(tmp_path.iterdir()) == []


def test_report_only_without_cells_is_one_line_and_writes_nothing(tmp_path, capsys, monkeypatch):
    line = _one_line(capsys, monkeypatch, ["--report-only", "--out", str(tmp_path)])
    assert line == (
        f"pegg: configuration error: --report-only --out {tmp_path}: no cell files under "
        f"{tmp_path / 'cells'}, expected the cells of earlier trials (run without --report-only "
        "first)"
    )
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("argv", "line"),
    [
        (["--seed", "-5"], "--seed -5: expected a whole number >= 0 (the trials' random seed)"),
        (["--size", "8"], "--size 8: expected a whole number >= 32 (the camera image's side in"),
        (["--threads", "0"], "--threads 0: expected a whole number >= 1 (torch CPU threads)"),
        (["--scenarios", "static,fly"], "--scenarios 'fly': expected some of static, dynamic"),
        (["--scenarios", ","], "--scenarios '': expected some of static, dynamic, clutter"),
    ],
)
def test_bad_flags_are_one_line_before_any_trial(tmp_path, capsys, monkeypatch, argv, line):
    got = _one_line(capsys, monkeypatch, [*argv, "--networks", "oracle", "--out", str(tmp_path)])
    assert got.startswith(f"pegg: configuration error: {line}")
    assert list(tmp_path.iterdir()) == []


def test_a_damaged_cell_file_is_one_data_error_line(out, capsys, monkeypatch):
    damaged = cell_path(out, "oracle", "off", "static")
    damaged.write_text("trial,attempts\n0,one\n")
    line = _one_line(capsys, monkeypatch, ["--report-only", "--out", str(out)])
    assert line.startswith(f"pegg: data error: {damaged}: not a cell file of python -m pegg.sim")
    assert line.endswith("expected one trial per row with whole-number attempts and cleared")
