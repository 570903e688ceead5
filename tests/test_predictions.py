"""Specification of ``pegg-predict``'s library (:mod:`pegg.inference.files.frames`,
:mod:`~pegg.inference.files.records`, :mod:`~pegg.inference.files.predictions`), without the
command."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from pegg.geometry import Grasps
from pegg.inference import InputCrop, InputError
from pegg.inference.files.frames import image_camera, read_intrinsics
from pegg.inference.files.predictions import PredictionRequest
from pegg.inference.files.records import (
    MaxOpening,
    keep_fitting,
    parse_max_opening,
    rows_grasps,
)
from pegg.inference.metric.plane import Plane
from pegg.inference.metric.tiling import Tiling
from pegg.inference.result import InputMaps, MetricFields, Prediction
from pegg.models.blocks import GraspMaps
from pegg.scale import TrainingScale


def _grasps(openings: list[float]) -> Grasps:
    n = len(openings)
    return Grasps(
        np.array([[40.0, 30.0 + 10 * i] for i in range(n)]),
        np.full(n, np.pi / 6),
        np.array(openings, dtype=np.float64),
        np.full(n, 10.0),
        np.linspace(0.9, 0.5, n),
    )


def test_max_opening_needs_a_unit_and_turns_lengths_into_metres():
    assert parse_max_opening("8cm") == MaxOpening(pytest.approx(0.08), True)
    assert parse_max_opening(" 80 mm ") == MaxOpening(pytest.approx(0.08), True)
    assert parse_max_opening("120px") == MaxOpening(120.0, False)
    with pytest.raises(ValueError, match="give a length with its unit"):
        parse_max_opening("8")


def _crop_prediction(grasps: Grasps) -> Prediction:
    maps = torch.zeros(1, 1, 8, 8)
    crop = InputCrop.centred((80, 64), 8)
    empty = torch.zeros(8, 8)
    return Prediction(
        grasps,
        input=InputMaps(grasps, GraspMaps(maps, maps, maps, maps), empty, empty, empty, crop),
    )


def _metric_prediction(grasps: Grasps, z: float, fx: float) -> Prediction:
    n = len(grasps)
    tiling = Tiling.plan((0, 0, 80, 64), 1.0, 32, 32)
    metric = MetricFields(
        np.tile([0.01, -0.02, z], (n, 1)),
        np.full(n, z),
        grasps.openings * z / fx,
        grasps.jaws * z / fx,
        Plane(np.array([0.0, 0.0, 1.0]), 0.52, 0.9),
        tiling,
        z / fx,
        TrainingScale(0.002, 0.0015, 0.0025, "test"),
        clearance_m=np.full(n, 0.004),
        antipodal_deg=np.full(n, 7.0),
    )
    return Prediction(grasps, {"network": 0.01}, {"duplicates": 2}, metric=metric)


def test_records_are_pixels_on_the_crop_and_add_metres_and_margins_on_the_metric_path():
    (crop,) = _crop_prediction(_grasps([50.0])).records()
    assert crop["angle_deg"] == pytest.approx(30.0)
    assert crop["quality"] == pytest.approx(0.9)
    assert (crop["row"], crop["col"], crop["opening_px"], crop["jaw_px"]) == (
        40.0,
        30.0,
        50.0,
        10.0,
    )
    assert "x_m" not in crop and "clearance_m" not in crop
    (metric,) = _metric_prediction(_grasps([50.0]), 0.5, 500.0).records()
    assert {k: metric[k] for k in crop} == crop  # the same pixel fields, then the metric ones
    assert (metric["x_m"], metric["y_m"], metric["z_m"]) == pytest.approx((0.01, -0.02, 0.5))
    assert metric["opening_m"] == pytest.approx(50 * 0.5 / 500)
    assert metric["jaw_m"] == pytest.approx(10 * 0.5 / 500)
    assert (metric["clearance_m"], metric["antipodal_deg"]) == pytest.approx((0.004, 7.0))


def test_one_prediction_type_names_the_path_a_missing_field_belongs_to():
    crop, metric = (
        _crop_prediction(_grasps([50.0])),
        _metric_prediction(_grasps([50.0]), 0.5, 500.0),
    )
    assert (crop.path, metric.path) == ("crop", "metric")
    assert crop.crop.side == 64 and metric.plane.distance_m == 0.52
    assert metric.counts == {"duplicates": 2} and crop.counts == {}
    with pytest.raises(AttributeError, match="centres_m: a centred-crop prediction has no metric"):
        _ = crop.centres_m
    with pytest.raises(AttributeError, match="quality: a metric-scale prediction has no centred"):
        _ = metric.quality
    with pytest.raises(ValueError, match="exactly one of input="):
        Prediction(_grasps([50.0]))


def test_keep_fitting_skips_wide_grasps_and_renumbers_the_ranks():
    rows = _crop_prediction(_grasps([150.0, 90.0, 60.0])).records()
    kept = keep_fitting(rows, MaxOpening(100.0, False), top_k=1)
    assert [(r["rank"], r["opening_px"]) for r in kept] == [(1, 90.0)]
    assert [r["rank"] for r in keep_fitting(rows, None, top_k=5)] == [1, 2, 3]
    back = rows_grasps(rows)
    assert back.openings.tolist() == [150.0, 90.0, 60.0]
    assert back.centres.shape == (3, 2)


def test_intrinsics_name_what_is_missing_and_a_size_that_is_not_the_images(tmp_path):
    path = tmp_path / "camera.json"
    path.write_text(json.dumps({"fx": 500, "cy": 40}))
    with pytest.raises(InputError, match=r"camera.json: needs numbers .* missing fy, cx"):
        read_intrinsics(path)
    path.write_text(json.dumps({"fx": 500, "fy": 500, "cx": 30, "cy": 40, "width": 64}))
    # the intrinsics file is named first: it is what to change
    with pytest.raises(InputError, match=r"camera.json .*: describe a 64x80 image but a_depth"):
        image_camera(read_intrinsics(path), (80, 32), Path("a_depth.tiff"))


def test_a_request_refuses_contradicting_settings_before_loading_anything(tmp_path):
    request = PredictionRequest("missing.ckpt", [tmp_path], tmp_path / "out", top_k=0)
    with pytest.raises(InputError, match="--top-k 0: expected at least 1"):
        request.check()
    metric = PredictionRequest(
        "missing.ckpt", [tmp_path], tmp_path / "out", max_opening=MaxOpening(0.08, True)
    )
    with pytest.raises(InputError, match="a length in metres needs --intrinsics"):
        metric.check()
