"""The executability checks on hand-made depth frames: a table 0.5 m below a camera looking
straight down (fx 250 px: 2 mm per pixel on the table), objects as raised height fields."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from pegg.camera import PinholeCamera
from pegg.executability import REASONS, Checks, check_grasps, object_labels, ranking_score
from pegg.geometry import Grasps
from pegg.inference.metric.grasps import predict_metric
from pegg.inference.metric.jaws import JawCheck
from pegg.inference.metric.plane import Plane
from pegg.inference.metric.shortfall import EXECUTABILITY_NOTES, shortfall_line
from pegg.inference.result import Prediction
from pegg.models import GraspMaps
from pegg.plausibility import grasp_slots, plausible_grasps
from pegg.scale import TrainingScale

SIDE = 128
TABLE_M = 0.5
CAMERA = PinholeCamera(SIDE, SIDE, 250.0, 250.0, (SIDE - 1) / 2, (SIDE - 1) / 2)
PLANE = Plane(np.array([0.0, 0.0, 1.0]), TABLE_M, 1.0)
MM_PER_PX = 2.0  # on the table


def frame(heights_mm: np.ndarray) -> np.ndarray:
    """The z-depth (metres) of a height field (mm above the table)."""
    return (TABLE_M - heights_mm / 1000.0).astype(np.float32)


def box(h: np.ndarray, rows: tuple[int, int], cols: tuple[int, int], mm: float) -> None:
    h[rows[0] : rows[1], cols[0] : cols[1]] = np.maximum(
        h[rows[0] : rows[1], cols[0] : cols[1]], mm
    )


def grasp(row: float, col: float, angle: float, opening_mm: float, z_m: float) -> Grasps:
    """One grasp; the opening in frame pixels at z-depth ``z_m`` (the centre's)."""
    opening_px = opening_mm / 1000.0 * CAMERA.fx / z_m
    return Grasps(
        np.array([[row, col]], float), np.array([angle]), np.array([opening_px]), np.array([8.0])
    )


def reason(heights_mm: np.ndarray, g: Grasps) -> str:
    return check_grasps(g, frame(heights_mm), CAMERA, PLANE).reasons()[0]


def isolated_box() -> np.ndarray:
    """A 30 mm tall box 20 mm (10 px) along the grasp axis (columns) and 30 mm across."""
    h = np.zeros((SIDE, SIDE))
    box(h, (56, 71), (59, 69), 30.0)
    return h


def box_grasp() -> Grasps:
    """Across the box along the image rows' direction (angle 0: the axis runs along columns),
    opening 20 mm + 2 x 5 mm margin, at the box top's depth."""
    return grasp(63.0, 63.5, 0.0, 32.0, TABLE_M - 0.03)


def test_clean_isolated_box_passes_every_rule_with_full_clearance() -> None:
    result = check_grasps(box_grasp(), frame(isolated_box()), CAMERA, PLANE)
    assert result.reasons() == ["ok"]
    assert result.clearance_m[0] == pytest.approx(Checks().clearance_band_m)
    assert result.antipodal_deg[0] < 5.0
    assert result.top_m[0] == pytest.approx(0.03, abs=1e-6)
    assert result.grasp_depth_m[0] == pytest.approx(0.03 - 0.003, abs=1e-6)  # tip 3 mm up


def test_neighbour_under_one_finger_off_the_axis_line_is_rejected() -> None:
    h = isolated_box()
    # beside the right finger (cols 72-75), 6-8 mm across from the axis line (rows 66-67)
    box(h, (66, 70), (71, 78), 20.0)
    assert reason(h, box_grasp()) == "finger_blocked"


def test_neighbour_just_beside_a_finger_fails_the_clearance_margin() -> None:
    h = isolated_box()
    box(h, (69, 75), (71, 78), 20.0)  # 12 mm across: 2 mm past the finger's side
    result = check_grasps(box_grasp(), frame(h), CAMERA, PLANE)
    assert result.reasons() == ["clearance"]
    assert 0.0 < result.clearance_m[0] < 0.005


def test_bin_wall_under_a_finger_is_rejected() -> None:
    h = isolated_box()
    h[:, 73:76] = 80.0  # a wall along the rows, 8-14 mm right of the box
    assert reason(h, box_grasp()) == "finger_blocked"


def test_palm_over_a_taller_neighbour_is_rejected() -> None:
    h = isolated_box()
    # 50 mm tall, 16-28 mm across from the axis: clear of the fingers' band, under the palm;
    # the palm's underside is 3 + 40 = 43 mm up, the finger tips 3 mm
    h[:] = 0.0
    box(h, (56, 71), (59, 69), 20.0)
    box(h, (71, 78), (50, 78), 50.0)
    result = check_grasps(grasp(63.0, 63.5, 0.0, 32.0, TABLE_M - 0.02), frame(h), CAMERA, PLANE)
    assert result.reasons() == ["palm_blocked"]
    lower = h.copy()
    lower[71:78] = np.minimum(lower[71:78], 30.0)  # the same neighbour below the palm passes
    assert reason(lower, grasp(63.0, 63.5, 0.0, 32.0, TABLE_M - 0.02)) == "ok"


def prism(slope_deg: float) -> np.ndarray:
    """A 24 mm tall ridge along the rows, flat top 10 mm wide (cols 59-63), faces rising at
    ``slope_deg`` from the table towards it."""
    h = np.zeros((SIDE, SIDE))
    cols = np.arange(SIDE) * MM_PER_PX
    top0, top1 = 59 * MM_PER_PX, 64 * MM_PER_PX
    rise = np.tan(math.radians(slope_deg))
    profile = np.minimum(24.0, np.maximum(0.0, np.minimum(cols - top0, top1 - cols) * rise + 24.0))
    h[40:90] = profile[None, :]
    return h


def test_contact_on_a_slope_outside_the_friction_cone_is_rejected() -> None:
    h = prism(45.0)  # normal 45 degrees from the closing direction: outside 20
    g = grasp(63.0, 61.0, 0.0, 66.0, TABLE_M - 0.024)
    result = check_grasps(g, frame(h), CAMERA, PLANE)
    assert result.reasons() == ["not_antipodal"]
    assert 35.0 < result.antipodal_deg[0] < 55.0


def test_contact_on_a_steep_slope_inside_the_friction_cone_passes() -> None:
    h = prism(80.0)  # normal 10 degrees from the closing direction
    g = grasp(63.0, 61.0, 0.0, 30.0, TABLE_M - 0.024)
    result = check_grasps(g, frame(h), CAMERA, PLANE)
    assert result.reasons() == ["ok"]
    assert result.antipodal_deg[0] <= 20.0


def test_box_turned_against_the_axis_is_not_antipodal() -> None:
    h = np.zeros((SIDE, SIDE))
    rows, cols = np.indices(h.shape)
    a = math.radians(40)
    u = (cols - 63.5) * math.cos(a) + (rows - 63) * math.sin(a)
    v = -(cols - 63.5) * math.sin(a) + (rows - 63) * math.cos(a)
    h[(np.abs(u) <= 6) & (np.abs(v) <= 12)] = 30.0
    # 40 degrees off the box's faces; an opening wide enough for its corners
    result = check_grasps(grasp(63.0, 63.5, 0.0, 60.0, TABLE_M - 0.03), frame(h), CAMERA, PLANE)
    assert result.reasons() == ["not_antipodal"]


def test_grasp_over_nothing_has_no_contact() -> None:
    h = np.zeros((SIDE, SIDE))
    assert reason(h, box_grasp()) == "no_contact"


def test_every_reason_is_counted_and_ranking_vetoes_rejections() -> None:
    h = isolated_box()
    box(h, (66, 70), (71, 78), 20.0)  # the finger_blocked neighbour
    grasps = Grasps(
        np.array([[63.0, 63.5], [20.0, 20.0]]), np.zeros(2), np.full(2, 16.3), np.full(2, 8.0)
    )
    result = check_grasps(grasps, frame(h), CAMERA, PLANE)
    counts = result.counts()
    assert set(counts) == set(REASONS) - {"ok"}
    assert counts["finger_blocked"] == 1 and counts["no_contact"] == 1
    assert np.isneginf(ranking_score(np.array([0.9, 0.8]), result)).all()


def test_ranking_orders_near_ties_by_the_geometry_only() -> None:
    h = isolated_box()
    box(h, (20, 35), (59, 69), 30.0)
    box(h, (22, 33), (81, 86), 20.0)  # about 8 mm behind the first grasp's right finger
    grasps = Grasps(
        np.array([[27.0, 63.5], [63.0, 63.5]]), np.zeros(2), np.full(2, 17.1), np.full(2, 8.0)
    )
    result = check_grasps(grasps, frame(h), CAMERA, PLANE)
    assert result.ok.all() and result.clearance_m[0] < result.clearance_m[1]
    near_tie = ranking_score(np.array([0.805, 0.80]), result, weight=0.1)
    assert near_tie[1] > near_tie[0]  # the clearer grasp first
    apart = ranking_score(np.array([0.95, 0.80]), result, weight=0.1)
    assert apart[0] > apart[1]  # the network's clear preference stands
    assert (ranking_score(np.array([0.805, 0.8]), result, weight=0.0) == [0.805, 0.8]).all()


def test_objects_that_separate_in_the_depth_get_their_own_labels() -> None:
    h = np.zeros((SIDE, SIDE))
    box(h, (50, 70), (40, 50), 25.0)
    box(h, (50, 70), (70, 80), 25.0)  # 40 mm apart
    labels = object_labels(frame(h), CAMERA, PLANE)
    assert labels[60, 45] > 0 and labels[60, 75] > 0 and labels[60, 45] != labels[60, 75]
    assert labels[10, 10] == 0


def raised_is_better(angle: float):
    """A stand-in network: quality where the tile's normalised depth is below its mean
    (raised), the grasp angle ``angle`` and an opening of 10 input pixels everywhere."""

    def maps(x):
        x = torch.as_tensor(x)
        q = (-x[:, :1] * 20).clamp(0, 1)
        two = torch.full_like(q, 2 * angle)
        return GraspMaps(q, torch.cos(two), torch.sin(two), torch.full_like(q, 10 / 150))

    return maps


def metric_grasps(h: np.ndarray, angle: float = 0.0, size: int = 32, **options) -> Prediction:
    """``predict_metric`` with both checks (unless ``options`` say otherwise), 4 mm per input
    pixel (a factor of 0.5 on the 2 mm frame)."""
    settings = {"k": 5, "jaws": JawCheck(), "checks": Checks(), **options}
    scale = TrainingScale.given(0.004)
    return predict_metric(
        raised_is_better(angle), "d", size, scale, None, frame(h), CAMERA, **settings
    )


def two_boxes_40_mm_apart() -> np.ndarray:
    """Two 30 mm tall boxes, 20 mm along the axis (columns) and 16 mm across, their centres
    40 mm (20 px) apart across the axis."""
    h = np.zeros((SIDE, SIDE))
    box(h, (44, 52), (59, 69), 30.0)
    box(h, (64, 72), (59, 69), 30.0)
    return h


def test_two_objects_40_mm_apart_give_two_grasps() -> None:
    result = metric_grasps(two_boxes_40_mm_apart())
    rows = sorted(result.grasps.centres[:, 0])
    assert len(result.grasps) == 2
    assert rows[0] == pytest.approx(47.5, abs=2) and rows[1] == pytest.approx(67.5, abs=2)
    assert result.clearance_m is not None and len(result.clearance_m) == 2
    # spaced by 20 input pixels (80 mm) as the centred crop spaces them, they merge into one
    wide = metric_grasps(two_boxes_40_mm_apart(), size=64)
    assert len(wide.grasps) == 2
    merged = metric_grasps(
        two_boxes_40_mm_apart(), size=64, separation_m=None, min_distance=20, fill=0
    )  # (the fill would find the other box at the quality map's next best pixels)
    assert len(merged.grasps) == 1


def test_objects_at_the_frame_edge_and_at_the_mask_edge_are_found() -> None:
    h = np.zeros((SIDE, SIDE))
    box(h, (54, 64), (0, 8), 30.0)  # touching the frame's left edge
    edge = metric_grasps(h, angle=math.pi / 2)  # the axis along the rows: fingers in the frame
    assert len(edge.grasps) >= 1
    assert edge.grasps.centres[0] == pytest.approx([58.5, 3.5], abs=2.5)
    h = np.zeros((SIDE, SIDE))
    box(h, (54, 64), (60, 68), 30.0)
    mask = np.zeros((SIDE, SIDE), bool)
    mask[:, 60:] = True  # the mask's edge on the box's
    inside = metric_grasps(h, angle=math.pi / 2, workspace_mask=mask)
    assert len(inside.grasps) >= 1
    assert inside.grasps.centres[0] == pytest.approx([58.5, 63.5], abs=2.5)


def test_a_rejected_grasp_is_counted_and_stays_in_the_unchecked_ranking() -> None:
    h = isolated_box()
    box(h, (66, 70), (71, 78), 18.0)  # under the right finger: above half the box's 30 mm

    def on_box(grasps: Grasps) -> bool:
        return any(56 <= r < 71 and 59 <= c < 69 for r, c in np.rint(grasps.centres))

    result = metric_grasps(h, fill=0)  # (the fill finds a grasp at the box's far edge)
    assert result.counts["exec_finger_blocked"] >= 1 and not on_box(result.grasps)
    assert result.unchecked is not None and on_box(result.unchecked)
    unchecked = metric_grasps(h, checks=None)
    assert on_box(unchecked.grasps) and unchecked.clearance_m is None


def test_a_finger_may_rest_on_something_lower_than_half_the_object() -> None:
    h = isolated_box()
    box(h, (66, 70), (71, 78), 8.0)  # a depth edge's smear or a low object under a finger
    result = check_grasps(box_grasp(), frame(h), CAMERA, PLANE)
    assert result.reasons() == ["ok"]
    assert result.grasp_depth_m[0] == pytest.approx(0.03 - 0.008, abs=1e-6)  # it holds it up


def plausible(h: np.ndarray, g: Grasps, cameras: list | None) -> bool:
    mask = (h > 0).astype(np.uint8)
    centres, angles, openings, valid = grasp_slots([g], 1)
    return bool(
        plausible_grasps(
            centres, angles, openings, valid, mask[None], frame(h)[None], CAMERA.fx,
            cameras=cameras,
        )[0, 0]
    )  # fmt: skip


def test_plausibility_depth_rules_reject_what_the_mask_only_score_passes() -> None:
    assert plausible(isolated_box(), box_grasp(), None)
    assert plausible(isolated_box(), box_grasp(), [CAMERA])
    h = isolated_box()
    box(h, (66, 70), (71, 78), 20.0)  # under the right finger, off the axis line
    assert plausible(h, box_grasp(), None) and not plausible(h, box_grasp(), [CAMERA])
    slope = grasp(63.0, 61.0, 0.0, 66.0, TABLE_M - 0.024)
    assert plausible(prism(45.0), slope, None) and not plausible(prism(45.0), slope, [CAMERA])
    steep = grasp(63.0, 61.0, 0.0, 30.0, TABLE_M - 0.024)
    assert plausible(prism(80.0), steep, [CAMERA])


def test_the_shortfall_note_names_each_executability_rejection() -> None:
    census = {"peaks": 9, "exec_finger_blocked": 3, "exec_not_antipodal": 2, "exec_clearance": 0}
    settings = {"threshold": "0.2", "min_distance": "5 px", "max_opening": "", "duplicates": "x"}
    line = shortfall_line("d", 1, 5, census, settings)
    assert line is not None
    assert "3 with something under a finger's footprint" in line
    assert "2 with a contact's surface normal outside the friction cone" in line
    assert "clearance margin" not in line  # a rule that removed none is not named
    assert set(EXECUTABILITY_NOTES) == set(REASONS) - {"ok"}


def one_peak(x):
    """A stand-in network with one quality peak per pass: the raised pixels' quality falling
    off with the distance from the pass's centre (sigma 15 input pixels), angle 0, an opening
    of 10 input pixels."""
    x = torch.as_tensor(x)
    raised = (-x[:, :1] * 20).clamp(0, 1)
    h, w = raised.shape[-2:]
    r, c = torch.meshgrid(torch.arange(h), torch.arange(w), indexing="ij")
    q = raised * torch.exp(-((r - (h - 1) / 2) ** 2 + (c - (w - 1) / 2) ** 2) / (2 * 15.0**2))
    zero = torch.zeros_like(q)
    return GraspMaps(q, torch.cos(zero), torch.sin(zero), torch.full_like(q, 10 / 150))


def long_bar() -> np.ndarray:
    """A 30 mm tall bar, 20 mm (10 px) along the grasp axis (columns) and 120 mm (60 px)
    along the rows, across the middle of the frame."""
    h = np.zeros((SIDE, SIDE))
    box(h, (34, 94), (59, 69), 30.0)
    return h


def test_a_long_object_with_one_peak_gets_k_grasps_along_it_its_peak_first() -> None:
    scale = TrainingScale.given(0.004)
    depth = frame(long_bar())

    def run(**options) -> Prediction:
        settings = {"k": 5, "jaws": JawCheck(), "checks": Checks(), **options}
        return predict_metric(one_peak, "d", 32, scale, None, depth, CAMERA, **settings)

    peak_only = run(fill=0, slide_m=0.0)
    assert peak_only.grasps.centres.tolist() == [[62.0, 64.0]]
    filled = run(slide_m=0.0)  # the fill alone: grasps at the quality map's best pixels
    rows = filled.grasps.centres[:, 0]
    assert len(filled.grasps) == 5 and filled.grasps.centres[0].tolist() == [62.0, 64.0]
    assert np.all((rows >= 34) & (rows < 94)) and np.ptp(rows) >= 48  # along the bar
    assert np.all(filled.grasps.centres[:, 1] == 64.0)
    assert np.all(np.diff(filled.grasps.quality) <= 0)  # best first
    # distinct: more than the 20 mm spacing apart on the bar's top (0.47 m from the camera)
    assert np.diff(np.sort(rows)).min() * 0.47 / CAMERA.fx >= 0.02
    assert run(fill=0).grasps.centres.shape[0] == 3  # the peak and its two slides
