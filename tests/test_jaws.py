"""Specification of the jaw clearance check (``pegg.inference.metric.jaws``) on hand-built depth
frames: a top-down camera 0.5 m over a table (fx 200 px: 2.5 mm per pixel on the table) and boxes of
known size, so every checked opening can be worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from pegg.camera import PinholeCamera
from pegg.geometry import Grasps
from pegg.inference.errors import InputError
from pegg.inference.metric.jaws import JawCheck, check_jaws
from pegg.inference.metric.plane import Plane
from pegg.plausibility import plausible_grasps

H, W = 120, 160
CAMERA = PinholeCamera(width=W, height=H, fx=200.0, fy=200.0, cx=79.5, cy=59.5)
TABLE = Plane(np.array([0.0, 0.0, 1.0]), 0.5, 1.0)
CENTRE = (60.0, 80.0)


def frame(boxes: list[tuple[slice, slice, float]]) -> tuple[np.ndarray, np.ndarray]:
    """Depth (table at 0.5 m) and object mask with boxes ``(rows, cols, height m)``."""
    depth = np.full((H, W), 0.5, np.float32)
    mask = np.zeros((H, W), np.uint8)
    for rows, cols, height in boxes:
        depth[rows, cols] = 0.5 - height
        mask[rows, cols] = 1
    return depth, mask


def grasps(centres, openings, angle: float = 0.0) -> Grasps:
    n = len(openings)
    return Grasps(
        np.asarray(centres, np.float64).reshape(n, 2),
        np.full(n, angle),
        np.asarray(openings, np.float64),
        np.full(n, 5.0),
        np.linspace(1.0, 0.5, n),
    )


# A box 16 px (40 mm on the table) wide in columns 72..87 and 20 px tall, 30 mm high. Its top
# is at 0.47 m, where a pixel is 0.47 / 200 = 2.35 mm: the margin of 5 mm is 2.128 px there.
BOX = (slice(50, 70), slice(72, 88), 0.03)
MARGIN_PX = 0.005 * 200 / 0.47


def test_a_too_narrow_opening_widens_until_both_fingers_clear_the_box():
    depth, mask = frame([BOX])
    result = check_jaws(grasps([CENTRE], [10.0]), depth, CAMERA, TABLE)
    # axis (angle 0) along +col, half-pixel steps rounded to the nearest pixel (halves to
    # even): free at 7.5 px right (col 87.5 -> 88) and 9.0 px left (col 71; 71.5 -> 72 is the
    # box): 2 * (9.0 + margin)
    assert result.keep.tolist() == [0]
    assert result.openings_px[0] == pytest.approx(2 * (9.0 + MARGIN_PX), abs=1e-6)
    opening = result.openings_px[:1]
    ok = plausible_grasps(
        np.array([[CENTRE]]),
        np.zeros((1, 1)),
        opening[None],
        np.ones((1, 1), bool),
        mask[None],
        depth[None],
        CAMERA.fx,
    )
    assert ok[0, 0]
    narrow = plausible_grasps(
        np.array([[CENTRE]]),
        np.zeros((1, 1)),
        np.array([[10.0]]),
        np.ones((1, 1), bool),
        mask[None],
        depth[None],
        CAMERA.fx,
    )
    assert not narrow[0, 0]  # the network's own opening put both jaws on the box


def test_the_opening_comes_from_the_depth_and_the_axis_follows_the_angle():
    depth, _ = frame([BOX])
    wide = check_jaws(grasps([CENTRE, CENTRE], [30.0, 90.0]), depth, CAMERA, TABLE)
    np.testing.assert_allclose(wide.openings_px, 2 * (9.0 + MARGIN_PX))  # not 30 nor 90 px
    # at 90 degrees the axis runs along -row: the box's rows 50..69 from row 60: free at row
    # 69.5 -> 70 (9.5 px down) and row 49 (11 px up; 49.5 -> 50 is the box)
    upright = check_jaws(grasps([CENTRE], [4.0], np.pi / 2), depth, CAMERA, TABLE)
    assert upright.openings_px[0] == pytest.approx(2 * (11.0 + MARGIN_PX), abs=1e-6)


def test_grasps_on_the_bare_table_or_wider_than_the_gripper_are_dropped():
    # a box 120 px (282 mm) wide along the axis: no free point within the gripper's reach
    depth, _ = frame([BOX, (slice(5, 25), slice(20, 140), 0.03)])
    found = grasps([(100.0, 20.0), CENTRE, (15.0, 80.0)], [10.0, 10.0, 10.0])
    result = check_jaws(found, depth, CAMERA, TABLE)
    assert result.keep.tolist() == [1]
    assert (result.not_raised, result.blocked) == (1, 1)


def test_holes_are_stepped_over_neither_free_nor_blocked():
    # a shadow of holes (zero depth) right of the box, columns 88..91: the right finger comes
    # down at col 91.5 -> 92 (11.5 px); NaN holes on the box's top change nothing
    depth, _ = frame([BOX])
    depth[50:70, 88:92] = 0.0
    depth[58:63, 74:78] = np.nan
    result = check_jaws(grasps([CENTRE], [10.0]), depth, CAMERA, TABLE)
    assert result.openings_px[0] == pytest.approx(2 * (11.5 + MARGIN_PX), abs=1e-6)


def test_a_low_neighbour_is_free_below_half_the_centres_height():
    # the box between two 10 mm slabs 4 px wide touching it: below half of its 30 mm, so the
    # fingers may come down on them; with free_fraction 0.2 (6 mm) they block, and the opening
    # grows past the slabs (col 67: 13 px left; col 91.5 -> 92: 11.5 px right)
    slabs = [(slice(50, 70), slice(68, 72), 0.01), (slice(50, 70), slice(88, 92), 0.01)]
    depth, _ = frame([BOX, *slabs])
    assert check_jaws(grasps([CENTRE], [4.0]), depth, CAMERA, TABLE).openings_px[0] == (
        pytest.approx(2 * (9.0 + MARGIN_PX), abs=1e-6)
    )
    strict = check_jaws(grasps([CENTRE], [4.0]), depth, CAMERA, TABLE, JawCheck(free_fraction=0.2))
    assert strict.openings_px[0] == pytest.approx(2 * (13.0 + MARGIN_PX), abs=1e-6)


def test_the_gripper_limit_comes_from_the_settings():
    depth, _ = frame([BOX])
    # the checked opening is 22.3 px = 52 mm at the top: a 50 mm gripper cannot take it
    tight = check_jaws(grasps([CENTRE], [10.0]), depth, CAMERA, TABLE, JawCheck(max_opening_m=0.05))
    assert tight.keep.size == 0 and tight.blocked == 1
    assert check_jaws(grasps([], []), depth, CAMERA, TABLE).keep.size == 0


@pytest.mark.parametrize(
    "settings",
    [
        {"margin_m": -0.001},
        {"step_px": 0.0},
        {"free_fraction": 1.5},
        {"max_opening_m": float("nan")},
    ],
)
def test_bad_settings_are_refused(settings):
    with pytest.raises(InputError, match=r"JawCheck\(.*expected finite values >= 0"):
        JawCheck(**settings)
