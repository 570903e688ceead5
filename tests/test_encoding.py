"""The target encoding and its inverse (docs/protocol.md sections 6 and 7): target maps drawn
from rectangles, post-processing of network maps back to quality, angle and opening."""

import math

import numpy as np
import pytest
import torch
from datasets_fixtures import box
from scipy import ndimage as ndi
from skimage.filters import gaussian

from pegg.encoding import MAP_NAMES, draw_grasp_maps, gaussian_blur, grasp_targets, postprocess
from pegg.geometry import grasps_to_rectangles, polygon_mask, rectangles_to_grasps
from pegg.models import GraspMaps


def test_network_outputs_and_targets_share_the_map_order():
    assert GraspMaps._fields == MAP_NAMES == ("quality", "cos", "sin", "opening")


# --- targets -------------------------------------------------------------------------------------


def test_grasp_maps_paint_centre_third():
    rect = box((20, 20), 30, 6)  # centre third: cols 15..25, rows 17..23
    quality, angle, opening = draw_grasp_maps(rect, (40, 40))
    assert quality.dtype == np.float32
    assert quality[17:24, 15:26].all() and quality.sum() == 7 * 11
    assert np.all(opening[quality > 0] == 30) and np.all(angle[quality > 0] == 0)


def test_grasp_maps_later_rectangles_overwrite():
    rects = np.concatenate([box((20, 20), 30, 6), box((20, 20), 15, 6, math.pi / 4)])
    quality, angle, opening = draw_grasp_maps(rects, (40, 40))
    assert math.isclose(angle[20, 20], math.pi / 4, rel_tol=1e-6) and opening[20, 20] == 15
    assert angle[20, 16] == 0 and opening[20, 16] == 30  # only the first covers this pixel


def test_horizontal_rectangle_paints_its_centre_third():
    target = grasp_targets(box((20.5, 30.5), 30, 12), 64)
    q, cos, sin, opening = target
    expected = np.zeros((64, 64), bool)
    expected[15:27, 26:36] = True  # rows 20.5 +- 6, columns 30.5 +- 5 (a third of 30)
    assert np.array_equal(q == 1, expected) and np.all(q[~expected] == 0)
    assert np.all(cos == 1) and np.all(sin == 0)  # angle 0 inside, and 0 (cos 1) outside
    np.testing.assert_allclose(opening[expected], 30 / 150)
    assert np.all(opening[~expected] == 0)


def test_vertical_rectangle_has_cos_minus_one():
    q, cos, sin, opening = grasp_targets(box((40.5, 10.5), 30, 12, np.pi / 2), 64)
    inside = np.zeros((64, 64), bool)
    inside[36:46, 5:17] = True  # rows 40.5 +- 5, columns 10.5 +- 6
    assert np.array_equal(q == 1, inside)
    np.testing.assert_allclose(cos[inside], -1, atol=1e-6)
    np.testing.assert_allclose(sin[inside], 0, atol=1e-6)


def test_diagonal_rectangle_has_sin_one_and_wide_openings_are_clipped():
    q, cos, sin, opening = grasp_targets(box((32.0, 32.0), 300, 12, np.pi / 4), 64)
    assert q[32, 32] == 1
    assert cos[32, 32] == pytest.approx(0, abs=1e-6) and sin[32, 32] == pytest.approx(1)
    assert opening[32, 32] == 1.0  # clip(300, 0, 150) / 150


def test_later_rectangles_overwrite_earlier_ones():
    rects = np.concatenate([box((32.5, 32.5), 30, 12), box((32.5, 32.5), 60, 12, np.pi / 2)])
    q, cos, sin, opening = grasp_targets(rects, 64)
    assert cos[32, 32] == pytest.approx(-1) and opening[32, 32] == pytest.approx(60 / 150)


def reference_targets(rects: np.ndarray, size: int) -> np.ndarray:
    """The targets painted rectangle by rectangle with full-image masks (protocol section 6)."""
    quality, angle, opening = (np.zeros((size, size), np.float32) for _ in range(3))
    centres, angles, openings, jaws = rectangles_to_grasps(np.asarray(rects, np.float64))
    thirds = grasps_to_rectangles(centres, angles, openings / 3, jaws)
    for third, theta, length in zip(thirds, angles, openings, strict=True):
        mask = polygon_mask(third, (size, size))
        quality[mask], angle[mask], opening[mask] = 1.0, theta, length
    return np.stack(
        [quality, np.cos(2 * angle), np.sin(2 * angle), np.clip(opening / 150, 0.0, 1.0)]
    )


@pytest.mark.parametrize("size", [32, 97, 224])
def test_targets_equal_the_rectangle_by_rectangle_painting_bit_for_bit(size):
    rng = np.random.default_rng(size)
    for case in range(40):
        n = int(rng.integers(0, 40))
        angles = rng.uniform(-np.pi, np.pi, n)
        if case % 3 == 0:  # edges along rows, columns and diagonals meet pixel centres exactly
            angles = np.round(angles / (np.pi / 4)) * np.pi / 4
        rects = grasps_to_rectangles(
            rng.uniform(-20, size + 20, (n, 2)),
            angles,
            rng.uniform(0, 200, n),
            rng.uniform(0, 60, n),
        )
        if case % 4 == 0:
            rects = np.round(rects * 2) / 2  # corners on the half-pixel grid
        rects = rects.astype(np.float32)
        want = reference_targets(rects, size)
        got = grasp_targets(rects, size)
        assert got.dtype == np.float32
        assert np.array_equal(got.view(np.uint32), want.view(np.uint32)), f"case {case}"
        quality, angle, opening = draw_grasp_maps(rects, (size, size))
        assert np.array_equal(quality, want[0]) and np.array_equal(np.cos(2 * angle), want[1])


# --- post-processing -----------------------------------------------------------------------------


def const(value: float, shape=(1, 1, 48, 48)) -> torch.Tensor:
    return torch.full(shape, value)


@pytest.mark.parametrize("theta", [-1.2, -0.5, 0.0, 0.7, 1.5])
def test_postprocess_angle_is_half_the_atan2_of_sin_and_cos(theta):
    _, angle, _ = postprocess(
        const(0.5), const(math.cos(2 * theta)), const(math.sin(2 * theta)), const(0.3)
    )
    assert angle.shape == (1, 48, 48)
    np.testing.assert_allclose(angle.numpy(), theta, atol=1e-6)


def test_postprocess_width_is_150_pixels_per_unit_and_quality_is_kept():
    quality, _, opening = postprocess(const(0.7), const(1.0), const(0.0), const(0.4))
    np.testing.assert_allclose(opening.numpy(), 60.0, rtol=1e-6)
    np.testing.assert_allclose(quality.numpy(), 0.7, rtol=1e-6)
    assert quality.dtype == torch.float32 and opening.dtype == torch.float32


def test_postprocess_smooths_like_the_reference_pipeline():
    rng = np.random.default_rng(0)
    q, c, s, w = (rng.uniform(-1, 1, (2, 40, 52)).astype(np.float32) for _ in range(4))
    quality, angle, opening = postprocess(*(torch.from_numpy(x) for x in (q, c, s, w)))
    for i in range(2):
        ang = (torch.atan2(torch.from_numpy(s[i]), torch.from_numpy(c[i])) / 2).numpy()
        np.testing.assert_allclose(quality[i], gaussian(q[i], 2.0, preserve_range=True), atol=1e-5)
        np.testing.assert_allclose(angle[i], gaussian(ang, 2.0, preserve_range=True), atol=1e-5)
        np.testing.assert_allclose(
            opening[i], gaussian(w[i] * 150, 1.0, preserve_range=True), atol=1e-4
        )


@pytest.mark.parametrize("sigma", [1.0, 2.0])
@pytest.mark.parametrize("shape", [(30, 41), (6, 7)])
def test_gaussian_blur_matches_scipy_nearest_truncate_4(sigma, shape):
    x = np.random.default_rng(1).normal(size=(3, *shape)).astype(np.float32)
    got = gaussian_blur(torch.from_numpy(x), sigma).numpy()
    for i in range(3):
        want = ndi.gaussian_filter(x[i], sigma, mode="nearest", truncate=4.0)
        np.testing.assert_allclose(got[i], want, atol=1e-5)


def test_postprocess_rejects_maps_of_the_wrong_shape():
    with pytest.raises(ValueError, match="quality"):
        postprocess(torch.zeros(2, 3, 8, 8), *(torch.zeros(2, 1, 8, 8) for _ in range(3)))
    with pytest.raises(ValueError, match="share one shape"):
        postprocess(torch.zeros(2, 1, 8, 8), torch.zeros(2, 1, 8, 9), *(torch.zeros(2, 8, 8),) * 2)


def test_gaussian_blur_of_float64_maps_matches_scipy_too():
    x = np.random.default_rng(4).normal(size=(2, 30, 41))
    got = gaussian_blur(torch.from_numpy(x), 2.0).numpy()
    for i in range(2):
        want = ndi.gaussian_filter(x[i], 2.0, mode="nearest", truncate=4.0)
        np.testing.assert_allclose(got[i], want, atol=1e-12)
