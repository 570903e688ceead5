"""The network's view of a camera image: training's crop and resize policy, both ways.

An image of any size is cut to its largest centred square and resized to the network input
with :func:`pegg.data.dataset.resize_square` (Jacquard's rule, as in training); grasps found in
the input are mapped back to image pixels, and image points into the input.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pegg.data.dataset import resize_square
from pegg.geometry import Grasps, offset_rectangles, scale_rectangles

__all__ = ["InputCrop"]


@dataclass(frozen=True)
class InputCrop:
    """The network's view of a camera image: the square of side ``side`` at ``(top, left)``
    resized to ``size`` pixels (coordinates scale as in :func:`pegg.geometry.scale_rectangles`)."""

    top: int
    left: int
    side: int
    size: int

    @classmethod
    def centred(cls, shape: tuple[int, int], size: int) -> InputCrop:
        """The largest centred square of an image of ``shape`` (H, W), resized to ``size``."""
        height, width = int(shape[0]), int(shape[1])
        side = min(height, width)
        return cls((height - side) // 2, (width - side) // 2, side, int(size))

    def image(self, image: np.ndarray) -> np.ndarray:
        """The cropped and resized image ``(size, size, ...)``."""
        window = image[self.top : self.top + self.side, self.left : self.left + self.side]
        return resize_square(np.ascontiguousarray(window), self.size)

    def rects_to_input(self, rects: np.ndarray) -> np.ndarray:
        """Rectangles ``(N, 4, 2)`` in camera pixels -> network-input pixels."""
        return scale_rectangles(offset_rectangles(rects, (-self.top, -self.left)), self.factor)

    def grasps_to_camera(self, grasps: Grasps) -> Grasps:
        """Grasps in network-input pixels -> camera pixels (quality kept)."""
        rects = scale_rectangles(grasps.rectangles(), 1 / self.factor)
        out = Grasps.from_rectangles(offset_rectangles(rects, (self.top, self.left)))
        out.quality = grasps.quality
        return out

    def point_to_input(self, row: float, col: float) -> tuple[float, float]:
        """A camera pixel ``(row, col)`` in network-input pixels."""
        return ((row - self.top) * self.factor, (col - self.left) * self.factor)

    @property
    def factor(self) -> float:
        """Network-input pixels per camera pixel."""
        return self.size / self.side
