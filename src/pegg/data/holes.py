"""Depth holes: the one rule that fills them, for training and for inference alike.

A hole is a pixel without a depth reading: zero, negative, NaN or infinite (a real sensor's
dropout, a synthetic sensor model's shadow or a Cornell pixel without a point). A network is
trained and run under one of two rules (:data:`HOLE_RULES`, :func:`apply_hole_rule`):

- ``fill`` (the default of every data config): holes inpainted by :func:`fill_holes`;
- ``keep``: holes left at zero (the shipped ``sim_*`` networks were trained so).

The rule is a setting of the data (``data.holes``), recorded in the network's card
(:mod:`pegg.card`), and inference follows the network's own: the Jacquard loader (training,
validation, ``eval.py``, whose ``data.holes`` defaults to the checkpoint's) and
:class:`pegg.inference.GraspPredictor` (``pegg-predict``, the simulator, the transfer
benchmark) apply the same function. A network
therefore never meets at inference a filling it was not trained on, nor holes it was trained
without. An image without holes is returned unchanged (bit for bit) under both rules, so perfect
depth and the real Jacquard depth read the same under either.
"""

from __future__ import annotations

import cv2
import numpy as np

from pegg.camera import valid_depth

__all__ = ["HOLE_RULES", "apply_hole_rule", "check_hole_rule", "fill_holes", "inpaint_holes"]

HOLE_RULES = ("fill", "keep")
"""How a network sees depth holes: inpainted, or left at zero."""


def inpaint_holes(depth: np.ndarray) -> np.ndarray:
    """Fill the zero pixels (holes) of a depth image ``(H, W)`` with OpenCV's Navier-Stokes
    inpainting (radius 1) on a 1-pixel-padded copy scaled to [-1, 1], as the lineage does."""
    padded = cv2.copyMakeBorder(depth.astype(np.float32), 1, 1, 1, 1, cv2.BORDER_DEFAULT)
    mask = (padded == 0).astype(np.uint8)
    scale = float(np.abs(padded).max())
    if scale == 0:
        raise ValueError("depth image has no valid (non-zero) pixel to inpaint from")
    filled = cv2.inpaint((padded / scale).astype(np.float32), mask, 1, cv2.INPAINT_NS)
    return (filled[1:-1, 1:-1] * scale).astype(np.float32)


def fill_holes(depth: np.ndarray) -> np.ndarray:
    """``depth`` (metres, float32) with its holes (module docstring) inpainted; the same array
    when it has none. :class:`ValueError` when no pixel is valid (callers name the file)."""
    return apply_hole_rule(depth, "fill")


def check_hole_rule(rule: str) -> str:
    """``rule`` if it is one of :data:`HOLE_RULES`, else :class:`ValueError` naming them."""
    if rule not in HOLE_RULES:
        raise ValueError(f"holes={rule!r}: expected one of {', '.join(HOLE_RULES)}")
    return rule


def apply_hole_rule(depth: np.ndarray, rule: str) -> np.ndarray:
    """``depth`` (metres) as a network trained under ``rule`` reads it: holes inpainted
    (``fill``, :func:`fill_holes`) or set to zero (``keep``: NaN, inf and negative values
    become 0, zeros stay); the same array when it has no hole. :class:`ValueError` when no
    pixel is valid, under either rule (callers name the file)."""
    check_hole_rule(rule)
    depth = np.asarray(depth, dtype=np.float32)
    valid = valid_depth(depth)
    if valid.all():
        return depth
    if not valid.any():
        raise ValueError("the depth image has no valid (positive) pixel")
    zeroed = np.where(valid, depth, 0.0).astype(np.float32)
    return inpaint_holes(zeroed) if rule == "fill" else zeroed
