"""Issue 19's two-camera case: one rendered scene seen from 0.4 m and 0.8 m with two focal
lengths gives the same grasps in metres through ``pegg-predict --intrinsics`` with the shipped
``pretrained:sim_pegg_rgbd`` network (top-down cameras: camera-frame grasps compared in the
world frame, each of the far camera's grasps matched to the nearest of the near camera's).
The jaw check and the executability checks are off (``--no-jaw-check --no-checks``): this
measures the network's own scale, and the checks would replace its openings by ones read from
each camera's depth and re-rank its grasps."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from two_cameras import CAMERAS, match, render_two_cameras, world_grasps

from pegg.cli.predict import main

TOP_K = 3


@pytest.fixture(scope="module")
def grasps(tmp_path_factory):
    root = tmp_path_factory.mktemp("two_cameras")
    folders = render_two_cameras(root, seed=0)
    found = {}
    for name, folder in folders.items():
        out = root / f"out_{name}"
        argv = [
            "pretrained:sim_pegg_rgbd",
            str(folder / "color.png"),
            "--depth",
            str(folder / "depth.png"),
            "--depth-scale",
            "0.001",
            "--intrinsics",
            str(folder / "intrinsics.json"),
            "--top-k",
            str(TOP_K),
            "--out",
            str(out),
            "--quiet",
            "--no-jaw-check",
            "--no-checks",
        ]
        assert main(argv) == 0
        with open(out / "grasps.csv") as f:
            found[name] = world_grasps(list(csv.DictReader(f)), name)
    return found


def test_both_cameras_find_grasps_on_the_same_objects(grasps):
    far, near = grasps["far"], grasps["near"]
    assert len(far) == len(near) == TOP_K
    assert set(CAMERAS) == {"near", "far"}
    centres, openings = match(far, near)
    # measured (seed 0, one padded pass over the canvas): centres 4.0, 5.9, 4.9 mm apart;
    # openings 1.7, 17.4, 6.6 mm apart (the canvas is normalised as one image, not per tile)
    assert centres.max() < 0.015 and openings.max() < 0.02
    assert np.all(np.abs(far[:, :2]).max(axis=1) < 0.2)  # on the objects, not at the edges


@pytest.mark.xfail(
    strict=True,
    reason="the 5 mm two-camera goal is not met: seed 0 gives centres 3.7-12.4 mm and openings "
    "7.5-11.4 mm apart (docs/scale.md, 'Two cameras')",
)
def test_two_cameras_agree_within_5_mm(grasps):
    centres, openings = match(grasps["far"], grasps["near"])
    assert centres.max() < 0.005 and openings.max() < 0.005
