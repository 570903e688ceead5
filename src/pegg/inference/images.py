"""The user's own RGB-D images: finding colour / depth pairs, reading them in metres, filling
depth holes.

- Colour: PNG or JPG, any bit depth OpenCV reads, returned as ``(H, W, 3)`` uint8 RGB.
- Depth: a float TIFF (metres), a 16-bit PNG (integer units: give ``depth_scale``, metres per
  unit, e.g. ``0.001`` for millimetres) or an NPY array (float: metres; integers: as PNG).
  ``depth_scale`` multiplies any depth. Holes (zero, negative, NaN, inf) are filled by the
  rule the training loaders use too (:mod:`pegg.data.holes`).
- Pairs in a folder are matched by name: ``NAME.png`` (or ``.jpg``, ``.jpeg``, or
  ``NAME_color`` / ``_colour`` / ``_rgb`` with those suffixes) with ``NAME_depth.tiff`` (or
  ``.tif``, ``.npy``, ``.png``); a RealSense-style dump ``color.png`` + ``depth.png`` is the
  frame named after its folder. :func:`explicit_pair` pairs a colour image with any depth file.
  A depth-only network needs only the depth files, a colour-only one only the colour files.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from pegg.camera import valid_depth
from pegg.data.files import imread_quietly
from pegg.data.holes import apply_hole_rule, check_hole_rule
from pegg.data.normalise import needs_depth, needs_rgb
from pegg.inference.errors import FrameSizeError, InputError

__all__ = [
    "COLOUR_SUFFIXES",
    "DEPTH_SUFFIXES",
    "DEPTH_TAG",
    "ImagePair",
    "explicit_pair",
    "apply_depth_holes",
    "fill_depth_holes",
    "find_pairs",
    "read_colour",
    "read_depth_metres",
    "read_pair",
]

COLOUR_SUFFIXES = (".png", ".jpg", ".jpeg")
DEPTH_SUFFIXES = (".tiff", ".tif", ".npy", ".png")
DEPTH_TAG = "_depth"
DEPTH_TAGS = ("depth",)
"""Names of depth files: ``depth.*`` or ``NAME_depth.*`` (any case)."""
COLOUR_TAGS = ("color", "colour", "rgb")
"""Tags a colour image's name may carry: ``color.png``, ``NAME_rgb.png`` (any case)."""
MAX_METRES = 20.0  # a float depth whose median is larger is not in metres


@dataclass(frozen=True)
class ImagePair:
    """One frame's files: ``name`` (the colour stem), ``rgb`` and ``depth`` paths (either
    ``None`` when the modality does not use it)."""

    name: str
    rgb: Path | None
    depth: Path | None


def read_colour(path: Path) -> np.ndarray:
    """A colour image ``(H, W, 3)`` uint8 RGB (8- or 16-bit files; grey images are repeated)."""
    image = imread_quietly(path, cv2.IMREAD_UNCHANGED)
    if image is None:
        state = "is missing" if not path.exists() else "is corrupt or not an image"
        raise InputError(f"{path}: cannot read the colour image (the file {state})")
    if image.dtype == np.uint16:
        image = (image // 257).astype(np.uint8)
    if image.dtype != np.uint8:
        raise InputError(f"{path}: colour image of type {image.dtype}; expected 8 or 16 bits")
    if image.ndim == 2:
        image = np.repeat(image[..., None], 3, axis=2)
    if image.shape[2] == 4:
        image = image[..., :3]
    return np.ascontiguousarray(cv2.cvtColor(image, cv2.COLOR_BGR2RGB))


def _read_depth_raw(path: Path) -> np.ndarray:
    if path.suffix.lower() == ".npy":
        try:
            depth = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as error:
            raise InputError(f"{path}: cannot read the depth array ({error})") from error
    else:
        depth = imread_quietly(path, cv2.IMREAD_UNCHANGED)
        if depth is None:
            state = "is missing" if not path.exists() else "is corrupt or not an image"
            raise InputError(f"{path}: cannot read the depth image (the file {state})")
    if depth.ndim == 3 and depth.shape[2] == 1:
        depth = depth[..., 0]
    if depth.ndim != 2:
        raise InputError(f"{path}: depth of shape {depth.shape}; expected one channel (H, W)")
    return depth


def apply_depth_holes(depth: np.ndarray, rule: str, path: Path | str = "depth") -> np.ndarray:
    """``depth`` (metres) with its holes (zero, negative, NaN, inf) treated by a network's
    ``rule`` (inpainted or zeroed: :func:`pegg.data.holes.apply_hole_rule`, as training does);
    :class:`InputError` naming ``path`` when no pixel is valid."""
    check_hole_rule(rule)
    try:
        return apply_hole_rule(depth, rule)
    except ValueError:
        raise InputError(f"{path}: the depth image has no valid (positive) pixel") from None


def fill_depth_holes(depth: np.ndarray, path: Path | str = "depth") -> np.ndarray:
    """``depth`` (metres) with its holes inpainted (:func:`apply_depth_holes`, rule ``fill``)."""
    return apply_depth_holes(depth, "fill", path)


def read_depth_metres(
    path: Path, depth_scale: float | None = None, fill: bool = True
) -> np.ndarray:
    """Depth ``(H, W)`` float32 metres of a TIFF, PNG or NPY file, holes filled (module
    docstring; ``fill=False``: holes kept, for a predictor that fills them itself); integer
    files need ``depth_scale`` (metres per unit)."""
    raw = _read_depth_raw(path)
    if depth_scale is not None and not depth_scale > 0:
        raise InputError(f"--depth-scale {depth_scale}: expected metres per unit > 0")
    if np.issubdtype(raw.dtype, np.integer) or raw.dtype == np.bool_:
        if depth_scale is None:
            raise InputError(
                f"{path}: integer depth ({raw.dtype}) in unknown units; give --depth-scale in "
                "metres per unit (0.001 for millimetres)"
            )
    elif not np.issubdtype(raw.dtype, np.floating):
        raise InputError(f"{path}: depth of type {raw.dtype}; expected float metres or integers")
    depth = raw.astype(np.float32) * np.float32(depth_scale or 1.0)
    valid = depth[valid_depth(depth)]
    if valid.size and float(np.median(valid)) > MAX_METRES:
        median = float(np.median(valid))
        given = "" if depth_scale is None else f" with --depth-scale {depth_scale:g}"
        raise InputError(
            f"{path}: median depth {median:.4g}{given} is not plausible in metres (more than "
            f"{MAX_METRES:g}); give --depth-scale in metres per unit (0.001 for millimetres)"
        )
    if not valid.size:
        raise InputError(f"{path}: the depth image has no valid (positive) pixel")
    return fill_depth_holes(depth, path) if fill else depth


def check_frame_size(
    rgb: np.ndarray | None,
    depth: np.ndarray | None,
    depth_name: str = "depth",
    colour_name: str = "the colour image",
) -> None:
    """The one check of a frame's two images: refuse (:class:`FrameSizeError`, naming
    ``depth_name`` and ``colour_name``) a depth image of another size than the colour image."""
    if rgb is not None and depth is not None and rgb.shape[:2] != depth.shape[:2]:
        raise FrameSizeError(
            f"{depth_name}: depth is {depth.shape[1]}x{depth.shape[0]} but {colour_name} is "
            f"{rgb.shape[1]}x{rgb.shape[0]}; they must be registered images of one camera"
        )


def read_pair(
    pair: ImagePair, depth_scale: float | None = None, fill: bool = True
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """``(rgb, depth)`` of a pair (module docstring; ``fill``: see :func:`read_depth_metres`);
    sizes must agree."""
    rgb = read_colour(pair.rgb) if pair.rgb is not None else None
    depth = read_depth_metres(pair.depth, depth_scale, fill) if pair.depth is not None else None
    colour = pair.rgb.name if pair.rgb is not None else "the colour image"
    check_frame_size(rgb, depth, str(pair.depth), colour)
    return rgb, depth


def _untagged(stem: str, tags: tuple[str, ...]) -> str | None:
    """``stem`` without a trailing tag (``depth`` -> ``""``, ``a_Depth`` -> ``a``); ``None``
    if it carries none of ``tags``."""
    low = stem.lower()
    for tag in tags:
        if low == tag:
            return ""
        if low.endswith("_" + tag):
            return stem[: -len(tag) - 1]
    return None


def _partner(folder: Path, stems: list[str], suffixes: tuple[str, ...]) -> Path | None:
    """The one file of ``folder`` named a stem of ``stems`` with a suffix of ``suffixes``
    (any case)."""
    names = {(t + s).lower() for t in stems for s in suffixes}
    found = sorted(p for p in folder.iterdir() if p.name.lower() in names and p.is_file())
    if len(found) > 1:
        raise InputError(f"{folder}: {', '.join(p.name for p in found)} are all candidates")
    return found[0] if found else None


def _is_depth_name(path: Path) -> bool:
    return path.suffix.lower() in DEPTH_SUFFIXES and _untagged(path.stem, DEPTH_TAGS) is not None


def _tagged(base: str, tag: str) -> str:
    return f"{base}_{tag}" if base else tag


def _frame_name(path: Path, base: str) -> str:
    """A frame's name: its files' common stem, or their folder's name for ``color.png``."""
    return base or path.resolve().parent.name or "frame"


def explicit_pair(rgb: Path, depth: Path, modality: str) -> ImagePair:
    """The frame of colour image ``rgb`` and depth file ``depth`` (``--depth``), whatever
    their names; named after the colour image (without a colour tag)."""
    for path, kind in ((rgb, "colour image"), (depth, "depth file")):
        if not path.is_file():
            raise InputError(f"{path}: no such {kind}")
    if rgb.suffix.lower() not in COLOUR_SUFFIXES:
        raise InputError(f"{rgb}: not a colour image ({', '.join(COLOUR_SUFFIXES)})")
    if depth.suffix.lower() not in DEPTH_SUFFIXES:
        raise InputError(f"--depth {depth}: not a depth file ({', '.join(DEPTH_SUFFIXES)})")
    base = _untagged(rgb.stem, COLOUR_TAGS)
    name = _frame_name(rgb, rgb.stem if base is None else base)
    return ImagePair(
        name, rgb if needs_rgb(modality) else None, depth if needs_depth(modality) else None
    )


def _pair_of(path: Path, modality: str) -> ImagePair:
    """The pair a colour or depth file belongs to."""
    if _is_depth_name(path):
        base = _untagged(path.stem, DEPTH_TAGS) or ""
        stems = [_tagged(base, t) for t in COLOUR_TAGS] + ([base] if base else [])
        rgb = _partner(path.parent, stems, COLOUR_SUFFIXES) if needs_rgb(modality) else None
        depth: Path | None = path
        wanted = f"{_tagged(base, 'color')}.png or {base or 'color'}.jpg"
    elif path.suffix.lower() in COLOUR_SUFFIXES:
        untagged = _untagged(path.stem, COLOUR_TAGS)
        base, rgb = path.stem if untagged is None else untagged, path
        depth = (
            _partner(path.parent, [_tagged(base, "depth")], DEPTH_SUFFIXES)
            if needs_depth(modality)
            else None
        )
        wanted = f"{_tagged(base, 'depth')}.tiff/.npy/.png"
    else:
        raise InputError(
            f"{path}: not a colour image ({', '.join(COLOUR_SUFFIXES)}) or a NAME{DEPTH_TAG} "
            f"depth file ({', '.join(DEPTH_SUFFIXES)})"
        )
    if needs_rgb(modality) and rgb is None:
        raise InputError(f"{path}: no colour image {wanted} beside it (modality {modality})")
    if needs_depth(modality) and depth is None:
        raise InputError(
            f"{path}: no depth file {wanted} beside it (modality {modality}); or name it "
            "with --depth"
        )
    return ImagePair(
        _frame_name(path, base),
        rgb if needs_rgb(modality) else None,
        depth if needs_depth(modality) else None,
    )


def _leads(path: Path, modality: str) -> bool:
    """Whether ``path`` names a frame in a folder: its colour image, or for a depth-only
    network its depth file."""
    if needs_rgb(modality):
        return path.suffix.lower() in COLOUR_SUFFIXES and not _is_depth_name(path)
    return _is_depth_name(path)


def find_pairs(inputs: list[Path], modality: str) -> list[ImagePair]:
    """The frames of ``inputs`` (files or folders; see the module docstring), sorted by name
    within each folder; each frame once."""
    pairs: dict[tuple, ImagePair] = {}
    for item in inputs:
        if item.is_dir():
            files = sorted(p for p in item.iterdir() if p.is_file())
            lead = [p for p in files if _leads(p, modality)]
            if not lead:
                raise InputError(f"{item}: no images for modality {modality} in this folder")
            found = [_pair_of(p, modality) for p in lead]
        elif item.is_file():
            found = [_pair_of(item, modality)]
        else:
            raise InputError(f"{item}: no such file or folder")
        for pair in found:
            pairs.setdefault((pair.rgb, pair.depth), pair)
    return list(pairs.values())
