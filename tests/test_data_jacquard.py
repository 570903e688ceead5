"""Jacquard reader: grasp lines (angle flip), discovery, resizing, depth kind, bad input."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from datasets_fixtures import jacquard_line, make_jacquard, write_jacquard_sample

from pegg.data.jacquard import JacquardDataset, read_jacquard_grasps
from pegg.errors import DataError
from pegg.geometry import rectangles_to_grasps

# Line 50;40;30;20;10: centre row 40, col 50, image angle -30 deg, opening 20, jaw 10.
# Axis (row, col) = (-sin, cos)(-30 deg) * 10 = (5, 8.660254); jaw = (cos, sin)(-30 deg) * 5
# = (4.330127, -2.5); corners c - axis - jaw, c + axis - jaw, c + axis + jaw, c - axis + jaw.
HAND_CORNERS = [
    [30.669873, 43.839746],
    [40.669873, 61.160254],
    [49.330127, 56.160254],
    [39.330127, 38.839746],
]


def test_jacquard_line_gives_hand_computed_corners(tmp_path):
    path = tmp_path / "0_obj_grasps.txt"
    path.write_text("50;40;30;20;10\n")
    np.testing.assert_allclose(read_jacquard_grasps(path), [HAND_CORNERS], atol=1e-5)


def test_jacquard_angle_is_flipped(tmp_path):
    path = tmp_path / "0_obj_grasps.txt"
    path.write_text("50;40;30;20;10\n")
    centres, angles, openings, jaws = rectangles_to_grasps(read_jacquard_grasps(path))
    assert angles[0] == pytest.approx(-np.pi / 6)
    np.testing.assert_allclose(
        [centres[0, 0], centres[0, 1], openings[0], jaws[0]], [40, 50, 20, 10]
    )


def test_scale_multiplies_coordinates_and_sizes(tmp_path):
    path = tmp_path / "0_obj_grasps.txt"
    path.write_text("50;40;30;20;10\n\n")
    np.testing.assert_allclose(
        read_jacquard_grasps(path, scale=0.5), [np.array(HAND_CORNERS) / 2], atol=1e-5
    )


def test_malformed_jacquard_line_names_file_and_line(tmp_path):
    path = tmp_path / "3_obj_grasps.txt"
    path.write_text("50;40;30;20;10\n50;40;30;20\n")
    with pytest.raises(ValueError, match=r"3_obj_grasps\.txt line 2: expected 5 numbers"):
        read_jacquard_grasps(path)


@pytest.fixture
def jacquard_root(tmp_path):
    root = tmp_path / "jacquard"
    make_jacquard(root, count=6, size=64)
    return root


def test_samples_are_files_sorted_by_path(jacquard_root):
    dataset = JacquardDataset(jacquard_root, input_size=32)
    assert [s.name for s in dataset.samples] == [
        "0_obj0",
        "1_obj0",
        "0_obj1",
        "1_obj1",
        "0_obj2",
        "1_obj2",
    ]


def test_whole_image_is_resized_and_rectangles_scaled(jacquard_root):
    dataset = JacquardDataset(jacquard_root, input_size=32)
    item = dataset[2]
    np.testing.assert_allclose(item["rects"].numpy(), dataset.samples[2].rects * 0.5, atol=1e-5)
    assert dataset.load_rgb(2).shape == (32, 32, 3)
    # area-averaged gradient (R = column): output column j averages input columns 2j, 2j + 1
    np.testing.assert_allclose(dataset.load_rgb(2)[5, :, 0], np.arange(32) * 2 + 0.5, atol=0.51)


def test_image_size_is_read_from_the_file(tmp_path):
    write_jacquard_sample(tmp_path, "p", "o", 0, [jacquard_line(24, 20, 0, 12, 4)], size=48)
    dataset = JacquardDataset(tmp_path, input_size=24)
    centres, _, openings, _ = rectangles_to_grasps(dataset[0]["rects"].numpy())
    np.testing.assert_allclose([centres[0, 0], centres[0, 1], openings[0]], [10, 12, 6], atol=1e-5)


def test_depth_kind_selects_perfect_or_stereo_files(jacquard_root):
    perfect = JacquardDataset(jacquard_root, input_size=32, depth="perfect").load_depth(0)
    stereo = JacquardDataset(jacquard_root, input_size=32, depth="stereo").load_depth(0)
    np.testing.assert_allclose(stereo - perfect, 0.01, atol=1e-5)
    assert perfect[0, 0] == pytest.approx(1.001, abs=1e-4)  # rows 0 and 1 of 1 + 0.002 * row


def test_stereo_holes_are_filled_as_inference_fills_them(tmp_path):
    # A stereo image with a 6x6 hole (zeros) and a NaN pixel in a ramp: the loader's view has no
    # hole left, the filled values lie within the ramp's range around the hole, and it is exactly
    # what the predictor's fill gives (one rule); the hole-free perfect depth is untouched.
    from pegg.inference.files.images import fill_depth_holes

    ramp = (0.5 + 0.004 * np.mgrid[:48, :48][1]).astype(np.float32)
    paths = write_jacquard_sample(
        tmp_path, "p", "o", 0, [jacquard_line(24, 24, 0, 12, 4)], 48, ramp
    )
    holed = ramp + 0.01
    holed[20:26, 10:16] = 0.0
    holed[5, 40] = np.nan
    assert cv2.imwrite(str(paths["stereo"]), holed)
    stereo = JacquardDataset(tmp_path, input_size=48, depth="stereo").load_depth(0)
    assert np.isfinite(stereo).all() and stereo.min() > 0.5
    hole = stereo[20:26, 10:16]
    assert hole.min() >= 0.01 + 0.5 + 0.004 * 9 - 1e-4 and hole.max() <= 0.51 + 0.004 * 16 + 1e-4
    np.testing.assert_array_equal(stereo, fill_depth_holes(holed))
    perfect = JacquardDataset(tmp_path, input_size=48, depth="perfect").load_depth(0)
    np.testing.assert_array_equal(perfect, ramp)


def test_depth_without_a_valid_pixel_names_the_file(tmp_path):
    paths = write_jacquard_sample(tmp_path, "p", "o", 0, [jacquard_line(24, 24, 0, 12, 4)], 48)
    assert cv2.imwrite(str(paths["stereo"]), np.zeros((48, 48), np.float32))
    dataset = JacquardDataset(tmp_path, input_size=48, depth="stereo")
    with pytest.raises(DataError, match=r"0_o_stereo_depth\.tiff: the depth image has no valid"):
        dataset.load_depth(0)


def test_limit_keeps_the_first_sorted_samples(jacquard_root):
    dataset = JacquardDataset(jacquard_root, input_size=32, limit=2)
    assert [s.name for s in dataset.samples] == ["0_obj0", "1_obj0"]


def test_unknown_depth_kind_lists_the_choices(jacquard_root):
    with pytest.raises(ValueError, match=r"unknown depth 'fake'; expected one of: perfect, stereo"):
        JacquardDataset(jacquard_root, depth="fake")


def test_missing_root_names_the_path_the_layout_and_the_readme_section(tmp_path):
    with pytest.raises(DataError) as error:
        JacquardDataset(tmp_path / "nowhere")
    assert str(error.value) == (
        f"Jacquard dataset root {tmp_path / 'nowhere'} does not exist or is not a folder; "
        f"expected {tmp_path / 'nowhere'}/<part>/<object>/<n>_<object>_{{RGB.png, "
        "perfect_depth.tiff, stereo_depth.tiff, grasps.txt} (see docs/datasets.md, 'The datasets')"
    )


def test_empty_root_names_the_path_and_the_layout(tmp_path):
    (tmp_path / "part0" / "obj").mkdir(parents=True)
    with pytest.raises(DataError, match=r"holds no sample \(no <part>/<object>/\*_grasps\.txt\)"):
        JacquardDataset(tmp_path)


def test_missing_depth_file_is_named(jacquard_root):
    (jacquard_root / "part0" / "obj1" / "1_obj1_stereo_depth.tiff").unlink()
    with pytest.raises(DataError, match=r"1_obj1_stereo_depth\.tiff is missing"):
        JacquardDataset(jacquard_root, input_size=32, depth="stereo")
    assert len(JacquardDataset(jacquard_root, input_size=32, depth="perfect")) == 6


def test_corrupt_depth_file_is_named_when_read(jacquard_root):
    (jacquard_root / "part0" / "obj0" / "1_obj0_perfect_depth.tiff").write_bytes(b"II*\x00junk")
    dataset = JacquardDataset(jacquard_root, input_size=32)
    with pytest.raises(ValueError, match=r"1_obj0_perfect_depth\.tiff: the file is corrupt"):
        dataset[1]


def test_non_square_image_is_refused_by_name(tmp_path):
    paths = write_jacquard_sample(tmp_path, "p", "o", 0, [jacquard_line(24, 20, 0, 12, 4)])
    write_jacquard_sample(tmp_path, "p", "o", 1, [jacquard_line(24, 20, 0, 12, 4)])
    cv2.imwrite(str(paths["rgb"].with_name("1_o_RGB.png")), np.zeros((64, 80, 3), np.uint8))
    dataset = JacquardDataset(tmp_path, input_size=32)
    with pytest.raises(ValueError, match=r"1_o_RGB\.png is 80x64; expected square images"):
        dataset[1]


def test_empty_grasp_file_is_skipped_with_one_warning(jacquard_root):
    (jacquard_root / "part1" / "obj2" / "0_obj2_grasps.txt").write_text("")
    with pytest.warns(UserWarning, match=r"skipped 1 of 6 samples .*0_obj2_grasps\.txt"):
        dataset = JacquardDataset(jacquard_root, input_size=32)
    assert len(dataset) == 5


def test_input_size_larger_than_the_images_is_refused(jacquard_root):
    with pytest.raises(ValueError, match=r"input_size=96 is larger than the images .*64x64"):
        JacquardDataset(jacquard_root, input_size=96)
