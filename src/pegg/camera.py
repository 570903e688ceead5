"""The pinhole camera model, in pixels and metres (numpy only).

Conventions (``docs/protocol.md``): pixel ``(row, col)`` with pixel centres at integer
coordinates; the camera frame has ``x`` right (``+col``), ``y`` down (``+row``) and ``z`` forward
along the optical axis; depth is the z-depth along the optical axis in metres. So pixel
``(row, col)`` at z-depth ``z`` is the camera-frame point ``((col - cx) z / fx, (row - cy) z / fy,
z)``.

One type serves every user: the controller of a real or simulated robot, the pybullet world's
render camera (which adds its height, near/far planes and pose) and the synthetic datasets'
``camera.json``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np
import numpy.typing as npt

__all__ = ["PinholeCamera", "robust_depth", "robust_depths", "valid_depth"]


def valid_depth(depth: np.ndarray) -> np.ndarray:
    """Which pixels of a depth image (metres) hold a reading: finite and positive. Zero,
    negative, NaN and infinite pixels are holes (:mod:`pegg.data.holes`)."""
    return np.isfinite(depth) & (depth > 0)


@dataclass(frozen=True)
class PinholeCamera:
    """Pinhole intrinsics of a ``width x height`` image: focal lengths ``fx``, ``fy`` and
    principal point ``cx`` (column), ``cy`` (row), all in pixels."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def from_fov(cls, width: int, height: int, fov_y_deg: float) -> PinholeCamera:
        """Square pixels, vertical field of view ``fov_y_deg`` degrees, principal point at the
        image centre ``((width - 1) / 2, (height - 1) / 2)``."""
        if width <= 0 or height <= 0 or not 0 < fov_y_deg < 180:
            raise ValueError(
                f"PinholeCamera.from_fov: need positive width/height and 0 < fov_y_deg < 180; "
                f"got {width}, {height}, {fov_y_deg}"
            )
        f = (height / 2) / math.tan(math.radians(fov_y_deg) / 2)
        return cls(width=width, height=height, fx=f, fy=f, cx=(width - 1) / 2, cy=(height - 1) / 2)

    def shifted(self, rows: float, cols: float) -> PinholeCamera:
        """The same camera with the principal point moved by ``(rows, cols)`` pixels."""
        return replace(self, cx=self.cx + cols, cy=self.cy + rows)

    def back_project(
        self, row: npt.ArrayLike, col: npt.ArrayLike, depth: npt.ArrayLike
    ) -> np.ndarray:
        """Camera-frame points ``(..., 3)`` metres of pixels ``(row, col)`` at z-depth ``depth``
        (metres); the arrays broadcast together (scalars give a ``(3,)`` point)."""
        r, c, z = (np.asarray(a, dtype=np.float64) for a in (row, col, depth))
        return np.stack(
            np.broadcast_arrays((c - self.cx) * z / self.fx, (r - self.cy) * z / self.fy, z),
            axis=-1,
        )

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels ``(..., 2)`` ``(row, col)`` and z-depths ``(...,)`` (metres) of camera-frame
        points ``(..., 3)`` (metres): the inverse of :meth:`back_project`."""
        points = np.asarray(points, dtype=np.float64)
        z = points[..., 2]
        rows = self.cy + self.fy * points[..., 1] / z
        cols = self.cx + self.fx * points[..., 0] / z
        return np.stack([rows, cols], axis=-1), z

    def half_extent_m(self, depth_m: float) -> tuple[float, float]:
        """Half the width and height (metres) of the area seen at z-depth ``depth_m``."""
        return (self.width / 2) * depth_m / self.fx, (self.height / 2) * depth_m / self.fy

    def to_json(self) -> dict:
        """``width, height, fx, fy, cx, cy`` as a JSON-ready dict."""
        return asdict(self)


def robust_depth(depth: np.ndarray, row: float, col: float, radius: int = 2) -> float:
    """Median z-depth (metres) of the ``(2 radius + 1)``-square window around pixel
    ``(row, col)``, ignoring holes (zero, negative or non-finite) and the window's part
    outside the frame; ``nan`` if all are holes (:func:`robust_depths` for many pixels)."""
    return float(robust_depths(depth, np.array([row]), np.array([col]), radius)[0])


def robust_depths(
    depth: np.ndarray, rows: npt.ArrayLike, cols: npt.ArrayLike, radius: int = 2
) -> np.ndarray:
    """:func:`robust_depth` of each pixel ``(rows[i], cols[i])`` at once: ``(N,)`` float64."""
    depth = np.asarray(depth)
    r = np.rint(np.asarray(rows, np.float64)).astype(np.int64).reshape(-1)
    c = np.rint(np.asarray(cols, np.float64)).astype(np.int64).reshape(-1)
    offsets = np.arange(-radius, radius + 1)
    wr = r[:, None, None] + offsets[None, :, None]
    wc = c[:, None, None] + offsets[None, None, :]
    height, width = depth.shape[:2]
    inside = (wr >= 0) & (wr < height) & (wc >= 0) & (wc < width)
    values = depth[np.clip(wr, 0, height - 1), np.clip(wc, 0, width - 1)].astype(np.float64)
    window = np.where(inside & valid_depth(values), values, np.nan).reshape(len(r), offsets.size**2)
    ordered = np.sort(window, axis=1)  # holes (nan) sort last
    count = np.isfinite(ordered).sum(axis=1)
    low = np.take_along_axis(ordered, np.maximum(count - 1, 0)[:, None] // 2, axis=1)[:, 0]
    high = np.take_along_axis(ordered, (count // 2)[:, None], axis=1)[:, 0]
    return np.where(count > 0, (low + high) / 2, np.nan)
