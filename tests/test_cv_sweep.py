"""``sweep=cv``: Cornell cross-validation over ``data.fold``, ending in a table of every fold and
their mean ± std (``SweepResults(mean_std=True)``)."""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from datasets_fixtures import make_cornell
from hydra import compose, initialize_config_dir
from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.override_parser.overrides_parser import OverridesParser

from pegg.cli.common import CONFIG_DIR
from pegg.sweeps import SweepResults, collect_results, results_table

REPO = Path(__file__).resolve().parents[1]
#: Fake folds: fold -> test accuracy (fold 3 failed).
FOLDS = {0: 0.90, 1: 0.80, 2: 0.85, 3: None, 4: 0.95}


def jobs(*overrides: str) -> list[dict[str, str]]:
    """The runs Hydra's basic sweeper launches for ``sweep=cv`` and ``overrides``."""
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose(
            "train",
            ["sweep=cv", "paths.output_dir=/tmp/pegg-cv", *(o for o in overrides if "," not in o)],
            return_hydra_config=True,
        )
    params = [f"{k}={v}" for k, v in cfg.hydra.sweeper.params.items()]
    extra = [o for o in overrides if "," in o]  # swept on the command line: after the params
    parsed = OverridesParser.create().parse_overrides([*params, *extra])
    batches = BasicSweeper.split_arguments(parsed, max_batch_size=None)
    return [dict(o.split("=", 1) for o in job) for batch in batches for job in batch]


def fake_folds(sweep_dir: Path, modality: str | None = None) -> None:
    for fold, accuracy in FOLDS.items():
        job = sweep_dir / str(len(list(sweep_dir.glob("*"))))
        (job / ".hydra").mkdir(parents=True)
        overrides = [f"data.fold={fold}", *([f"modality={modality}"] if modality else [])]
        (job / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides))
        if accuracy is None:
            result = {"status": "failed", "error": "ValueError: fold must be an integer in [0, 2]"}
        else:
            result = {"status": "ok", "metrics": {"test/acc": accuracy}}
        (job / "result.json").write_text(json.dumps(result))


def rows(markdown: str) -> dict[str, list[str]]:
    table = [line for line in markdown.splitlines() if line.startswith("| ")][1:]
    return {
        cells[0]: cells[1:]
        for cells in ([c.strip() for c in line.strip("|").split("|")] for line in table)
    }


def test_cv_sweep_runs_folds_0_to_k_minus_1_on_cornell():
    assert [j["data.fold"] for j in jobs()] == ["0", "1", "2", "3", "4"]
    assert [j["data.fold"] for j in jobs("k=3")] == ["0", "1", "2"]
    assert [j["data.fold"] for j in jobs("data.fold=1,3")] == ["1", "3"]
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose("train", ["sweep=cv", "paths.output_dir=/tmp/x"], return_hydra_config=True)
    assert cfg.data._target_.endswith("CornellDataModule")
    assert cfg.hydra.callbacks.results.mean_std is True and "/sweeps/cv/" in cfg.hydra.sweep.dir


def test_table_lists_every_fold_and_the_mean_and_std_of_the_scored_ones(tmp_path):
    fake_folds(tmp_path)
    paths = SweepResults(rows="data.fold", columns="modality", mean_std=True).report(tmp_path)
    table = rows(paths["md"].read_text())
    assert {fold: cells for fold, cells in table.items() if fold != "mean ± std"} == {
        "0": ["90.0"],
        "1": ["80.0"],
        "2": ["85.0"],
        "3": ["failed"],
        "4": ["**95.0**"],
    }
    scored = [a for a in FOLDS.values() if a is not None]
    mean, std = 100 * statistics.fmean(scored), 100 * statistics.stdev(scored)
    assert (mean, round(std, 1)) == (87.5, 6.5)
    assert table["mean ± std"] == [f"{mean:.1f} ± {std:.1f} (4 of 5 rows)"]
    assert "Last row: mean ± std of each column over its rows" in paths["md"].read_text()


def test_each_swept_modality_is_a_column_with_its_own_mean(tmp_path):
    fake_folds(tmp_path, "d")
    fake_folds(tmp_path, "rgbd")
    markdown = results_table(
        collect_results(tmp_path),
        rows="data.fold",
        columns="modality",
        mean_std=True,
    )
    header = next(line for line in markdown.splitlines() if line.startswith("| data.fold"))
    assert header == "| data.fold | modality=d | modality=rgbd |"
    assert rows(markdown)["mean ± std"] == ["87.5 ± 6.5 (4 of 5 rows)"] * 2


def test_without_mean_std_there_is_no_summary_row(tmp_path):
    fake_folds(tmp_path)
    paths = SweepResults(rows="data.fold", columns="modality").report(tmp_path)
    assert "mean ± std" not in paths["md"].read_text()


@pytest.mark.slow
def test_smoke_cv_sweep_runs_two_folds_end_to_end(tmp_path):
    data = tmp_path / "cornell"
    make_cornell(data, count=10)
    sweep_dir = tmp_path / "sweep"
    proc = subprocess.run(
        [
            sys.executable,
            str(REPO / "train.py"),
            "-m",
            "sweep=cv",
            "k=2",
            "budget=smoke",
            "data.input_size=64",
            f"data.root={data}",
            "logger=csv",
            f"hydra.sweep.dir={sweep_dir}",
            "trainer.enable_progress_bar=false",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    table = rows((sweep_dir / "results.md").read_text())
    assert set(table) == {"0", "1", "mean ± std"}
    assert all("failed" not in cell for cells in table.values() for cell in cells)
    assert " ± " in table["mean ± std"][0]
