"""Frames from a live Intel RealSense camera (``pyrealsense2``, the ``realsense`` extra).

:class:`RealSenseSource` adapts a started pipeline: each frame set is aligned to the colour
stream (``rs.align(rs.stream.color)``, so depth is registered to colour pixels), the colour
frame's intrinsics (``fx, fy, ppx, ppy``) become the frame's camera and the depth sensor's
depth scale turns ``z16`` units into metres. :func:`open_realsense` starts a camera; only it
imports ``pyrealsense2``, so the adapter runs on any object shaped like the SDK's.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from pegg.inference.errors import BackendUnavailable, InputError
from pegg.inference.files.frames import image_camera
from pegg.inference.files.intrinsics import FORMATS, Intrinsics, intrinsics_from_values
from pegg.sources.frame import CameraFrame

__all__ = ["RealSenseSource", "open_realsense"]

COLOUR_FORMATS = {"rgb8": None, "bgr8": cv2.COLOR_BGR2RGB, "rgba8": cv2.COLOR_RGBA2RGB}
COLOUR_FORMATS |= {"bgra8": cv2.COLOR_BGRA2RGB}


def _import_sdk() -> Any:
    try:
        import pyrealsense2 as rs
    except ImportError:
        raise BackendUnavailable(
            "a RealSense camera needs pyrealsense2: pip install 'pegg[realsense]'"
        ) from None
    return rs


def _format_name(profile: Any) -> str:
    """``rgb8`` of the SDK's ``format.rgb8`` (the enum's name, without importing the SDK)."""
    return str(profile.format()).rsplit(".", 1)[-1].lower()


class RealSenseSource:
    """Frames of a started RealSense ``pipeline`` (``rs.pipeline``; module docstring).

    ``align``: the aligner (default ``rs.align(rs.stream.color)``); ``depth_scale``: metres
    per depth unit (default: the device's, ``first_depth_sensor().get_depth_scale()``);
    ``max_frames``: stop after so many frames (``None``: until interrupted); ``timeout_ms``:
    the longest wait for a frame set."""

    def __init__(
        self,
        pipeline: Any,
        align: Any | None = None,
        depth_scale: float | None = None,
        max_frames: int | None = None,
        timeout_ms: int = 5000,
        frame_id: str = "camera_color_optical_frame",
    ) -> None:
        self.pipeline = pipeline
        if align is None:
            rs = _import_sdk()
            align = rs.align(rs.stream.color)
        self.align = align
        if depth_scale is None:
            device = pipeline.get_active_profile().get_device()
            depth_scale = float(device.first_depth_sensor().get_depth_scale())
        if not depth_scale > 0:
            raise InputError(f"RealSense depth scale {depth_scale}: expected metres per unit > 0")
        self.depth_scale = depth_scale
        self.max_frames, self.timeout_ms, self.frame_id = max_frames, timeout_ms, frame_id
        self.count: int | None = max_frames
        self._intrinsics: tuple[tuple, Intrinsics] | None = None

    def describe(self) -> str:
        return f"RealSense (depth aligned to colour, {1000 * self.depth_scale:g} mm per unit)"

    def intrinsics(self, colour: Any) -> Intrinsics:
        """The colour stream's intrinsics (read once per stream profile)."""
        intr = colour.profile.as_video_stream_profile().intrinsics
        key = (intr.width, intr.height, intr.fx, intr.fy, intr.ppx, intr.ppy)
        if self._intrinsics is None or self._intrinsics[0] != key:
            values = {"fx": intr.fx, "fy": intr.fy, "cx": intr.ppx, "cy": intr.ppy}
            values |= {"width": intr.width, "height": intr.height}
            where = "RealSense colour stream intrinsics"
            found = intrinsics_from_values(
                values, Path("realsense"), FORMATS[1], where, None, where
            )
            self._intrinsics = (key, found)
        return self._intrinsics[1]

    def frame(self, frames: Any, index: int) -> CameraFrame | None:
        """The frame of one frame set, depth aligned to colour; ``None`` if it lacks either."""
        aligned = self.align.process(frames)
        colour, depth = aligned.get_color_frame(), aligned.get_depth_frame()
        if not colour or not depth:
            return None
        name = _format_name(colour.profile)
        if name not in COLOUR_FORMATS:
            raise InputError(
                f"RealSense colour format {name}: expected {', '.join(COLOUR_FORMATS)} "
                "(enable the colour stream as rs.format.rgb8)"
            )
        pixels = np.asanyarray(colour.get_data())
        conversion = COLOUR_FORMATS[name]
        # a copy, never a view of the SDK's buffer: a stream reads frames ahead, and the SDK
        # reuses a frame's memory (from a small pool) once the frame is let go
        rgb = np.array(pixels) if conversion is None else cv2.cvtColor(pixels, conversion)
        rgb = np.ascontiguousarray(rgb)
        raw = np.asanyarray(depth.get_data())
        if raw.dtype != np.uint16 or raw.shape != rgb.shape[:2]:
            raise InputError(
                f"RealSense depth of {raw.dtype} {raw.shape}: expected z16 aligned to the "
                f"{rgb.shape[1]}x{rgb.shape[0]} colour frame"
            )
        metres = raw.astype(np.float32) * np.float32(self.depth_scale)
        camera = image_camera(self.intrinsics(colour), rgb.shape, Path("RealSense colour frame"))
        stamp = int(round(float(colour.get_timestamp()) * 1e6))  # the SDK's milliseconds
        return CameraFrame(
            f"{int(colour.get_frame_number()):06d}", rgb, metres, camera, stamp, self.frame_id
        )

    def __iter__(self) -> Iterator[CameraFrame]:
        emitted = 0
        while self.max_frames is None or emitted < self.max_frames:
            found = self.frame(self.pipeline.wait_for_frames(self.timeout_ms), emitted)
            if found is not None:
                yield found
                emitted += 1

    def stop(self) -> None:
        """Stop the pipeline."""
        self.pipeline.stop()


def open_realsense(
    width: int = 640,
    height: int = 480,
    fps: int = 30,
    serial: str | None = None,
    max_frames: int | None = None,
) -> RealSenseSource:
    """Start a RealSense camera (``serial``: a particular one) streaming colour ``rgb8`` and
    depth ``z16`` at ``width x height`` and ``fps``; its :class:`RealSenseSource`."""
    rs = _import_sdk()
    config = rs.config()
    if serial:
        config.enable_device(serial)
    config.enable_stream(rs.stream.color, width, height, rs.format.rgb8, fps)
    config.enable_stream(rs.stream.depth, width, height, rs.format.z16, fps)
    pipeline = rs.pipeline()
    try:
        pipeline.start(config)
    except RuntimeError as error:
        raise InputError(f"--realsense: cannot start the camera ({error})") from None
    return RealSenseSource(pipeline, rs.align(rs.stream.color), max_frames=max_frames)
