"""Specification of the synthetic dataset generator (``pegg.data.synthetic``, ``pegg-synth``)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from pegg.camera import PinholeCamera
from pegg.cli.synth import main, parse_objects
from pegg.data.cornell import pcd_to_depth, read_cornell_grasps
from pegg.data.jacquard import JacquardDataset, read_jacquard_grasps
from pegg.data.synthetic import dataset_exists, generate_dataset
from pegg.data.synthetic import generator as generator_module
from pegg.data.synthetic.generator import format_camera, make_scene
from pegg.data.synthetic.writers import (
    cornell_lines,
    format_number,
    jacquard_dataset_lines,
    pack_rgb,
    pcd_text,
)
from pegg.geometry import Grasps, angle_difference, grasps_to_rectangles, polygon_mask
from pegg.labeller import GraspLabels, sample_grasps
from pegg.world import RenderCamera, TabletopWorld, stereo_depth

SIZE = 128  # Jacquard side used by the fast tests


def _grasps(centres, angles, openings, jaws) -> Grasps:
    return Grasps(*(np.asarray(v, dtype=np.float64) for v in (centres, angles, openings, jaws)))


def _jacquard(root: Path, scenes: int, seed: int = 0, **kwargs) -> Path:
    generate_dataset("jacquard", root, scenes, seed=seed, size=SIZE, progress=False, **kwargs)
    return root


def _grasp_files(root: Path) -> list[Path]:
    return sorted(root.glob("*/*/*_grasps.txt"))


@pytest.fixture(scope="module")
def jacquard_root(tmp_path_factory) -> Path:
    return _jacquard(tmp_path_factory.mktemp("jacquard"), scenes=3)


@pytest.fixture(scope="module")
def cornell_root(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("cornell")
    generate_dataset("cornell", root, 2, seed=0, progress=False)
    return root


# --- number formatting and label lines -------------------------------------------------------


def test_numbers_are_plain_decimals_with_up_to_three_places():
    assert [format_number(v) for v in (12.5, -30, 0.12345, -0.0001, 1e-7, 640)] == [
        "12.5",
        "-30.0",
        "0.123",
        "0.0",
        "0.0",
        "640.0",
    ]


def test_jacquard_line_is_col_row_flipped_degrees_opening_jaw():
    grasps = _grasps([[10, 20]], [math.pi / 6], [12.5], [4])
    assert jacquard_dataset_lines(grasps) == ["20.0;10.0;-30.0;12.5;4.0"]


def test_cornell_lines_are_geometry_corners_as_col_row():
    # angle 0: the axis runs along +col, corner 0 is at (row - jaw/2, col - length/2)
    grasps = _grasps([[50, 100]], [0.0], [20], [10])
    assert cornell_lines(grasps) == ["90.0 45.0", "110.0 45.0", "110.0 55.0", "90.0 55.0"]


# --- the labelling rule on hand-made scenes (fx 480 px at 0.48 m: 1 cm = 10 px) ---------------


def _bar_scene() -> tuple[np.ndarray, np.ndarray]:
    """A 2 x 8 cm bar (rows 40-59, cols 20-99) 2 cm above a table at 0.5 m."""
    labels = np.zeros((128, 128), np.int32)
    labels[40:60, 20:100] = 1
    depth = np.where(labels > 0, 0.48, 0.5).astype(np.float32)
    return depth, labels


def test_a_bar_is_grasped_across_its_width_at_its_middle():
    depth, labels = _bar_scene()
    grasps = sample_grasps(depth, labels, 0.5, 480.0, np.random.default_rng(0)).positives
    assert len(grasps) >= 5
    # 8 cm + margins is past the 8 cm range, so only grasps across the 20 px width remain,
    # within the 20 degree friction cone of the faces' normals
    assert np.all(angle_difference(grasps.angles, math.pi / 2) <= math.radians(20) + 1e-9)
    np.testing.assert_allclose(grasps.centres[:, 0], 49.5, atol=1.0)  # faces at 39.5 and 59.5
    # opening = contact distance + 2 x 5 mm margin; tilted by phi, the axis crosses the bar in
    # 20 / cos(phi) px and the 20 px jaws touch the faces with their corners first (up to
    # 20 tan(phi) more, less near the bar's ends where a jaw corner overhangs)
    phi = angle_difference(grasps.angles, math.pi / 2)
    assert np.all(grasps.openings >= 20 / np.cos(phi) + 10 - 1)
    assert np.all(grasps.openings <= 20 / np.cos(phi) + 20 * np.tan(phi) + 10 + 1)
    assert np.all(grasps.jaws == pytest.approx(20.0))  # 2 cm jaws


def test_no_finger_may_land_on_a_neighbouring_object():
    depth, labels = _bar_scene()
    labels[30:38, 20:60] = 2  # a flat object 2 px above the bar's left half
    depth[labels == 2] = 0.49
    out = sample_grasps(depth, labels, 0.5, 480.0, np.random.default_rng(0))
    assert np.all(out.objects == 1)  # every grasp of object 2 puts a finger on the bar
    assert np.all(out.positives.centres[:, 1] > 60)  # and the bar is free only on its right
    assert len(out.negatives) > 0


def test_stereo_shadow_has_the_width_of_the_disparity_step():
    depth = np.full((4, 40), 0.5, np.float32)
    depth[:, 20:] = 0.45  # disparity 50 px on the table, 55.6 px on the block (fx 500, b 5 cm)
    noisy = stereo_depth(
        depth,
        500.0,
        np.random.default_rng(0),
        disparity_noise_px=0.0,
        edge_dropout=0.0,
        speckle_rate=0.0,
    )
    holes = noisy == 0
    assert holes[:, 15:20].all() and not holes[:, :15].any() and not holes[:, 20:].any()
    np.testing.assert_allclose(noisy[:, 20:], 0.45, atol=0.001)  # 1/8 px disparity steps
    np.testing.assert_allclose(noisy[:, :15], 0.5, atol=1e-6)


# --- point clouds ----------------------------------------------------------------------------


def test_pcd_has_v07_header_and_one_line_per_valid_pixel():
    pinhole = PinholeCamera(3, 2, fx=100.0, fy=100.0, cx=1.0, cy=0.5)
    camera = RenderCamera(pinhole, fov_y_deg=1.0, near_m=0.1, far_m=1.0, height_m=0.5)
    depth = np.array([[0.5, 0.0, 0.5], [0.4, 0.5, 0.5]], np.float32)  # one hole at (0, 1)
    rgb = np.zeros((2, 3, 3), np.uint8)
    rgb[1, 0] = (10, 20, 30)
    lines = pcd_text(depth, rgb, camera).splitlines()
    assert lines[:11] == [
        "# .PCD v.7 - Point Cloud Data file format",
        "VERSION .7",
        "FIELDS x y z rgb index",
        "SIZE 4 4 4 4 4",
        "TYPE F F F F U",
        "COUNT 1 1 1 1 1",
        "WIDTH 5",
        "HEIGHT 1",
        "VIEWPOINT 0 0 0 1 0 0 0",
        "POINTS 5",
        "DATA ascii",
    ]
    rows = [line.split() for line in lines[11:]]
    assert all(len(r) == 5 for r in rows)
    assert [int(r[4]) for r in rows] == [0, 2, 3, 4, 5]  # index = row * width + col
    x, y, z = (float(v) for v in rows[2][:3])  # pixel (1, 0): 0.4 m deep, col - cx = -1
    assert (x, y, z) == pytest.approx((-4.0, 2.0, 400.0), abs=1e-3)  # millimetres
    packed = np.float32(float(rows[2][3])).view(np.uint32)
    assert int(packed) == (10 << 16) | (20 << 8) | 30


def test_packed_colour_round_trips_through_uint32_bits():
    rgb = np.array([[255, 128, 1]], np.uint8)
    assert int(pack_rgb(rgb).view(np.uint32)[0]) == 0xFF8001


# --- camera ----------------------------------------------------------------------------------


def test_camera_projection_matches_the_renderer_matrices():
    camera = format_camera("cornell", 0)
    view = np.array(camera.view_matrix()).reshape(4, 4).T
    proj = np.array(camera.projection_matrix()).reshape(4, 4).T
    world = np.array([[0.1, 0.05, 0.03], [-0.12, -0.08, 0.0], [0.0, 0.0, 0.1]])
    clip = (proj @ view @ np.c_[world, np.ones(3)].T).T
    ndc = clip[:, :3] / clip[:, 3:]
    gl_rows = (1 - ndc[:, 1]) / 2 * camera.pinhole.height - 0.5  # pixel centres at integers
    gl_cols = (ndc[:, 0] + 1) / 2 * camera.pinhole.width - 0.5
    np.testing.assert_allclose(camera.project(world), np.c_[gl_rows, gl_cols], atol=1e-6)


def test_cornell_camera_is_640_by_480_whatever_the_size():
    camera = format_camera("cornell", 96)
    assert (camera.pinhole.width, camera.pinhole.height) == (640, 480)
    assert (camera.pinhole.cx, camera.pinhole.cy) == (319.5, 239.5)


def test_rendered_table_lies_at_the_camera_height():
    camera = format_camera("jacquard", 64)
    with TabletopWorld() as world:
        scene = world.render_scene(np.random.default_rng(0), camera, 1, "everyday", "plain")
    table = scene.labels == 0
    np.testing.assert_allclose(scene.depth[table], camera.height_m, atol=1e-4)
    assert scene.depth[~table].max() < camera.height_m - 1e-3


# --- Jacquard layout -------------------------------------------------------------------------


def test_jacquard_files_have_the_real_layout_types_and_sizes(jacquard_root):
    for index in range(3):
        stem = jacquard_root / f"part_00/scene{index:06d}/0_scene{index:06d}"
        rgb = cv2.imread(f"{stem}_RGB.png", cv2.IMREAD_UNCHANGED)
        assert rgb.shape == (SIZE, SIZE, 3) and rgb.dtype == np.uint8
        for kind in ("perfect", "stereo"):
            depth = cv2.imread(f"{stem}_{kind}_depth.tiff", cv2.IMREAD_UNCHANGED)
            assert depth.shape == (SIZE, SIZE) and depth.dtype == np.float32
        mask = cv2.imread(f"{stem}_mask.png", cv2.IMREAD_UNCHANGED)
        assert mask.shape == (SIZE, SIZE) and set(np.unique(mask)) <= {0, 255}


def test_jacquard_grasp_lines_have_five_semicolon_separated_floats(jacquard_root):
    for path in _grasp_files(jacquard_root):
        lines = path.read_text().splitlines()
        assert lines, path
        for line in lines:
            x, y, theta, w, h = (float(v) for v in line.split(";"))
            assert 0 <= x < SIZE and 0 <= y < SIZE and -90 <= theta <= 90 and w > 0 and h > 0


def test_stereo_depth_is_perfect_depth_with_noise_and_holes(jacquard_root):
    stem = jacquard_root / "part_00/scene000000/0_scene000000"
    perfect = cv2.imread(f"{stem}_perfect_depth.tiff", cv2.IMREAD_UNCHANGED)
    stereo = cv2.imread(f"{stem}_stereo_depth.tiff", cv2.IMREAD_UNCHANGED)
    valid = stereo > 0
    assert 0.0 < 1 - valid.mean() < 0.2  # some holes, mostly valid
    error = np.abs(stereo[valid] - perfect[valid])
    assert 0 < np.median(error) < 0.005


def test_camera_json_stores_intrinsics_height_and_depth_units(jacquard_root):
    info = json.loads((jacquard_root / "camera.json").read_text())
    camera = format_camera("jacquard", SIZE)
    assert info["fx"] == pytest.approx(camera.pinhole.fx) and info["cy"] == pytest.approx(63.5)
    assert info["camera_height_m"] == 0.5 and info["depth_units"] == "metres"


def _label_quality(root: Path) -> tuple[float, float]:
    """Over all Jacquard grasps under ``root``: the fraction of centre-third pixels on an object
    and the fraction of points along the jaw edges that land on an object."""
    third_in = third_all = jaw_in = jaw_all = 0
    steps = np.linspace(0, 1, 9)[:, None]
    for path in _grasp_files(root):
        mask = cv2.imread(str(path).replace("grasps.txt", "mask.png"), cv2.IMREAD_UNCHANGED) > 0
        values = np.array([[float(v) for v in ln.split(";")] for ln in path.read_text().split()])
        centres, angles = values[:, [1, 0]], -np.radians(values[:, 2])
        for third in grasps_to_rectangles(centres, angles, values[:, 3] / 3, values[:, 4]):
            pixels = polygon_mask(third, mask.shape)
            third_in += np.count_nonzero(pixels & mask)
            third_all += np.count_nonzero(pixels)
        for rect in grasps_to_rectangles(centres, angles, values[:, 3], values[:, 4]):
            for a, b in ((1, 2), (3, 0)):  # the two jaw edges
                points = np.rint(rect[a] * (1 - steps) + rect[b] * steps).astype(int)
                points = np.clip(points, 0, np.array(mask.shape) - 1)
                jaw_in += np.count_nonzero(mask[points[:, 0], points[:, 1]])
                jaw_all += len(points)
    assert third_all > 0 and jaw_all > 0
    return third_in / third_all, jaw_in / jaw_all


def test_grasp_centre_thirds_lie_on_objects(jacquard_root):
    assert _label_quality(jacquard_root)[0] > 0.8


def test_grasp_jaws_land_on_free_table(jacquard_root):
    assert _label_quality(jacquard_root)[1] < 0.02


@pytest.mark.slow
@pytest.mark.parametrize("object_set", ["random", "everyday", "mixed"])
@pytest.mark.parametrize("background", ["plain", "textured", "cluttered"])
def test_labels_hold_for_every_background_and_object_set(tmp_path, background, object_set):
    generate_dataset(
        "jacquard",
        tmp_path,
        10,
        size=320,
        background=background,
        object_set=object_set,
        objects=(1, 4),
        progress=False,
    )
    on_object, jaws_on_object = _label_quality(tmp_path)
    assert on_object > 0.8 and jaws_on_object < 0.02


# --- Cornell layout --------------------------------------------------------------------------


def test_cornell_layout_numbers_folders_and_backgrounds(cornell_root):
    names = sorted(p.name for p in (cornell_root / "01").iterdir())
    assert names == [
        f"pcd{n}{suffix}"
        for n in ("0100", "0101")
        for suffix in (".txt", "cneg.txt", "cpos.txt", "r.png")
    ]
    assert (cornell_root / "backgrounds").is_dir()
    assert not any((cornell_root / "backgrounds").iterdir())
    rgb = cv2.imread(str(cornell_root / "01/pcd0100r.png"))
    assert rgb.shape == (480, 640, 3)


def test_cornell_rectangle_files_have_col_row_float_pairs_in_fours(cornell_root):
    for name in ("pcd0100cpos.txt", "pcd0100cneg.txt"):
        lines = (cornell_root / "01" / name).read_text().splitlines()
        assert len(lines) % 4 == 0
        for line in lines:
            col, row = (float(v) for v in line.split(" "))
            assert math.isfinite(col) and math.isfinite(row)
    assert (cornell_root / "01/pcd0100cpos.txt").read_text()


def test_cornell_point_norms_are_ranges_to_the_camera(cornell_root):
    camera = format_camera("cornell", 0).pinhole
    lines = (cornell_root / "01/pcd0100.txt").read_text().splitlines()
    assert lines[6] == f"WIDTH {len(lines) - 11}"
    data = np.array([[float(v) for v in ln.split()] for ln in lines[11:2011]])
    rows, cols = data[:, 4] // 640, data[:, 4] % 640
    z = data[:, 2] / 1000
    ray = np.sqrt(1 + ((cols - camera.cx) / camera.fx) ** 2 + ((rows - camera.cy) / camera.fy) ** 2)
    np.testing.assert_allclose(np.linalg.norm(data[:, :3], axis=1) / 1000, z * ray, rtol=1e-5)
    assert np.all(np.abs(z - format_camera("cornell", 0).height_m) < 0.01)  # the first rows: table


# --- through the project's loaders -----------------------------------------------------------


def _first_scene(fmt: str, size: int = 0):
    with TabletopWorld() as world:
        return make_scene(world, format_camera(fmt, size), seed=0, index=0)


def test_jacquard_grasps_load_back_through_the_project_reader(jacquard_root):
    sample = _first_scene("jacquard", SIZE)
    rects = read_jacquard_grasps(_grasp_files(jacquard_root)[0])
    np.testing.assert_allclose(rects, sample.labels.positives.rectangles(), atol=2e-3)
    assert len(JacquardDataset(jacquard_root, input_size=SIZE)) == 3


def test_cornell_rectangles_and_depth_load_back_through_the_project_readers(cornell_root):
    sample = _first_scene("cornell")
    rects = read_cornell_grasps(cornell_root / "01/pcd0100cpos.txt")
    np.testing.assert_allclose(rects, sample.labels.positives.rectangles(), atol=1e-3)
    depth = pcd_to_depth(cornell_root / "01/pcd0100.txt")
    camera = format_camera("cornell", 0).pinhole
    rows, cols = np.nonzero(sample.stereo > 0)
    ray = np.sqrt(1 + ((cols - camera.cx) / camera.fx) ** 2 + ((rows - camera.cy) / camera.fy) ** 2)
    np.testing.assert_allclose(depth[rows, cols], sample.stereo[rows, cols] * ray, rtol=1e-5)


# --- determinism -----------------------------------------------------------------------------


def test_same_seed_gives_the_same_grasp_bytes(tmp_path, jacquard_root):
    again = _jacquard(tmp_path / "again", scenes=3)
    for a, b in zip(_grasp_files(jacquard_root), _grasp_files(again), strict=True):
        assert a.read_bytes() == b.read_bytes()


def test_a_scene_does_not_depend_on_the_scenes_before_it(jacquard_root):
    with TabletopWorld() as world:  # scene 2 alone, in a fresh world
        sample = make_scene(world, format_camera("jacquard", SIZE), seed=0, index=2)
    alone = "".join(line + "\n" for line in jacquard_dataset_lines(sample.labels.positives))
    assert _grasp_files(jacquard_root)[2].read_text() == alone


def test_different_seeds_give_different_grasps(tmp_path, jacquard_root):
    other = _jacquard(tmp_path / "other", scenes=1, seed=1)
    assert _grasp_files(other)[0].read_bytes() != _grasp_files(jacquard_root)[0].read_bytes()


# --- regeneration ----------------------------------------------------------------------------


def test_scene_without_grasps_is_regenerated_and_counted(tmp_path, monkeypatch):
    real = generator_module.sample_grasps
    calls = []

    def first_call_finds_nothing(*args, **kwargs) -> GraspLabels:
        labels = real(*args, **kwargs)
        calls.append(len(labels.positives))
        if len(calls) == 1:
            empty = _grasps(np.zeros((0, 2)), [], [], [])
            return GraspLabels(empty, empty, np.zeros(0, int))
        return labels

    monkeypatch.setattr(generator_module, "sample_grasps", first_call_finds_nothing)
    report = generate_dataset("jacquard", tmp_path, 1, size=SIZE, progress=False)
    assert report.scenes_written == 1 and report.scenes_regenerated == 1
    assert report.grasps_written == len(_grasp_files(tmp_path)[0].read_text().splitlines()) > 0


# --- output folder safety --------------------------------------------------------------------


def test_existing_dataset_is_refused_without_overwrite(tmp_path):
    _jacquard(tmp_path, scenes=1)
    with pytest.raises(FileExistsError, match="--overwrite"):
        _jacquard(tmp_path, scenes=1)


def test_overwrite_deletes_only_generated_files(tmp_path):
    _jacquard(tmp_path, scenes=2)
    keep = [
        tmp_path / "notes.txt",
        tmp_path / "part_00/notes.txt",
        tmp_path / "part_00/scene000001/extra.png",
    ]
    for path in keep:
        path.write_text("mine")
    _jacquard(tmp_path, scenes=1, overwrite=True, seed=3)
    assert all(path.read_text() == "mine" for path in keep)
    assert [p.parent.name for p in _grasp_files(tmp_path)] == ["scene000000"]
    assert sorted(p.name for p in (tmp_path / "part_00/scene000001").iterdir()) == ["extra.png"]
    assert json.loads((tmp_path / "pegg_synth.json").read_text())["seed"] == 3


def test_overwrite_also_deletes_the_cornell_depth_derived_from_our_clouds(tmp_path):
    generate_dataset("cornell", tmp_path, 1, progress=False)
    derived = tmp_path / "01/pcd0100d.tiff"  # written by the Cornell loader on first use
    derived.write_bytes(b"stale")
    generate_dataset("cornell", tmp_path, 1, seed=1, overwrite=True, progress=False)
    assert not derived.exists()
    assert (tmp_path / "01/pcd0100cpos.txt").is_file()


def test_dataset_not_written_by_the_generator_is_never_touched(tmp_path):
    real = tmp_path / "Jacquard_Dataset_0/1a2b/0_1a2b_grasps.txt"
    real.parent.mkdir(parents=True)
    real.write_text("1;2;3;4;5\n")
    with pytest.raises(FileExistsError, match="not written by pegg-synth"):
        _jacquard(tmp_path, scenes=1, overwrite=True)
    assert real.read_text() == "1;2;3;4;5\n"


def test_dataset_exists_reports_complete_datasets_of_a_format(tmp_path, jacquard_root):
    assert dataset_exists("jacquard", jacquard_root)
    assert not dataset_exists("cornell", jacquard_root)
    assert not dataset_exists("jacquard", tmp_path)
    assert not dataset_exists("jacquard", tmp_path / "missing")


# --- bad input -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"fmt": "voc"}, "format must be one of jacquard, cornell"),
        ({"background": "fancy"}, "background must be one of plain, textured, cluttered"),
        ({"object_set": "toys"}, "object set must be one of random, everyday, mixed"),
        ({"objects": (0, 2)}, "objects must be a range MIN-MAX"),
        ({"objects": (3, 2)}, "objects must be a range MIN-MAX"),
        ({"scenes": 0}, "scenes must be >= 1"),
    ],
)
def test_bad_arguments_name_the_choices(tmp_path, kwargs, message):
    args = {"fmt": "jacquard", "out": tmp_path, "scenes": 1, "progress": False, **kwargs}
    with pytest.raises(ValueError, match=message):
        generate_dataset(**args)
    assert not any(tmp_path.iterdir())


def test_objects_option_takes_a_count_or_a_range():
    assert parse_objects("2") == (2, 2)
    assert parse_objects("1-4") == (1, 4)


def test_cli_rejects_an_unknown_format_listing_the_choices(capsys, monkeypatch):
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)  # the one-line report
    with pytest.raises(SystemExit) as exit_info:
        main(["--format", "voc", "--out", "x"])
    assert exit_info.value.code == 2
    assert "choose from jacquard, cornell" in capsys.readouterr().err.replace("'", "")


def test_cli_rejects_a_reversed_object_range(capsys, monkeypatch):
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)  # the one-line report
    with pytest.raises(SystemExit):
        main(["--format", "jacquard", "--out", "x", "--objects", "5-2"])
    assert "MIN-MAX" in capsys.readouterr().err


def test_cli_writes_a_dataset_and_a_preview(tmp_path, capsys):
    preview = tmp_path / "preview.png"
    args = [
        "--format",
        "jacquard",
        "--out",
        str(tmp_path / "d"),
        "--scenes",
        "2",
        "--size",
        "96",
        "--quiet",
        "--preview",
        str(preview),
    ]
    assert main(args) == 0
    assert "2 scenes" in capsys.readouterr().out
    assert len(_grasp_files(tmp_path / "d")) == 2
    image = cv2.imread(str(preview))
    assert image.shape[0] > 96 and image.shape[1] > 4 * 96


def test_full_size_jacquard_scene(tmp_path):
    generate_dataset("jacquard", tmp_path, 1, progress=False)
    depth = cv2.imread(str(next(tmp_path.glob("*/*/*_perfect_depth.tiff"))), cv2.IMREAD_UNCHANGED)
    assert depth.shape == (1024, 1024) and depth.dtype == np.float32
