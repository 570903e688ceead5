"""What a Jacquard-layout frame's files tell about its scene beyond the grasps: the object mask,
the true depth and the camera that saw it.

A sample ``<n>_<object>`` of the Jacquard layout (real or ``pegg-synth``) may have
``<n>_<object>_mask.png`` (non-zero on the objects) beside its ``_grasps.txt``; its
``_perfect_depth.tiff`` is the true z-depth (metres). A ``pegg-synth`` set's ``camera.json``
gives the intrinsics: the format camera's ``width``, ``height``, ``fx``, ``fy``, ``cx``, ``cy``
and, for a styled set, each scene's own ``fx`` (``scenes[i]``, drawn with the field of view;
``docs/synthetic.md``). These are what the plausibility score (:mod:`pegg.plausibility`) and the
transfer benchmark need.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from pegg.camera import PinholeCamera
from pegg.data.dataset import read_depth, read_rgb
from pegg.data.files import imread_quietly
from pegg.data.jacquard import read_jacquard_grasps
from pegg.data.manifest import CAMERA_FILE
from pegg.errors import DataError

__all__ = [
    "SceneFrame",
    "SceneTruth",
    "mask_path",
    "read_mask",
    "read_scene_frame",
    "read_set_camera",
    "scene_camera",
    "scene_index",
    "scene_truth",
]

_LABEL_SUFFIX = "_grasps.txt"
_SCENE_NAME = re.compile(r"\d+_scene(\d+)")


def _prefix(label_path: Path) -> str:
    name = Path(label_path).name
    if not name.endswith(_LABEL_SUFFIX):
        raise DataError(f"{label_path}: expected a Jacquard label file <n>_<object>{_LABEL_SUFFIX}")
    return name[: -len(_LABEL_SUFFIX)]


def mask_path(label_path: Path | str) -> Path:
    """The object mask beside a Jacquard label file (``<n>_<object>_mask.png``)."""
    label_path = Path(label_path)
    return label_path.with_name(f"{_prefix(label_path)}_mask.png")


def read_mask(path: Path | str) -> np.ndarray:
    """An object mask ``(H, W)`` bool (True on any object); a missing or unreadable file raises
    :class:`~pegg.errors.DataError` naming it."""
    image = imread_quietly(Path(path), cv2.IMREAD_GRAYSCALE)
    if image is None:
        raise DataError(f"{path}: cannot read the object mask; expected a one-channel PNG")
    return image > 0


def scene_index(name: str) -> int | None:
    """Scene number of a ``pegg-synth`` sample name (``0_scene000012`` -> 12), else ``None``."""
    match = _SCENE_NAME.fullmatch(name)
    return int(match.group(1)) if match else None


def read_set_camera(root: Path | str) -> dict[str, Any] | None:
    """A set's ``camera.json`` contents (``None`` when it has none: e.g. the real Jacquard)."""
    path = Path(root) / CAMERA_FILE
    if not path.is_file():
        return None
    try:
        record = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise DataError(f"{path}: cannot read the set's camera ({error})") from None
    if not isinstance(record, dict) or any(k not in record for k in ("width", "height", "fx")):
        raise DataError(f"{path}: expected an object with width, height and fx (pixels)")
    return record


def scene_camera(record: dict[str, Any], index: int | None) -> PinholeCamera:
    """The intrinsics (frame pixels) of scene ``index`` of a set with ``camera.json``
    contents ``record``: the scene's own ``fx`` (square pixels, principal point unchanged) when
    the set records scenes, else the set's camera."""
    width, height = int(record["width"]), int(record["height"])
    fx = float(record["fx"])
    fy = float(record.get("fy", fx))
    scenes = record.get("scenes")
    if scenes is not None and index is not None:
        found = [s for s in scenes if s.get("index") == index]
        if not found:
            raise DataError(f"{CAMERA_FILE}: records no scene {index}")
        fx = fy = float(found[0]["fx"])
    cx = float(record.get("cx", (width - 1) / 2))
    cy = float(record.get("cy", (height - 1) / 2))
    return PinholeCamera(width, height, fx, fy, cx, cy)


@dataclass
class SceneTruth:
    """A frame's object ``mask`` ``(S, S)`` bool, true z-depth ``depth`` ``(S, S)`` metres,
    focal length ``fx`` and intrinsics ``camera`` in the same pixels (``camera``: what the
    plausibility score's depth rules need; ``None`` where unknown)."""

    mask: np.ndarray
    depth: np.ndarray
    fx: float
    camera: PinholeCamera | None = None


def scene_truth(
    label_path: Path | str, record: dict[str, Any] | None, size: int | None = None
) -> SceneTruth | None:
    """The :class:`SceneTruth` of the Jacquard sample of ``label_path`` in a set with
    ``camera.json`` contents ``record``, resized to ``size x size`` (the lineage's whole-image
    resize; the mask by nearest neighbour, ``fx`` scaled alike); ``None`` when the sample has no
    mask or no perfect depth, or the set no camera."""
    label_path = Path(label_path)
    mask_file = mask_path(label_path)
    depth_file = label_path.with_name(f"{_prefix(label_path)}_perfect_depth.tiff")
    if record is None or not mask_file.is_file() or not depth_file.is_file():
        return None
    mask, depth = read_mask(mask_file), read_depth(depth_file)
    if mask.shape != depth.shape:
        raise DataError(
            f"{mask_file} is {mask.shape[::-1]} but {depth_file} is {depth.shape[::-1]}"
        )
    camera = scene_camera(record, scene_index(_prefix(label_path)))
    if size is not None and mask.shape != (size, size):
        camera = _resized_camera(camera, mask.shape, size)
        mask = cv2.resize(mask.astype(np.uint8), (size, size), interpolation=cv2.INTER_NEAREST) > 0
        depth = cv2.resize(depth, (size, size), interpolation=cv2.INTER_NEAREST)
    return SceneTruth(mask, depth, float(camera.fx), camera)


def _resized_camera(camera: PinholeCamera, shape: tuple[int, ...], size: int) -> PinholeCamera:
    """The intrinsics of a frame of ``shape`` (H, W) resized whole to ``size x size``: focal
    lengths scaled by each side's factor, the principal point moved with the pixel centres
    (``(p + 0.5) * factor - 0.5``)."""
    sr, sc = size / shape[0], size / shape[1]
    return PinholeCamera(
        size,
        size,
        camera.fx * sc,
        camera.fy * sr,
        (camera.cx + 0.5) * sc - 0.5,
        (camera.cy + 0.5) * sr - 0.5,
    )


@dataclass
class SceneFrame:
    """One frame of a ``pegg-synth`` Jacquard set as a camera gave it: ``rgb`` ``(H, W, 3)``
    uint8, the sensor's ``depth`` ``(H, W)`` metres (holes 0), its ``camera`` (intrinsics),
    the labelled rectangles ``rects`` ``(N, 4, 2)`` (row, col) px and the :class:`SceneTruth`
    at frame pixels."""

    name: str
    rgb: np.ndarray
    depth: np.ndarray
    camera: PinholeCamera
    rects: np.ndarray
    truth: SceneTruth


def read_scene_frame(label_path: Path | str, record: dict[str, Any]) -> SceneFrame:
    """The :class:`SceneFrame` of the sample of ``label_path`` (its ``_RGB.png``,
    ``_stereo_depth.tiff``: the sensor model's depth, mask and perfect depth) in a set with
    ``camera.json`` contents ``record``."""
    label_path = Path(label_path)
    prefix = _prefix(label_path)
    truth = scene_truth(label_path, record)
    if truth is None:
        raise DataError(f"{label_path}: the scene has no {prefix}_mask.png or perfect depth")
    rgb = read_rgb(label_path.with_name(f"{prefix}_RGB.png"))
    depth = read_depth(label_path.with_name(f"{prefix}_stereo_depth.tiff"))
    camera = scene_camera(record, scene_index(prefix))
    rects = read_jacquard_grasps(label_path)
    return SceneFrame(prefix, rgb, depth, camera, rects, truth)
