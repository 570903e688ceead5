"""The user's own RGB-D images: finding colour / depth pairs, reading them in metres, filling
depth holes.

- Colour: PNG or JPG, any bit depth OpenCV reads, returned as ``(H, W, 3)`` uint8 RGB.
- Depth: a float TIFF (metres), a 16-bit PNG (integer units: give ``depth_scale``, metres per
  unit, e.g. ``0.001`` for millimetres) or an NPY array (float: metres; integers: as PNG).
  ``depth_scale`` multiplies any depth. Holes (zero, negative, NaN, inf) are filled by the
  rule the training loaders use too (:mod:`pegg.data.holes`).
- Pairs in a folder are matched by name: ``NAME.png`` (or ``.jpg``, ``.jpeg``, or
  ``NAME_color`` / ``_colour`` / ``_rgb``, or ``rgb_NAME`` / ``color_NAME``) with
  ``NAME_depth`` or ``depth_NAME`` (``.tiff``, ``.tif``, ``.npy``, ``.png``); a RealSense or
  GraspNet dump ``color.png`` + ``depth.png`` is the frame named after its folder; a folder
  with ``color/`` (or ``colour/``, ``rgb/``) and ``depth/`` sub-folders pairs their files by
  name. Masks (a word ``mask`` in the name: ``workspace_mask.png``, ``NAME_mask.png``) and
  camera metadata (``meta.mat``, ``NAME_meta.mat``, ``meta/NAME.mat``, ``camera_info.yaml``,
  ``intrinsics.json``, ``camera.json``) are never taken for images: they are recorded with
  the frame they belong to (:class:`ImagePair`), a folder's own ones with each of its frames.
  :func:`explicit_pair` pairs a colour image with any depth file. A depth-only network needs
  only the depth files, a colour-only one only the colour files.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from pegg.camera import valid_depth
from pegg.data.files import imread_quietly
from pegg.data.holes import apply_hole_rule, check_hole_rule
from pegg.data.normalise import needs_depth, needs_rgb
from pegg.inference.errors import FrameSizeError, InputError
from pegg.inference.files.limits import check_image_file

__all__ = [
    "COLOUR_SUFFIXES",
    "DEPTH_SUFFIXES",
    "DEPTH_TAG",
    "ImagePair",
    "explicit_pair",
    "apply_depth_holes",
    "fill_depth_holes",
    "find_pairs",
    "is_mask_name",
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
SHARED_MASKS = ("workspace_mask", "mask", "workspace-mask")
"""Masks of every frame of their folder (GraspNet's ``workspace_mask.png``)."""
META_STEMS = ("meta", "camera_info", "intrinsics", "camera", "camera_intrinsics", "camk")
"""Camera metadata beside frames: GraspNet's ``meta.mat``, a ROS ``camera_info.yaml``, ..."""
META_SUFFIXES = (".mat", ".json", ".yaml", ".yml", ".npy")
MAX_METRES = 20.0  # a float depth whose median is larger is not in metres


@dataclass(frozen=True)
class ImagePair:
    """One frame's files: ``name`` (the colour stem), ``rgb`` and ``depth`` paths (either
    ``None`` when the modality does not use it) and, where found beside them, its ``mask``
    (nonzero = workspace) and its camera metadata ``meta`` (an intrinsics file)."""

    name: str
    rgb: Path | None
    depth: Path | None
    mask: Path | None = None
    meta: Path | None = None


def read_colour(path: Path) -> np.ndarray:
    """A colour image ``(H, W, 3)`` uint8 RGB (8- or 16-bit files; grey images are repeated)."""
    check_image_file(path)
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
    check_image_file(path)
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
    if depth_scale is not None and not (math.isfinite(depth_scale) and depth_scale > 0):
        raise InputError(
            f"--depth-scale {depth_scale}: expected a finite number of metres per unit > 0 "
            "(0.001 for millimetres)"
        )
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


def _base(stem: str, tags: tuple[str, ...]) -> str | None:
    """``stem`` without a tag of ``tags`` as its whole, its suffix or its prefix (``depth`` ->
    ``""``, ``a_Depth`` -> ``a``, ``rgb_0001`` -> ``0001``); ``None`` if it carries none."""
    low = stem.lower()
    for tag in tags:
        if low == tag:
            return ""
        if low.endswith("_" + tag):
            return stem[: -len(tag) - 1]
        if low.startswith(tag + "_"):
            return stem[len(tag) + 1 :]
    return None


def is_mask_name(path: Path) -> bool:
    """Whether ``path`` names a mask (a word ``mask``: ``workspace_mask.png``, ``a_mask.png``,
    ``mask_0001.png``), which is never a colour or depth image."""
    return "mask" in re.split(r"[_\-. ]+", path.stem.lower())


def _is_meta_name(path: Path) -> bool:
    if path.suffix.lower() not in META_SUFFIXES:
        return False
    low = path.stem.lower()
    return any(low == m or low.endswith("_" + m) for m in META_STEMS)


def _find(files: dict[str, Path], stems: list[str], suffixes: tuple[str, ...]) -> list[Path]:
    """The files among ``files`` (lower-case name -> path) named a stem with a suffix."""
    names = dict.fromkeys((t + s).lower() for t in stems for s in suffixes)
    return [files[n] for n in names if n in files]


def _partner(folder: Path, stems: list[str], suffixes: tuple[str, ...]) -> Path | None:
    """The one file of ``folder`` named a stem of ``stems`` with a suffix of ``suffixes``
    (any case)."""
    files = {p.name.lower(): p for p in folder.iterdir() if p.is_file()}
    found = sorted(set(_find(files, stems, suffixes)))
    if len(found) > 1:
        raise InputError(
            f"{folder}: {', '.join(p.name for p in found)} are all candidates for one frame; "
            "keep one, or give the pair with --depth"
        )
    return found[0] if found else None


def _is_depth_name(path: Path) -> bool:
    return (
        path.suffix.lower() in DEPTH_SUFFIXES
        and not is_mask_name(path)
        and _base(path.stem, DEPTH_TAGS) is not None
    )


def _tagged(base: str, tag: str) -> list[str]:
    """The stems of a file tagged ``tag`` of frame ``base``: ``base_tag``, ``tag_base``, or
    ``tag`` for the frame named after its folder."""
    return [f"{base}_{tag}", f"{tag}_{base}"] if base else [tag]


def _frame_name(path: Path, base: str) -> str:
    """A frame's name: its files' common stem, or their folder's name for ``color.png``."""
    return base or path.resolve().parent.name or "frame"


def _beside(folder: Path, base: str) -> tuple[Path | None, Path | None]:
    """The mask and the camera metadata of frame ``base`` in ``folder``: its own
    (``base_mask.png``, ``mask_base.png``, ``base_meta.mat``, ``meta/base.mat``), else the
    folder's (``workspace_mask.png``, ``mask.png``; ``meta.mat``, ``camera_info.yaml``,
    ``intrinsics.json``, ``camera.json``)."""
    files = {p.name.lower(): p for p in folder.iterdir() if p.is_file()}
    masks: list[Path] = []
    metas: list[Path] = []
    if base:
        masks = _find(files, [*_tagged(base, "mask"), f"{base}_workspace_mask"], COLOUR_SUFFIXES)
        metas = _find(files, [s for m in META_STEMS for s in _tagged(base, m)], META_SUFFIXES)
        sub = folder / "meta"
        if not metas and sub.is_dir():
            metas = _find({p.name.lower(): p for p in sub.iterdir()}, [base], META_SUFFIXES)
    masks = masks or _find(files, list(SHARED_MASKS), COLOUR_SUFFIXES)
    metas = metas or _find(files, list(META_STEMS), META_SUFFIXES)
    return (masks[0] if masks else None), (metas[0] if metas else None)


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
    base = _base(rgb.stem, COLOUR_TAGS)
    name = _frame_name(rgb, rgb.stem if base is None else base)
    mask, meta = _beside(rgb.parent, rgb.stem if base is None else base)
    return ImagePair(
        name,
        rgb if needs_rgb(modality) else None,
        depth if needs_depth(modality) else None,
        mask,
        meta,
    )


def _not_an_image(path: Path) -> InputError:
    if is_mask_name(path):
        return InputError(
            f"{path}: a mask, not a colour or depth image; give it with --workspace-mask and "
            "the colour image or folder as the input"
        )
    if _is_meta_name(path) or path.suffix.lower() in META_SUFFIXES:
        return InputError(
            f"{path}: camera metadata, not an image; give it with --intrinsics and the colour "
            "image or folder as the input"
        )
    return InputError(
        f"{path}: not a colour image ({', '.join(COLOUR_SUFFIXES)}) or a NAME{DEPTH_TAG} / "
        f"depth_NAME depth file ({', '.join(DEPTH_SUFFIXES)})"
    )


def _pair_of(path: Path, modality: str) -> ImagePair:
    """The pair a colour or depth file belongs to, with the mask and metadata beside it."""
    if is_mask_name(path) or _is_meta_name(path):
        raise _not_an_image(path)
    if _is_depth_name(path):
        base = _base(path.stem, DEPTH_TAGS) or ""
        stems = [s for t in COLOUR_TAGS for s in _tagged(base, t)] + ([base] if base else [])
        rgb = _partner(path.parent, stems, COLOUR_SUFFIXES) if needs_rgb(modality) else None
        depth: Path | None = path
        colour = _tagged(base, "color")
        wanted = f"{' or '.join(c + '.png' for c in colour)} (or .jpg, or {base or 'rgb'}.png)"
    elif path.suffix.lower() in COLOUR_SUFFIXES:
        untagged = _base(path.stem, COLOUR_TAGS)
        base, rgb = path.stem if untagged is None else untagged, path
        stems = _tagged(base, "depth")
        if untagged is not None and untagged != "":
            stems.append(f"{path.stem}_depth")
        depth = _partner(path.parent, stems, DEPTH_SUFFIXES) if needs_depth(modality) else None
        wanted = f"{stems[0]}.tiff/.npy/.png"
    else:
        raise _not_an_image(path)
    if needs_rgb(modality) and rgb is None:
        raise InputError(
            f"{path}: no colour image {wanted} beside it (modality {modality}); rename the "
            "colour image so, or give COLOUR --depth DEPTH"
        )
    if needs_depth(modality) and depth is None:
        raise InputError(
            f"{path}: no depth file {wanted} beside it (modality {modality}); rename the depth "
            "file so, or give it with --depth FILE"
        )
    mask, meta = _beside(path.parent, base)
    return ImagePair(
        _frame_name(path, base),
        rgb if needs_rgb(modality) else None,
        depth if needs_depth(modality) else None,
        mask,
        meta,
    )


def _leads(path: Path, modality: str) -> bool:
    """Whether ``path`` names a frame in a folder: its colour image, or for a depth-only
    network its depth file; masks and metadata never do."""
    if is_mask_name(path):
        return False
    if needs_rgb(modality):
        return path.suffix.lower() in COLOUR_SUFFIXES and not _is_depth_name(path)
    return _is_depth_name(path)


def _sub_folder(folder: Path, names: tuple[str, ...]) -> Path | None:
    found = [p for p in folder.iterdir() if p.is_dir() and p.name.lower() in names]
    return found[0] if len(found) == 1 else None


def _sub_folder_pairs(folder: Path, modality: str) -> list[ImagePair] | None:
    """The frames of ``folder/color`` (or ``colour``, ``rgb``) and ``folder/depth`` paired by
    stem (``color/0001.png`` with ``depth/0001.png``), with ``meta/0001.mat`` and the folder's
    mask; ``None`` without such sub-folders."""
    colour_dir, depth_dir = _sub_folder(folder, COLOUR_TAGS), _sub_folder(folder, DEPTH_TAGS)
    if depth_dir is None or (colour_dir is None and needs_rgb(modality)):
        return None
    depths = {p.stem: p for p in sorted(depth_dir.iterdir()) if p.suffix.lower() in DEPTH_SUFFIXES}
    colours = {}
    if colour_dir is not None:
        colours = {
            p.stem: p for p in sorted(colour_dir.iterdir()) if p.suffix.lower() in COLOUR_SUFFIXES
        }
    lead = colours if needs_rgb(modality) else depths
    pairs = []
    for stem in sorted(lead):
        if needs_depth(modality) and stem not in depths:
            raise InputError(
                f"{lead[stem]}: no depth file {depth_dir / stem}.tiff/.npy/.png; sub-folders "
                f"{colour_dir.name if colour_dir else 'color'}/ and {depth_dir.name}/ pair files "
                "by name"
            )
        if needs_rgb(modality) and stem not in colours:
            raise InputError(f"{lead[stem]}: no colour image {stem}.png in {colour_dir}")
        mask, meta = _beside(folder, stem)
        pairs.append(
            ImagePair(
                stem,
                colours.get(stem) if needs_rgb(modality) else None,
                depths.get(stem) if needs_depth(modality) else None,
                mask,
                meta,
            )
        )
    return pairs


def _no_frames(folder: Path, modality: str) -> InputError:
    files = sorted(p.name for p in folder.iterdir())
    seen = ", ".join(files[:6]) + (" ..." if len(files) > 6 else "") if files else "nothing"
    want = "depth files" if not needs_rgb(modality) else "colour images"
    return InputError(
        f"{folder}: no {want} for modality {modality} in this folder (it holds {seen}); name "
        "frames NAME.png + NAME_depth.png, color.png + depth.png or rgb_N.png + depth_N.png, "
        "or put them in color/ and depth/ sub-folders"
    )


def find_pairs(inputs: list[Path], modality: str) -> list[ImagePair]:
    """The frames of ``inputs`` (files or folders; see the module docstring), sorted by name
    within each folder; each frame once."""
    pairs: dict[tuple, ImagePair] = {}
    for item in inputs:
        if item.is_dir():
            files = sorted(p for p in item.iterdir() if p.is_file())
            lead = [p for p in files if _leads(p, modality)]
            if lead:
                found = [_pair_of(p, modality) for p in lead]
            else:
                sub = _sub_folder_pairs(item, modality)
                if not sub:
                    raise _no_frames(item, modality)
                found = sub
        elif item.is_file():
            found = [_pair_of(item, modality)]
        else:
            raise InputError(f"{item}: no such file or folder")
        for pair in found:
            pairs.setdefault((pair.rgb, pair.depth), pair)
    return list(pairs.values())
