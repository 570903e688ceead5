"""``eval.py`` on a set with object masks and a ``camera.json``: the plausibility score with
the depth rules per image (``results.csv``) and per network (``summary.json``), with
hand-checkable values; sets without masks keep the outputs they had."""

from __future__ import annotations

import csv
import json

import cv2
import numpy as np
import pytest
import test_jacquard_output as jacquard_output
from datasets_fixtures import make_jacquard
from test_jacquard_output import SIDE, BlobNet  # noqa: F401  (the network with a known grasp)

from pegg.data.scenes import mask_path, scene_truth
from pegg.evaluation import RESULTS_CSV_FIELDS
from pegg.models import registry

# BlobNet's best grasp in a 96 px image: centre (36, 48), 30 degrees, opening 24 px; its
# jaw ends lie at (36, 48) +- 12 (-sin 30, cos 30) = (30, 58.4) and (42, 37.6). Depth there is
# 1.072 m (datasets_fixtures), so at fx 400 px the opening is 24 * 1.072 / 400 = 64 mm.
FX = 400.0
HELD_OUT = ("3_obj3", "4_obj3")  # the last 10 % of 20 samples sorted by path


def _box(mask: np.ndarray, r0: int, r1: int, c0: int, c1: int) -> None:
    mask[r0:r1, c0:c1] = 255


@pytest.fixture(autouse=True)
def blob_model(monkeypatch):
    monkeypatch.setitem(registry._REGISTRY, "blob", BlobNet)


def _masked_set(root, raised_m: float):
    """20 samples, each with a mask and a true depth that holds its objects ``raised_m``
    above the table: ``3_obj3`` a round object of radius 5 px (13 mm) under the grasp centre
    (plausible when raised: the fingers come down beside it and its contact normals lie along
    the axis), ``4_obj3`` the same and a box under the jaw end at (30, 58)."""
    make_jacquard(root, count=20, size=SIDE, objects=4)
    for label in sorted(root.glob("*/*/*_grasps.txt")):
        mask = np.zeros((SIDE, SIDE), np.uint8)
        cv2.circle(mask, (48, 36), 5, 255, -1)
        if label.name.startswith("4_obj3"):
            _box(mask, 26, 34, 55, 62)
        cv2.imwrite(str(mask_path(label)), mask)
        depth_file = label.with_name(label.name.replace("_grasps.txt", "_perfect_depth.tiff"))
        depth = cv2.imread(str(depth_file), cv2.IMREAD_UNCHANGED)
        cv2.imwrite(str(depth_file), np.where(mask > 0, depth - raised_m, depth).astype(np.float32))
    camera = {"width": SIDE, "height": SIDE, "fx": FX, "fy": FX, "cx": 47.5, "cy": 47.5}
    (root / "camera.json").write_text(json.dumps(camera))
    return root


@pytest.fixture(scope="module")
def masked_root(tmp_path_factory):
    return _masked_set(tmp_path_factory.mktemp("masked"), 0.03)


def run_eval(tmp_path, root, input_size: int) -> tuple[dict, list[dict]]:
    summary = jacquard_output.run_eval(tmp_path, root, input_size, pictures=0, submission=False)
    with open(tmp_path / "eval" / "results.csv") as f:
        return summary, list(csv.DictReader(f))


@pytest.mark.parametrize("input_size", [96, 64])
def test_eval_reports_the_plausibility_of_each_image_and_the_set(input_size, masked_root, tmp_path):
    summary, rows = run_eval(tmp_path, masked_root, input_size)
    assert [r["image"] for r in rows] == list(HELD_OUT)
    # one grasp per image (one quality peak): the first plausible, the second's jaw on a neighbour
    assert [r["top1_plausible"] for r in rows] == ["True", "False"]
    assert [float(r["top5_plausible_share"]) for r in rows] == [0.2, 0.0]
    assert summary["top1_plausible"] == 0.5
    assert summary["top5_plausible_share"] == pytest.approx(0.1)
    assert (
        list(rows[0])[: len(RESULTS_CSV_FIELDS)] == RESULTS_CSV_FIELDS
    )  # the existing columns stay first


def test_the_score_judges_the_contacts_on_the_true_depth(tmp_path_factory, tmp_path):
    # the masks of masked_root, but a depth without the objects: the best grasp's centre is
    # on the mask and its jaw ends off it, but the closing fingers meet nothing
    root = _masked_set(tmp_path_factory.mktemp("flat"), 0.0)
    summary, rows = run_eval(tmp_path, root, 96)
    assert [r["top1_plausible"] for r in rows] == ["False", "False"]
    assert summary["top1_plausible"] == 0.0


def test_scene_truth_scales_fx_with_the_resize(masked_root):
    label = next(masked_root.glob("*/obj3/3_obj3_grasps.txt"))
    camera = json.loads((masked_root / "camera.json").read_text())
    full, half = scene_truth(label, camera), scene_truth(label, camera, 48)
    assert (full.fx, half.fx) == (FX, FX / 2)
    assert half.camera is not None and full.camera is not None
    assert (half.camera.fy, half.camera.cx, half.camera.cy) == (FX / 2, 23.5, 23.5)
    assert (full.camera.cx, full.camera.width) == (47.5, SIDE)
    assert half.mask.shape == (48, 48) and half.mask[18, 24] and not half.mask[0, 0]
    assert half.depth[18, 24] == pytest.approx(full.depth[36, 48], abs=0.003)


def test_a_set_without_masks_keeps_its_outputs(small_jacquard_root, tmp_path):
    summary, rows = run_eval(tmp_path, small_jacquard_root, 64)
    assert "top1_plausible" not in summary and "top5_plausible_share" not in summary
    assert list(rows[0]) == RESULTS_CSV_FIELDS
