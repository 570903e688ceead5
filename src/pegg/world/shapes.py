"""Procedural objects: compound shapes of boxes, cylinders and spheres for families that
``pybullet_data`` lacks (tools, clamps, flat objects, bottles, cans, toys).

Each family draws its proportions from the scene's generator and returns its :class:`Part` list
in the object's frame (metres); :class:`pegg.world.TabletopWorld` builds one rigid body of them.
Sizes keep at least one side of every object within the labeller's 1-8 cm opening (a handle, a
neck, a jaw, a rim), so the antipodal labeller finds grasps on each.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["FAMILIES", "Part", "procedural_parts"]

_ALONG_X = (0.0, math.sqrt(0.5), 0.0, math.sqrt(0.5))  # turns a cylinder's z axis onto x
_UPRIGHT = (0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True)
class Part:
    """One primitive of a compound object: ``kind`` ``box`` (``size`` = half extents x, y, z),
    ``cylinder`` (``size`` = radius, length; axis along local z) or ``sphere`` (``size`` =
    radius,), at ``position`` with ``orientation`` (quaternion x, y, z, w) in the object's frame,
    metres."""

    kind: str
    size: tuple[float, ...]
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    orientation: tuple[float, float, float, float] = _UPRIGHT


def _tool(rng: np.random.Generator) -> list[Part]:
    """A handle along x with a head: a hammer (cross box), a spatula (flat blade) or a
    screwdriver (thin shaft)."""
    radius, length = rng.uniform(0.01, 0.018), rng.uniform(0.08, 0.15)
    handle = Part("cylinder", (radius, length), orientation=_ALONG_X)
    end = length / 2
    kind = int(rng.integers(3))
    if kind == 0:
        half = (rng.uniform(0.012, 0.02), rng.uniform(0.03, 0.05), rng.uniform(0.012, 0.02))
        head = Part("box", half, (end + half[0], 0.0, 0.0))
    elif kind == 1:
        half = (rng.uniform(0.03, 0.05), rng.uniform(0.02, 0.035), rng.uniform(0.002, 0.004))
        head = Part("box", half, (end + half[0], 0.0, 0.0))
    else:
        shaft = (rng.uniform(0.003, 0.006), rng.uniform(0.05, 0.09))
        head = Part("cylinder", shaft, (end + shaft[1] / 2, 0.0, 0.0), _ALONG_X)
    return [handle, head]


def _clamp(rng: np.random.Generator) -> list[Part]:
    """A C-clamp: a back bar along y with two jaws along x and a screw through one jaw."""
    span, reach = rng.uniform(0.03, 0.06), rng.uniform(0.03, 0.05)
    t = rng.uniform(0.006, 0.012)  # half thickness of the bars
    back = Part("box", (t, span / 2 + t, t), (0.0, 0.0, 0.0))
    jaws = [Part("box", (reach / 2, t, t), (reach / 2, s * span / 2, 0.0)) for s in (-1, 1)]
    along_y = (math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5))
    screw = Part("cylinder", (t * 0.6, span * 0.6), (reach * 0.8, span * 0.2, 0.0), along_y)
    return [back, *jaws, screw]


def _flat(rng: np.random.Generator) -> list[Part]:
    """A flat object: a plate or card (thin box) or a disc (thin cylinder), 0.5-1.5 cm thick."""
    thickness = rng.uniform(0.005, 0.015)
    if rng.random() < 0.6:
        return [Part("box", (rng.uniform(0.02, 0.06), rng.uniform(0.015, 0.035), thickness / 2))]
    return [Part("cylinder", (rng.uniform(0.02, 0.038), thickness))]


def _bottle(rng: np.random.Generator) -> list[Part]:
    """A bottle: a body cylinder and a narrower neck, along z."""
    radius, height = rng.uniform(0.018, 0.032), rng.uniform(0.1, 0.18)
    neck = (rng.uniform(0.008, 0.013), rng.uniform(0.025, 0.05))
    return [
        Part("cylinder", (radius, height)),
        Part("cylinder", neck, (0.0, 0.0, height / 2 + neck[1] / 2)),
    ]


def _can(rng: np.random.Generator) -> list[Part]:
    """A can: one cylinder, 2.5-3.3 cm radius, 5-12 cm high."""
    return [Part("cylinder", (rng.uniform(0.025, 0.033), rng.uniform(0.05, 0.12)))]


def _toy(rng: np.random.Generator) -> list[Part]:
    """A toy: a figure (box body, sphere head), an L of two blocks or a dumbbell (two balls on a
    bar)."""
    kind = int(rng.integers(3))
    if kind == 0:
        body = (rng.uniform(0.012, 0.02), rng.uniform(0.01, 0.018), rng.uniform(0.02, 0.035))
        head = rng.uniform(0.012, 0.02)
        return [Part("box", body), Part("sphere", (head,), (0.0, 0.0, body[2] + head * 0.9))]
    if kind == 1:
        a, b, t = rng.uniform(0.02, 0.045), rng.uniform(0.015, 0.035), rng.uniform(0.01, 0.02)
        return [
            Part("box", (a, t, t), (a - t, 0.0, 0.0)),
            Part("box", (t, b, t), (0.0, b - t, 0.0)),
        ]
    ball, bar = rng.uniform(0.015, 0.025), rng.uniform(0.03, 0.06)
    return [
        Part("cylinder", (ball * 0.4, bar), orientation=_ALONG_X),
        Part("sphere", (ball,), (-bar / 2, 0.0, 0.0)),
        Part("sphere", (ball,), (bar / 2, 0.0, 0.0)),
    ]


FAMILIES = {
    "tool": _tool,
    "clamp": _clamp,
    "flat": _flat,
    "bottle": _bottle,
    "can": _can,
    "toy": _toy,
}
"""The procedural families by name."""


def procedural_parts(family: str, rng: np.random.Generator) -> list[Part]:
    """The parts of one object of ``family`` (:data:`FAMILIES`), proportions drawn from ``rng``."""
    if family not in FAMILIES:
        raise ValueError(f"object family must be one of {', '.join(FAMILIES)}; got {family!r}")
    return FAMILIES[family](rng)
