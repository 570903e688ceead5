"""Specification of the plausibility score: each rule on hand-made frames, and the rates."""

import math

import numpy as np
import pytest

from pegg.plausibility import grasp_slots, plausibility_scores, plausible_grasps

FX = 500.0
DEPTH_M = 0.5  # 1 px = 1 mm at the centre's depth: an opening of 40 px is 40 mm


def scene():
    """Two boxes on a 100 x 120 table: A at rows 40-59, cols 30-49; B at rows 40-59, cols 62-79."""
    mask = np.zeros((1, 100, 120), dtype=np.uint8)
    mask[0, 40:60, 30:50] = 1
    mask[0, 40:60, 62:80] = 2
    return mask, np.full((1, 100, 120), DEPTH_M)


def judge(center, angle=0.0, opening=40.0):
    mask, depth = scene()
    return bool(
        plausible_grasps(
            np.array([[center]]),
            np.array([[angle]]),
            np.array([[opening]]),
            [[True]],
            mask,
            depth,
            FX,
        )[0, 0]
    )


def test_a_grasp_across_an_object_from_free_space_is_plausible():
    assert judge((50, 40), angle=0.0, opening=30.0)  # jaws at cols 25 and 55: free space
    assert judge((50, 40), angle=math.pi / 2, opening=30.0)  # jaws at rows 35 and 65


def test_a_centre_off_every_object_is_implausible():
    assert not judge((20, 40), opening=30.0)


def test_a_jaw_end_on_a_neighbour_is_implausible():
    # centred on A, opening 50 px: the right jaw end (col 65) lands on B
    assert not judge((50, 40), opening=50.0)


def test_a_jaw_end_on_the_object_itself_is_implausible():
    assert not judge((50, 40), opening=10.0)  # jaws at cols 35 and 45: inside A (10 mm)


def test_openings_outside_5_to_85_mm_are_implausible():
    mask, depth = scene()
    mask[0, 40:60, 62:80] = 0  # no neighbour: only the width rule can refuse
    wide = plausible_grasps([[[50, 40]]], [[math.pi / 2]], [[90.0]], [[True]], mask, depth, FX)
    assert not wide[0, 0]  # 90 mm
    mask[0] = 0
    mask[0, 50, 40] = 1  # a 1-px object: a 4 px (4 mm) opening clears it but is too narrow
    narrow = plausible_grasps([[[50, 40]]], [[0.0]], [[4.0]], [[True]], mask, depth, FX)
    fits = plausible_grasps([[[50, 40]]], [[0.0]], [[6.0]], [[True]], mask, depth, FX)
    assert not narrow[0, 0] and fits[0, 0]


def test_opening_in_metres_uses_the_depth_at_the_centre_and_fx():
    mask, depth = scene()
    depth[0, 50, 40] = 1.5  # 3x farther: a 30 px opening is 90 mm
    assert not plausible_grasps([[[50, 40]]], [[0.0]], [[30.0]], [[True]], mask, depth, FX)[0, 0]


def test_missing_grasps_count_as_implausible_in_both_rates():
    mask, depth = scene()
    mask, depth = np.repeat(mask, 2, 0), np.repeat(depth, 2, 0)
    centres = np.array([[[50, 40], [20, 40]], [[50, 40], [0, 0]]], dtype=float)
    valid = np.array([[True, True], [False, False]])  # frame 2 found nothing
    good = plausible_grasps(
        centres, np.zeros((2, 2)), np.full((2, 2), 30.0), valid, mask, depth, FX
    )
    assert good.tolist() == [[True, False], [False, False]]
    scores = plausibility_scores(good)
    assert scores == {"top1_plausible": 0.5, "top5_plausible_share": pytest.approx(1 / 10)}


def test_scores_refuse_an_empty_set():
    with pytest.raises(ValueError, match="expected \\(frames, grasps\\)"):
        plausibility_scores(np.zeros((0, 5), dtype=bool))


def test_grasp_slots_pad_each_frame_to_k_and_mark_the_missing():
    import torch

    from pegg.geometry import Grasps

    two = Grasps(
        torch.tensor([[50.0, 40.0], [5.0, 5.0]]),
        torch.zeros(2),
        torch.full((2,), 40.0),
        torch.full((2,), 20.0),
    )
    none = Grasps(np.zeros((0, 2)), np.zeros(0), np.zeros(0), np.zeros(0))
    centres, angles, openings, valid = grasp_slots([two, none], k=3)
    assert centres.shape == (2, 3, 2) and valid.tolist() == [[True, True, False], [False] * 3]
    assert centres[0, :2].tolist() == [[50.0, 40.0], [5.0, 5.0]] and openings[0, 0] == 40.0
    mask, depth = scene()
    masks, depths = np.concatenate([mask, mask]), np.concatenate([depth, depth])
    plausible = plausible_grasps(centres, angles, openings, valid, masks, depths, FX)
    assert plausible.tolist() == [[True, False, False], [False] * 3]
