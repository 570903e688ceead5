"""Specification of metric-scale prediction: the plane fit, the resampling and tiling and their
exact inverse, grasps in metres, one hole filling with pegg-predict, and the bad inputs."""

import math
import warnings

import cv2
import numpy as np
import pytest
import torch

from pegg.camera import PinholeCamera
from pegg.inference import GraspPredictor
from pegg.inference.errors import (
    FrameSizeError,
    InputError,
    IntrinsicsError,
    PlaneDistanceError,
    RegionError,
)
from pegg.inference.files.frames import read_frame
from pegg.inference.files.images import ImagePair, read_depth_metres
from pegg.inference.metric.grasps import predict_metric
from pegg.inference.metric.plane import fit_plane
from pegg.inference.metric.tiling import Tiling, resample
from pegg.inference.predictor import ScaleWarning
from pegg.models import GraspMaps, build_model
from pegg.scale import TrainingScale

SIZE = 32
CAMERA = PinholeCamera(width=80, height=64, fx=100.0, fy=100.0, cx=39.5, cy=31.5)


def tilted_plane_depth(camera, normal, distance):
    rows, cols = np.indices((camera.height, camera.width))
    rays = camera.back_project(rows, cols, 1.0)
    return (distance / (rays @ normal)).astype(np.float32)


def test_plane_fit_finds_a_tilted_table_among_outliers():
    camera = PinholeCamera(width=128, height=96, fx=110.0, fy=110.0, cx=63.5, cy=47.5)
    tilt = math.radians(20)
    normal = np.array([0.0, math.sin(tilt), math.cos(tilt)])
    depth = tilted_plane_depth(camera, normal, 0.6)
    rng = np.random.default_rng(1)
    depth += rng.normal(0, 0.001, depth.shape).astype(np.float32)
    outliers = rng.random(depth.shape) < 0.3  # objects and noise: 30 % of the pixels
    depth[outliers] = rng.uniform(0.3, 0.55, outliers.sum())
    depth[rng.random(depth.shape) < 0.05] = 0.0  # holes are skipped
    plane = fit_plane(depth, camera)
    angle = math.degrees(math.acos(min(1.0, float(plane.normal @ normal))))
    assert angle < 0.5 and plane.distance_m == pytest.approx(0.6, abs=0.002)
    assert 0.6 < plane.inliers < 0.7
    assert np.array_equal(fit_plane(depth, camera).normal, plane.normal)  # seeded


def test_a_depth_in_millimetres_puts_the_plane_hundreds_of_metres_away():
    depth = np.full((CAMERA.height, CAMERA.width), 500.0, dtype=np.float32)
    with pytest.raises(PlaneDistanceError, match=r"lies 500 m from the camera .* depth scale"):
        fit_plane(depth, CAMERA)


@pytest.mark.parametrize("factor", [0.2, 0.45, 1.7])  # 0.2, 0.45: halved twice, once
def test_resampling_and_tile_to_frame_are_exact_inverses(factor):
    tiling = Tiling.plan((10, 20, 40, 50), factor, SIZE, 12, max_pixels=0)  # tiles
    rows, cols = np.indices((CAMERA.height, CAMERA.width)).astype(np.float32)
    got_rows, got_cols = resample(rows, tiling, True), resample(cols, tiling, True)
    v, u = np.indices(tiling.canvas)
    want_rows, want_cols = tiling.to_frame(v, u)
    m = max(3, 2 / factor)  # away from the replicated borders the low-pass reaches
    inner = (want_rows > m) & (want_rows < 63 - m) & (want_cols > m) & (want_cols < 79 - m)
    np.testing.assert_allclose(got_rows[inner], want_rows[inner], atol=1e-3)
    np.testing.assert_allclose(got_cols[inner], want_cols[inner], atol=1e-3)
    # tiles cover the canvas, the last ones flush with its end
    starts = np.array(tiling.starts)
    assert starts.min() == 0 and (starts.max(0) + SIZE == tiling.canvas).all()


def bump_frame(row, col, plane_m=0.5, height_m=0.04, radius_px=9):
    """A flat table ``plane_m`` away with a paraboloid bump (closest at ``(row, col)``)."""
    rows, cols = np.indices((CAMERA.height, CAMERA.width))
    d2 = ((rows - row) ** 2 + (cols - col) ** 2) / radius_px**2
    depth = plane_m - height_m * np.clip(1 - d2, 0, None)
    return depth.astype(np.float32)


def closer_is_better(x):
    """A stand-in network: quality where the tile's normalised depth is below its mean,
    angle 0 and an opening of 15 input pixels everywhere."""
    x = torch.as_tensor(x)
    q = (-x[:, :1] * 20).clamp(0, 1)
    return GraspMaps(q, torch.ones_like(q), torch.zeros_like(q), torch.full_like(q, 15 / 150))


@pytest.mark.parametrize("pass_pixels", [0, 128 * 128])  # tiles; one pass
@pytest.mark.parametrize("m_per_px", [0.004, 0.0065])  # the frame is 5 mm/px: up and down
def test_a_grasp_found_in_tiles_maps_back_to_its_frame_pixel_and_metres(m_per_px, pass_pixels):
    row, col = 30.0, 47.0
    depth = bump_frame(row, col)
    scale = TrainingScale.given(m_per_px)
    result = predict_metric(
        closer_is_better,
        "d",
        SIZE,
        scale,
        None,
        depth,
        CAMERA,
        k=5,
        min_distance=4,
        pass_pixels=pass_pixels,
    )
    # several overlapping tiles saw the bump, or the one pass did
    assert (len(result.tiling.starts) > 1) == (pass_pixels == 0)
    assert len(result.grasps) == 1  # and suppression in metres kept one grasp
    assert result.frame_m_per_px == pytest.approx(0.5 / 100, rel=1e-3)  # the table, fitted
    assert result.tiling.factor == pytest.approx(0.005 / m_per_px, rel=1e-3)
    np.testing.assert_allclose(result.grasps.centres[0], [row, col], atol=0.5)
    z = result.depth_m[0]
    assert z == pytest.approx(0.46, abs=0.002)  # the bump's top, 4 cm above the table
    np.testing.assert_allclose(
        result.centres_m[0], CAMERA.back_project(*result.grasps.centres[0], z)
    )
    assert result.grasps.openings[0] == pytest.approx(15 / result.tiling.factor, rel=1e-4)
    assert result.openings_m[0] == pytest.approx(result.grasps.openings[0] * z / CAMERA.fx)
    assert result.openings_m[0] == pytest.approx(15 * m_per_px * z / 0.5, rel=1e-3)
    assert set(result.records()[0]) >= {"row", "col", "x_m", "opening_m", "opening_px"}


def test_roi_and_mask_limit_the_grasp_centres():
    depth = bump_frame(30, 47)
    scale = TrainingScale.given(0.005)
    args = (closer_is_better, "d", SIZE, scale, None, depth, CAMERA)
    away = predict_metric(*args, roi=(0, 0, 40, 64), min_distance=4)
    assert len(away.grasps) == 0  # the bump lies outside the roi: no centre on the table peaks
    mask = np.zeros(depth.shape, dtype=bool)
    mask[20:40, 40:56] = True
    near = predict_metric(*args, workspace_mask=mask, min_distance=4)
    np.testing.assert_allclose(near.grasps.centres[0], [30, 47], atol=0.5)


def test_height_input_is_the_distance_along_the_planes_normal():
    normal = np.array([0.0, math.sin(0.3), math.cos(0.3)])
    depth = tilted_plane_depth(CAMERA, normal, 0.5)
    from pegg.inference.metric.grasps import _network_depth

    plane = fit_plane(depth, CAMERA)
    flat = _network_depth(depth, CAMERA, plane, "height")
    np.testing.assert_allclose(flat, 0.5, atol=1e-4)  # a tilted table reads as a flat one
    assert _network_depth(depth, CAMERA, plane, "depth") is depth


@pytest.fixture(scope="module")
def predictor():
    torch.manual_seed(0)
    net = build_model("pegg", in_channels=4)
    return GraspPredictor(net, input_size=SIZE, k=3, min_distance=4, threshold=None, scale=0.004)


def frame(seed=0):
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 256, (CAMERA.height, CAMERA.width, 3), dtype=np.uint8)
    return rgb, bump_frame(30, 47)


def test_the_api_fills_depth_holes_as_pegg_predict_does(predictor, tmp_path):
    rgb, depth = frame()
    depth[10:20, 5:30] = 0.0
    depth[40, 60] = np.nan
    cv2.imwrite(str(tmp_path / "d_depth.tiff"), depth)
    loaded = read_depth_metres(tmp_path / "d_depth.tiff")  # filled on loading
    as_read = read_frame(ImagePair("d", None, tmp_path / "d_depth.tiff")).depth  # pegg-predict's
    assert as_read is not None and (as_read == 0).sum() == 250
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScaleWarning)
        api, cli = predictor.predict(rgb, depth), predictor.predict(rgb, loaded)
    np.testing.assert_array_equal(api.grasps.centres, cli.grasps.centres)
    np.testing.assert_array_equal(api.grasps.quality, cli.grasps.quality)
    metric = predictor.predict(rgb, depth, intrinsics=CAMERA)
    again = predictor.predict(rgb, as_read, intrinsics=CAMERA)
    np.testing.assert_array_equal(metric.grasps.centres, again.grasps.centres)
    np.testing.assert_array_equal(metric.grasps.quality, again.grasps.quality)


def test_without_intrinsics_a_warning_says_what_is_lost_once():
    net = build_model("pegg", in_channels=4)
    fresh = GraspPredictor(net, input_size=SIZE, min_distance=4, threshold=None)
    rgb, depth = frame()
    with pytest.warns(ScaleWarning, match="not at the scale .* openings are in pixels only"):
        fresh.predict(rgb, depth)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ScaleWarning)
        fresh.predict(rgb, depth)  # once per predictor
    with pytest.raises(InputError, match="records no training scale"):
        fresh.predict(rgb, depth, intrinsics=CAMERA)


@pytest.mark.parametrize(
    ("change", "error", "message"),
    [
        ({"camera": {"fx": 0.0}}, IntrinsicsError, r"fx 0, fy 100: focal lengths must be > 0"),
        ({"camera": {"cx": 120.0}}, IntrinsicsError, r"principal point .* outside the 80x64"),
        ({"camera": {"width": 640}}, IntrinsicsError, r"describe a 640x64 image"),
        ({"depth_scale": 1000.0}, PlaneDistanceError, r"lies 500 m from the camera"),
        ({"roi": (70, 10, 20, 20)}, RegionError, r"roi \(70, 10, 20, 20\).* inside the 80x64"),
        ({"mask": (32, 40)}, RegionError, r"mask of shape \(32, 40\): expected .* \(64, 80\)"),
        ({"depth_size": (32, 40)}, FrameSizeError, r"depth is 40x32 but the colour image is 80x64"),
    ],
)
def test_bad_inputs_are_one_clear_error_each(predictor, change, error, message):
    from dataclasses import replace

    rgb, depth = frame()
    camera = replace(CAMERA, **change.get("camera", {}))
    depth = depth * change.get("depth_scale", 1.0)
    if "depth_size" in change:
        depth = depth[: change["depth_size"][0], : change["depth_size"][1]]
    mask = np.ones(change["mask"], dtype=bool) if "mask" in change else None
    with pytest.raises(error, match=message) as raised:
        predictor.predict(rgb, depth, intrinsics=camera, roi=change.get("roi"), workspace_mask=mask)
    assert isinstance(raised.value, ValueError) and "\n" not in str(raised.value)


def test_suppression_keeps_the_best_and_whatever_only_a_dropped_grasp_was_near():
    from pegg.inference.metric.tiling import suppress

    centres = np.array([[0.06, 0, 0.5], [0.0, 0, 0.5], [0.03, 0, 0.5], [0.2, 0, 0.5]])
    quality = np.array([0.7, 0.9, 0.8, 0.1])
    np.testing.assert_array_equal(suppress(centres, quality, 0.04), [1, 0, 3])
    np.testing.assert_array_equal(suppress(centres, quality, 0.01), [1, 2, 0, 3])
