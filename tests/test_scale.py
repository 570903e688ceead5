"""Specification of the training scale: derived from the data, recorded in checkpoints, model
cards and summaries, and read back."""

import json
import math
from types import SimpleNamespace

import pytest
import torch

from pegg.card import CARD_KEY
from pegg.data.datamodules import CornellDataModule, SyntheticDataModule
from pegg.models import build_model, model_summary
from pegg.models.shipped import pretrained_sidecar
from pegg.scale import (
    SCALE_KEY,
    ScaleError,
    TrainingScale,
    cornell_scale,
    jacquard_scale,
    nominal_scale,
    synthetic_scale,
)
from pegg.training.checkpoint import load_module, save_checkpoint
from pegg.training.module import GraspModule

CAMERA_256 = {"width": 256, "height": 256, "fx": 351.6760, "camera_height_m": 0.5}


def test_scale_round_trips_through_json_and_refuses_what_cannot_be():
    scale = TrainingScale(0.002, 0.001, 0.003, "test")
    assert TrainingScale.from_json(json.loads(json.dumps(scale.to_json()))) == scale
    with pytest.raises(ScaleError, match="outside its range"):
        TrainingScale(0.004, 0.001, 0.003, "test")
    with pytest.raises(ScaleError, match="expected positive metres per pixel"):
        TrainingScale(-0.002, 0.001, 0.003, "test")
    with pytest.raises(ScaleError, match="ckpt: expected an object with m_per_px"):
        TrainingScale.from_json({"m_per_px": 0.002}, "ckpt")
    with pytest.raises(ScaleError, match="expected metres per pixel > 0"):
        TrainingScale.given(0.0)


def test_cornell_nominal_is_1_1_mm_per_pixel_of_native_crops():
    scale = cornell_scale()
    assert scale.m_per_px == pytest.approx(0.65 / 589.5, rel=2e-3)
    assert (scale.min_m_per_px, scale.max_m_per_px) == pytest.approx((1.018e-3, 1.188e-3), abs=2e-6)
    assert nominal_scale("cornell", 300) == scale  # no resize: the crop size does not matter


def test_jacquard_nominal_follows_the_whole_image_resize():
    assert jacquard_scale(224).m_per_px == pytest.approx(0.5 / 224)
    assert jacquard_scale(448).m_per_px == pytest.approx(jacquard_scale(224).m_per_px / 2)
    assert "assumed" in jacquard_scale(224).source
    with pytest.raises(ScaleError, match="nominal scales are known for cornell and jacquard"):
        nominal_scale("ycb", 224)


def test_synthetic_scale_from_its_camera_heights_tilt_and_resize():
    scale = synthetic_scale(CAMERA_256, "jacquard", 128, (0.25, 0.55), 10.0)
    # 256 px resized to 128: 2 image pixels per input pixel; z / fx metres per image pixel
    assert scale.min_m_per_px == pytest.approx(0.25 / 351.676 * 2)
    assert scale.max_m_per_px == pytest.approx(0.55 / math.cos(math.radians(10)) / 351.676 * 2)
    assert scale.m_per_px == pytest.approx((scale.min_m_per_px + scale.max_m_per_px) / 2)
    fixed = synthetic_scale(CAMERA_256, "cornell", 224)  # native crops at the camera's height
    assert fixed.m_per_px == fixed.min_m_per_px == pytest.approx(0.5 / 351.676)


def test_a_styled_sets_scale_comes_from_its_scene_records():
    # fields of view differ per scene: the recorded metres per pixel, not the format camera's fx
    records = [(0.001, 0.0), (0.002, 60.0), (0.003, 0.0)]  # (metres per pixel, tilt degrees)
    camera = {"fx": 300.0, "width": 256, "height": 256, "camera_height_m": 0.5}
    camera["scenes"] = [{"metres_per_pixel": m, "tilt_deg": t} for m, t in records]
    scale = synthetic_scale(camera, "jacquard", 128)
    # x2 for the 256 -> 128 resize; the tilted scene's table is 1 / cos(60 deg) = 2x farther
    assert (scale.min_m_per_px, scale.m_per_px, scale.max_m_per_px) == pytest.approx(
        (0.002, 0.006, 0.008)
    )
    assert "per-scene" in scale.source


def test_datamodules_state_their_training_scale(tmp_path):
    (tmp_path / "camera.json").write_text(json.dumps(CAMERA_256))
    module = SyntheticDataModule(
        tmp_path, size=256, input_size=128, camera_heights=(0.25, 0.55), tilt=10.0
    )
    assert module.training_scale() == synthetic_scale(CAMERA_256, "jacquard", 128, (0.25, 0.55), 10)
    assert CornellDataModule.training_scale(None) == cornell_scale()


def tiny_module() -> GraspModule:
    return GraspModule({"name": "ggcnn"}, modality="d", input_size=32)


def test_fitting_records_the_datamodules_scale_and_checkpoints_keep_it(tmp_path):
    module = tiny_module()
    scale = TrainingScale(0.002, 0.0015, 0.0025, "synthetic")
    module._trainer = SimpleNamespace(datamodule=SimpleNamespace(training_scale=lambda: scale))
    module.setup("fit")
    module._trainer = None
    assert module.training_scale == scale
    checkpoint = {}
    module.on_save_checkpoint(checkpoint)  # what Lightning's checkpoints get
    assert checkpoint[CARD_KEY][SCALE_KEY] == scale.to_json()
    path = save_checkpoint(module, tmp_path / "net.ckpt")
    assert torch.load(path, weights_only=True)[CARD_KEY][SCALE_KEY] == scale.to_json()
    assert load_module(path).training_scale == scale
    assert (
        load_module(save_checkpoint(tiny_module(), tmp_path / "none.ckpt")).training_scale is None
    )


def test_shipped_networks_cards_record_the_sim_sets_scale():
    card = pretrained_sidecar("sim_pegg_d")
    want = synthetic_scale(CAMERA_256, "jacquard", 128, (0.25, 0.55), 10.0)
    scale = TrainingScale.from_json(card[SCALE_KEY])
    assert scale.m_per_px == pytest.approx(want.m_per_px, rel=1e-5)  # 2.30 mm per input pixel
    assert scale.m_per_px == pytest.approx(2.299e-3, abs=1e-6)
    assert load_module("pretrained:sim_pegg_d").training_scale == scale


def test_the_summary_shows_the_scale():
    net = build_model("ggcnn", in_channels=1)
    text = model_summary(net, 1, 32, TrainingScale(0.0011, 0.001, 0.0012, "Cornell nominal"))
    assert "\nscale        1.1 mm/px (1-1.2 mm/px; Cornell nominal)" in text
    assert "scale" not in model_summary(net, 1, 32)
