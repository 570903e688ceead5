"""Tiny real trainings through the composed configs: every model, both loggers, checkpoints,
evaluation of the saved checkpoint, resuming, and the configuration errors."""

import csv
import json
from pathlib import Path

import cv2
import pytest
import torch
from datasets_fixtures import make_jacquard
from training_fixtures import compose_cfg, tiny

from pegg.models import available_models
from pegg.training.checks import ConfigError
from pegg.training.run import fit


@pytest.fixture(scope="module")
def jacquard_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("jacquard")
    make_jacquard(root, count=10, size=96)
    return root


@pytest.mark.parametrize("model", available_models())
def test_every_model_trains_checkpoints_and_logs(model, jacquard_root, tmp_path):
    """With the default loggers: offline Weights & Biases plus CSV."""
    overrides = tiny(jacquard_root, tmp_path, f"model={model}", "logger=wandb")
    result = fit(compose_cfg("train", overrides))
    metrics = result["metrics"]
    assert 0.0 <= metrics["test/acc"] <= 1.0 and torch.isfinite(
        torch.tensor(metrics["train/loss_epoch"])
    )
    assert Path(result["best_checkpoint"]).name == "best.ckpt"
    assert (tmp_path / "checkpoints" / "last.ckpt").is_file()
    assert (tmp_path / "config.yaml").read_text().count(f"name: {model}") >= 1
    with open(tmp_path / "csv" / "metrics.csv") as f:
        header = next(csv.reader(f))
    assert {"train/loss_step", "val/acc", "val/loss_quality", "test/acc"} <= set(header)
    picture = cv2.imread(str(tmp_path / "images" / "val_epoch000.png"))
    assert picture is not None and picture.std() > 0
    runs = list((tmp_path / "wandb").glob("offline-run-*"))
    assert len(runs) == 1 and any(runs[0].rglob("*.wandb"))
    assert any(runs[0].rglob("val/grasps*.png"))  # the validation pictures reached the dashboard


def test_synthetic_default_generates_on_first_use_and_tests_best_checkpoint(tmp_path):
    """Also runs the loaders in a worker process (train, validation and test)."""
    root = tmp_path / "synthetic"
    overrides = tiny(
        root,
        tmp_path / "run",
        "data.scenes=12",
        "data.size=96",
        "data.objects=[1,2]",
        "data.num_workers=1",
        data="synthetic",
    )
    result = fit(compose_cfg("train", overrides))
    assert (root / "camera.json").is_file() and len(list(root.rglob("*_grasps.txt"))) == 12
    assert "test/acc" in result["metrics"]  # the best checkpoint reloaded for testing


@pytest.mark.runtimes
def test_checkpoint_evaluates_and_resumes(jacquard_root, tmp_path):
    from pegg.evaluation import RESULTS_CSV_FIELDS, evaluate

    train_dir = tmp_path / "train"
    result = fit(compose_cfg("train", tiny(jacquard_root, train_dir, "test=false")))
    best = result["best_checkpoint"]

    summary = evaluate(
        compose_cfg(
            "eval",
            [
                f"ckpt_path={best}",
                "data=jacquard",
                f"data.root={jacquard_root}",
                "data.num_workers=0",
                f"paths.output_dir={tmp_path / 'eval'}",
                "num_pictures=2",
            ],
        )
    )
    assert summary["modality"] == "rgbd" and summary["input_size"] == 64
    with open(tmp_path / "eval" / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == summary["images"] > 0
    assert summary["correct"] == sum(r["correct"] == "True" for r in rows)
    assert summary["accuracy"] == pytest.approx(summary["correct"] / summary["images"])
    assert list(rows[0]) == RESULTS_CSV_FIELDS and "opening_px" in rows[0] and "jaw_px" in rows[0]
    assert (
        json.loads((tmp_path / "eval" / "summary.json").read_text())["accuracy"]
        == summary["accuracy"]
    )
    assert cv2.imread(str(tmp_path / "eval" / "pictures.png")) is not None

    exported = evaluate(
        compose_cfg(
            "eval",
            [
                f"ckpt_path={best}",
                "data=jacquard",
                f"data.root={jacquard_root}",
                "data.num_workers=0",
                f"paths.output_dir={tmp_path / 'eval_ov'}",
                "num_pictures=0",
                "backend=openvino",
            ],
        )
    )
    assert (exported["backend"], exported["precision"]) == ("openvino", "fp32")
    assert (summary["backend"], summary["precision"]) == ("torch", "fp32")
    with open(tmp_path / "eval_ov" / "results.csv") as f:
        on_openvino = list(csv.DictReader(f))
    assert [(r["row"], r["col"]) for r in on_openvino] == [(r["row"], r["col"]) for r in rows]
    assert exported["correct"] == summary["correct"]

    resumed = fit(
        compose_cfg(
            "train",
            tiny(
                jacquard_root,
                tmp_path / "resumed",
                "test=false",
                f"ckpt_path={result['last_checkpoint']}",
                "trainer.max_epochs=2",
            ),
        )
    )
    state = torch.load(resumed["last_checkpoint"], map_location="cpu", weights_only=False)
    assert state["epoch"] == 1  # continued from epoch 0 into epoch 1, not restarted


def test_input_size_not_multiple_of_eight_is_refused(jacquard_root, tmp_path):
    cfg = compose_cfg("train", tiny(jacquard_root, tmp_path, "data.input_size=100"))
    with pytest.raises(
        ConfigError, match=r"data.input_size=100 .* multiples of 8 \(try 96 or 104\)"
    ):
        fit(cfg)
    assert not (tmp_path / "checkpoints").exists()


def test_unknown_modality_is_refused(jacquard_root, tmp_path):
    cfg = compose_cfg("train", tiny(jacquard_root, tmp_path, "data.modality=depth"))
    with pytest.raises(
        ConfigError,
        match=r"data.modality='depth' is not a modality; expected "
        r"one of \('d', 'rgb', 'rgbd'\)",
    ):
        fit(cfg)


def test_missing_data_root_is_refused(tmp_path):
    cfg = compose_cfg("train", tiny(tmp_path / "nowhere", tmp_path))
    with pytest.raises(ConfigError, match=r"data.root=.*nowhere.* does not exist"):
        fit(cfg)


def test_checkpoint_of_another_modality_is_refused(jacquard_root, tmp_path):
    from pegg.evaluation import evaluate

    result = fit(compose_cfg("train", tiny(jacquard_root, tmp_path / "t", "test=false")))
    cfg = compose_cfg(
        "eval",
        [
            f"ckpt_path={result['best_checkpoint']}",
            "data=jacquard",
            f"data.root={jacquard_root}",
            "data.modality=d",
            f"paths.output_dir={tmp_path / 'e'}",
        ],
    )
    with pytest.raises(
        ConfigError,
        match=r"data.modality='d' but the checkpoint was trained "
        r"with modality 'rgbd'",
    ):
        evaluate(cfg)


def test_predict_step_returns_best_grasps_per_image(jacquard_root, tmp_path):
    from pegg.data.datamodules import JacquardDataModule
    from pegg.geometry import Grasps
    from pegg.training.checkpoint import load_module

    result = fit(compose_cfg("train", tiny(jacquard_root, tmp_path, "test=false")))
    module = load_module(result["best_checkpoint"]).eval()
    dm = JacquardDataModule(jacquard_root, input_size=64, batch_size=3, augment=False)
    dm.setup("predict")
    batch = next(iter(dm.test_dataloader()))
    with torch.inference_mode():
        grasps = module.predict_step(batch, 0)
    assert len(grasps) == batch["x"].shape[0] and all(isinstance(g, Grasps) for g in grasps)
    for g in grasps:  # at most k=1 grasp, inside the image, jaw half the opening
        assert len(g) <= 1
        if len(g):
            assert 0 <= float(g.centres[0, 0]) < 64 and 0 <= float(g.centres[0, 1]) < 64
            assert torch.isclose(g.jaws[0], g.openings[0] / 2)
