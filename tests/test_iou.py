"""Batched raster IoU (pixel sets, as the reference implementations) and exact polygon IoU."""

import math

import numpy as np
import pytest
import torch

from pegg.geometry import grasps_to_rectangles, polygon_mask
from pegg.iou import (
    convex_intersection_areas,
    convex_row_spans,
    polygon_areas,
    raster_areas,
    rectangle_iou_exact,
    rectangle_iou_raster,
    rectangle_iou_raster_pairs,
)


def test_raster_iou_of_half_overlapping_squares():
    a = np.array([[0.0, 0.0], [0.0, 9.0], [9.0, 9.0], [9.0, 0.0]])  # 10x10 pixels
    b = a + [0.0, 5.0]  # shares 10x5 pixels
    assert math.isclose(rectangle_iou_raster(a, b), 50 / 150)
    assert rectangle_iou_raster(a, a) == 1.0


def box(r0: float, c0: float, r1: float, c1: float) -> np.ndarray:
    """Axis-aligned rectangle with rows r0..r1 and columns c0..c1, as (4, 2) (row, col)."""
    return np.array([[r0, c0], [r0, c1], [r1, c1], [r1, c0]], dtype=np.float64)


def test_axis_aligned_integer_boxes_have_known_exact_and_raster_iou():
    a, b = box(0, 0, 10, 20), box(5, 10, 15, 30)
    # exact: areas 200 and 200, overlap 5 x 10 = 50; raster: 11 x 21 = 231 points each,
    # overlap 6 x 11 = 66 points.
    assert rectangle_iou_exact(a[None], b[None])[0] == pytest.approx(50 / 350)
    assert rectangle_iou_raster_pairs(a[None], b[None])[0] == pytest.approx(66 / 396)
    assert rectangle_iou_raster(a, b) == pytest.approx(66 / 396)


def test_half_shifted_copy():
    a = box(0, 0, 10, 20)
    b = a + np.array([0.0, 10.0])
    assert rectangle_iou_exact(a[None], b[None])[0] == pytest.approx(100 / 300)
    assert rectangle_iou_raster_pairs(a[None], b[None])[0] == pytest.approx(121 / 341)


@pytest.mark.parametrize("angle", [0.0, 0.3, math.pi / 4, 1.2])
def test_rotated_square_against_itself(angle):
    sq = grasps_to_rectangles(
        np.array([[30.0, 30.0]]), np.array([angle]), np.array([10.0]), np.array([10.0])
    )
    assert polygon_areas(sq)[0] == pytest.approx(100.0)
    assert rectangle_iou_exact(sq, sq)[0] == pytest.approx(1.0)
    assert rectangle_iou_raster_pairs(sq, sq)[0] == 1.0


def test_exact_intersection_of_disjoint_and_nested_rectangles():
    outer, inner, far = box(0, 0, 10, 10), box(2, 3, 6, 8), box(20, 20, 30, 30)
    areas = convex_intersection_areas(np.stack([outer, outer]), np.stack([inner, far]))
    np.testing.assert_allclose(areas, [20.0, 0.0])


def test_exact_iou_ignores_corner_order():
    a = grasps_to_rectangles(
        np.array([[20.0, 20.0]]), np.array([0.4]), np.array([20.0]), np.array([8.0])
    )
    b = a + np.array([2.0, 3.0])
    assert rectangle_iou_exact(a[:, ::-1], b)[0] == pytest.approx(rectangle_iou_exact(a, b)[0])


def random_pairs(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Float, integer-cornered, right-angled and partly negative rectangles (some degenerate)."""
    rng = np.random.default_rng(seed)
    c = rng.uniform(-8, 50, (n, 2))
    angles = rng.uniform(-2, 2, n)
    angles[: n // 4] = rng.choice([0.0, math.pi / 2, -math.pi / 2, math.pi / 4, math.pi], n // 4)
    openings, jaws = rng.uniform(0, 30, n), rng.uniform(0, 15, n)
    openings[:5] = 0.0
    a = grasps_to_rectangles(c, angles, openings, jaws)
    b = grasps_to_rectangles(
        c + rng.normal(0, 4, (n, 2)),
        angles + rng.normal(0, 0.3, n),
        openings * rng.uniform(0.5, 1.5, n),
        jaws,
    )
    third = n // 3
    a[third : 2 * third], b[third : 2 * third] = (
        np.round(a[third : 2 * third]),
        np.round(b[third : 2 * third]),
    )
    return a, b


def test_batched_raster_iou_equals_the_slow_reference():
    a, b = random_pairs(240)
    fast = rectangle_iou_raster_pairs(a, b)
    slow = np.array([rectangle_iou_raster(x, y) for x, y in zip(a, b, strict=True)])
    np.testing.assert_array_equal(fast, slow)


def test_raster_areas_count_the_pixels_of_polygon_mask():
    a, _ = random_pairs(120, seed=1)
    counts = [np.count_nonzero(polygon_mask(r, (80, 80))) for r in a]
    np.testing.assert_array_equal(raster_areas(a), counts)


def test_row_spans_are_the_same_from_numpy_and_torch():
    a, _ = random_pairs(120, seed=3)
    a = np.round(a * 2) / 2  # half-pixel corners: many span ends exactly on a column
    rows = np.floor(a[..., 0].min(-1)).clip(min=0)[:, None] + np.arange(40.0)
    from_numpy = convex_row_spans(a, rows)
    from_torch = convex_row_spans(torch.from_numpy(a), torch.from_numpy(rows))
    assert all(isinstance(end, np.ndarray) for end in from_numpy)
    for got, want in zip(from_numpy, from_torch, strict=True):
        np.testing.assert_array_equal(got, want.numpy())


def test_pairs_score_one_rectangle_against_many():
    a, b = random_pairs(20, seed=2)
    pairs = torch.tensor([[3, j] for j in range(20)] + [[7, 7]])
    got = rectangle_iou_raster_pairs(torch.from_numpy(a), torch.from_numpy(b), pairs)
    want = [rectangle_iou_raster(a[3], b[j]) for j in range(20)] + [
        rectangle_iou_raster(a[7], b[7])
    ]
    assert isinstance(got, torch.Tensor)
    np.testing.assert_array_equal(got.numpy(), want)


def test_raster_iou_counts_only_non_negative_pixels():
    # Rows -10..-1 lie outside the image: only row 0 of `a` counts (21 points), all in `b`.
    a, b = box(-10, 0, 0, 20), box(0, 0, 4, 20)
    assert rectangle_iou_raster_pairs(a[None], b[None])[0] == pytest.approx(21 / 105)
