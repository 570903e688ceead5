"""Specification of `pegg.sweeps`: a sweep's results.csv, results.md (the paper's table), chart."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import cv2
import pytest
import yaml
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate
from omegaconf import OmegaConf

from pegg.cli.common import CONFIG_DIR
from pegg.cli.sweeps import main
from pegg.sweeps import (
    NO_RESULT,
    SweepResults,
    collect_results,
    parse_overrides,
    results_table,
    write_results,
)

ABLATIONS = [
    "maxpool_mish_smoothl1",
    "strided_relu_smoothl1",
    "strided_mish_mse",
    "strided_mish_smoothl1",
]
PUBLISHED = {
    "maxpool_mish_smoothl1": {"d": 51.7, "rgbd": 78.7},
    "strided_relu_smoothl1": {"d": 71.9, "rgbd": 71.9},
    "strided_mish_mse": {"d": 62.9, "rgbd": 83.1},
    "strided_mish_smoothl1": {"d": 87.6, "rgbd": 91.0},
}
TITLE = "Ablation (Cornell object-wise): accuracy %"
# job number -> what its result.json says (Hydra numbers the grid ablation-major, modality-minor)
OUTCOMES = {
    0: {"status": "ok", "metrics": {"val/acc": 0.40, "test/acc": 0.412}},
    1: {"status": "ok", "metrics": {"val/acc": 0.60, "test/acc": 0.655}},
    2: {"status": "ok", "metrics": {"val/acc": 0.55, "test/acc": 0.598}},
    3: {"status": "failed", "error": "RuntimeError: CUDA out of memory"},
    4: {"status": "ok", "metrics": {"val/acc": 0.85, "test/acc": 0.873}},
    5: {"status": "ok", "metrics": {"val/acc": 0.69, "val/acc_best": 0.701}},  # no test/acc
    6: None,  # crashed before writing result.json
    7: {"status": "ok", "metrics": {"val/acc": 0.80, "test/acc": 0.812}},
}


def _write_job(job_dir: Path, overrides: list[str], result: dict | None, size: int = 64) -> None:
    (job_dir / ".hydra").mkdir(parents=True)
    (job_dir / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides))
    (job_dir / ".hydra" / "config.yaml").write_text(yaml.safe_dump({"data": {"input_size": size}}))
    if result is not None:
        (job_dir / "result.json").write_text(json.dumps({"overrides": overrides, **result}))


@pytest.fixture
def ablation_dir(tmp_path: Path) -> Path:
    """The ablation grid: 4 combinations x 2 modalities, job 3 failed, job 6 without result.json."""
    sweep = tmp_path / "ablation"
    for job, result in OUTCOMES.items():
        ablation, modality = ABLATIONS[job // 2], ["d", "rgbd"][job % 2]
        overrides = [
            "sweep=ablation",
            f"ablation={ablation}",
            f"modality={modality}",
            "+budget=smoke",
        ]
        _write_job(sweep / str(job), overrides, result)
    return sweep


def _grid(markdown: str) -> dict[str, dict[str, str]]:
    """The markdown table as {row label: {column header: cell text}}."""
    lines = [line for line in markdown.splitlines() if line.startswith("|")]
    split = [[cell.strip() for cell in line.strip("|").split("|")] for line in lines]
    header, body = split[0], split[2:]
    return {row[0]: dict(zip(header[1:], row[1:], strict=True)) for row in body}


def _ablation_table(ablation_dir: Path) -> str:
    records = collect_results(ablation_dir)
    return results_table(records, "ablation", "modality", PUBLISHED, TITLE, "test/acc")


# --- collecting ------------------------------------------------------------------------------


def test_overrides_become_string_values_without_plus_prefixes():
    assert parse_overrides(["+budget=smoke", "++a.b=0.1", "input_size=480"]) == {
        "budget": "smoke",
        "a.b": "0.1",
        "input_size": "480",
    }


def test_collect_results_gives_one_record_per_job_in_job_order(ablation_dir):
    records = collect_results(ablation_dir)
    assert [r["job"] for r in records] == [str(j) for j in range(8)]
    assert records[4]["overrides"] == {
        "sweep": "ablation",
        "ablation": "strided_mish_mse",
        "modality": "d",
        "budget": "smoke",
    }
    assert (records[4]["status"], records[4]["metric"], records[4]["value"]) == (
        "ok",
        "test/acc",
        0.873,
    )
    assert records[4]["input_size"] == 64


def test_failed_and_crashed_jobs_are_failed_records_with_their_error(ablation_dir):
    records = collect_results(ablation_dir)
    assert (records[3]["status"], records[3]["error"]) == (
        "failed",
        "RuntimeError: CUDA out of memory",
    )
    assert (records[6]["status"], records[6]["error"]) == ("failed", NO_RESULT)
    assert records[6]["overrides"]["ablation"] == "strided_mish_smoothl1"  # from overrides.yaml
    assert records[3]["value"] is None and records[6]["value"] is None


def test_a_missing_metric_falls_back_to_the_first_present(ablation_dir):
    record = collect_results(ablation_dir)[5]
    assert (record["metric"], record["value"]) == ("val/acc_best", 0.701)


def test_a_status_that_is_neither_ok_nor_failed_is_an_error_naming_the_file(tmp_path):
    _write_job(tmp_path / "0", ["modality=d"], {"status": "done"})
    with pytest.raises(ValueError, match=r"0/result.json: field 'status'"):
        collect_results(tmp_path)


# --- results.csv -----------------------------------------------------------------------------


def test_results_csv_has_one_row_per_job_with_overrides_status_and_value(ablation_dir):
    paths = write_results(ablation_dir, collect_results(ablation_dir), "ablation", "modality")
    with paths["csv"].open() as file:
        rows = list(csv.DictReader(file))
    assert [row["job"] for row in rows] == [str(j) for j in range(8)]
    assert {k: rows[4][k] for k in ("ablation", "modality", "budget", "status", "metric")} == {
        "ablation": "strided_mish_mse",
        "modality": "d",
        "budget": "smoke",
        "status": "ok",
        "metric": "test/acc",
    }
    assert float(rows[4]["value"]) == 0.873
    assert rows[4]["input_size_used"] == "64"
    assert (rows[6]["status"], rows[6]["value"], rows[6]["error"]) == ("failed", "", NO_RESULT)


# --- results.md ------------------------------------------------------------------------------


def test_table_has_every_cell_of_the_grid_in_the_papers_row_order(ablation_dir):
    grid = _grid(_ablation_table(ablation_dir))
    assert list(grid) == ABLATIONS
    assert all(list(cells) == ["modality=d", "modality=rgbd"] for cells in grid.values())


def test_cells_show_percent_with_the_paper_figure_beside_them(ablation_dir):
    grid = _grid(_ablation_table(ablation_dir))
    assert grid["maxpool_mish_smoothl1"]["modality=d"] == "41.2 (paper 51.7)"
    assert grid["strided_mish_smoothl1"]["modality=rgbd"] == "**81.2** (paper 91.0)"


def test_failed_runs_are_cells_saying_failed(ablation_dir):
    grid = _grid(_ablation_table(ablation_dir))
    assert grid["strided_relu_smoothl1"]["modality=rgbd"] == "failed (paper 71.9)"
    assert grid["strided_mish_smoothl1"]["modality=d"] == "failed (paper 87.6)"


def test_the_best_cell_of_each_column_is_bold_and_only_it(ablation_dir):
    grid = _grid(_ablation_table(ablation_dir))
    bold = {
        c: [r for r, cells in grid.items() if "**" in cells[c]]
        for c in ["modality=d", "modality=rgbd"]
    }
    assert bold == {"modality=d": ["strided_mish_mse"], "modality=rgbd": ["strided_mish_smoothl1"]}
    assert grid["strided_mish_mse"]["modality=d"] == "**87.3** (paper 62.9)"


def test_a_fallback_metric_is_marked_and_explained(ablation_dir):
    markdown = _ablation_table(ablation_dir)
    assert _grid(markdown)["strided_mish_mse"]["modality=rgbd"] == "70.1† (paper 83.1)"
    assert "job 5 `val/acc_best`" in markdown


def test_heading_gives_title_metric_run_counts_and_the_comparison(ablation_dir):
    markdown = _ablation_table(ablation_dir)
    assert markdown.startswith(f"# {TITLE}\n")
    assert "Metric: `test/acc`, in %." in markdown
    assert "Runs: 8 (6 ok, 2 failed)." in markdown
    assert "This run's numbers vs the paper's published figures" in markdown
    assert "Input size actually used (data.input_size): 64 px." in markdown
    assert "Common overrides: `sweep=ablation`, `budget=smoke`." in markdown
    assert (
        "- job 6 (sweep=ablation ablation=strided_mish_smoothl1 modality=d budget=smoke): "
        "no result.json (crashed?)" in markdown
    )


def test_a_cell_the_paper_lacks_shows_a_dash_and_an_unrun_one_says_so(tmp_path):
    _write_job(
        tmp_path / "0",
        ["model=ggcnn", "input_size=224"],
        {"status": "ok", "metrics": {"test/acc": 0.5}},
    )
    published = {"ggcnn": {"480": 74.2}}
    grid = _grid(results_table(collect_results(tmp_path), "model", "input_size", published))
    assert grid["ggcnn"] == {
        "input_size=224": "**50.0** (paper —)",
        "input_size=480": "not run (paper 74.2)",
    }


def test_several_runs_in_a_cell_show_their_mean(tmp_path):
    for job, (seed, acc) in enumerate([("1", 0.8), ("2", 0.6)]):
        overrides = ["model=pegg", "modality=d", f"seed={seed}"]
        _write_job(tmp_path / str(job), overrides, {"status": "ok", "metrics": {"test/acc": acc}})
    markdown = results_table(collect_results(tmp_path), "model", "modality")
    assert _grid(markdown)["pegg"]["modality=d"] == "**70.0 (mean of 80.0, 60.0)**"
    assert (
        "Other overrides that vary (a cell with several runs shows their mean): `seed`." in markdown
    )


def test_without_rows_and_columns_the_table_lists_runs_best_first(tmp_path):
    trials = {0: 0.61, 1: None, 2: 0.75, 3: 0.50}
    for job, acc in trials.items():
        result = (
            {"status": "failed", "error": "ValueError: nan loss"}
            if acc is None
            else {"status": "ok", "metrics": {"val/acc": acc - 0.1, "val/acc_best": acc}}
        )
        _write_job(tmp_path / str(job), [f"module.lr=0.00{job + 1}", "data.batch_size=8"], result)
    markdown = results_table(collect_results(tmp_path), metric="val/acc_best", title="Optuna")
    rows = [line.split("|")[1:-1] for line in markdown.splitlines() if line.startswith("| ")]
    assert [cell.strip() for cell in rows[0]] == ["job", "module.lr", "status", "val/acc_best %"]
    assert [[cell.strip() for cell in row] for row in rows[1:]] == [
        ["2", "0.003", "ok", "75.0"],
        ["0", "0.001", "ok", "61.0"],
        ["3", "0.004", "ok", "50.0"],
        ["1", "0.002", "failed", "failed"],
    ]
    assert "Common overrides: `data.batch_size=8`." in markdown


# --- results.png -----------------------------------------------------------------------------


def _assert_chart(path: Path) -> None:
    image = cv2.imread(str(path))
    assert image is not None, f"{path} is not a readable image"
    height, width, channels = image.shape
    assert channels == 3 and height > 200 and width > 400
    assert image.std() > 10  # bars and text, not a blank canvas


def test_results_png_is_a_chart_of_the_grid(ablation_dir):
    paths = write_results(
        ablation_dir, collect_results(ablation_dir), "ablation", "modality", PUBLISHED, TITLE
    )
    _assert_chart(paths["png"])


def test_results_png_of_a_list_sweep_is_a_chart_too(ablation_dir):
    paths = write_results(ablation_dir, collect_results(ablation_dir), title="list")
    _assert_chart(paths["png"])


# --- callback and command line ---------------------------------------------------------------


def _expect_all_files(sweep: Path) -> None:
    for name in ("results.csv", "results.md", "results.png"):
        assert (sweep / name).stat().st_size > 0, name


def _save_multirun_yaml(sweep: Path) -> None:
    settings = {"_target_": "pegg.sweeps.SweepResults", "title": TITLE, "rows": "ablation"}
    settings |= {"columns": "modality", "metric": "test/acc", "published": PUBLISHED}
    config = {"hydra": {"callbacks": {"results": settings}}}
    (sweep / "multirun.yaml").write_text(yaml.safe_dump(config))


def test_cli_rebuilds_the_files_with_the_settings_of_multirun_yaml(ablation_dir):
    _save_multirun_yaml(ablation_dir)
    command = [sys.executable, "-m", "pegg.sweeps", str(ablation_dir)]
    out = subprocess.run(command, check=True, capture_output=True, text=True).stdout
    _expect_all_files(ablation_dir)
    markdown = (ablation_dir / "results.md").read_text()
    assert markdown.startswith(f"# {TITLE}\n")
    assert _grid(markdown)["strided_mish_smoothl1"]["modality=rgbd"] == "**81.2** (paper 91.0)"
    assert markdown in out and str(ablation_dir / "results.png") in out


def test_cli_options_replace_the_saved_layout_and_drop_its_paper_figures(ablation_dir):
    _save_multirun_yaml(ablation_dir)
    main([str(ablation_dir), "--rows", "modality", "--columns", "ablation", "--metric", "val/acc"])
    grid = _grid((ablation_dir / "results.md").read_text())
    assert list(grid) == ["d", "rgbd"]
    assert grid["d"]["ablation=maxpool_mish_smoothl1"] == "40.0"


def test_cli_reports_a_folder_without_jobs_clearly(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)  # the one-line report
    with pytest.raises(SystemExit) as exit_info:
        main([str(tmp_path)])
    assert exit_info.value.code == 2
    assert "no job folders" in capsys.readouterr().err


@pytest.mark.parametrize("sweep", ["ablation", "baselines", "input_size", "optuna"])
def test_the_sweep_configs_build_the_callback_and_it_writes_the_results(sweep, ablation_dir):
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose(
            "train", [f"sweep={sweep}", f"hydra.sweep.dir={ablation_dir}"], return_hydra_config=True
        )
    callback = instantiate(cfg.hydra.callbacks.results)
    assert isinstance(callback, SweepResults)
    callback.on_multirun_end(cfg)
    _expect_all_files(ablation_dir)
    if sweep == "ablation":
        grid = _grid((ablation_dir / "results.md").read_text())
        assert grid["strided_mish_smoothl1"]["modality=rgbd"] == "**81.2** (paper 91.0)"


def test_a_real_hydra_multirun_ends_with_the_results(tmp_path):
    """A tiny Hydra app (no training) whose jobs write result.json; the callback runs at the end."""
    (tmp_path / "app.yaml").write_text(
        textwrap.dedent(f"""\
        size: 1
        kind: a
        hydra:
          sweep: {{dir: {tmp_path / "sweep"}, subdir: "${{hydra.job.num}}"}}
          callbacks:
            results:
              _target_: pegg.sweeps.SweepResults
              rows: size
              columns: kind
              published: {{"2": {{b: 50.0}}}}
        """)
    )
    (tmp_path / "app.py").write_text(
        textwrap.dedent("""\
        import json, pathlib
        import hydra
        from hydra.core.hydra_config import HydraConfig

        @hydra.main(version_base="1.3", config_path=".", config_name="app")
        def run(cfg):
            if cfg.kind == "b" and cfg.size == 1:
                return  # as if killed before writing result.json
            out = pathlib.Path(HydraConfig.get().runtime.output_dir)
            metrics = {"test/acc": cfg.size / 10 + (cfg.kind == "b") / 100}
            (out / "result.json").write_text(json.dumps({"status": "ok", "metrics": metrics}))

        run()
        """)
    )
    run = [sys.executable, "app.py", "-m", "size=1,2", "kind=a,b"]
    subprocess.run(run, cwd=tmp_path, check=True, capture_output=True)
    markdown = (tmp_path / "sweep" / "results.md").read_text()
    main([str(tmp_path / "sweep")])  # the CLI finds the same settings in Hydra's multirun.yaml
    assert (tmp_path / "sweep" / "results.md").read_text() == markdown
    assert _grid(markdown) == {
        "2": {"kind=a": "**20.0** (paper —)", "kind=b": "**21.0** (paper 50.0)"},
        "1": {"kind=a": "10.0 (paper —)", "kind=b": "failed (paper —)"},
    }


def test_the_callback_logs_instead_of_failing_the_finished_sweep(tmp_path, caplog):
    config = OmegaConf.create({"hydra": {"sweep": {"dir": str(tmp_path)}}})
    SweepResults().on_multirun_end(config)
    assert "python -m pegg.sweeps" in caplog.text and "no job folders" in caplog.text


def test_override_values_are_kept_as_written():
    assert parse_overrides(["data.input_size=480", 'model="pegg"', "tag=it's"]) == {
        "data.input_size": "480",
        "model": '"pegg"',
        "tag": "it's",
    }
