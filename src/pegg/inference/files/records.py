"""Grasp records in files: the CSV's columns, the gripper's opening limit that keeps the
grasps it can take, and records back as grasps.

The records themselves come from :meth:`pegg.inference.result.Prediction.records`, the one
place a prediction becomes records.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from pegg.geometry import Grasps

__all__ = [
    "GRASPS_CSV_FIELDS",
    "MaxOpening",
    "keep_fitting",
    "parse_max_opening",
    "rows_grasps",
]

#: The columns of ``grasps.csv``: the frame's name, then the record's keys (blank without camera).
GRASPS_CSV_FIELDS = [
    "image",
    "rank",
    "row",
    "col",
    "angle_deg",
    "opening_px",
    "jaw_px",
    "quality",
    "depth_m",
    "x_m",
    "y_m",
    "z_m",
    "opening_m",
    "jaw_m",
]
_LENGTH = re.compile(r"^\s*([0-9]*\.?[0-9]+)\s*(px|mm|cm|m)\s*$")
_METRES = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}


@dataclass(frozen=True)
class MaxOpening:
    """The user's gripper limit: ``value`` in pixels (``metric=False``) or metres."""

    value: float
    metric: bool

    def describe(self) -> str:
        return f"{self.value:g} m" if self.metric else f"{self.value:g} px"


def parse_max_opening(text: str) -> MaxOpening:
    """``120px``, ``80mm``, ``8cm`` or ``0.08m`` (a unit is required; else ``ValueError``)."""
    match = _LENGTH.match(text)
    if not match:
        raise ValueError(f"{text!r}: give a length with its unit, e.g. 0.08m, 8cm, 80mm or 120px")
    value, unit = float(match[1]), match[2]
    return MaxOpening(value * _METRES[unit], True) if unit in _METRES else MaxOpening(value, False)


def keep_fitting(
    rows: list[dict[str, Any]], limit: MaxOpening | None, top_k: int
) -> list[dict[str, Any]]:
    """The first ``top_k`` records whose opening is within ``limit`` (ranks renumbered); a
    metric limit needs records in metres."""
    key = "opening_m" if limit is not None and limit.metric else "opening_px"
    kept = [r for r in rows if limit is None or r[key] <= limit.value][:top_k]
    return [r | {"rank": i + 1} for i, r in enumerate(kept)]


def rows_grasps(rows: list[dict[str, Any]]) -> Grasps:
    """The records back as :class:`~pegg.geometry.Grasps` (pixels, radians; no quality)."""
    n = len(rows)
    return Grasps(
        np.array([[r["row"], r["col"]] for r in rows], dtype=np.float64).reshape(n, 2),
        np.array([r["angle_rad"] for r in rows], dtype=np.float64),
        np.array([r["opening_px"] for r in rows], dtype=np.float64),
        np.array([r["jaw_px"] for r in rows], dtype=np.float64),
    )
