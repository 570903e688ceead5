"""Specification of the network card (:mod:`pegg.card`): written into every checkpoint, export
and imported file, read by the predictor, and the only record a moved file needs."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest
import torch
import yaml

from pegg.card import CARD_KEY, CardError, NetworkCard, Provenance
from pegg.cli.ckpt import main as pegg_ckpt
from pegg.cli.predict import main as pegg_predict
from pegg.detection import PeakSettings
from pegg.gripper import Gripper
from pegg.inference import GraspPredictor
from pegg.inference.export.writer import export_model, exported_card, read_metadata
from pegg.models.shipped import available_pretrained, pretrained_sidecar
from pegg.scale import TrainingScale
from pegg.training.checkpoint import load_module, read_card, save_checkpoint
from pegg.training.module import GraspModule

SIZE = 32
SCALE = TrainingScale(0.0023, 0.0014, 0.0032, "synthetic jacquard set")


def trained_module(depth: str, holes: str) -> GraspModule:
    """A module as fitting leaves it: the datamodule's scale, depth and hole rule recorded."""
    module = GraspModule({"name": "ggcnn2"}, modality="rgbd", input_size=SIZE)
    data = SimpleNamespace(training_scale=lambda: SCALE, depth=depth, holes=holes)
    module._trainer = SimpleNamespace(datamodule=data)
    module.setup("fit")
    module._trainer = None
    module.provenance = Provenance("python train.py data=x", None, "ab" * 32)
    return module


@pytest.fixture(params=[("stereo", "keep"), ("perfect", "fill")], ids=["stereo-keep", "fill"])
def trained(request, tmp_path):
    """A checkpoint written where it was trained, then copied alone into an empty folder."""
    depth, holes = request.param
    run = tmp_path / "run" / "checkpoints"
    run.mkdir(parents=True)
    path = save_checkpoint(trained_module(depth, holes), run / "best.ckpt")
    alone = tmp_path / "elsewhere" / "net.ckpt"
    alone.parent.mkdir()
    shutil.copy(path, alone)
    return alone, depth, holes


def test_a_card_round_trips_through_json():
    card = trained_module("stereo", "keep").card()
    text = json.dumps(card.to_json())
    assert NetworkCard.from_json(json.loads(text)) == card
    assert card.to_json()["pegg_scale"]["m_per_px"] == 0.0023
    assert card.detection == PeakSettings(20, 0.2, 1) and card.gripper == Gripper()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"holes": "drip"}, r"card\.holes='drip': expected one of fill, keep"),
        ({"depth": "lidar"}, r"card\.depth='lidar': expected one of perfect, stereo"),
        ({"modality": "x"}, r"card\.modality='x': expected one of d, rgb, rgbd"),
        ({"input_size": 0}, r"card\.input_size=0 must be a positive integer"),
        ({"model": "resnet"}, r"card\.model='resnet': expected one of"),
    ],
)
def test_a_bad_card_names_its_field(change, message):
    data = {**trained_module("perfect", "fill").card().to_json(), **change}
    with pytest.raises(CardError, match=message):
        NetworkCard.from_json(data)


def test_a_card_missing_a_field_or_with_a_bad_gripper_names_it():
    data = trained_module("perfect", "fill").card().to_json()
    with pytest.raises(CardError, match=r"ckpt: no field 'holes'"):
        NetworkCard.from_json({k: v for k, v in data.items() if k != "holes"}, "ckpt")
    data["gripper"] = {**data["gripper"], "jaw_m": -1}
    with pytest.raises(CardError, match=r"ckpt\.gripper: gripper jaw_m=-1: expected a number"):
        NetworkCard.from_json(data, "ckpt")


def test_a_moved_checkpoint_runs_with_the_depth_and_holes_it_was_trained_with(trained, capsys):
    path, depth, holes = trained
    predictor = GraspPredictor(path)
    assert (predictor.depth, predictor.holes, predictor.scale) == (depth, holes, SCALE)
    assert read_card(path).provenance.train_command == "python train.py data=x"
    assert "pegg: note" not in capsys.readouterr().err  # it carries its card: nothing to say


def test_the_card_round_trips_checkpoint_export_predictor_unchanged(trained, tmp_path):
    path, depth, holes = trained
    card = read_card(path)
    result = export_model(path, tmp_path / "export", "onnx")
    assert exported_card(read_metadata(result.path), result.path) == card
    predictor = GraspPredictor(result.path)
    assert predictor.card == card == GraspPredictor(path).card
    assert (predictor.depth, predictor.holes, predictor.scale) == (depth, holes, SCALE)


def test_lightning_checkpoints_carry_the_card():
    module = trained_module("stereo", "keep")
    checkpoint: dict = {}
    module.on_save_checkpoint(checkpoint)  # what Lightning's checkpoints get
    assert checkpoint[CARD_KEY] == module.card().to_json()
    fresh = GraspModule({"name": "ggcnn2"}, modality="rgbd", input_size=SIZE)
    fresh.on_load_checkpoint(checkpoint)
    assert fresh.card() == module.card()


def test_an_imported_file_runs_filled_on_perfect_depth(tmp_path):
    from pegg.models.released import original_names
    from pegg.training.import_weights import import_weights, save_imported

    ours = GraspModule({"name": "ggcnn2"}, modality="d", input_size=SIZE).net.state_dict()
    released = tmp_path / "release" / "epoch_10_iou_0.9_statedict.pt"
    released.parent.mkdir()
    names = original_names("ggcnn2", list(ours))
    torch.save({original: ours[name] for original, name in names.items()}, released)
    out = save_imported(
        import_weights(released, model="ggcnn2", input_size=SIZE), tmp_path / "i.ckpt"
    )
    alone = tmp_path / "moved" / "imported.ckpt"
    alone.parent.mkdir()
    shutil.copy(out, alone)
    card = read_card(alone)
    assert (card.depth, card.holes) == ("perfect", "fill")
    assert card.provenance.source.startswith(f"imported from {released.resolve()}")
    assert GraspPredictor(alone).holes == "fill"


def cardless_checkpoint(tmp_path: Path, data: dict | None) -> Path:
    """A checkpoint written without a card, in a run folder whose config holds ``data``."""
    module = GraspModule({"name": "ggcnn2"}, modality="rgbd", input_size=SIZE)
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    if data is not None:
        (run / ".hydra").mkdir()
        (run / ".hydra" / "config.yaml").write_text(yaml.safe_dump({"data": data}))
        (run / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(["data=synthetic_sim"]))
    path = run / "checkpoints" / "best.ckpt"
    torch.save(
        {
            "state_dict": module.state_dict(),
            "hyper_parameters": dict(module.hparams),
            "pegg_scale": SCALE.to_json(),
        },
        path,
    )
    return path


def test_a_checkpoint_without_a_card_takes_its_run_folders_once_with_a_note(tmp_path, capsys):
    path = cardless_checkpoint(tmp_path, {"depth": "stereo"})
    card = read_card(path)
    assert (card.depth, card.holes, card.scale) == ("stereo", "keep", SCALE)
    assert card.provenance.train_command == "python train.py data=synthetic_sim"
    load_module(path)
    notes = [line for line in capsys.readouterr().err.splitlines() if line.startswith("pegg:")]
    assert len(notes) == 1 and notes[0].startswith(f"pegg: note: {path} carries no network card")
    assert "depth stereo, holes keep" in notes[0] and "pegg-ckpt upgrade" in notes[0]


def test_pegg_ckpt_upgrade_writes_the_card_in_place_keeping_the_weights(tmp_path, capsys):
    path = cardless_checkpoint(tmp_path, {"depth": "stereo", "holes": "fill"})
    before = torch.load(path, weights_only=True)
    assert pegg_ckpt(["upgrade", str(path)]) == 0
    assert "wrote its card (depth stereo, holes fill)" in capsys.readouterr().out
    after = torch.load(path, weights_only=True)
    assert after[CARD_KEY]["holes"] == "fill" and "pegg_scale" not in after
    assert all(torch.equal(before["state_dict"][k], v) for k, v in after["state_dict"].items())
    assert [p.name for p in path.parent.iterdir()] == ["best.ckpt"]  # no temporary left
    shutil.rmtree(path.parent.parent / ".hydra")  # the card is the file's own now
    assert read_card(path).holes == "fill"
    assert pegg_ckpt(["upgrade", str(path)]) == 0
    assert "already carries its card" in capsys.readouterr().out
    assert "pegg: note" not in capsys.readouterr().err


def test_pegg_ckpt_refuses_a_bad_file_on_one_line(tmp_path):
    bad = tmp_path / "bad.ckpt"
    bad.write_bytes(b"not a checkpoint")
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    result = subprocess.run(
        [sys.executable, "-W", "ignore", "-m", "pegg.cli.ckpt", "upgrade", str(bad)],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert result.returncode == 2
    assert (
        result.stderr.startswith("pegg: checkpoint error: FILE=") and result.stderr.count("\n") == 1
    )


def test_pegg_predict_show_card_prints_the_card(capsys):
    assert pegg_predict(["--show-card", "pretrained:sim_pegg_d"]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert shown == read_card("pretrained:sim_pegg_d").to_json()
    assert (shown["depth"], shown["holes"], shown["modality"]) == ("stereo", "keep", "d")


def test_every_shipped_network_carries_the_card_of_its_training_config():
    for name in available_pretrained():
        sidecar, card = pretrained_sidecar(name), read_card(f"pretrained:{name}")
        data = sidecar["config"]["data"]
        assert card.depth == data["depth"], name
        assert card.holes == data.get("holes", "keep"), name  # the sim runs left holes at 0
        assert card.provenance.train_command == sidecar["train_command"], name
        assert card.scale == TrainingScale.from_json(sidecar["pegg_scale"]), name
        assert (card.model, card.input_size) == (sidecar["model"], sidecar["input_size"]), name


def test_a_card_that_describes_another_network_is_refused(tmp_path):
    path = save_checkpoint(trained_module("perfect", "fill"), tmp_path / "net.ckpt")
    state = torch.load(path, weights_only=True)
    state[CARD_KEY]["input_size"] = 64
    torch.save(state, path)
    with pytest.raises(CardError, match=r"its card's input_size 64 differs from its hyper"):
        load_module(path)
