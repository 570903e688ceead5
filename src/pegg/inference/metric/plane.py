"""The working plane (the table) of a depth frame: a robust plane fit on back-projected points.

:func:`fit_plane` back-projects the valid depth pixels with the camera's intrinsics
(:meth:`pegg.camera.PinholeCamera.back_project`), finds the plane with the most inliers by
RANSAC (seeded: the same frame gives the same plane) and refines it by least squares (the
smallest principal axis of the inliers, twice: refit, re-select inliers, refit). The points are
the pixels of a regular grid (every ``s``-th row and column, ``s`` chosen for at most
``max_points`` pixels); the hypotheses are scored on a random subset of ``score_points`` of
them and the refinement uses all. Camera frame, metres (``docs/protocol.md``): ``x`` right,
``y`` down, ``z`` forward.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pegg.camera import PinholeCamera, valid_depth
from pegg.inference.errors import InputError, PlaneDistanceError

__all__ = ["MAX_PLANE_M", "MIN_PLANE_M", "Plane", "fit_plane"]

MIN_PLANE_M = 0.05
"""The nearest plausible working plane, metres from the camera."""
MAX_PLANE_M = 5.0
"""The farthest plausible working plane, metres (farther: the depth scale is wrong)."""


@dataclass(frozen=True)
class Plane:
    """The plane ``normal . p = distance_m`` (camera frame, metres): ``normal`` unit ``(3,)``
    pointing away from the camera (``normal[2] > 0``), ``distance_m`` the camera's distance to
    it, ``inliers`` the fraction of the fitted points within the RANSAC threshold."""

    normal: np.ndarray
    distance_m: float
    inliers: float

    def height(self, points: np.ndarray) -> np.ndarray:
        """Heights (metres) of camera-frame points ``(..., 3)`` above the plane, towards the
        camera (points on the plane: 0; on an object: > 0)."""
        return self.distance_m - np.asarray(points, dtype=np.float64) @ self.normal

    def depth_at(self, camera: PinholeCamera, row: npt.ArrayLike, col: npt.ArrayLike) -> np.ndarray:
        """The plane's z-depth (metres) along the rays of pixels ``(row, col)``."""
        rays = camera.back_project(row, col, 1.0)
        return self.distance_m / (rays @ self.normal)


def _plane_of(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares plane (unit normal away from the camera, distance) of points ``(N, 3)``."""
    centre = points.mean(axis=0)
    normal = np.linalg.svd(points - centre, full_matrices=False)[2][-1]
    normal = normal if normal[2] > 0 else -normal
    return normal, float(centre @ normal)


def fit_plane(
    depth: np.ndarray,
    camera: PinholeCamera,
    mask: np.ndarray | None = None,
    threshold_m: float = 0.005,
    iterations: int = 200,
    max_points: int = 10000,
    seed: int = 0,
    score_points: int = 2000,
) -> Plane:
    """The dominant plane of ``depth`` ``(H, W)`` (z-depth, metres; holes are zero, negative
    or non-finite and are skipped) seen by ``camera``, over the pixels of ``mask`` (all by
    default).

    RANSAC over ``iterations`` triples drawn with ``seed`` from the grid's valid pixels (at most
    ``max_points``; module docstring), each scored on ``score_points`` of them; a point is an
    inlier within ``threshold_m`` metres of the plane. A plane nearer than
    :data:`MIN_PLANE_M` or farther than :data:`MAX_PLANE_M` is a :class:`PlaneDistanceError`
    (a depth in other units than metres).
    """
    depth = np.asarray(depth)
    step = max(1, math.ceil(math.sqrt(depth.shape[0] * depth.shape[1] / max_points)))
    grid = depth[::step, ::step].astype(np.float64)
    valid = valid_depth(grid)
    if mask is not None:
        valid &= np.asarray(mask, dtype=bool)[::step, ::step]
    rows, cols = np.nonzero(valid)
    if len(rows) < 3:
        raise InputError("depth: fewer than 3 valid pixels to fit the working plane to")
    rng = np.random.default_rng(seed)
    points = camera.back_project(rows * step, cols * step, grid[rows, cols])
    scored = points
    if len(points) > score_points:
        scored = points[rng.choice(len(points), score_points, replace=False)]
    triples = rng.integers(0, len(scored), size=(iterations, 3))
    a, b, c = (scored[triples[:, i]] for i in range(3))
    normals = np.cross(b - a, c - a)
    norms = np.linalg.norm(normals, axis=1)
    good = norms > 1e-12
    if not good.any():
        raise InputError("depth: its points are collinear; no working plane can be fitted")
    normals = normals[good] / norms[good, None]
    offsets = np.einsum("ij,ij->i", normals, a[good])
    counts = (np.abs(scored @ normals.T - offsets) < threshold_m).sum(axis=0)
    best = int(np.argmax(counts))
    inliers = np.abs(points @ normals[best] - offsets[best]) < threshold_m
    for _ in range(2):
        normal, distance = _plane_of(points[inliers])
        inliers = np.abs(points @ normal - distance) < threshold_m
    if not MIN_PLANE_M <= distance <= MAX_PLANE_M:
        raise PlaneDistanceError(
            f"depth: the working plane lies {distance:.4g} m from the camera (expected "
            f"{MIN_PLANE_M:g}-{MAX_PLANE_M:g} m); is the depth scale right (metres per unit, "
            "0.001 for millimetres)?"
        )
    return Plane(normal, distance, float(inliers.mean()))
