"""Specification of ``pegg.camera``: the one pinhole camera model (pixels, metres)."""

import numpy as np
import pytest

from pegg.camera import WINDOW_RADIUS, PinholeCamera, robust_depth, window_depths

K = PinholeCamera(100, 80, fx=500.0, fy=500.0, cx=49.5, cy=39.5)


def test_principal_point_maps_to_the_optical_axis():
    assert np.allclose(K.back_project(K.cy, K.cx, 0.7), [0.0, 0.0, 0.7])


def test_a_pixel_one_focal_length_right_at_one_metre_is_one_metre_right():
    assert np.allclose(K.back_project(K.cy, K.cx + K.fx, 1.0), [1.0, 0.0, 1.0])
    assert np.allclose(K.back_project(K.cy + K.fy / 2, K.cx, 2.0), [0.0, 1.0, 2.0])


def test_back_projection_is_vectorised():
    rows, cols = np.meshgrid(np.arange(3), np.arange(4), indexing="ij")
    points = K.back_project(rows, cols, np.full((3, 4), 0.5))
    assert points.shape == (3, 4, 3)
    assert np.allclose(points[2, 3], [(3 - K.cx) * 0.5 / K.fx, (2 - K.cy) * 0.5 / K.fy, 0.5])


def test_projection_inverts_back_projection():
    pixels, z = K.project(K.back_project(np.array([12.0, 70.5]), np.array([3.0, 99.0]), 0.55))
    assert np.allclose(pixels, [[12.0, 3.0], [70.5, 99.0]]) and np.allclose(z, 0.55)


def test_from_fov_puts_the_principal_point_at_the_image_centre():
    k = PinholeCamera.from_fov(160, 120, 90.0)
    assert (k.width, k.height, k.cx, k.cy) == (160, 120, 79.5, 59.5)
    assert k.fx == pytest.approx(60.0) and k.fy == pytest.approx(60.0)  # tan(45 deg) = 1


def test_from_fov_refuses_a_field_of_view_outside_0_to_180_degrees():
    with pytest.raises(ValueError, match="0 < fov_y_deg < 180; got 160, 120, 180"):
        PinholeCamera.from_fov(160, 120, 180.0)


def test_shifted_moves_only_the_principal_point():
    moved = K.shifted(-0.5, 0.5)
    assert (moved.cx, moved.cy, moved.fx, moved.width) == (50.0, 39.0, 500.0, 100)


def test_half_extent_is_half_the_image_in_metres_at_a_depth():
    assert K.half_extent_m(1.0) == pytest.approx((0.1, 0.08))


def test_a_centres_depth_is_the_median_of_its_window_cut_at_the_border_holes_skipped():
    depth = np.arange(1, 7 * 9 + 1, dtype=np.float64).reshape(7, 9) / 100
    depth[3, 4] = 0.0  # a hole at the centre of the inner window
    depth[0, 1] = np.nan
    assert WINDOW_RADIUS == 2
    inner = np.delete(depth[1:6, 2:7].ravel(), 12)  # 24 valid values
    corner = depth[0:3, 0:3].ravel()  # cut to 3 x 3 at the corner, not padded
    corner = corner[np.isfinite(corner)]
    got = window_depths(depth, [3.4, 0.0], [4.0, -0.2])
    np.testing.assert_allclose(got, [np.median(inner), np.median(corner)])
    assert robust_depth(depth, 3, 4) == pytest.approx(np.median(inner))
    assert window_depths(depth, [], []).shape == (0,)  # no centres, no depths
    holes = np.zeros((7, 9))
    assert np.isnan(window_depths(holes, [3], [4])).all()
