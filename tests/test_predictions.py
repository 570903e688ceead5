"""Specification of ``pegg-predict``'s library (:mod:`pegg.inference.files.frames`,
:mod:`~pegg.inference.files.records`, :mod:`~pegg.inference.files.predictions`), without the
command."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pegg.geometry import Grasps
from pegg.inference import InputError
from pegg.inference.files.frames import image_camera, read_intrinsics
from pegg.inference.files.predictions import PredictionRequest
from pegg.inference.files.records import (
    MaxOpening,
    grasp_rows,
    keep_fitting,
    parse_max_opening,
    rows_grasps,
)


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


def test_records_give_metres_from_the_window_depth_and_the_focal_length(tmp_path):
    intrinsics_file = tmp_path / "camera.json"
    intrinsics_file.write_text(json.dumps({"fx": 500, "fy": 500, "cx": 30, "cy": 40}))
    camera = image_camera(read_intrinsics(intrinsics_file), (80, 64), Path("scene_depth.tiff"))
    depth = np.full((80, 64), 0.5, dtype=np.float32)
    (record,) = grasp_rows(_grasps([50.0]), depth, camera)
    assert record["angle_deg"] == pytest.approx(30.0)
    assert record["quality"] == pytest.approx(0.9)
    # the centre (40, 30) is the principal point: on the optical axis, 0.5 m away
    assert (record["x_m"], record["y_m"], record["z_m"]) == pytest.approx((0.0, 0.0, 0.5))
    assert record["opening_m"] == pytest.approx(50 * 0.5 / 500)
    assert record["jaw_m"] == pytest.approx(10 * 0.5 / 500)
    assert "x_m" not in grasp_rows(_grasps([50.0]), depth, None)[0]


def test_keep_fitting_skips_wide_grasps_and_renumbers_the_ranks():
    rows = grasp_rows(_grasps([150.0, 90.0, 60.0]), None, None)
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
