"""Faults in dataset files: NaN points, stale or corrupt derived depth, file modes,
incomplete generated datasets, truncated and non-text files, empty label sets, NaN grasps.
Every bad file is refused with one message naming the file (and line) and what was expected."""

from __future__ import annotations

import json
import logging
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from datasets_fixtures import (
    box,
    depth_points,
    make_cornell,
    make_jacquard,
    write_cornell_sample,
    write_pcd,
)
from PIL import Image

from pegg.data.cornell import (
    CornellDataset,
    crop_window,
    derive_depth,
    derived_source,
    pcd_to_depth,
    read_cornell_grasps,
    read_derived_depth,
    read_pcd,
)
from pegg.data.datamodules import CornellDataModule, JacquardDataModule, SyntheticDataModule
from pegg.data.jacquard import JacquardDataset, read_jacquard_grasps
from pegg.data.manifest import CAMERA_FILE, SYNTH_MANIFEST, IncompleteDatasetError
from pegg.errors import ConfigError, DataError

SHAPE = (72, 96)
REPO = Path(__file__).resolve().parents[1]


def _depth(offset: float = 0.0) -> np.ndarray:
    rows, cols = np.mgrid[: SHAPE[0], : SHAPE[1]]
    return 0.6 + 0.002 * rows + 0.001 * cols + offset


def _rewrite_cloud(pcd: Path, depth: np.ndarray, holes: np.ndarray | None = None) -> None:
    """Rewrite a point cloud with a modification time one second later than before."""
    before = pcd.stat().st_mtime_ns
    write_pcd(pcd, *depth_points(depth, holes))
    os.utime(pcd, ns=(before + 10**9, before + 10**9))


# --- item 2: NaN points, stale and non-finite derived depth ---------------------------------------


def test_nan_points_are_holes_inpainted_like_absent_points(tmp_path):
    holes = np.zeros(SHAPE, bool)
    holes[30:33, 40:44] = True
    holes[0, :5] = True
    xyz, index = depth_points(_depth())
    xyz[holes.ravel()[index]] = np.nan
    write_pcd(tmp_path / "with_nan.txt", xyz, index)
    write_pcd(tmp_path / "without.txt", *depth_points(_depth(), holes))
    with_nan = pcd_to_depth(tmp_path / "with_nan.txt", SHAPE)
    without = pcd_to_depth(tmp_path / "without.txt", SHAPE)
    assert np.isfinite(with_nan).all()
    np.testing.assert_array_equal(with_nan, without)
    np.testing.assert_allclose(with_nan[~holes], _depth()[~holes], rtol=1e-5)


def test_a_rewritten_point_cloud_is_derived_again(tmp_path):
    paths = write_cornell_sample(tmp_path, 100, box((36, 48), 20, 10), SHAPE, _depth())
    first = derive_depth(paths["pcd"], SHAPE, tmp_path)
    _rewrite_cloud(paths["pcd"], _depth(0.25))
    dataset = CornellDataset(tmp_path, input_size=32, modality="d")
    top, left = crop_window(dataset.samples[0].rects, SHAPE, 32)
    expected = _depth(0.25)[top : top + 32, left : left + 32]
    np.testing.assert_allclose(dataset.load_depth(0), expected, rtol=1e-5)
    np.testing.assert_allclose(cv2.imread(str(first), cv2.IMREAD_UNCHANGED), _depth(0.25), 1e-5)
    record = derived_source(first)
    assert record == {
        "source": "pcd0100.txt",
        "size": paths["pcd"].stat().st_size,
        "mtime_ns": paths["pcd"].stat().st_mtime_ns,
    }


def test_an_unchanged_point_cloud_is_not_derived_again(tmp_path):
    paths = write_cornell_sample(tmp_path, 100, box((36, 48), 20, 10), SHAPE, _depth())
    first = derive_depth(paths["pcd"], SHAPE, tmp_path)
    written = first.stat().st_mtime_ns
    assert derive_depth(paths["pcd"], SHAPE, tmp_path) == first
    assert first.stat().st_mtime_ns == written


def test_a_fixed_nan_cloud_replaces_its_derived_depth(tmp_path):
    paths = write_cornell_sample(tmp_path, 100, box((36, 48), 20, 10), SHAPE, _depth())
    xyz, index = depth_points(_depth())
    xyz[:4] = np.nan
    write_pcd(paths["pcd"], xyz, index)
    assert np.isfinite(read_derived_depth(paths["pcd"], SHAPE, tmp_path)[0]).all()
    _rewrite_cloud(paths["pcd"], _depth(0.1))
    depth, _ = read_derived_depth(paths["pcd"], SHAPE, tmp_path)
    np.testing.assert_allclose(depth, _depth(0.1), rtol=1e-5)


def test_a_hand_corrupted_derived_depth_is_derived_again(tmp_path):
    paths = write_cornell_sample(tmp_path, 100, box((36, 48), 20, 10), SHAPE, _depth())
    target = derive_depth(paths["pcd"], SHAPE, tmp_path)
    with Image.open(target) as image:
        record = image.tag_v2[270]
    corrupt = np.full(SHAPE, np.nan, np.float32)
    Image.fromarray(corrupt).save(target, format="TIFF", tiffinfo={270: record})
    depth, path = read_derived_depth(paths["pcd"], SHAPE, tmp_path)
    assert path == target
    np.testing.assert_allclose(depth, _depth(), rtol=1e-5)
    assert np.isfinite(cv2.imread(str(target), cv2.IMREAD_UNCHANGED)).all()


def test_a_foreign_non_finite_depth_file_is_refused_by_name(tmp_path):
    paths = write_cornell_sample(tmp_path, 100, box((36, 48), 20, 10), SHAPE, _depth())
    depth = _depth().astype(np.float32)
    depth[3, :7] = np.nan
    assert cv2.imwrite(str(paths["depth"]), depth)  # e.g. made by another tool: no record
    dataset = CornellDataset(tmp_path, input_size=32, modality="d")
    with pytest.raises(DataError) as error:
        dataset.load_depth(0)
    assert str(error.value) == (
        f"{paths['depth']}: 7 non-finite depth values; a depth image must be finite (delete it "
        f"to derive it again from {paths['pcd']})"
    )
    assert np.isnan(cv2.imread(str(paths["depth"]), cv2.IMREAD_UNCHANGED)).sum() == 7  # kept


def test_a_foreign_finite_depth_file_is_used_as_is(tmp_path):
    paths = write_cornell_sample(tmp_path, 100, box((36, 48), 20, 10), SHAPE, _depth())
    assert cv2.imwrite(str(paths["depth"]), np.full(SHAPE, 0.75, np.float32))
    _rewrite_cloud(paths["pcd"], _depth(0.3))
    dataset = CornellDataset(tmp_path, input_size=32, modality="d")
    np.testing.assert_array_equal(dataset.load_depth(0), np.full((32, 32), 0.75, np.float32))


def test_a_cached_depth_file_without_a_record_is_derived_again(tmp_path):
    root, cache = tmp_path / "cornell", tmp_path / "cache"
    paths = write_cornell_sample(root, 100, box((36, 48), 20, 10), SHAPE, _depth())
    target = derive_depth(paths["pcd"], SHAPE, root, depth_cache=cache)
    assert cv2.imwrite(str(target), np.full(SHAPE, 0.75, np.float32))  # an earlier version's
    depth, path = read_derived_depth(paths["pcd"], SHAPE, root, depth_cache=cache)
    assert path == target and derived_source(target) is not None
    np.testing.assert_allclose(depth, _depth(), rtol=1e-5)


# --- item 7: the derived files' mode -------------------------------------------------------------


@pytest.mark.parametrize(("umask", "mode"), [(0o022, 0o644), (0o002, 0o664), (0o077, 0o600)])
def test_derived_depth_gets_a_normal_files_mode(tmp_path, umask, mode):
    paths = write_cornell_sample(tmp_path, 100, box((36, 48), 20, 10), SHAPE, _depth())
    previous = os.umask(umask)
    try:
        target = derive_depth(paths["pcd"], SHAPE, tmp_path)
    finally:
        os.umask(previous)
    assert target.stat().st_mode & 0o777 == mode


# --- item 6: incomplete pegg-synth datasets -------------------------------------------------------


def _write_manifest(root: Path, fmt: str, complete: bool, camera: bool = True) -> None:
    manifest = {"generator": "pegg-synth", "format": fmt, "scenes": 9, "complete": complete}
    (root / SYNTH_MANIFEST).write_text(json.dumps(manifest))
    if camera:
        (root / CAMERA_FILE).write_text("{}")


@pytest.mark.parametrize("camera", [True, False])
def test_an_incomplete_generated_jacquard_dataset_is_refused(tmp_path, camera):
    make_jacquard(tmp_path)
    _write_manifest(tmp_path, "jacquard", complete=not camera, camera=camera)
    why = "its manifest says complete: false" if camera else "camera.json is missing"
    message = re.escape(f"{tmp_path} holds an incomplete pegg-synth dataset ({why}: ")
    with pytest.raises(IncompleteDatasetError, match=message + ".*pegg-synth --overwrite"):
        JacquardDataset(tmp_path, input_size=32)
    with pytest.raises(IncompleteDatasetError, match=message):
        JacquardDataModule(tmp_path, input_size=32)


def test_an_incomplete_generated_cornell_dataset_is_refused(tmp_path):
    make_cornell(tmp_path, shape=SHAPE)
    _write_manifest(tmp_path, "cornell", complete=False)
    message = re.escape(f"{tmp_path} holds an incomplete pegg-synth dataset")
    with pytest.raises(IncompleteDatasetError, match=message):
        CornellDataset(tmp_path, input_size=32)
    with pytest.raises(IncompleteDatasetError, match=message):
        CornellDataModule(tmp_path, input_size=32)


def test_a_complete_generated_dataset_loads(tmp_path):
    make_jacquard(tmp_path)
    _write_manifest(tmp_path, "jacquard", complete=True)
    assert len(JacquardDataset(tmp_path, input_size=32)) == 6


def test_a_killed_generation_is_refused_by_the_loaders(tmp_path):
    root = tmp_path / "killed"
    command = [sys.executable, "-m", "pegg.data.synthetic", "--format", "jacquard", "--out"]
    command += [str(root), "--scenes", "400", "--size", "32", "--quiet"]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    process = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while not list(root.glob("*/*/*_grasps.txt")) and time.monotonic() < deadline:
            assert process.poll() is None, process.stderr.read().decode()
            time.sleep(0.05)
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait()
    assert process.returncode == -signal.SIGKILL
    assert list(root.glob("*/*/*_grasps.txt")) and not (root / CAMERA_FILE).exists()
    message = re.escape(f"{root} holds an incomplete pegg-synth dataset")
    with pytest.raises(IncompleteDatasetError, match=message):
        JacquardDataset(root, input_size=32)
    with pytest.raises(IncompleteDatasetError, match=message):
        JacquardDataModule(root, input_size=32)


# --- item 5: a cached synthetic dataset is reused only when its manifest matches ----------------

SYNTHETIC = {"format": "jacquard", "scenes": 2, "seed": 3, "size": 32, "objects": [1, 2]}
SYNTHETIC_DATA = {"input_size": 32, "modality": "d", "batch_size": 1}


@pytest.fixture(scope="module")
def generated(tmp_path_factory) -> Path:
    """A dataset written by the pegg-synth command with the settings of ``SYNTHETIC``."""
    from pegg.cli.synth import main

    root = tmp_path_factory.mktemp("synthetic") / "set"
    flags = ["--format", "jacquard", "--out", str(root), "--scenes", "2", "--seed", "3"]
    assert main([*flags, "--size", "32", "--objects", "1-2", "--quiet"]) == 0
    return root


def _copy(generated: Path, tmp_path: Path) -> Path:
    return Path(shutil.copytree(generated, tmp_path / "set"))


def test_a_matching_generated_dataset_is_reused(generated, tmp_path):
    root = _copy(generated, tmp_path)
    written = {p: p.stat().st_mtime_ns for p in root.rglob("*") if p.is_file()}
    datamodule = SyntheticDataModule(root, **SYNTHETIC, workers=2, **SYNTHETIC_DATA)
    assert datamodule.check_cached() == "matching"  # workers do not change the files
    datamodule.prepare_data()
    datamodule.setup("fit")
    assert {p: p.stat().st_mtime_ns for p in root.rglob("*") if p.is_file()} == written
    assert datamodule.module.num_samples == 2


@pytest.mark.parametrize(
    ("change", "difference"),
    [
        ({"scenes": 3}, "scenes: 2 in the dataset, 3 asked"),
        ({"seed": 0}, "seed: 3 in the dataset, 0 asked"),
        ({"size": 64}, "size: [32, 32] in the dataset, [64, 64] asked"),
        ({"objects": [1, 3]}, "objects: [1, 2] in the dataset, [1, 3] asked"),
        ({"background": "plain"}, 'background: "cluttered" in the dataset, "plain" asked'),
        (
            {"tilt": 5},
            'views: null in the dataset, {"heights_m": null, "max_tilt_deg": 5.0} asked',
        ),
        ({"format": "cornell"}, 'format: "jacquard" in the dataset, "cornell" asked'),
    ],
)
def test_a_generated_dataset_with_other_settings_is_refused_naming_the_difference(
    generated, change, difference
):
    datamodule = SyntheticDataModule(generated, **{**SYNTHETIC, **change}, **SYNTHETIC_DATA)
    with pytest.raises(ConfigError) as error:
        datamodule.prepare_data()
    message = str(error.value)
    assert message.startswith(
        f"data.root={str(generated)!r} holds a pegg-synth dataset generated with other settings "
    )
    assert difference in message
    assert message.endswith(
        "point data.root at another folder (the dataset is generated there) or delete that one "
        "to generate it again"
    )
    with pytest.raises(ConfigError):
        datamodule.setup("fit")


def test_the_make_data_set_matches_the_default_synthetic_config(tmp_path):
    """``make data``'s pegg-synth flags (scenes and size scaled down) and ``data=synthetic`` with
    the run's default seed 42 describe the same dataset."""
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    from pegg.cli.synth import main

    root = tmp_path / "synthetic_jacquard_480"
    flags = ["--format", "jacquard", "--out", str(root), "--scenes", "2", "--size", "32"]
    assert main([*flags, "--seed", "0", "--background", "cluttered", "--objects", "1-4"]) == 0
    overrides = [f"data.root={root}", "data.scenes=2", "data.size=32", "data.input_size=32"]
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        cfg = compose("train", overrides=["data=synthetic", *overrides])
    datamodule = instantiate(cfg.data)
    assert datamodule.seed == 42 and datamodule.check_cached() == "matching"


def test_a_stopped_generation_is_generated_again_by_the_synthetic_module(generated, tmp_path):
    root = _copy(generated, tmp_path)
    manifest = json.loads((root / SYNTH_MANIFEST).read_text())
    (root / SYNTH_MANIFEST).write_text(json.dumps({**manifest, "complete": False}))
    (root / CAMERA_FILE).unlink()
    datamodule = SyntheticDataModule(root, **SYNTHETIC, **SYNTHETIC_DATA)
    assert datamodule.check_cached() == "incomplete"
    datamodule.prepare_data()
    assert json.loads((root / SYNTH_MANIFEST).read_text()) == manifest
    assert (root / CAMERA_FILE).read_text() == (generated / CAMERA_FILE).read_text()
    assert datamodule.check_cached() == "matching"


# --- item 9: messages naming the file and line ---------------------------------------------------


def test_a_truncated_point_cloud_names_the_file_and_the_line(tmp_path):
    path = tmp_path / "pcd0100.txt"
    write_pcd(path, *depth_points(_depth()))
    text = path.read_text()
    path.write_text(text[: text.index("\n", len(text) // 2) + 8])
    lines = path.read_text().splitlines()
    with pytest.raises(DataError) as error:
        read_pcd(path)
    message = str(error.value)
    assert message.startswith(
        f"{path} line {len(lines)}: expected a point of 5 numbers (FIELDS x y z rgb index), got "
    )
    assert "usecols" not in message
    assert error.value.report() == f"pegg: data error: {message}"  # one line at the entry point


def test_a_point_cloud_cut_at_a_line_end_names_the_file_and_its_last_line(tmp_path):
    path = tmp_path / "pcd0100.txt"
    write_pcd(path, *depth_points(_depth()))
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[:100]) + "\n")
    with pytest.raises(DataError) as error:
        read_pcd(path)
    assert str(error.value) == (
        f"{path}: POINTS says {SHAPE[0] * SHAPE[1]} but the file has 90 points (it ends at line "
        "100; truncated?)"
    )


def test_a_non_utf8_byte_in_a_point_cloud_names_the_file_and_the_line(tmp_path):
    path = tmp_path / "pcd0100.txt"
    write_pcd(path, *depth_points(_depth()))
    raw = path.read_bytes().split(b"\n")
    raw[20] = raw[20][:3] + b"\xff" + raw[20][3:]
    path.write_bytes(b"\n".join(raw))
    with pytest.raises(DataError) as error:
        read_pcd(path)
    assert str(error.value) == f"{path} line 21: byte 0xff is not UTF-8 text; expected a text file"


def test_non_utf8_label_files_are_named(tmp_path):
    cpos, grasps = tmp_path / "pcd0100cpos.txt", tmp_path / "0_o_grasps.txt"
    cpos.write_bytes(b"1 2\n3 4\n5 \xe96\n7 8\n")
    grasps.write_bytes(b"\x80;1;2;3;4\n")
    with pytest.raises(DataError, match=re.escape(f"{cpos} line 3: byte 0xe9 is not UTF-8")):
        read_cornell_grasps(cpos)
    with pytest.raises(DataError, match=re.escape(f"{grasps} line 1: byte 0x80 is not UTF-8")):
        read_jacquard_grasps(grasps)


def test_a_cornell_dataset_without_a_labelled_sample_names_its_folder(tmp_path):
    make_cornell(tmp_path, count=2, shape=SHAPE)
    for label in tmp_path.glob("*/pcd*cpos.txt"):
        label.write_text("nan 1\n2 3\n4 5\n6 7\n")
    with pytest.warns(UserWarning, match="skipped 2 of 2 samples"):
        with pytest.raises(DataError) as error:
            CornellDataset(tmp_path, input_size=32)
    assert str(error.value) == (
        f"{tmp_path}: none of its 2 label files (NN/pcdXXXXcpos.txt) holds a valid grasp "
        "rectangle (rectangles with NaN are dropped); no sample to use"
    )


def test_a_jacquard_dataset_without_a_labelled_sample_names_its_folder(tmp_path):
    make_jacquard(tmp_path, count=3)
    for label in tmp_path.glob("*/*/*_grasps.txt"):
        label.write_text("")
    datamodule = JacquardDataModule(tmp_path, input_size=32)
    with pytest.warns(UserWarning, match="skipped 3 of 3 samples"):
        with pytest.raises(DataError) as error:
            datamodule.setup()
    assert str(error.value) == (
        f"{tmp_path}: none of its 3 label files (*_grasps.txt) holds a valid grasp (grasps with "
        "a non-finite value are dropped); no sample to use"
    )


def test_nan_jacquard_grasps_are_dropped_with_a_warning_naming_the_file_and_count(tmp_path, caplog):
    path = tmp_path / "0_o_grasps.txt"
    path.write_text("10;12;0;20;5\nnan;12;0;20;5\n10;12;0;nan;5\n11;12;30;20;5\n")
    with caplog.at_level(logging.WARNING, logger="pegg.data.jacquard"):
        rects = read_jacquard_grasps(path)
    assert len(rects) == 2
    assert [r.getMessage() for r in caplog.records] == [
        f"{path}: dropped 2 of 4 grasps with a non-finite value"
    ]


def test_every_docs_section_a_message_points_to_exists():
    cited = set()
    for path in (REPO / "src" / "pegg").rglob("*.py"):
        cited |= set(re.findall(r"(docs/[\w.]+\.md|README\.md), '([^']+)'", path.read_text()))
    assert ("docs/datasets.md", "The datasets") in cited
    for page, section in cited:
        headings = re.findall(r"^#+ (.+)$", (REPO / page).read_text(), re.MULTILINE)
        assert section in headings, f"{page} has no section {section!r}"
