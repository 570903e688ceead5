"""Cornell reader: rectangles, point clouds, derived depth and its cache, crops, bad input."""

from __future__ import annotations

import os
import warnings

import cv2
import numpy as np
import pytest
from datasets_fixtures import (
    box,
    depth_points,
    make_cornell,
    write_cornell_rects,
    write_cornell_sample,
    write_pcd,
)

from pegg.data import cornell
from pegg.data.cornell import (
    CornellDataset,
    crop_window,
    depth_path,
    derive_depth,
    pcd_to_depth,
    read_cornell_grasps,
    read_pcd,
)
from pegg.errors import DataError

# --- rectangles ----------------------------------------------------------------------------------


def test_cornell_lines_are_column_then_row(tmp_path):
    path = tmp_path / "pcd0100cpos.txt"
    path.write_text("10.5 20.25\n30 20.25\n30 40\n10.5 40\n")
    rects = read_cornell_grasps(path)
    expected = [[[20.25, 10.5], [20.25, 30.0], [40.0, 30.0], [40.0, 10.5]]]
    np.testing.assert_array_equal(rects, expected)


def test_rectangles_with_nan_are_dropped_and_counted(tmp_path):
    path = tmp_path / "pcd0100cpos.txt"
    path.write_text("1 2\n3 4\n5 6\n7 8\nNaN 2\n3 NaN\n5 6\n7 8\n9 10\n11 12\n13 14\n15 16\n")
    rects, dropped = read_cornell_grasps(path, return_dropped=True)
    assert dropped == 1
    np.testing.assert_array_equal(rects[:, 0], [[2, 1], [10, 9]])


def test_blank_lines_are_ignored(tmp_path):
    path = tmp_path / "pcd0100cpos.txt"
    path.write_text("1 2\n3 4\n\n5 6\n7 8\n\n")
    assert read_cornell_grasps(path).shape == (1, 4, 2)


def test_malformed_cornell_line_names_file_and_line(tmp_path):
    path = tmp_path / "pcd0107cpos.txt"
    path.write_text("1 2\n12.0 abc\n5 6\n7 8\n")
    with pytest.raises(ValueError, match=r"pcd0107cpos\.txt line 2: expected two numbers 'x y'"):
        read_cornell_grasps(path)


def test_corner_count_not_multiple_of_four_names_file(tmp_path):
    path = tmp_path / "pcd0108cpos.txt"
    path.write_text("1 2\n3 4\n5 6\n7 8\n9 10\n")
    with pytest.raises(ValueError, match=r"pcd0108cpos\.txt: 5 corner lines .* multiple of 4"):
        read_cornell_grasps(path)


# --- point clouds and depth ----------------------------------------------------------------------


def test_read_pcd_parses_the_real_header_and_columns(tmp_path):
    path = tmp_path / "pcd0100.txt"
    write_pcd(path, np.array([[1924.064, -647.111, -119.4176], [1.0, 2.0, 3.0]]), np.array([7, 9]))
    cloud = read_pcd(path)
    assert cloud.fields == ("x", "y", "z", "rgb", "index")
    np.testing.assert_allclose(cloud.column("x"), [1924.06, 1.0], atol=0.01)
    np.testing.assert_array_equal(cloud.column("index"), [7, 9])


def test_pcd_without_index_field_names_file_and_field(tmp_path):
    path = tmp_path / "pcd0101.txt"
    write_pcd(path, np.ones((2, 3)), np.array([0, 1]), fields=("x", "y", "z", "rgb"))
    with pytest.raises(ValueError, match=r"pcd0101\.txt: FIELDS 'x y z rgb' lacks field index"):
        read_pcd(path)


def test_binary_pcd_is_refused_by_name(tmp_path):
    path = tmp_path / "pcd0102.txt"
    path.write_text("FIELDS x y z rgb index\nPOINTS 1\nDATA binary\n\x00\x01")
    with pytest.raises(ValueError, match=r"pcd0102\.txt: DATA binary .* expected DATA ascii"):
        read_pcd(path)


def test_pcd_point_count_must_match_points_field(tmp_path):
    path = tmp_path / "pcd0103.txt"
    path.write_text("FIELDS x y z rgb index\nPOINTS 3\nDATA ascii\n1 2 3 0 0\n1 2 3 0 1\n")
    with pytest.raises(ValueError, match=r"pcd0103\.txt: POINTS says 3 but the file has 2"):
        read_pcd(path)


def test_text_that_is_not_a_pcd_names_the_file(tmp_path):
    path = tmp_path / "pcd0104.txt"
    path.write_text("1 2 3 0 0\n")
    with pytest.raises(ValueError, match=r"pcd0104\.txt line 1: expected a PCD header field"):
        read_pcd(path)


def test_depth_is_the_norm_in_metres_at_index_pixel(tmp_path):
    shape = (6, 8)
    depth = np.full(shape, 2.0)
    xyz, index = depth_points(depth)
    xyz[13] = [3.0, 4.0, 12.0]  # index 13 = row 1, col 5; norm 13 mm
    write_pcd(tmp_path / "pcd0100.txt", xyz, index)
    result = pcd_to_depth(tmp_path / "pcd0100.txt", shape)
    assert result.dtype == np.float32
    assert result[1, 5] == pytest.approx(0.013, rel=1e-5)
    assert result[0, 0] == pytest.approx(2.0, rel=1e-5)
    assert np.count_nonzero(np.abs(result - 2.0) > 1e-4) == 1


def test_hole_is_inpainted_between_its_neighbours(tmp_path):
    shape = (8, 10)
    depth = 1.0 + 0.1 * np.mgrid[: shape[0], : shape[1]][1]
    holes = np.zeros(shape, bool)
    holes[3, 4] = True  # neighbours: 1.3 left, 1.5 right, 1.4 above and below
    write_pcd(tmp_path / "pcd0100.txt", *depth_points(depth, holes))
    filled = pcd_to_depth(tmp_path / "pcd0100.txt", shape)[3, 4]
    assert 1.3 < filled < 1.5


def test_index_outside_the_image_names_file_and_field(tmp_path):
    write_pcd(tmp_path / "pcd0100.txt", np.ones((1, 3)), np.array([48]))
    with pytest.raises(ValueError, match=r"pcd0100\.txt: field index .* 8x6 image"):
        pcd_to_depth(tmp_path / "pcd0100.txt", (6, 8))


def test_depth_is_derived_once_beside_the_point_cloud(tmp_path):
    paths = write_cornell_sample(tmp_path, 100, box((36, 48), 20, 10))
    first = derive_depth(paths["pcd"], (72, 96), tmp_path)
    assert first == paths["depth"]
    mtime = first.stat().st_mtime_ns
    assert derive_depth(paths["pcd"], (72, 96), tmp_path) == first
    assert first.stat().st_mtime_ns == mtime
    written = cv2.imread(str(first), cv2.IMREAD_UNCHANGED)
    assert written.dtype == np.float32 and written.shape == (72, 96)
    assert not [p for p in first.parent.iterdir() if p.name.startswith(".")]  # no temp files left


def _read_only(monkeypatch, folder):
    real_access = os.access

    def access(path, mode, *args, **kwargs):
        if mode & os.W_OK and os.path.abspath(path) == os.path.abspath(folder):
            return False
        return real_access(path, mode, *args, **kwargs)

    monkeypatch.setattr(cornell.os, "access", access)


def test_read_only_dataset_folder_sends_depth_to_the_cache(tmp_path, monkeypatch):
    root, cache = tmp_path / "cornell", tmp_path / "xdg"
    paths = write_cornell_sample(root, 100, box((36, 48), 20, 10))
    monkeypatch.setenv("XDG_CACHE_HOME", str(cache))
    _read_only(monkeypatch, paths["pcd"].parent)
    target = derive_depth(paths["pcd"], (72, 96), root)
    assert target.is_relative_to(cache / "pegg" / "cornell")
    assert target.parts[-2:] == ("01", "pcd0100d.tiff") and target.is_file()
    assert not paths["depth"].exists()
    assert depth_path(paths["pcd"], root) == target  # found again on the next run


@pytest.mark.skipif(os.geteuid() == 0, reason="root ignores folder permissions")
def test_chmod_read_only_folder_sends_depth_to_the_cache(tmp_path, monkeypatch):
    root = tmp_path / "cornell"
    paths = write_cornell_sample(root, 100, box((36, 48), 20, 10))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    paths["pcd"].parent.chmod(0o555)
    try:
        target = derive_depth(paths["pcd"], (72, 96), root)
    finally:
        paths["pcd"].parent.chmod(0o755)
    assert target.is_file() and not paths["depth"].exists()


def test_explicit_depth_cache_is_used(tmp_path):
    root = tmp_path / "cornell"
    paths = write_cornell_sample(root, 100, box((36, 48), 20, 10))
    target = derive_depth(paths["pcd"], (72, 96), root, depth_cache=tmp_path / "cache")
    assert target.is_relative_to(tmp_path / "cache") and target.is_file()
    assert not paths["depth"].exists()


def test_depth_files_are_derived_in_parallel_workers(tmp_path):
    make_cornell(tmp_path, count=3)
    dataset = CornellDataset(tmp_path, input_size=32)
    assert dataset.prepare_depth(progress=False, workers=2) == 3
    assert len(list(tmp_path.glob("*/pcd*d.tiff"))) == 3
    assert dataset.prepare_depth(progress=False, workers=2) == 0


# --- crop ----------------------------------------------------------------------------------------


def test_crop_is_centred_on_the_mean_of_all_corners():
    rects = np.concatenate([box((30.2, 40.1), 10, 4), box((34.2, 50.1), 8, 4, 0.5)])
    # mean of corners (32.2, 45.1); the 24 px window's centre is top + 11.5
    assert crop_window(rects, (72, 96), 24) == (21, 34)


def test_crop_is_clamped_inside_the_image():
    assert crop_window(box((3.0, 90.0), 6, 4), (72, 96), 24) == (0, 72)
    assert crop_window(box((70.0, 2.0), 6, 4), (72, 96), 24) == (48, 0)


# --- dataset -------------------------------------------------------------------------------------


@pytest.fixture
def cornell_root(tmp_path):
    root = tmp_path / "cornell"
    make_cornell(root, count=4)
    return root


def test_dataset_crops_images_and_rectangles_together(cornell_root):
    dataset = CornellDataset(cornell_root, input_size=32, modality="rgbd")
    sample = dataset.samples[1]
    top, left = crop_window(sample.rects, sample.shape, 32)
    rgb = dataset.load_rgb(1)
    assert rgb.shape == (32, 32, 3) and rgb.dtype == np.uint8
    assert tuple(rgb[0, 0]) == (left, top, 7)  # gradient: R = column, G = row
    item = dataset[1]
    np.testing.assert_allclose(item["rects"].numpy(), sample.rects - [top, left], atol=1e-5)
    assert item["x"].shape == (4, 32, 32) and item["index"] == 1


def test_dataset_depth_view_is_the_derived_depth_crop(cornell_root):
    dataset = CornellDataset(cornell_root, input_size=32, modality="d")
    sample = dataset.samples[0]
    top, left = crop_window(sample.rects, sample.shape, 32)
    full = 0.5 + 0.001 * (np.mgrid[:72, :96][0] + np.mgrid[:72, :96][1] / 96)
    np.testing.assert_allclose(
        dataset.load_depth(0), full[top : top + 32, left : left + 32], atol=1e-5
    )
    np.testing.assert_allclose(dataset[0]["x"][0].mean().item(), 0.0, atol=1e-6)


def test_samples_are_sorted_by_number_across_folders(tmp_path):
    for number, folder in ((205, "01"), (150, "02"), (90, "10")):
        write_cornell_sample(tmp_path, number, box((36, 48), 20, 10), folder=folder)
    (tmp_path / "backgrounds").mkdir()
    dataset = CornellDataset(tmp_path, input_size=32)
    assert [s.name for s in dataset.samples] == ["pcd0090", "pcd0150", "pcd0205"]


def test_sample_without_valid_rectangle_is_skipped_with_one_warning(cornell_root):
    write_cornell_rects(
        cornell_root / "01" / "pcd0100cpos.txt", np.zeros((0, 4, 2)), ["nan 1", "2 3", "4 5", "6 7"]
    )
    (cornell_root / "02" / "pcd0103cpos.txt").write_text("")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        dataset = CornellDataset(cornell_root, input_size=32)
    messages = [str(w.message) for w in caught]
    assert len(messages) == 1
    assert "skipped 2 of 4 samples" in messages[0] and "pcd0100cpos.txt" in messages[0]
    assert [s.name for s in dataset.samples] == ["pcd0101", "pcd0102"]


def test_missing_root_names_the_path_the_layout_and_the_readme_section(tmp_path):
    with pytest.raises(DataError) as error:
        CornellDataset(tmp_path / "nowhere")
    assert str(error.value) == (
        f"Cornell dataset root {tmp_path / 'nowhere'} does not exist or is not a folder; expected "
        f"{tmp_path / 'nowhere'}/NN/pcdXXXXr.png, pcdXXXX.txt and pcdXXXXcpos.txt (NN two digits; "
        "see docs/datasets.md, 'The datasets')"
    )


def test_empty_root_names_the_path_and_the_layout(tmp_path):
    (tmp_path / "01").mkdir()
    with pytest.raises(DataError, match=r"holds no sample \(no NN/pcdXXXXcpos\.txt\); expected"):
        CornellDataset(tmp_path)


def test_garbage_image_is_named_at_construction(cornell_root):
    (cornell_root / "01" / "pcd0101r.png").write_bytes(b"not a png at all, just text....")
    with pytest.raises(ValueError, match=r"pcd0101r\.png: not a PNG file"):
        CornellDataset(cornell_root, input_size=32)


def test_truncated_image_is_named_when_read(cornell_root):
    path = cornell_root / "01" / "pcd0101r.png"
    path.write_bytes(path.read_bytes()[:60])
    dataset = CornellDataset(cornell_root, input_size=32)
    with pytest.raises(ValueError, match=r"pcd0101r\.png: the file is corrupt"):
        dataset.load_rgb(1)


def test_missing_point_cloud_is_named(cornell_root):
    (cornell_root / "02" / "pcd0102.txt").unlink()
    with pytest.raises(DataError, match=r"pcd0102\.txt is missing"):
        CornellDataset(cornell_root, input_size=32, modality="d")
    assert len(CornellDataset(cornell_root, input_size=32, modality="rgb")) == 4


def test_input_size_larger_than_the_image_is_refused(cornell_root):
    with pytest.raises(ValueError, match=r"input_size=80 is larger than the image .*96x72"):
        CornellDataset(cornell_root, input_size=80)
