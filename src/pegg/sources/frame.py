"""The frame every camera source yields, and the interface of a source."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from pegg.camera import PinholeCamera
from pegg.inference.files.frames import Frame
from pegg.inference.files.images import ImagePair

__all__ = ["CameraFrame", "FrameSource"]


@dataclass(frozen=True)
class CameraFrame:
    """One frame of a camera source.

    ``name``: unique within the source (output file names); ``rgb`` ``(H, W, 3)`` uint8 in RGB
    order; ``depth`` ``(H, W)`` float32 z-depth in metres, holes (zero, NaN) kept for the
    predictor's hole rule; ``camera``: the frame's intrinsics (``None`` where the source has
    none: the centred-crop path); ``stamp_ns``: capture time, nanoseconds (the message header's,
    the device's or the file's); ``frame_id``: the camera's optical frame (ROS's
    ``header.frame_id``); ``mask``: a boolean workspace mask of the frame, where the source
    has one; ``pair``: the files it was read from (folder sources).
    """

    name: str
    rgb: np.ndarray | None
    depth: np.ndarray | None
    camera: PinholeCamera | None
    stamp_ns: int
    frame_id: str
    mask: np.ndarray | None = None
    pair: ImagePair | None = None

    def as_frame(self) -> Frame:
        """The same frame as :class:`pegg.inference.files.frames.Frame` (what the file writers
        take)."""
        pair = self.pair or ImagePair(self.name, None, None)
        return Frame(pair, self.rgb, self.depth, self.camera)


class FrameSource(Protocol):
    """A source of frames: iterate it for :class:`CameraFrame` s; ``describe()`` names it in
    one line; ``count`` is its number of frames where known (a file list, a bag), else
    ``None`` (a live camera)."""

    count: int | None

    def __iter__(self) -> Iterator[CameraFrame]: ...

    def describe(self) -> str: ...
