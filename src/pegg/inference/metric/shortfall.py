"""Why a frame gave fewer grasps than asked: which filter removed how many candidates.

A candidate is a peak of the post-processed quality map (a pixel equal to the maximum of its
``(2 min_distance + 1)``-square window, :func:`pegg.detection.detect_grasps`). Detection keeps
those above ``threshold`` and at least ``min_distance`` pixels from the input's border (at 128
px the default 20 px keep the centre 88 px: 31 % of each side's length is trimmed); the
metric path then drops grasps centred outside the region, those the jaw check finds nothing
to grasp under or no room for a finger beside (:mod:`pegg.inference.metric.jaws`), those the
executability checks reject (:mod:`pegg.executability`, one count per rule) and duplicates (of
overlapping tiles, or closer than the grasps' spacing on one object); ``--max-opening`` drops
grasps the gripper cannot take.
:func:`peak_census` counts the first two on the maps themselves (by detecting again on the
maps padded by ``min_distance`` pixels of their minimum, so the border keeps no peak out),
:func:`shortfall_line` says it.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from pegg.detection import detect_grasps

__all__ = ["EXECUTABILITY_NOTES", "border_share", "peak_census", "shortfall_line"]

EXECUTABILITY_NOTES = {
    "finger_blocked": "with something under a finger's footprint (a neighbour, a wall, an "
    "overhang)",
    "palm_blocked": "with something under the palm higher than it clears",
    "no_contact": "where a closing finger meets nothing above the fingertips",
    "not_antipodal": "with a contact's surface normal outside the friction cone",
    "clearance": "with an obstacle within the clearance margin of a finger",
}
"""What each executability rejection (:data:`pegg.executability.REASONS`) says in the note;
``--no-checks`` ranks without the checks."""


def border_share(input_size: int, min_distance: int) -> float:
    """The share of each side of an ``input_size`` input that no peak may lie in (both ends)."""
    return min(2 * min_distance / input_size, 1.0)


def _count(quality: torch.Tensor, min_distance: int, threshold: float | None) -> int:
    zeros = torch.zeros_like(quality)
    many = int(quality.shape[-1] * quality.shape[-2])
    found = detect_grasps(
        quality, zeros, zeros, k=many, min_distance=min_distance, threshold=threshold
    )
    return sum(len(g) for g in found)


def peak_census(quality: np.ndarray, min_distance: int, threshold: float | None) -> dict[str, int]:
    """Candidate counts of quality maps ``(B, S, S)`` (or ``(S, S)``): ``peaks`` (all window
    maxima above the maps' minimum), ``below_threshold`` (off the border, not above
    ``threshold``), ``border`` (above it but within ``min_distance`` of the border) and
    ``detected``."""
    q = torch.as_tensor(np.asarray(quality, dtype=np.float32)).reshape(-1, *np.shape(quality)[-2:])
    lowest = float(q.min())  # a flat floor (quality 0 off the objects) holds no peak
    padded = F.pad(q, (min_distance,) * 4, value=lowest - 1.0)
    peaks = _count(padded, min_distance, lowest)
    above = _count(padded, min_distance, lowest if threshold is None else threshold)
    detected = _count(q, min_distance, threshold)
    return {
        "peaks": peaks,
        "below_threshold": peaks - above,
        "border": above - detected,
        "detected": detected,
    }


def shortfall_line(
    name: str,
    kept: int,
    top_k: int,
    census: dict[str, int],
    settings: dict[str, str],
) -> str | None:
    """One line saying why frame ``name`` kept ``kept`` < ``top_k`` grasps (``None`` when it
    kept them all). ``census``: :func:`peak_census` plus, where they apply, the counts
    ``outside_region``, ``jaws_not_raised``, ``jaws_blocked``, ``exec_<reason>`` (each
    executability rule, :data:`EXECUTABILITY_NOTES`), ``duplicates`` and ``too_wide``;
    ``settings``: how each filter was set, as shown to the user (``threshold``,
    ``min_distance``, ``max_opening``, ``duplicates``)."""
    if kept >= top_k:
        return None
    parts = [
        (census.get("below_threshold", 0), f"at or below --threshold {settings['threshold']}"),
        (census.get("border", 0), f"within the border band ({settings['min_distance']})"),
        (census.get("outside_region", 0), "centred outside the roi / workspace mask"),
        (
            census.get("duplicates", 0),
            f"too close to a better grasp ({settings['duplicates']})",
        ),
        (census.get("jaws_not_raised", 0), "centred where the depth rises nothing off the plane"),
        (
            census.get("jaws_blocked", 0),
            "with no room for a finger beside the object within the gripper's reach "
            "(--no-jaw-check keeps the network's openings)",
        ),
        *((census.get(f"exec_{name}", 0), why) for name, why in EXECUTABILITY_NOTES.items()),
        (census.get("too_wide", 0), f"wider than --max-opening {settings['max_opening']}"),
    ]
    removed = "; ".join(f"{n} {why}" for n, why in parts if n > 0) or "no filter removed any"
    return (
        f"{name}: {kept} of --top-k {top_k} grasp(s): the quality maps had "
        f"{census.get('peaks', 0)} peak(s); {removed}"
    )
