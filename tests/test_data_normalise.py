"""Input normalisation: depth and colour rules, channel order, modality errors."""

from __future__ import annotations

import numpy as np
import pytest

from pegg.data.normalise import channels_for, make_input


def test_channels_per_modality():
    assert [channels_for(m) for m in ("d", "rgb", "rgbd")] == [1, 3, 4]


def test_unknown_modality_lists_the_choices():
    with pytest.raises(ValueError, match="unknown modality 'rgb-d'; expected one of: d, rgb, rgbd"):
        channels_for("rgb-d")


def test_depth_minus_its_mean_clipped_to_one():
    depth = np.array([[1.0, 1.0], [1.0, 5.0]])  # mean 2
    np.testing.assert_allclose(make_input(depth, None, "d"), [[[-1.0, -1.0], [-1.0, 1.0]]])


def test_rgb_over_255_minus_the_image_mean():
    rgb = np.zeros((1, 2, 3), np.uint8)
    rgb[0, 1] = 255  # mean of all values 0.5
    x = make_input(None, rgb, "rgb")
    assert x.shape == (3, 1, 2) and x.dtype == np.float32
    np.testing.assert_allclose(x[:, 0, 0], -0.5)
    np.testing.assert_allclose(x[:, 0, 1], 0.5)


def test_rgbd_puts_depth_first_then_r_g_b():
    depth = np.array([[0.0, 0.2]])
    rgb = np.array([[[255, 0, 0], [255, 0, 0]]], np.uint8)  # red; mean 1/3
    x = make_input(depth, rgb, "rgbd")
    np.testing.assert_allclose(x[:, 0, 0], [-0.1, 2 / 3, -1 / 3, -1 / 3], atol=1e-6)


def test_missing_image_for_the_modality_is_named():
    with pytest.raises(ValueError, match="modality 'rgbd' needs an RGB image"):
        make_input(np.zeros((2, 2)), None, "rgbd")
