"""User errors at the entry points: one line on stderr naming the file or key, exit status 2,
the traceback only with ``--debug`` / ``HYDRA_FULL_ERROR=1``; and a run never writes into a
folder holding another run's records."""

import json
import os
import subprocess
import sys

import pytest
from omegaconf import OmegaConf
from torch.utils.data import DataLoader, Dataset
from training_fixtures import REPO, compose_cfg, tiny

from pegg.cli.common import FreshRunFolder
from pegg.errors import ConfigError, DataError
from pegg.training.results import RunFolderInUse, check_run_folder
from pegg.training.run import fit


def run_cli(args, cwd, **env):
    base = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    proc = subprocess.run(
        [sys.executable, "-W", "ignore", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        env={**base, "OMP_NUM_THREADS": "1", **env},
        timeout=300,
    )
    return proc.returncode, [line for line in proc.stderr.splitlines() if line.strip()]


def test_a_configuration_error_is_one_line_and_the_traceback_only_with_debug(tmp_path):
    args = [str(REPO / "train.py"), "data=cornell", f"data.root={tmp_path}/none", "logger=none"]
    status, lines = run_cli([*args, f"hydra.run.dir={tmp_path}/a"], tmp_path)
    assert status == 2
    assert lines == [
        f"pegg: configuration error: data.root='{tmp_path}/none' does not exist or is not a "
        "folder; point data.root at your copy of the dataset (see docs/datasets.md, "
        "'The datasets', for the expected layout)"
    ]
    status, lines = run_cli([*args, f"hydra.run.dir={tmp_path}/b", "--debug"], tmp_path)
    assert status != 0 and any(line.startswith("Traceback") for line in lines)
    assert any("ConfigError: data.root=" in line for line in lines)


def test_a_data_error_raised_while_the_data_module_is_built_is_one_line(tmp_path):
    """Hydra's instantiate wraps it; the entry point still reports the data error itself."""
    (tmp_path / "empty").mkdir()
    args = [str(REPO / "train.py"), "data=jacquard", f"data.root={tmp_path / 'empty'}"]
    status, lines = run_cli([*args, "logger=none", f"hydra.run.dir={tmp_path / 'run'}"], tmp_path)
    assert status == 2 and len(lines) == 1, lines
    assert lines[0].startswith(f"pegg: data error: Jacquard dataset root {tmp_path / 'empty'} ")


class _Broken(Dataset):
    def __len__(self):
        return 2

    def __getitem__(self, index):
        raise DataError(f"/data/{index}.tiff: not a TIFF image; expected float depth in metres")


def test_a_data_error_in_a_loader_worker_keeps_its_one_line_message():
    loader = DataLoader(_Broken(), num_workers=1, multiprocessing_context="fork")
    with pytest.raises(DataError) as caught:
        next(iter(loader))
    assert "Original Traceback" in str(caught.value)  # how torch re-raises it
    assert caught.value.report() == (
        "pegg: data error: /data/0.tiff: not a TIFF image; expected float depth in metres"
    )


def test_a_second_run_into_a_used_folder_is_refused_before_anything_is_written(tmp_path):
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    (run / "result.json").write_text('{"status": "ok"}')
    (run / "checkpoints" / "best.ckpt").write_bytes(b"first run")
    before = sorted(p.relative_to(run) for p in run.rglob("*"))
    args = [str(REPO / "train.py"), "logger=none", f"hydra.run.dir={run}"]
    status, lines = run_cli(args, tmp_path)
    assert status == 2 and len(lines) == 1
    assert lines[0].startswith(
        f"pegg: configuration error: hydra.run.dir='{run}' already holds a run"
    )
    assert "checkpoints" in lines[0] and "result.json" in lines[0]
    assert sorted(p.relative_to(run) for p in run.rglob("*")) == before  # no .hydra either
    assert (run / "checkpoints" / "best.ckpt").read_bytes() == b"first run"


def test_eval_into_a_used_folder_is_refused(tmp_path):
    (tmp_path / "eval").mkdir()
    (tmp_path / "eval" / "summary.json").write_text("{}")
    args = [str(REPO / "eval.py"), "ckpt_path=x.ckpt", f"hydra.run.dir={tmp_path / 'eval'}"]
    status, lines = run_cli(args, tmp_path)
    assert status == 2 and "already holds a run (summary.json)" in lines[0]


def test_fit_refuses_a_used_output_folder_and_allows_resuming_in_place(tmp_path):
    (tmp_path / "config.yaml").write_text("first run")
    cfg = compose_cfg("train", tiny(tmp_path / "data", tmp_path))
    with pytest.raises(RunFolderInUse, match=r"paths.output_dir=.* already holds a run"):
        fit(cfg)
    assert (tmp_path / "config.yaml").read_text() == "first run"
    assert issubclass(RunFolderInUse, ConfigError)
    check_run_folder(tmp_path, tmp_path / "checkpoints" / "last.ckpt")  # resuming in place
    with pytest.raises(RunFolderInUse):
        check_run_folder(tmp_path, tmp_path.parent / "elsewhere" / "last.ckpt")
    check_run_folder(tmp_path / "fresh")


def test_the_divergence_line_and_exit_status(tmp_path):
    from datasets_fixtures import make_jacquard

    make_jacquard(tmp_path / "data", count=10, size=96)
    overrides = tiny(tmp_path / "data", None, "model=ggcnn", "module.lr=1e12", "test=false")
    args = [str(REPO / "train.py"), *overrides, "trainer.precision=32-true"]
    status, lines = run_cli([*args, f"hydra.run.dir={tmp_path / 'run'}"], tmp_path)
    assert status == 3
    # after Lightning's progress messages: the one line, no traceback
    assert lines[-1].startswith("pegg: training diverged: non-finite loss (")
    assert "in training at global step" in lines[-1]
    assert [line for line in lines if line.startswith("pegg:")] == lines[-1:]
    assert not any("Traceback" in line for line in lines)
    assert json.loads((tmp_path / "run" / "result.json").read_text())["status"] == "diverged"


def test_a_sweep_into_a_used_sweep_folder_is_refused_but_other_ranks_are_not_checked(
    tmp_path, monkeypatch, capsys
):
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    (tmp_path / "multirun.yaml").write_text("first sweep")
    config = OmegaConf.create({"hydra": {"sweep": {"dir": str(tmp_path)}, "run": {"dir": "x"}}})
    with pytest.raises(SystemExit) as caught:
        FreshRunFolder().on_multirun_start(config)
    assert caught.value.code == 2
    assert capsys.readouterr().err == (
        f"pegg: configuration error: hydra.sweep.dir='{tmp_path}' already holds a run "
        "(multirun.yaml); a run never replaces another's records: choose a new folder or remove "
        "that one\n"
    )
    monkeypatch.setenv("LOCAL_RANK", "1")  # a DDP process started into its job's own folder
    FreshRunFolder().on_multirun_start(config)
