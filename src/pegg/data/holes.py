"""Depth holes: the one rule that fills them, for training and for inference alike.

A hole is a pixel without a depth reading: zero, negative, NaN or infinite (a real sensor's
dropout, a synthetic sensor model's shadow or a Cornell pixel without a point). Every depth image
a network reads has its holes inpainted first, by :func:`fill_holes`: the Jacquard and Cornell
loaders (so training, validation and ``eval.py``) and :class:`pegg.inference.GraspPredictor`
(so ``pegg-predict``, the simulator and the transfer benchmark). A network therefore never meets
at inference a hole it was not trained on, nor a filled one it was trained without. An image
without holes is returned unchanged (bit for bit), so perfect depth and the real Jacquard depth
read exactly as before.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["fill_holes", "inpaint_holes"]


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
    depth = np.asarray(depth, dtype=np.float32)
    valid = np.isfinite(depth) & (depth > 0)
    if valid.all():
        return depth
    if not valid.any():
        raise ValueError("the depth image has no valid (positive) pixel")
    return inpaint_holes(np.where(valid, depth, 0.0).astype(np.float32))
