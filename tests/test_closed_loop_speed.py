"""Issue 23: the closed loop's cheaper paths give the full-frame answers, the tie rule is stable,
the simulator / evaluation default to the network's training depth, the deploy-time rewrites
keep the maps, and prefetched frames are the frames rendered in turn."""

from __future__ import annotations

import threading

import numpy as np
import pytest
import torch

from pegg.control.tracking import GraspTracker
from pegg.detection import detect_grasps
from pegg.encoding import postprocess, postprocess_region
from pegg.inference.cards import choose_depth, read_network_card
from pegg.inference.export.folding import CascadedSPP, FusedGraspHeads, deploy_copy
from pegg.models import build_model
from pegg.models.blocks import SPP, GraspHeads
from pegg.sim import GraspWorld, SimConfig
from pegg.sim.prefetch import PrefetchedFrames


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
        torch.testing.assert_close(got.grasp.centres, want.grasp.centres)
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
    assert best.centres.tolist() == [[20.0, 44.0], [40.0, 20.0]]


def test_tie_rule_leaves_clear_winners_and_the_default_rule_alone():
    zero = torch.zeros_like(_two_peaks(0.5))
    (clear,) = detect_grasps(_two_peaks(0.5), zero, zero, min_distance=5, tie_tolerance=1e-3)
    (plain,) = detect_grasps(_two_peaks(0.8995), zero, zero, min_distance=5)
    assert clear.centres.tolist() == [[40.0, 20.0]] and plain.centres.tolist() == [[40.0, 20.0]]


def test_the_simulators_auto_depth_is_the_shipped_networks_card_depth():
    card = read_network_card("pretrained:sim_pegg_rgbd")
    assert card.depth == "stereo"
    assert choose_depth("auto", card) == "stereo"
    assert choose_depth("perfect", card) == "perfect"
    assert choose_depth("auto", None) == "perfect"  # the oracle


# --- deploy-time rewrites (the ONNX / OpenVINO backends' network) --------------------------------


@pytest.mark.parametrize("name", ["pegg", "ggcnn", "ggcnn2", "grconvnet"])
def test_the_deploy_copy_has_one_head_convolution_and_the_original_maps(name):
    torch.manual_seed(0)
    net = build_model(name, in_channels=4).eval()
    deployed = deploy_copy(net)
    x = torch.rand(2, 4, 32, 32)
    with torch.no_grad():
        want, got = net(x), deployed(x)
    for w, g in zip(want, got, strict=True):
        torch.testing.assert_close(g, w, rtol=1e-5, atol=1e-5)
    assert sum(isinstance(m, FusedGraspHeads) for m in deployed.modules()) == 1
    assert not any(isinstance(m, GraspHeads) for m in deployed.modules())
    assert any(isinstance(m, GraspHeads) for m in net.modules())  # the original is untouched


def test_cascaded_spp_pools_give_exactly_the_spp_output():
    spp = SPP((13, 9, 5))
    x = torch.randn(2, 8, 28, 28)
    cascaded = CascadedSPP(spp)
    assert [p.kernel_size for p in cascaded.pools] == [5, 5, 5]
    assert torch.equal(cascaded(x), spp(x))
    uneven = SPP((3, 7))  # any odd sizes, in any order
    assert torch.equal(CascadedSPP(uneven)(x), uneven(x))


# --- rendering overlapped with the network ------------------------------------------------------


def test_prefetched_frames_are_the_frames_rendered_in_turn_on_another_thread():
    def renderer():
        rng = np.random.default_rng(5)
        return lambda: (rng.random(3), threading.get_ident())

    in_turn = renderer()
    want = [in_turn()[0] for _ in range(4)]
    with PrefetchedFrames(renderer()) as frames:
        got = [frames.next() for _ in range(4)]
    for (frame, thread), expected in zip(got, want, strict=True):
        np.testing.assert_array_equal(frame, expected)
        assert thread != threading.get_ident()


def test_prefetched_camera_frames_equal_the_simulator_s_own():
    with GraspWorld(SimConfig(camera_size=48)) as world:
        world.build(np.random.default_rng(0), 1)
        rng = np.random.default_rng(1)
        want = [world.observe(rng) for _ in range(2)]
        rng = np.random.default_rng(1)
        with PrefetchedFrames(lambda: world.observe(rng)) as frames:
            got = [frames.next() for _ in range(2)]
    for g, w in zip(got, want, strict=True):
        for key in ("rgb", "depth", "segmentation", "T_world_camera"):
            np.testing.assert_array_equal(g[key], w[key])
