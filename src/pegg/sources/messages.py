"""ROS image messages to numpy and back, without ROS: ``sensor_msgs/Image`` (``rgb8``,
``bgr8``, ``rgba8``, ``bgra8``, ``mono8``, ``16UC1`` / ``mono16`` depth in millimetres,
``32FC1`` depth in metres), ``sensor_msgs/CompressedImage`` (PNG or JPEG colour;
``compressedDepth`` PNG depth as ``compressed_depth_image_transport`` writes it) and
``CameraInfo`` (:func:`pegg.inference.files.intrinsics.intrinsics_from_message`).

Messages are read by their fields alone, so ``rosbags``' message classes and ``rclpy``'s
serve alike. Depth conventions are ROS's (REP 118): integer depth in millimetres, float depth
in metres; a ``depth_scale`` (metres per unit) replaces the millimetre for integer depth.
"""

from __future__ import annotations

import struct
import sys
from typing import Any

import cv2
import numpy as np

from pegg.inference.errors import InputError
from pegg.inference.files.limits import check_frame_pixels

__all__ = [
    "COLOUR_ENCODINGS",
    "DEPTH_ENCODINGS",
    "colour_rgb",
    "depth_metres",
    "image_fields",
    "stamp_ns",
]

#: Image encodings read as colour: (dtype, channels, OpenCV conversion to RGB or None).
COLOUR_ENCODINGS: dict[str, tuple[Any, int, int | None]] = {
    "rgb8": (np.uint8, 3, None),
    "bgr8": (np.uint8, 3, cv2.COLOR_BGR2RGB),
    "rgba8": (np.uint8, 4, cv2.COLOR_RGBA2RGB),
    "bgra8": (np.uint8, 4, cv2.COLOR_BGRA2RGB),
    "mono8": (np.uint8, 1, cv2.COLOR_GRAY2RGB),
    "8uc1": (np.uint8, 1, cv2.COLOR_GRAY2RGB),
}
#: Image encodings read as depth: (dtype, metres per unit by ROS's convention).
DEPTH_ENCODINGS: dict[str, tuple[Any, float]] = {
    "16uc1": (np.uint16, 0.001),
    "mono16": (np.uint16, 0.001),
    "32fc1": (np.float32, 1.0),
}
MILLIMETRE = 0.001


def stamp_ns(message: Any) -> int:
    """The header stamp of ``message`` in nanoseconds."""
    stamp = message.header.stamp
    seconds = getattr(stamp, "sec", None)
    if seconds is None:  # rospy-style Time
        seconds = stamp.secs
    nanoseconds = getattr(stamp, "nanosec", None)
    if nanoseconds is None:
        nanoseconds = stamp.nsecs
    return int(seconds) * 10**9 + int(nanoseconds)


def _pixels(message: Any, dtype: Any, channels: int, where: str) -> np.ndarray:
    """The ``(H, W[, C])`` array of a ``sensor_msgs/Image`` (row padding dropped, byte order
    made native)."""
    height, width, step = int(message.height), int(message.width), int(message.step)
    check_frame_pixels(height, width, where)
    itemsize = np.dtype(dtype).itemsize
    row_bytes = width * channels * itemsize
    data = np.frombuffer(memoryview(message.data), dtype=np.uint8)
    if height < 1 or width < 1 or step < row_bytes or data.size < height * step:
        raise InputError(
            f"{where}: image of {width}x{height}, step {step} holds {data.size} bytes; "
            f"expected {height} rows of at least {row_bytes} bytes"
        )
    rows = data[: height * step].reshape(height, step)[:, :row_bytes]
    order = ">" if message.is_bigendian else "<"
    array = np.ascontiguousarray(rows).view(np.dtype(dtype).newbyteorder(order))
    array = array.reshape(height, width, channels) if channels > 1 else array.reshape(height, width)
    native = "<" if sys.byteorder == "little" else ">"
    return array.astype(np.dtype(dtype).newbyteorder(native), copy=order != native)


def _is_compressed(message: Any) -> bool:
    return hasattr(message, "format") and not hasattr(message, "encoding")


def colour_rgb(message: Any, where: str = "colour image") -> np.ndarray:
    """``(H, W, 3)`` uint8 RGB of a colour ``Image`` or ``CompressedImage``."""
    if _is_compressed(message):
        data = np.frombuffer(memoryview(message.data), dtype=np.uint8)
        image = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
        if image is None:
            raise InputError(f"{where}: cannot decode the {message.format!r} compressed image")
        return np.ascontiguousarray(cv2.cvtColor(image, cv2.COLOR_BGR2RGB))
    encoding = str(message.encoding).lower()
    if encoding not in COLOUR_ENCODINGS:
        raise InputError(
            f"{where}: encoding {message.encoding!r} is not a colour image "
            f"({', '.join(COLOUR_ENCODINGS)}); is this the depth topic?"
        )
    dtype, channels, conversion = COLOUR_ENCODINGS[encoding]
    pixels = _pixels(message, dtype, channels, where)
    return np.ascontiguousarray(pixels if conversion is None else cv2.cvtColor(pixels, conversion))


def _compressed_depth(message: Any, depth_scale: float | None, where: str) -> np.ndarray:
    """Depth of ``compressed_depth_image_transport``'s message: a 12-byte header (format,
    two quantisation parameters), then a PNG of 16-bit millimetres or of quantised inverse
    depth (``32FC1``: ``depth = a / (value - b)``)."""
    data = np.frombuffer(memoryview(message.data), dtype=np.uint8)
    image = cv2.imdecode(data[12:], cv2.IMREAD_UNCHANGED) if data.size > 12 else None
    if image is None or image.dtype != np.uint16:
        raise InputError(f"{where}: cannot decode the {message.format!r} compressed depth")
    if "32fc1" in str(message.format).lower():
        _, quant_a, quant_b = struct.unpack("<iff", bytes(data[:12]))
        value = image.astype(np.float32)
        with np.errstate(divide="ignore"):
            depth = np.where(value > 0, quant_a / (value - quant_b), 0.0)
        return depth.astype(np.float32)
    return np.multiply(image, np.float32(depth_scale or MILLIMETRE), dtype=np.float32)


def depth_metres(
    message: Any, depth_scale: float | None = None, where: str = "depth image"
) -> np.ndarray:
    """``(H, W)`` float32 z-depth in metres of a depth ``Image`` or ``CompressedImage``
    (module docstring: integer depth in millimetres unless ``depth_scale``; float in metres)."""
    if depth_scale is not None and not depth_scale > 0:
        raise InputError(f"--depth-scale {depth_scale}: expected metres per unit > 0")
    if _is_compressed(message):
        if "compresseddepth" not in str(message.format).lower():
            raise InputError(
                f"{where}: format {message.format!r} is not compressedDepth; a depth topic "
                "must be raw (16UC1, 32FC1) or compressedDepth"
            )
        return _compressed_depth(message, depth_scale, where)
    encoding = str(message.encoding).lower()
    if encoding not in DEPTH_ENCODINGS:
        raise InputError(
            f"{where}: encoding {message.encoding!r} is not depth (16UC1 millimetres, "
            "32FC1 metres); is this the colour topic?"
        )
    dtype, unit = DEPTH_ENCODINGS[encoding]
    pixels = _pixels(message, dtype, 1, where)
    if np.issubdtype(dtype, np.integer):  # converted and scaled in one pass
        return np.multiply(pixels, np.float32(depth_scale or unit), dtype=np.float32)
    return pixels.astype(np.float32)


def image_fields(rgb: np.ndarray) -> dict[str, Any]:
    """The fields of an ``rgb8`` ``sensor_msgs/Image`` of ``rgb`` ``(H, W, 3)`` uint8 (all but
    the header): for publishing a picture."""
    rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
    height, width = rgb.shape[:2]
    return {
        "height": height,
        "width": width,
        "encoding": "rgb8",
        "is_bigendian": 0,
        "step": width * 3,
        "data": rgb.reshape(-1),
    }
