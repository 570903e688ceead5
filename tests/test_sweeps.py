"""The sweeps expand to exactly the paper's runs, and a smoke ablation runs end to end."""

import subprocess
import sys
from pathlib import Path

import pytest
from datasets_fixtures import make_jacquard
from hydra import compose, initialize_config_dir
from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.override_parser.overrides_parser import OverridesParser

from pegg.cli.common import CONFIG_DIR

REPO = Path(__file__).resolve().parents[1]
ABLATION = [
    "maxpool_mish_smoothl1",
    "strided_relu_smoothl1",
    "strided_mish_mse",
    "strided_mish_smoothl1",
]


def sweep_config(name, *overrides):
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        return compose(
            "train",
            overrides=[f"sweep={name}", "paths.output_dir=/tmp/pegg-sweep", *overrides],
            return_hydra_config=True,
        )


def expand(cfg) -> list[dict[str, str]]:
    """The jobs Hydra's basic sweeper launches for the sweep's params, as key -> value."""
    params = [f"{k}={v}" for k, v in cfg.hydra.sweeper.params.items()]
    parsed = OverridesParser.create().parse_overrides(params)
    batches = BasicSweeper.split_arguments(parsed, max_batch_size=None)
    return [dict(o.split("=", 1) for o in job) for batch in batches for job in batch]


def test_ablation_sweep_is_the_papers_eight_runs():
    jobs = expand(sweep_config("ablation"))
    assert sorted((j["ablation"], j["modality"]) for j in jobs) == sorted(
        (a, m) for a in ABLATION for m in ["d", "rgbd"]
    )
    assert {j["data.input_size"] for j in jobs} == {"480"} and set(jobs[0]) == {
        "ablation",
        "modality",
        "data.input_size",
    }


def test_input_size_sweep_is_four_sizes_by_two_modalities():
    jobs = expand(sweep_config("input_size"))
    assert sorted((j["data.input_size"], j["modality"]) for j in jobs) == sorted(
        (str(s), m) for s in [224, 304, 320, 480] for m in ["d", "rgbd"]
    )
    assert all(set(j) == {"data.input_size", "modality"} for j in jobs)


def test_baselines_sweep_is_four_models_at_two_sizes():
    jobs = expand(sweep_config("baselines"))
    assert sorted((j["model"], j["data.input_size"]) for j in jobs) == sorted(
        (m, str(s)) for m in ["ggcnn", "ggcnn2", "grconvnet", "pegg"] for s in [224, 480]
    )
    assert {j["modality"] for j in jobs} == {"rgbd"}


def test_optuna_sweep_searches_lr_batch_size_and_beta():
    cfg = sweep_config("optuna")
    assert cfg.hydra.sweeper._target_.endswith("OptunaSweeper")
    assert cfg.hydra.sweeper.direction == "maximize" and cfg.objective == "val/acc"
    assert set(cfg.hydra.sweeper.params) == {"module.lr", "data.batch_size", "loss.beta"}


@pytest.mark.parametrize("name", ["ablation", "input_size", "baselines", "optuna"])
def test_sweeps_share_one_group_folder_and_results_callback(name):
    cfg = sweep_config(name)
    assert cfg.logger.wandb.group == name
    assert f"/sweeps/{name}/" in cfg.hydra.sweep.dir
    assert cfg.hydra.callbacks.results._target_ == "pegg.sweeps.SweepResults"


def test_budget_is_set_in_one_place_for_every_run():
    smoke = sweep_config("ablation", "budget=smoke")
    paper = sweep_config("ablation", "budget=paper")
    assert (smoke.trainer.max_epochs, smoke.data.batches_per_epoch) == (1, 2)
    assert (paper.trainer.max_epochs, paper.data.batches_per_epoch) == (50, 1000)


@pytest.mark.parametrize("name", ["ablation", "input_size", "baselines"])
def test_a_budget_never_overrides_the_swept_input_size(name):
    """The sweeper's params reach every job as command-line overrides, above any budget."""
    plain, smoke = expand(sweep_config(name)), expand(sweep_config(name, "budget=smoke"))
    assert plain == smoke and all("data.input_size" in job for job in smoke)
    job = smoke[-1]
    cfg = sweep_config(name, "budget=smoke", *(f"{k}={v}" for k, v in job.items()))
    assert cfg.data.input_size == int(job["data.input_size"]) and cfg.trainer.max_epochs == 1


def test_a_size_given_on_the_command_line_replaces_the_swept_ones():
    cfg = sweep_config("input_size")
    params = [f"{k}={v}" for k, v in cfg.hydra.sweeper.params.items()]
    parsed = OverridesParser.create().parse_overrides([*params, "data.input_size=64,96"])
    jobs = [
        dict(o.split("=", 1) for o in job)
        for batch in BasicSweeper.split_arguments(parsed, max_batch_size=None)
        for job in batch
    ]
    assert sorted((j["data.input_size"], j["modality"]) for j in jobs) == sorted(
        (s, m) for s in ["64", "96"] for m in ["d", "rgbd"]
    )


def test_the_sweeps_share_one_base_file_and_are_real_files():
    folder = Path(CONFIG_DIR) / "sweep"
    assert folder.is_dir() and not folder.is_symlink()
    sweeps = sorted(p.stem for p in folder.glob("*.yaml"))
    assert sweeps == ["ablation", "baselines", "cv", "input_size", "optuna"]
    for name in sweeps:
        text = (folder / f"{name}.yaml").read_text()
        assert "  - base/common\n" in text and "mode: MULTIRUN" not in text


def test_smoke_ablation_runs_end_to_end_and_fills_the_table(tmp_path):
    data = tmp_path / "jacquard"
    make_jacquard(data, count=8, size=96)
    sweep_dir = tmp_path / "sweep"
    proc = subprocess.run(
        [
            sys.executable,
            str(REPO / "train.py"),
            "-m",
            "sweep=ablation",
            "budget=smoke",
            "data.input_size=64",
            "data=jacquard",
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
    table = (sweep_dir / "results.md").read_text()
    for combination in ABLATION:
        row = next(line for line in table.splitlines() if line.startswith(f"| {combination}"))
        cells = [c.strip() for c in row.strip("|").split("|")[1:]]
        assert len(cells) == 2 and all("failed" not in c and "not run" not in c for c in cells)
    assert "(paper 91.0)" in table and "(paper 51.7)" in table
    assert (sweep_dir / "results.png").stat().st_size > 0
    assert len((sweep_dir / "results.csv").read_text().strip().splitlines()) == 9
