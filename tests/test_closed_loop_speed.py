"""Issue 23: the closed loop's cheaper paths give the full-frame answers, the tie rule is stable,
and the simulator / evaluation default to the network's training depth."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from pegg.control.tracking import GraspTracker
from pegg.detection import detect_grasps
from pegg.encoding import postprocess, postprocess_region
from pegg.inference.network import choose_depth, training_depth


def _bump(size: int, centre: tuple[float, float], height: float, sigma: float) -> np.ndarray:
    rows, cols = np.mgrid[:size, :size]
    d2 = (rows - centre[0]) ** 2 + (cols - centre[1]) ** 2
    return height * np.exp(-d2 / (2 * sigma**2))


def _raw_maps(seed: int = 0, size: int = 96) -> tuple[torch.Tensor, ...]:
    """Raw network maps (1, 1, S, S): three quality bumps on noise, random angle and opening."""
    rng = np.random.default_rng(seed)
    q = 0.05 * rng.random((size, size))
    for centre, height in (((30, 30), 0.9), ((60, 62), 0.8), ((25, 75), 0.6)):
        q += _bump(size, centre, height, 4.0)
    maps = [
        q,
        rng.normal(size=(size, size)),
        rng.normal(size=(size, size)),
        rng.random((size, size)),
    ]
    return tuple(torch.from_numpy(m.astype(np.float32))[None, None] for m in maps)


def test_region_postprocess_equals_the_full_frame_cut_to_the_region():
    raw = _raw_maps()
    full = postprocess(*raw)
    for rows, cols in (((10, 50), (40, 90)), ((0, 30), (0, 96)), ((70, 96), (5, 20))):
        part = postprocess_region(*raw, rows, cols)
        for p, f in zip(part, full, strict=True):
            cut = f[:, rows[0] : rows[1], cols[0] : cols[1]]
            torch.testing.assert_close(p, cut, rtol=1e-6, atol=1e-6)


def test_windowed_tracking_gives_the_full_frame_grasp_when_the_peak_is_in_the_window():
    raw = _raw_maps()
    full, windowed = GraspTracker(), GraspTracker(window=16)
    post = [m[0] for m in postprocess(*raw)]
    full.update(*post)
    windowed.update(*post)  # the first frame: the whole frame in both
    assert windowed.region((96, 96)) is not None
    for reference in ((58.0, 60.0), (31.0, 27.0)):  # a grasp inside the window
        want = full.update(*post, reference=reference)
        region = windowed.region((96, 96), reference)
        cut = [m[0] for m in postprocess_region(*raw, *region)]
        got = windowed.update(*cut, reference, origin=(region[0][0], region[1][0]))
        torch.testing.assert_close(got.grasp.centers, want.grasp.centers)
        torch.testing.assert_close(got.grasp.angles, want.grasp.angles, rtol=1e-6, atol=1e-6)
        torch.testing.assert_close(got.grasp.quality, want.grasp.quality, rtol=1e-6, atol=1e-6)


def test_window_leaving_the_frame_falls_back_to_the_whole_frame():
    tracker = GraspTracker(window=8)
    assert tracker.region((96, 96)) is None  # nothing tracked yet
    tracker.update(*[m[0] for m in postprocess(*_raw_maps())])
    assert tracker.region((96, 96), (-40.0, 10.0)) is None


def _two_peaks(second: float) -> torch.Tensor:
    q = _bump(64, (40, 20), 0.9, 3.0) + _bump(64, (20, 44), second, 3.0)
    return torch.from_numpy(q.astype(np.float32))[None]


@pytest.mark.parametrize("second", [0.8995, 0.9, 0.9004])
def test_tie_rule_picks_the_top_left_of_near_equal_peaks_whichever_is_higher(second):
    q = _two_peaks(second)
    zero = torch.zeros_like(q)
    (best,) = detect_grasps(q, zero, zero, k=2, min_distance=5, tie_tolerance=1e-3)
    assert best.centers.tolist() == [[20.0, 44.0], [40.0, 20.0]]


def test_tie_rule_leaves_clear_winners_and_the_default_rule_alone():
    zero = torch.zeros_like(_two_peaks(0.5))
    (clear,) = detect_grasps(_two_peaks(0.5), zero, zero, min_distance=5, tie_tolerance=1e-3)
    (plain,) = detect_grasps(_two_peaks(0.8995), zero, zero, min_distance=5)
    assert clear.centers.tolist() == [[40.0, 20.0]] and plain.centers.tolist() == [[40.0, 20.0]]


def test_training_depth_of_the_shipped_network_is_its_cards_data_depth():
    assert training_depth("pretrained:sim_pegg_rgbd") == "stereo"
    assert choose_depth("auto", "pretrained:sim_pegg_rgbd") == "stereo"
    assert choose_depth("perfect", "pretrained:sim_pegg_rgbd") == "perfect"
    assert choose_depth("auto", None) == "perfect"  # the oracle


def test_training_depth_of_a_checkpoint_is_its_runs_hydra_config(tmp_path):
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    (run / ".hydra").mkdir()
    ckpt = run / "checkpoints" / "best.ckpt"
    ckpt.write_bytes(b"")
    assert training_depth(ckpt) == "perfect"  # no config: the data default
    (run / ".hydra" / "config.yaml").write_text(json.dumps({"data": {"depth": "stereo"}}))
    assert training_depth(ckpt) == "stereo"
