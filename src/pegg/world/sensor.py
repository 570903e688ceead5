"""A stereo-like depth sensor model applied to the renderer's perfect depth (numpy, OpenCV).

A horizontal stereo pair with baseline ``b`` sees disparity ``d = fx * b / z`` (pixels). The model
adds sub-pixel disparity noise and quantisation, leaves holes where the second camera cannot see
the surface (occlusion shadows beside foreground edges), drops some pixels on depth edges and a
few random speckles. Holes are ``0.0``.
"""

from __future__ import annotations

import cv2
import numpy as np


def stereo_depth(
    depth: np.ndarray,
    fx: float,
    rng: np.random.Generator,
    baseline_m: float = 0.05,
    disparity_noise_px: float = 0.15,
    subpixel: float = 1 / 8,
    edge_dropout: float = 0.5,
    speckle_rate: float = 0.002,
) -> np.ndarray:
    """Noisy z-depth (H, W) float32 metres with holes (``0.0``) from perfect z-depth ``depth``
    (metres) and the focal length ``fx`` (pixels)."""
    disparity = fx * baseline_m / depth.astype(np.float64)
    noisy = disparity + rng.normal(0.0, disparity_noise_px, depth.shape)
    noisy = np.round(noisy / subpixel) * subpixel
    out = (fx * baseline_m / np.maximum(noisy, subpixel)).astype(np.float32)

    # A pixel is hidden from the second camera when a pixel k columns to its right is at least
    # k pixels of disparity closer: it maps onto the same spot of the second image.
    holes = np.zeros(depth.shape, bool)
    reach = int(min(np.ceil(disparity.max() - disparity.min()), 96))
    for k in range(1, reach + 1):
        holes[:, :-k] |= disparity[:, k:] - disparity[:, :-k] >= k

    grad_r, grad_c = np.gradient(depth.astype(np.float32))
    edges = np.hypot(grad_r, grad_c) > 0.004
    edges = cv2.dilate(edges.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    holes |= edges & (rng.random(depth.shape) < edge_dropout)
    holes |= rng.random(depth.shape) < speckle_rate
    out[holes] = 0.0
    return out
