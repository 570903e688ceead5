"""``python -m pegg.sim`` and ``python -m pegg.sim.table`` under a huge trial count and Ctrl-C:
an estimate and a bound before any work; after SIGINT one line, the finished cells reported and
kept by the next run."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_sim_cli import one_line_exit

from pegg.cli.sim import duration, estimate_seconds
from pegg.cli.sim import main as sim_main
from pegg.cli.sim_table import main as table_main
from pegg.sim.table import cell_path, read_cell

SRC = str(Path(__file__).resolve().parents[1] / "src")


def test_a_million_trials_are_refused_with_an_estimate_before_any_work(
    tmp_path, capsys, monkeypatch
):
    out = tmp_path / "run"
    line = one_line_exit(sim_main, capsys, monkeypatch, ["--trials", "1000000", "--out", str(out)])
    assert line.startswith("pegg: configuration error: --trials 1000000: about ")
    assert "days" in line and "--max-trials 1000 allows; pass --max-trials 1000000" in line
    assert not out.exists()


def test_the_estimate_grows_with_trials_objects_and_pixels():
    one = estimate_seconds("static", 1, 5)
    assert estimate_seconds("static", 10, 5) == 10 * one
    assert estimate_seconds("clutter", 1, 5) == 1.3 * 5 * one
    assert estimate_seconds("static", 1, 5, 320) > one
    assert (
        duration(30) == "30 s" and duration(5400) == "1.5 h" and duration(2 * 86400) == "2.0 days"
    )


def test_the_table_bounds_its_trials_too(tmp_path, capsys, monkeypatch):
    argv = ["--trials", "5000", "--networks", "oracle", "--out", str(tmp_path / "t")]
    line = one_line_exit(table_main, capsys, monkeypatch, argv)
    assert line.startswith("pegg: configuration error: --trials 5000: about ")


def _table(out: Path, scenarios: str, **popen) -> subprocess.Popen:
    argv = [sys.executable, "-m", "pegg.sim.table", "--networks", "oracle", "--noise", "off"]
    argv += ["--trials", "1", "--clutter-trials", "1", "--objects", "3", "--size", "64"]
    argv += ["--scenarios", scenarios, "--out", str(out)]
    env = {**os.environ, "PYTHONPATH": SRC, "PYTHONUNBUFFERED": "1"}
    # SIGINT as at a terminal, even when the suite runs in the background (which ignores it)
    popen.setdefault("preexec_fn", lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    return subprocess.Popen(
        argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **popen
    )


@pytest.mark.slow  # two interpreters and a trial: about 50 s on a loaded 2-core machine
def test_ctrl_c_reports_the_finished_cells_and_a_rerun_keeps_them(tmp_path):
    out = tmp_path / "table"
    run = _table(out, "static,clutter")
    assert run.stdout is not None
    lines = []
    deadline = time.monotonic() + 600
    for line in run.stdout:  # wait for the static cell to finish, then press Ctrl-C
        lines.append(line)
        if line.startswith("oracle noise off static:") or time.monotonic() > deadline:
            break
    run.send_signal(signal.SIGINT)
    _, err = run.communicate(timeout=300)
    assert run.returncode == 130, (lines, err)
    assert err.strip().splitlines() == [
        f"pegg: interrupted: 1 finished cell(s) in {out / 'results.md'}; the same command goes "
        "on from there"
    ]
    assert "oracle (antipodal labeller) | off | " in (out / "results.md").read_text()
    static = cell_path(out, "oracle", "off", "static")
    assert read_cell(static).trials == 1
    assert not cell_path(out, "oracle", "off", "clutter").exists()
    assert json.loads((out / "table.json").read_text())["pipeline"] == "metric"
    before = static.stat().st_mtime_ns
    again = _table(out, "static")
    stdout, err = again.communicate(timeout=300)
    assert again.returncode == 0, err
    assert "oracle noise off static: kept " in stdout
    assert static.stat().st_mtime_ns == before


def test_a_rerun_with_other_settings_into_the_same_out_is_refused(tmp_path, capsys, monkeypatch):
    (tmp_path / "table.json").write_text(json.dumps({"seed": 0, "size": 160, "pipeline": "crop"}))
    argv = ["--networks", "oracle", "--out", str(tmp_path)]
    line = one_line_exit(table_main, capsys, monkeypatch, argv)
    assert line == (
        f"pegg: configuration error: --out {tmp_path}: its cells were run with pipeline 'crop', "
        "not pipeline 'metric'; choose another --out"
    )


def test_a_network_without_a_training_scale_on_the_metric_pipeline_is_one_line(
    tmp_path, capsys, monkeypatch
):
    import torch

    from pegg.card import CARD_KEY
    from pegg.training.module import GraspModule

    module = GraspModule({"name": "ggcnn"}, modality="d", input_size=64)
    path = tmp_path / "net.ckpt"
    state = {"state_dict": module.state_dict(), "hyper_parameters": dict(module.hparams)}
    torch.save({**state, CARD_KEY: module.card().to_json()}, path)  # a card without a scale
    line = one_line_exit(sim_main, capsys, monkeypatch, ["--ckpt", str(path), "--size", "64"])
    assert line == (
        f"pegg: configuration error: --ckpt {path}: records no training scale (metres per input "
        "pixel), which --pipeline metric needs; use --pipeline crop"
    )


def test_cells_without_a_settings_record_are_taken_for_the_crop_pipeline(
    tmp_path, capsys, monkeypatch
):
    cell = cell_path(tmp_path, "oracle", "off", "static")
    cell.parent.mkdir(parents=True)
    cell.write_text("trial,attempts,cleared\n0,1,1\n")
    line = one_line_exit(
        table_main, capsys, monkeypatch, ["--networks", "oracle", "--out", str(tmp_path)]
    )
    assert "its cells were run with pipeline 'crop', not pipeline 'metric'" in line
