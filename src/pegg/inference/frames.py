"""A user's frame for prediction: its colour, its depth in metres and, with the camera's
intrinsics, its camera.

Intrinsics come from a JSON file with ``fx``, ``fy``, ``cx``, ``cy`` in pixels of the images
(e.g. the synthetic data's ``camera.json``) and, optionally, the image ``width`` and ``height``,
which must then be the frame's. The files of a frame and their units: :mod:`pegg.inference.images`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pegg.camera import PinholeCamera
from pegg.inference.errors import InputError
from pegg.inference.images import ImagePair, read_pair

__all__ = ["Frame", "Intrinsics", "image_camera", "read_frame", "read_intrinsics"]

FOCAL_AND_CENTRE = ("fx", "fy", "cx", "cy")


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics read from ``source``: ``values`` holds ``fx``, ``fy``, ``cx``, ``cy``
    (pixels) and, where the file states them, ``width`` and ``height``."""

    values: dict[str, float]
    source: Path


@dataclass(frozen=True)
class Frame:
    """One frame read: ``rgb`` ``(H, W, 3)`` uint8, ``depth`` ``(H, W)`` float32 metres, its
    holes (zero, NaN) kept for the predictor to fill, as the Python API's (either ``None``
    when the network does not use it) and its ``camera`` (``None`` without intrinsics)."""

    pair: ImagePair
    rgb: np.ndarray | None
    depth: np.ndarray | None
    camera: PinholeCamera | None


def read_intrinsics(path: Path) -> Intrinsics:
    """The intrinsics in the JSON file ``path`` (other keys are ignored); a file that is not
    JSON or lacks a number is an :class:`InputError` naming it."""
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise InputError(f"--intrinsics {path}: not a readable JSON file ({error})") from error
    if not isinstance(data, dict):
        raise InputError(f"--intrinsics {path}: expected a JSON object with fx, fy, cx, cy")
    missing = [k for k in FOCAL_AND_CENTRE if not isinstance(data.get(k), (int, float))]
    if missing:
        raise InputError(
            f"--intrinsics {path}: needs numbers fx, fy, cx, cy (pixels); missing "
            f"{', '.join(missing)}"
        )
    values = {k: data[k] for k in (*FOCAL_AND_CENTRE, "width", "height") if k in data}
    return Intrinsics(values, path)


def image_camera(intrinsics: Intrinsics, shape: tuple[int, ...], image: Path) -> PinholeCamera:
    """The camera of ``image``, of ``shape`` ``(H, W, ...)``; a size the intrinsics state must
    be the image's."""
    height, width = int(shape[0]), int(shape[1])
    stated = (intrinsics.values.get("height", height), intrinsics.values.get("width", width))
    if tuple(int(v) for v in stated) != (height, width):
        raise InputError(
            f"{image}: image is {width}x{height} but --intrinsics {intrinsics.source} describe "
            f"{int(stated[1])}x{int(stated[0])}"
        )
    values = {k: float(intrinsics.values[k]) for k in FOCAL_AND_CENTRE}
    return PinholeCamera(width=width, height=height, **values)


def read_frame(
    pair: ImagePair, depth_scale: float | None = None, intrinsics: Intrinsics | None = None
) -> Frame:
    """The frame of ``pair`` (``depth_scale``: metres per depth unit, see
    :func:`~pegg.inference.images.read_depth_metres`), with its camera given ``intrinsics``."""
    rgb, depth = read_pair(pair, depth_scale, fill=False)
    if intrinsics is None:
        return Frame(pair, rgb, depth, None)
    image = depth if depth is not None else rgb
    assert image is not None
    camera = image_camera(intrinsics, image.shape, pair.depth or pair.rgb or Path(pair.name))
    return Frame(pair, rgb, depth, camera)
