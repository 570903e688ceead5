"""Augmentation: images and rectangles move together; reproducible per sample."""

from __future__ import annotations

import numpy as np
import pytest
from datasets_fixtures import box

from pegg.data.augment import Augmentation, check_zoom_range, rotate90, sample_rng, zoom
from pegg.geometry import polygon_mask, rectangles_to_grasps

SIZE = 64


def _painted(rect: np.ndarray) -> np.ndarray:
    return polygon_mask(rect, (SIZE, SIZE)).astype(np.float32)


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return np.count_nonzero(a & b) / np.count_nonzero(a | b)


def test_quarter_turn_is_anticlockwise_on_screen():
    image = np.zeros((8, 8), np.float32)
    image[1, 6] = 1.0  # near the top-right corner
    rotated, _ = rotate90(image, box((1, 6), 2, 2), 1)
    assert rotated[1, 1] == 1.0  # now near the top-left corner


@pytest.mark.parametrize("k", [0, 1, 2, 3, -1, 5])
def test_quarter_turns_move_every_plane_like_numpy_rot90(k):
    image = np.random.default_rng(k % 4).random((4, 9, 9)).astype(np.float32)
    rotated, _ = rotate90(image, box((4, 4), 2, 2), k)
    assert np.array_equal(rotated, np.rot90(image, k, axes=(-2, -1)))
    assert rotated.flags.c_contiguous and rotated.dtype == np.float32


@pytest.mark.parametrize("k", [1, 2, 3])
def test_rotated_rectangle_covers_the_rotated_pixels_exactly(k):
    rect = box((20.3, 40.6), 24, 10, 0.4)
    image, rects = rotate90(_painted(rect[0])[None], rect, k)
    assert np.array_equal(image[0] > 0.5, polygon_mask(rects[0], (SIZE, SIZE)))


def test_zoom_moves_rectangles_away_from_the_centre_and_grows_them():
    rect = box((35.5, 21.5), 10, 4)  # 10 px left of the centre 31.5, 4 px below
    _, zoomed = zoom(np.zeros((SIZE, SIZE), np.float32), rect, 0.5)
    centres, _, openings, jaws = rectangles_to_grasps(zoomed)
    np.testing.assert_allclose([*centres[0], openings[0], jaws[0]], [39.5, 11.5, 20, 8])


@pytest.mark.parametrize("seed", range(6))
def test_augmented_rectangle_covers_the_augmented_pixels(seed):
    rect = box((26.0, 36.0), 26, 12, 0.3)
    image = np.stack([_painted(rect[0]), np.zeros((SIZE, SIZE), np.float32)])
    out, rects = Augmentation()(image, rect, np.random.default_rng(seed))
    assert out.shape == image.shape and not out[1].any()
    assert _iou(out[0] > 0.5, polygon_mask(rects[0], (SIZE, SIZE))) > 0.9


def test_zoom_fraction_and_turns_are_drawn_in_the_published_ranges():
    rect = box((31.5, 31.5), 20, 8)
    augment = Augmentation()
    openings, turns = [], set()
    for index in range(200):
        image = np.zeros((1, SIZE, SIZE), np.float32)
        image[0, 0, 0] = 1.0  # a marker in the top-left corner shows the quarter turn
        out, rects = augment(image, rect, sample_rng(0, index))
        openings.append(rectangles_to_grasps(rects)[2][0])
        turns.add(np.unravel_index(np.argmax(out[0]), out[0].shape) == (0, 0))
    growth = np.array(openings) / 20  # 1 / f with f ~ U(0.5, 1)
    assert growth.min() >= 1.0 and growth.max() <= 2.0 + 1e-6
    assert growth.min() < 1.05 and growth.max() > 1.95
    assert turns == {True, False}


def test_per_sample_generator_is_reproducible_and_epoch_dependent():
    rect = box((30.0, 30.0), 20, 8)
    image = np.random.default_rng(1).random((1, SIZE, SIZE), dtype=np.float32)
    a = Augmentation()(image, rect, sample_rng(3, 7, 0, 0))
    b = Augmentation()(image, rect, sample_rng(3, 7, 0, 0))
    c = Augmentation()(image, rect, sample_rng(3, 7, 1, 0))
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.allclose(a[1], c[1])


def test_non_square_images_are_refused():
    with pytest.raises(ValueError, match="square image; got 32x64"):
        rotate90(np.zeros((32, 64)), box((10, 10), 4, 2), 1)


def test_a_fraction_above_one_zooms_out_about_the_centre():
    rect = box((31.5, 31.5), 24, 12)
    zoomed, moved = zoom(_painted(rect)[None], rect, 1.25)
    _, _, length, jaw = rectangles_to_grasps(moved)
    assert np.allclose([length[0], jaw[0]], [24 / 1.25, 12 / 1.25])
    assert _iou(zoomed[0] > 0.5, _painted(moved) > 0) > 0.85
    assert zoomed[0].sum() == pytest.approx(_painted(rect).sum() / 1.25**2, rel=0.1)


def test_zoom_ranges_are_checked():
    assert check_zoom_range(None) is None
    assert check_zoom_range([0.5, 1.4]) == (0.5, 1.4)
    for bad in ([1.2, 0.8], [0.0, 1.0], [0.5, 3.0], [1.0], "wide"):
        with pytest.raises(ValueError, match=r"zoom=.*expected \[min, max\] crop fractions"):
            check_zoom_range(bad)
