"""A user's frame for prediction: its colour, its depth in metres and, with the camera's
intrinsics, its camera.

Intrinsics come from a file in any format :func:`pegg.inference.files.intrinsics.read_intrinsics`
reads (``fx, fy, cx, cy`` JSON, a 3x3 ``K``, RealSense's, ROS's, Open3D's, GraspNet's
``meta.mat``); a size the file states must be the frame's. The files of a frame and their
units: :mod:`pegg.inference.files.images`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pegg.camera import PinholeCamera
from pegg.inference.errors import IntrinsicsError
from pegg.inference.files.images import ImagePair, read_pair
from pegg.inference.files.intrinsics import Intrinsics, read_intrinsics
from pegg.inference.metric.grasps import check_intrinsics

__all__ = [
    "Frame",
    "Intrinsics",
    "frame_depth_scale",
    "image_camera",
    "read_frame",
    "read_intrinsics",
]

FOCAL_AND_CENTRE = ("fx", "fy", "cx", "cy")


@dataclass(frozen=True)
class Frame:
    """One frame read: ``rgb`` ``(H, W, 3)`` uint8, ``depth`` ``(H, W)`` float32 metres, its
    holes (zero, NaN) kept for the predictor to fill, as the Python API's (either ``None``
    when the network does not use it) and its ``camera`` (``None`` without intrinsics)."""

    pair: ImagePair
    rgb: np.ndarray | None
    depth: np.ndarray | None
    camera: PinholeCamera | None


def image_camera(intrinsics: Intrinsics, shape: tuple[int, ...], image: Path) -> PinholeCamera:
    """The camera of ``image``, of ``shape`` ``(H, W, ...)``: a size the intrinsics state must
    be the image's, the principal point inside it (:func:`pegg.inference.metric.grasps.
    check_intrinsics`); a refusal names the intrinsics file first, then the image."""
    height, width = int(shape[0]), int(shape[1])
    stated = (intrinsics.values.get("height", height), intrinsics.values.get("width", width))
    if tuple(int(v) for v in stated) != (height, width):
        raise IntrinsicsError(
            f"{intrinsics.describe()}: describe a {int(stated[1])}x{int(stated[0])} "
            f"image but {image} is {width}x{height}; give the intrinsics of this resolution"
        )
    values = {k: float(intrinsics.values[k]) for k in FOCAL_AND_CENTRE}
    camera = PinholeCamera(width=width, height=height, **values)
    try:
        return check_intrinsics(camera, (height, width))
    except IntrinsicsError as error:
        where = intrinsics.origin or f"--intrinsics {intrinsics.source}"
        raise IntrinsicsError(f"{where}: {error} ({image})") from None


def frame_depth_scale(depth_scale: float | None, intrinsics: Intrinsics | None) -> float | None:
    """The depth scale of a frame: the user's ``depth_scale``, else the one the intrinsics
    file states (GraspNet's ``factor_depth``); both given and different is an
    :class:`IntrinsicsError`."""
    if intrinsics is None or intrinsics.depth_scale is None:
        return depth_scale
    stated = intrinsics.depth_scale
    if depth_scale is not None and not np.isclose(depth_scale, stated, rtol=1e-6):
        raise IntrinsicsError(
            f"--depth-scale {depth_scale:g} but {intrinsics.describe()} states "
            f"{stated:g} metres per depth unit; give one of them"
        )
    return stated


def read_frame(
    pair: ImagePair, depth_scale: float | None = None, intrinsics: Intrinsics | None = None
) -> Frame:
    """The frame of ``pair`` (``depth_scale``: metres per depth unit, see
    :func:`~pegg.inference.files.images.read_depth_metres`, or the intrinsics file's,
    :func:`frame_depth_scale`), with its camera given ``intrinsics``."""
    rgb, depth = read_pair(pair, frame_depth_scale(depth_scale, intrinsics), fill=False)
    if intrinsics is None:
        return Frame(pair, rgb, depth, None)
    image = depth if depth is not None else rgb
    assert image is not None
    camera = image_camera(intrinsics, image.shape, pair.depth or pair.rgb or Path(pair.name))
    return Frame(pair, rgb, depth, camera)
