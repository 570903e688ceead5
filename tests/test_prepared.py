"""Prepared datasets: the same items as the raw loaders, changes detected, interrupted
preparations never read (pegg.data.prepared and the data modules' ``prepared`` option)."""

from __future__ import annotations

import hashlib
import json
import logging
import os
import pickle
import subprocess
import sys
import time

import cv2
import numpy as np
import pytest
import torch
from datasets_fixtures import make_cornell, make_jacquard
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from pegg.cli.common import CONFIG_DIR
from pegg.data import prepared
from pegg.data.datamodules import CornellDataModule, JacquardDataModule
from pegg.data.dataset import collate_grasps
from pegg.data.prepared import (
    PreparedDataset,
    PreparedMismatchError,
    PreparedSettings,
    check_prepared,
    check_prepared_mode,
    prepare_dataset,
    prepared_location,
    raw_dataset,
)
from pegg.provenance import pegg_version

CORNELL = PreparedSettings("cornell", 32, "rgbd")
JACQUARD = PreparedSettings("jacquard", 32, "rgbd", "perfect")


@pytest.fixture
def cornell_root(tmp_path):
    root = tmp_path / "cornell"
    make_cornell(root, count=6)
    return root


@pytest.fixture
def jacquard_root(tmp_path):
    root = tmp_path / "jacquard"
    make_jacquard(root, count=6)
    return root


def prepare(settings, root, **kwargs):
    location = prepared_location(root, settings)
    return prepare_dataset(settings, root, location, progress=False, **kwargs)


def differences(settings, root, location=None, limit=None):
    location = location or prepared_location(root, settings)
    return check_prepared(location, settings, root, limit)


def assert_same_items(raw, prepared_dataset, keys):
    assert len(raw) == len(prepared_dataset)
    for key in keys:
        want, got = raw[key], prepared_dataset[key]
        for name in ("x", "target", "rects"):
            assert want[name].dtype == got[name].dtype, (key, name)
            assert torch.equal(want[name], got[name]), (key, name)
        assert want["index"] == got["index"]


def every_key(n):
    """Each sample unaugmented, and in two epochs and a second draw of the sampler."""
    return [*range(n), *((i, epoch, draw) for i in range(n) for epoch, draw in ((0, 0), (3, 1)))]


# --- the same samples and targets ----------------------------------------------------------------


@pytest.mark.parametrize("modality", ["rgbd", "d", "rgb"])
def test_prepared_cornell_gives_the_raw_loaders_inputs_targets_and_rectangles(
    cornell_root, modality
):
    settings = PreparedSettings("cornell", 32, modality)
    location = prepare(settings, cornell_root)
    for augment in (False, True):
        raw = raw_dataset(settings, cornell_root).subset(range(6), augment=augment)
        ready = PreparedDataset(location, augment=augment, seed=0)
        assert_same_items(raw, ready, every_key(6))
        assert [ready.sample_name(i) for i in range(6)] == [raw.sample_name(i) for i in range(6)]


@pytest.mark.parametrize("input_size", [32, 64])  # resized, and at the images' own size
def test_prepared_jacquard_gives_the_raw_loaders_inputs_targets_and_rectangles(
    jacquard_root, input_size
):
    settings = PreparedSettings("jacquard", input_size, "rgbd", "stereo")
    location = prepare(settings, jacquard_root)
    raw = raw_dataset(settings, jacquard_root).subset(range(6), augment=True)
    raw.seed = 7
    assert_same_items(raw, PreparedDataset(location, augment=True, seed=7), every_key(6))


@pytest.mark.parametrize("source", ["raw", "prepared"])
def test_a_batch_fetched_at_once_equals_its_items_stacked(cornell_root, source):
    dataset = raw_dataset(CORNELL, cornell_root).subset(range(6), augment=True)
    if source == "prepared":
        dataset = PreparedDataset(prepare(CORNELL, cornell_root), augment=True)
    keys = [(4, 2, 0), (0, 2, 0), (4, 3, 1)]
    batch = collate_grasps(dataset.__getitems__(keys))
    stacked = collate_grasps([dataset[key] for key in keys])
    assert torch.equal(batch["x"], stacked["x"]) and torch.equal(batch["target"], stacked["target"])
    assert all(torch.equal(a, b) for a, b in zip(batch["rects"], stacked["rects"], strict=True))
    assert batch["index"].tolist() == stacked["index"].tolist() == [4, 0, 4]


_TWO_PROCESSES = """
import sys
from pathlib import Path
from pegg.data.prepared import PreparedSettings, check_prepared, prepare_dataset
root, out = Path(sys.argv[1]), Path(sys.argv[2])
settings = PreparedSettings("cornell", 32, "rgbd")
one = prepare_dataset(settings, root, out / "one", progress=False)
two = prepare_dataset(settings, root, out / "two", workers=2, chunk=2)
for name in ("x.npy", "rects.npy", "offsets.npy"):
    assert (one / name).read_bytes() == (two / name).read_bytes(), name
assert check_prepared(two, settings, root, None) == []
print("same")
"""


def test_preparing_in_two_processes_writes_the_same_folder_as_one(cornell_root, tmp_path):
    """Run in a fresh interpreter, as pegg-prepare is: late in the whole suite's process (after
    pybullet, OpenVINO and ONNX Runtime were loaded there) the worker pool crashed that process
    with a segmentation fault, which no smaller set of test files reproduced."""
    done = subprocess.run(
        [sys.executable, "-c", _TWO_PROCESSES, str(cornell_root), str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0 and done.stdout.strip() == "same", done.stderr[-2000:]


def test_prepared_data_module_batches_equal_the_raw_modules(cornell_root, tmp_path):
    def batches(**kwargs):
        dm = CornellDataModule(cornell_root, input_size=32, batch_size=4, seed=3, **kwargs)
        dm.prepare_data()
        dm.setup("fit")
        return dm, [*dm.train_dataloader(), *dm.val_dataloader()]

    dm, ready = batches(prepared=True, prepared_dir=tmp_path / "prepared")
    assert isinstance(dm.train_dataset, PreparedDataset)
    assert dm.train_dataset.augment and not dm.val_dataset.augment
    assert f"read from {tmp_path / 'prepared' / 'cornell-32-rgbd'}: 6 samples" in dm.describe()
    _, raw = batches(prepared=False)
    assert len(ready) == len(raw) == 3
    for want, got in zip(raw, ready, strict=True):
        assert torch.equal(want["x"], got["x"]) and torch.equal(want["target"], got["target"])
        assert all(torch.equal(a, b) for a, b in zip(want["rects"], got["rects"], strict=True))


def test_a_prepared_folder_of_all_jacquard_samples_serves_a_limit(jacquard_root):
    location = prepare(JACQUARD, jacquard_root)
    assert differences(JACQUARD, jacquard_root, limit=4) == []
    dm = JacquardDataModule(jacquard_root, input_size=32, limit=4, prepared=True)
    dm.setup("fit")
    assert dm.num_samples == 4 and isinstance(dm.train_dataset, PreparedDataset)
    assert dm.train_dataset.location == location


def test_a_prepared_folder_of_the_first_samples_does_not_serve_all(jacquard_root):
    prepare(JACQUARD, jacquard_root, limit=4)
    found = differences(JACQUARD, jacquard_root)
    assert found == [
        "sample file part1/obj2/0_obj2_grasps.txt is new",
        "sample file part1/obj2/1_obj2_grasps.txt is new",
    ]


def test_a_prepared_dataset_is_sent_to_loader_workers_without_its_arrays(cornell_root):
    ready = PreparedDataset(prepare(CORNELL, cornell_root), augment=True)
    item = ready[(2, 0, 0)]
    copy = pickle.loads(pickle.dumps(ready))
    assert len(pickle.dumps(ready)) < 20_000  # x.npy alone is 6 x 4 x 32 x 32 x 4 = 98 kB
    assert torch.equal(copy[(2, 0, 0)]["x"], item["x"])


def test_a_prepared_dataset_has_no_source_images_to_show(cornell_root):
    ready = PreparedDataset(prepare(CORNELL, cornell_root))
    with pytest.raises(NotImplementedError, match="normalised network inputs"):
        ready.load_rgb(0)


# --- changes are detected ------------------------------------------------------------------------


def test_a_fresh_prepared_folder_matches(cornell_root):
    prepare(CORNELL, cornell_root)
    assert differences(CORNELL, cornell_root) == []


def test_a_rewritten_source_image_is_named(cornell_root):
    prepare(CORNELL, cornell_root)
    image = cornell_root / "01" / "pcd0101r.png"
    cv2.imwrite(str(image), np.full((72, 96, 3), 200, np.uint8))
    [found] = differences(CORNELL, cornell_root)
    assert found.startswith("source file 01/pcd0101r.png changed (size ")


def test_a_touched_source_file_is_named(jacquard_root):
    prepare(JACQUARD, jacquard_root)
    depth = jacquard_root / "part0" / "obj1" / "0_obj1_perfect_depth.tiff"
    stat = depth.stat()
    os.utime(depth, ns=(stat.st_atime_ns, stat.st_mtime_ns + 1_000_000))
    [found] = differences(JACQUARD, jacquard_root)
    assert found.startswith("source file part0/obj1/0_obj1_perfect_depth.tiff changed (modified ")


def test_added_and_removed_samples_are_named(cornell_root):
    prepare(CORNELL, cornell_root)
    make_cornell(cornell_root, count=1, first=200)
    (cornell_root / "02" / "pcd0105cpos.txt").unlink()
    assert differences(CORNELL, cornell_root) == [
        "sample file 01/pcd0200cpos.txt is new",
        "sample file 02/pcd0105cpos.txt is no longer there",
    ]


def test_a_folder_of_other_settings_is_named_setting_by_setting(cornell_root):
    location = prepare(CORNELL, cornell_root)
    other = PreparedSettings("cornell", 24, "d")
    moved = location.with_name(other.tag)
    location.rename(moved)
    assert differences(other, cornell_root, moved) == [
        "input_size: 32 in the folder, 24 asked",
        "modality: 'rgbd' in the folder, 'd' asked",
        "channels: ['depth', 'R', 'G', 'B'] in the folder, ['depth'] asked",
    ]


def test_a_folder_of_another_pegg_version_is_named(cornell_root, monkeypatch):
    prepare(CORNELL, cornell_root)
    monkeypatch.setattr(prepared, "pegg_version", lambda: "9.9")
    [found] = differences(CORNELL, cornell_root)
    assert found.startswith("pegg version: prepared by ") and found.endswith(", this is 9.9")


def test_prepared_true_refuses_a_stale_folder_in_setup_and_prepare_data_rebuilds_it(cornell_root):
    dm = CornellDataModule(cornell_root, input_size=32, prepared=True)
    dm.prepare_data()
    image = cornell_root / "02" / "pcd0104r.png"
    cv2.imwrite(str(image), np.full((72, 96, 3), 9, np.uint8))
    stale = CornellDataModule(cornell_root, input_size=32, prepared=True)
    with pytest.raises(PreparedMismatchError, match=r"source file 02/pcd0104r\.png changed"):
        stale.setup("fit")
    stale.prepare_data()
    stale.setup("fit")
    assert isinstance(stale.train_dataset, PreparedDataset)
    rebuilt = PreparedDataset(stale.prepared_location)
    assert_same_items(raw_dataset(CORNELL, cornell_root), rebuilt, range(6))


def test_prepared_auto_reads_a_matching_folder_and_the_raw_files_of_a_stale_one(
    cornell_root, caplog
):
    prepare(CORNELL, cornell_root)
    fresh = CornellDataModule(cornell_root, input_size=32)  # prepared=auto by default
    fresh.setup("fit")
    assert isinstance(fresh.train_dataset, PreparedDataset)
    (cornell_root / "01" / "pcd0100cpos.txt").write_text("10 10\n30 10\n30 20\n10 20\n")
    stale = CornellDataModule(cornell_root, input_size=32)
    with caplog.at_level(logging.WARNING, logger="pegg.data.datamodules"):
        stale.setup("fit")
    assert not isinstance(stale.train_dataset, PreparedDataset)
    assert "01/pcd0100cpos.txt changed" in caplog.text


def test_prepared_mode_is_true_false_or_auto():
    assert [check_prepared_mode(v) for v in (True, False, "auto")] == [True, False, "auto"]
    with pytest.raises(ValueError, match="prepared must be true, false or auto; got 'yes'"):
        check_prepared_mode("yes")
    with pytest.raises(ValueError, match="prepared must be"):
        CornellDataModule("unused", prepared=1)


# --- interrupted preparations are never read -----------------------------------------------------

# Prepares one sample at a time, says so after the first, then hangs until it is killed.
HANG_AFTER_ONE_SAMPLE = """
import sys, time
from pathlib import Path
from pegg.cli.common import CONFIG_DIR
from pegg.data import prepared
from pegg.data.dataset import collate_grasps

write_chunk = prepared._prepare_chunk

def write_then_hang(start, stop):
    result = write_chunk(start, stop)
    Path(sys.argv[3]).write_text("one sample written")
    time.sleep(120)
    return result

prepared._prepare_chunk = write_then_hang
settings = prepared.PreparedSettings("cornell", 32, "rgbd")
prepared.prepare_dataset(settings, sys.argv[1], sys.argv[2], progress=False, chunk=1)
"""


def kill_mid_preparation(root, location, tmp_path):
    """Run a preparation in another process and SIGKILL it after its first sample."""
    marker = tmp_path / "one-sample-written"
    process = subprocess.Popen(
        [sys.executable, "-c", HANG_AFTER_ONE_SAMPLE, str(root), str(location), str(marker)]
    )
    try:
        deadline = time.monotonic() + 120
        while not marker.exists():
            assert process.poll() is None, "the preparation ended before it was killed"
            assert time.monotonic() < deadline, "the preparation did not start"
            time.sleep(0.1)
    finally:
        process.kill()
        process.wait()
    assert process.returncode == -9


def test_a_killed_preparation_leaves_nothing_that_is_read(cornell_root, tmp_path):
    location = prepared_location(cornell_root, CORNELL)
    kill_mid_preparation(cornell_root, location, tmp_path)
    [left] = location.parent.glob(f".{location.name}.tmp-*")
    assert (left / "x.npy").exists() and not (left / "manifest.json").exists()
    assert not location.exists()
    assert differences(CORNELL, cornell_root) == [
        f"no prepared dataset at {location} (1 unfinished preparation folder(s) beside it)"
    ]
    auto = CornellDataModule(cornell_root, input_size=32)
    auto.setup("fit")
    assert not isinstance(auto.train_dataset, PreparedDataset)
    with pytest.raises(PreparedMismatchError, match="no prepared dataset at"):
        CornellDataModule(cornell_root, input_size=32, prepared=True).setup("fit")
    prepare(CORNELL, cornell_root)  # removes what the killed process left
    assert list(location.parent.glob(f".{location.name}.tmp-*")) == []
    assert differences(CORNELL, cornell_root) == []


def test_a_rebuild_killed_midway_leaves_the_old_folder_which_stays_stale(cornell_root, tmp_path):
    location = prepare(CORNELL, cornell_root)
    old_x = (location / "x.npy").read_bytes()
    cv2.imwrite(str(cornell_root / "01" / "pcd0102r.png"), np.zeros((72, 96, 3), np.uint8))
    kill_mid_preparation(cornell_root, location, tmp_path)
    assert (location / "x.npy").read_bytes() == old_x
    [found] = differences(CORNELL, cornell_root)
    assert found.startswith("source file 01/pcd0102r.png changed")


def test_a_folder_without_its_manifest_or_with_a_truncated_array_is_not_read(cornell_root):
    location = prepare(CORNELL, cornell_root)
    x = location / "x.npy"
    with open(x, "r+b") as f:
        f.truncate(x.stat().st_size // 2)
    [found] = differences(CORNELL, cornell_root)
    assert found.startswith(f"{x} is missing or damaged")
    (location / "manifest.json").unlink()
    assert differences(CORNELL, cornell_root) == [f"no prepared dataset at {location}"]


def test_the_manifest_records_settings_sources_and_versions(cornell_root):
    location = prepare(CORNELL, cornell_root)
    manifest = json.loads((location / "manifest.json").read_text())
    assert manifest["settings"] == {
        "dataset": "cornell",
        "input_size": 32,
        "modality": "rgbd",
        "depth": None,
        "holes": None,  # Cornell's depth is always inpainted: no rule to choose
        "channels": ["depth", "R", "G", "B"],
        "view": prepared.VIEWS["cornell"],
    }
    assert manifest["format_version"] == prepared.FORMAT_VERSION
    assert manifest["pegg_version"] == pegg_version()
    assert manifest["arrays"] == {"x": [6, 4, 32, 32], "rects": [12, 4, 2], "offsets": [7]}
    first = [entry[0] for entry in manifest["sources"] if entry[3] == 0]
    assert first == ["01/pcd0100cpos.txt", "01/pcd0100r.png", "01/pcd0100d.tiff", "01/pcd0100.txt"]
    stat = (cornell_root / "01" / "pcd0100r.png").stat()
    digest = hashlib.blake2b((cornell_root / "01" / "pcd0100r.png").read_bytes(), digest_size=16)
    entry = ["01/pcd0100r.png", stat.st_size, stat.st_mtime_ns, 0, digest.hexdigest()]
    assert entry in manifest["sources"]


# --- pegg-prepare ---------------------------------------------------------------------------------


def test_pegg_prepare_writes_the_folder_that_matches_the_raw_files(cornell_root, tmp_path):
    command = [
        sys.executable,
        "-m",
        "pegg.cli.prepare",
        "data=cornell",
        f"data.root={cornell_root}",
    ]
    command += ["data.input_size=32", "data.num_workers=0", f"hydra.run.dir={tmp_path / 'run'}"]
    result = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    location = cornell_root.resolve() / ".pegg-prepared" / "cornell-32-rgbd"
    assert result.stdout.strip().splitlines()[-1] == f"pegg-prepare: {location}"
    assert differences(CORNELL, cornell_root) == []


@pytest.mark.parametrize("data", ["cornell", "jacquard", "synthetic"])
def test_pegg_prepare_composes_the_data_settings_of_a_training_run(data):
    overrides = [f"data={data}", "data.input_size=320", "modality=d"]
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        train = compose("train", overrides=[*overrides, "paths.output_dir=/tmp/unused"])
        ready = compose("prepare", overrides=overrides)
    assert train.data.prepared == "auto"
    want = OmegaConf.to_container(train.data, resolve=True)
    assert OmegaConf.to_container(ready.data, resolve=True) == want


def test_a_label_edited_at_the_same_size_and_time_is_named_without_verify(cornell_root):
    """Small files (labels) are compared by content at every check; a large one edited the
    same way needs verify=true (docs/datasets.md, "Stale or edited sources")."""
    prepare(CORNELL, cornell_root)
    label = cornell_root / "01" / "pcd0101cpos.txt"
    stat = label.stat()
    text = label.read_text()
    digit = next(i for i, ch in enumerate(text) if ch.isdigit() and ch != "9")
    label.write_text(text[:digit] + str(int(text[digit]) + 1) + text[digit + 1 :])
    os.utime(label, ns=(stat.st_atime_ns, stat.st_mtime_ns))
    assert label.stat().st_size == stat.st_size
    assert differences(CORNELL, cornell_root) == [
        "source file 01/pcd0101cpos.txt changed (its content, at the same size and modification "
        "time)"
    ]
