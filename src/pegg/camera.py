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

__all__ = [
    "WINDOW_RADIUS",
    "PinholeCamera",
    "robust_depth",
    "row_medians",
    "valid_depth",
    "window_depths",
    "window_pixels",
]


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


#: The half side of the window a grasp centre's depth is the median of: 2, a 5 x 5 window (the
#: controller, the records, the jaw check and the executability checks all take it).
WINDOW_RADIUS = 2


def window_pixels(
    shape: tuple[int, int], rows: npt.ArrayLike, cols: npt.ArrayLike, radius: int = WINDOW_RADIUS
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ``(2 radius + 1)``-square windows around pixels ``(rows, cols)`` (rounded to the
    nearest pixel) of an image of ``shape`` ``(H, W)``: row and column indices ``(N, K)``
    clipped into the image and whether each lies inside it (a window at the border is cut,
    not padded)."""
    height, width = int(shape[0]), int(shape[1])
    r0 = np.rint(np.asarray(rows, np.float64)).astype(np.int64).reshape(-1)
    c0 = np.rint(np.asarray(cols, np.float64)).astype(np.int64).reshape(-1)
    offsets = np.arange(-radius, radius + 1)
    wr, wc = np.broadcast_arrays(
        r0[:, None, None] + offsets[None, :, None], c0[:, None, None] + offsets[None, None, :]
    )
    side = offsets.size * offsets.size
    wr, wc = wr.reshape(len(r0), side), wc.reshape(len(c0), side)
    inside = (wr >= 0) & (wr < height) & (wc >= 0) & (wc < width)
    return np.clip(wr, 0, height - 1), np.clip(wc, 0, width - 1), inside


def row_medians(values: np.ndarray) -> np.ndarray:
    """The median of each row's finite values ``(N, K) -> (N,)``; ``nan`` where a row has none."""
    ordered = np.sort(np.asarray(values, np.float64), axis=1)  # nan sorts last
    count = np.isfinite(ordered).sum(axis=1)
    low = np.take_along_axis(ordered, np.maximum(count - 1, 0)[:, None] // 2, axis=1)[:, 0]
    high = np.take_along_axis(ordered, np.minimum(count // 2, ordered.shape[1] - 1)[:, None], 1)
    return np.where(count > 0, (low + high[:, 0]) / 2, np.nan)


def window_depths(
    depth: np.ndarray, rows: npt.ArrayLike, cols: npt.ArrayLike, radius: int = WINDOW_RADIUS
) -> np.ndarray:
    """Median z-depth (metres) of the valid pixels (:func:`valid_depth`) of each window
    (:func:`window_pixels`) around pixels ``(rows, cols)``: ``(N,)``, ``nan`` where all are
    holes."""
    depth = np.asarray(depth)
    wr, wc, inside = window_pixels(depth.shape[:2], rows, cols, radius)
    window = depth[wr, wc].astype(np.float64)
    return row_medians(np.where(inside & valid_depth(window), window, np.nan))


def robust_depth(depth: np.ndarray, row: float, col: float, radius: int = WINDOW_RADIUS) -> float:
    """Median z-depth (metres) of the ``(2 radius + 1)``-square window around pixel
    ``(row, col)``, ignoring holes (zero, negative or non-finite); ``nan`` if all are holes
    (:func:`window_depths` of one pixel)."""
    return float(window_depths(depth, [row], [col], radius)[0])
