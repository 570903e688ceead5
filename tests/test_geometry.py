"""Grasp geometry: conventions of docs/protocol.md section 1, on numpy and torch alike."""

import math

import numpy as np
import pytest
import torch

from pegg import geometry as g


def one(center, angle, length, width):
    return g.grasps_to_rectangles(
        np.array([center], float), np.array([angle]), np.array([length]), np.array([width])
    )


def test_axis_aligned_grasp_corners_by_hand():
    rect = one((10, 20), 0.0, 8, 4)[0]
    # axis along +col (length 8), jaw along +row (size 4)
    np.testing.assert_allclose(rect, [[8, 16], [8, 24], [12, 24], [12, 16]])


def test_positive_angle_points_up_right_on_screen():
    rect = one((50, 50), math.radians(30), 20, 6)[0]
    axis = rect[1] - rect[0]
    assert axis[0] < 0 and axis[1] > 0  # row decreases (up), col increases (right)
    assert math.isclose(np.hypot(*axis), 20)
    assert math.isclose(np.hypot(*(rect[2] - rect[1])), 6)


def test_rectangles_round_trip_to_grasps():
    rng = np.random.default_rng(0)
    centres = rng.uniform(0, 100, (50, 2))
    angles = rng.uniform(-math.pi / 2, math.pi / 2, 50)
    openings, jaws = rng.uniform(5, 60, 50), rng.uniform(2, 30, 50)
    c, a, ln, w = g.rectangles_to_grasps(g.grasps_to_rectangles(centres, angles, openings, jaws))
    np.testing.assert_allclose(c, centres)
    np.testing.assert_allclose(a, angles, atol=1e-12)
    np.testing.assert_allclose(ln, openings)
    np.testing.assert_allclose(w, jaws)


def test_torch_and_numpy_agree():
    rect = one((30, 40), 0.7, 25, 9)
    rect_t = g.grasps_to_rectangles(
        torch.tensor([[30.0, 40.0]]), torch.tensor([0.7]), torch.tensor([25.0]), torch.tensor([9.0])
    )
    assert isinstance(rect_t, torch.Tensor)
    np.testing.assert_allclose(rect_t.numpy(), rect, rtol=1e-6, atol=1e-5)


def test_wrap_angle_range_and_symmetry():
    theta = np.array([math.pi / 2, -math.pi / 2, math.pi, 3.0, -3.0])
    wrapped = g.wrap_angle(theta)
    assert np.all(wrapped >= -math.pi / 2) and np.all(wrapped < math.pi / 2)
    np.testing.assert_allclose(wrapped, [-math.pi / 2, -math.pi / 2, 0.0, 3 - math.pi, math.pi - 3])


def test_angle_difference_is_modulo_pi():
    assert math.isclose(g.angle_difference(math.radians(85), math.radians(-85)), math.radians(10))
    assert math.isclose(g.angle_difference(0.3, 0.3 + math.pi), 0.0, abs_tol=1e-12)
    assert math.isclose(g.angle_difference(0.0, math.pi / 2), math.pi / 2)


def test_rotation_by_quarter_turn_matches_rot90():
    image = np.zeros((9, 9))
    image[1, 6] = 1  # a point up-right of the centre (4, 4)
    rotated = np.rot90(image, 1)
    point = np.array([[[1.0, 6.0]] * 4])
    moved = g.rotate_rectangles(point, math.pi / 2, (4, 4))[0, 0]
    assert rotated[int(round(moved[0])), int(round(moved[1]))] == 1


def test_rotation_adds_to_grasp_angle():
    rect = one((20, 20), 0.2, 10, 4)
    _, angle, length, _ = g.rectangles_to_grasps(g.rotate_rectangles(rect, 0.5, (0, 0)))
    assert math.isclose(angle[0], 0.7) and math.isclose(length[0], 10)


def test_zoom_scales_about_centre():
    rect = one((30, 30), 0.0, 10, 4)
    _, _, length, width = g.rectangles_to_grasps(g.zoom_rectangles(rect, 0.5, (30, 30)))
    assert math.isclose(length[0], 20) and math.isclose(width[0], 8)
    with pytest.raises(ValueError, match="crop_fraction"):
        g.zoom_rectangles(rect, 0.0, (0, 0))


def test_offset_and_scale():
    rect = one((10, 10), 0.0, 4, 2)
    np.testing.assert_allclose(g.rectangle_centres(g.offset_rectangles(rect, (-3, 5))), [[7, 15]])
    np.testing.assert_allclose(g.rectangle_centres(g.scale_rectangles(rect, 0.5)), [[5, 5]])


def test_bad_rectangle_shape_is_named():
    with pytest.raises(ValueError, match=r"\(N, 4, 2\)"):
        g.rectangles_to_grasps(np.zeros((3, 2)))


def test_polygon_mask_counts_boundary_pixels():
    square = np.array([[2.0, 2.0], [2.0, 5.0], [5.0, 5.0], [5.0, 2.0]])
    mask = g.polygon_mask(square, (10, 10))
    assert mask.sum() == 16 and mask[2:6, 2:6].all()


def test_polygon_mask_matches_scikit_image():
    from skimage.draw import polygon

    rng = np.random.default_rng(1)
    for _ in range(300):
        rect = one(
            rng.uniform(-5, 70, 2), rng.uniform(-1.6, 1.6), rng.uniform(1, 40), rng.uniform(1, 20)
        )[0]
        rr, cc = polygon(rect[:, 0], rect[:, 1], (64, 64))
        expected = np.zeros((64, 64), bool)
        expected[rr, cc] = True
        np.testing.assert_array_equal(g.polygon_mask(rect, (64, 64)), expected)


def test_grasps_dataclass_round_trip():
    grasps = g.Grasps.from_rectangles(one((5, 6), 0.1, 7, 3))
    assert len(grasps) == 1
    np.testing.assert_allclose(grasps.rectangles(), one((5, 6), 0.1, 7, 3))


def test_numpy_converts_tensor_fields_and_keeps_numpy_ones():
    grasps = g.Grasps(
        torch.tensor([[1.0, 2.0]]), torch.tensor([0.5]), torch.tensor([10.0]), torch.tensor([5.0])
    )
    out = grasps.numpy()
    assert all(isinstance(getattr(out, f), np.ndarray) for f in ("centres", "angles", "jaws"))
    np.testing.assert_array_equal(out.centres, [[1.0, 2.0]])
    assert out.openings[0] == 10.0 and out.quality is None
    scored = g.Grasps(np.ones((1, 2)), np.ones(1), np.ones(1), np.ones(1), torch.tensor([0.9]))
    assert scored.numpy().quality.tolist() == pytest.approx([0.9])
