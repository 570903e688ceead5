"""The Jacquard dataset (``docs/protocol.md`` sections 2.2 and 4).

Layout: ``ROOT/<part>/<object>/<n>_<object>_{RGB.png, perfect_depth.tiff, stereo_depth.tiff,
grasps.txt}``. A grasp line ``x;y;theta;w;h`` is the centre column and row, the angle in degrees
with Jacquard's flipped axis (image angle ``= -theta * pi / 180``), the opening ``w`` and the jaw
size ``h`` (pixels). The whole image is resized to ``S x S`` and the rectangles scaled by
``S / size``, with ``size`` read from the image (1024 in the real dataset; images must be square).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pegg.data.dataset import (
    GraspDataset,
    GraspSample,
    View,
    check_fits,
    png_size,
    read_depth,
    read_network_depth,
    read_rgb,
    resize_square,
)
from pegg.data.files import read_text
from pegg.data.holes import check_hole_rule
from pegg.data.manifest import check_complete
from pegg.data.modalities import DEPTH_KINDS
from pegg.data.normalise import needs_depth, needs_rgb
from pegg.errors import ConfigError, DataError
from pegg.geometry import grasps_to_rectangles, scale_rectangles

__all__ = [
    "DEPTH_KINDS",
    "check_depth_kind",
    "JACQUARD_LAYOUT",
    "JacquardDataset",
    "JacquardSample",
    "find_jacquard_samples",
    "first_jacquard_sample",
    "format_jacquard_grasps",
    "image_side",
    "labelled_image_side",
    "jacquard_label_files",
    "read_jacquard_grasps",
    "two_decimals",
]


JACQUARD_LAYOUT = """\
  ROOT/
    <part>/                          e.g. Jacquard_Dataset_0
      <object>/                      e.g. 1a1ec1cfe633adcdebbf11b1629979ea
        0_<object>_RGB.png           colour image, square (1024x1024)
        0_<object>_perfect_depth.tiff
        0_<object>_stereo_depth.tiff
        0_<object>_grasps.txt        one grasp a line: x;y;theta;w;h
        1_<object>_..."""

_SUFFIX = "_grasps.txt"

log = logging.getLogger(__name__)


def read_jacquard_grasps(path: Path | str, scale: float = 1.0) -> np.ndarray:
    """Rectangles ``(N, 4, 2)`` float64 (row, col) px from a ``_grasps.txt`` file.

    Line ``x;y;theta;w;h`` -> centre ``(y, x)``, angle ``-theta`` degrees in radians, opening
    ``w``, jaw size ``h``; ``scale`` multiplies coordinates and sizes. Blank lines are ignored;
    grasps with a non-finite value are dropped with a warning naming the file and the count; a
    malformed line raises :class:`~pegg.errors.DataError` naming the file and line.
    """
    path = Path(path)
    rows = []
    for number, line in enumerate(read_text(path).splitlines(), start=1):
        if not line.strip():
            continue
        try:
            values = [float(v) for v in line.split(";")]
            if len(values) != 5:
                raise ValueError
        except ValueError:
            raise DataError(
                f"{path} line {number}: expected 5 numbers 'x;y;theta;w;h' (centre column, "
                f"centre row, angle in degrees, opening, jaw size), got {line!r}"
            ) from None
        rows.append(values)
    grasps = np.asarray(rows, dtype=np.float64).reshape(-1, 5)
    finite = np.isfinite(grasps).all(axis=1)
    if not finite.all():
        log.warning(
            "%s: dropped %d of %d grasps with a non-finite value",
            path,
            (~finite).sum(),
            len(grasps),
        )
    grasps = grasps[finite]
    x, y, theta, opening, jaw = grasps.T
    rects = grasps_to_rectangles(np.stack([y, x], axis=1), -theta * math.pi / 180, opening, jaw)
    return scale_rectangles(rects, scale)


def two_decimals(value: float) -> str:
    """``12.50``: how Jacquard's own files and its submission files write a number."""
    return f"{value:.2f}"


def format_jacquard_grasps(
    centres: np.ndarray,
    angles: np.ndarray,
    openings: np.ndarray,
    jaws: np.ndarray,
    scale: float = 1.0,
    number: Callable[[float], str] = two_decimals,
) -> list[str]:
    """Grasp lines ``x;y;theta;w;h``, the inverse of :func:`read_jacquard_grasps`: the one
    formatter of the line format.

    ``centres`` ``(N, 2)`` (row, col) px, ``angles`` rad, ``openings`` and ``jaws`` px of an
    image resized by ``1 / scale``: coordinates and sizes are multiplied by ``scale`` (back to
    the original image's pixels) and the angle is written in Jacquard's degrees (``-angle``).
    ``number`` writes each field (default :func:`two_decimals`).
    """
    centres = np.asarray(centres, dtype=np.float64).reshape(-1, 2) * scale
    degrees = -np.degrees(np.asarray(angles, dtype=np.float64)).reshape(-1)
    sizes = np.stack([np.asarray(openings), np.asarray(jaws)], axis=1).astype(np.float64) * scale
    return [
        ";".join(number(float(v)) for v in (col, row, theta, opening, jaw))
        for (row, col), theta, (opening, jaw) in zip(centres, degrees, sizes, strict=True)
    ]


@dataclass
class JacquardSample(GraspSample):
    """A Jacquard sample: colour image and the selected depth image."""

    rgb_path: Path
    depth_path: Path


def _missing_root(root: Path, problem: str) -> DataError:
    return DataError(
        f"Jacquard dataset root {root} {problem}; expected {root}/<part>/<object>/"
        "<n>_<object>_{RGB.png, perfect_depth.tiff, stereo_depth.tiff, grasps.txt} "
        "(see docs/datasets.md, 'The datasets')"
    )


def check_depth_kind(depth: str) -> str:
    if depth not in DEPTH_KINDS:
        raise ConfigError(f"unknown depth {depth!r}; expected one of: {', '.join(DEPTH_KINDS)}")
    return depth


def _label_files(root: Path) -> list[Path]:
    if not root.is_dir():
        raise _missing_root(root, "does not exist or is not a folder")
    check_complete(root)
    labels = sorted(root.glob(f"*/*/*{_SUFFIX}"), key=lambda p: p.as_posix())
    if not labels:
        raise _missing_root(root, f"holds no sample (no <part>/<object>/*{_SUFFIX})")
    return labels


def _sample(label: Path, depth: str) -> JacquardSample:
    prefix = label.name[: -len(_SUFFIX)]
    return JacquardSample(
        prefix,
        label,
        np.zeros((0, 4, 2), dtype=np.float32),
        label.with_name(f"{prefix}_RGB.png"),
        label.with_name(f"{prefix}_{depth}_depth.tiff"),
    )


def first_jacquard_sample(root: Path | str, depth: str = "perfect") -> JacquardSample:
    """The first sample under ``root`` (rectangles not read), to check sizes without a full scan."""
    root = Path(root).expanduser()
    if not root.is_dir():
        raise _missing_root(root, "does not exist or is not a folder")
    check_complete(root)
    for label in root.glob(f"*/*/*{_SUFFIX}"):
        return _sample(label, check_depth_kind(depth))
    raise _missing_root(root, f"holds no sample (no <part>/<object>/*{_SUFFIX})")


def jacquard_label_files(root: Path | str, limit: int | None = None) -> list[Path]:
    """The ``_grasps.txt`` files of the samples :func:`find_jacquard_samples` reads (sorted by
    path, the first ``limit`` if given), without opening them."""
    return _label_files(Path(root).expanduser())[:limit]


def find_jacquard_samples(
    root: Path | str,
    depth: str = "perfect",
    limit: int | None = None,
    need_rgb: bool = True,
    need_depth: bool = True,
) -> list[JacquardSample]:
    """The samples under ``root`` (files sorted by path; the first ``limit`` if given) with their
    rectangles parsed at the images' own scale. Missing files the modality needs raise
    :class:`~pegg.errors.DataError` naming them, as does an incomplete ``pegg-synth`` dataset."""
    root = Path(root).expanduser()
    check_depth_kind(depth)
    labels = jacquard_label_files(root, limit)
    samples = []
    for label in labels:
        sample = _sample(label, depth)
        for needed, path in ((need_rgb, sample.rgb_path), (need_depth, sample.depth_path)):
            if needed and not path.is_file():
                raise DataError(f"{label} has no matching image: {path} is missing")
        sample.rects = read_jacquard_grasps(label).astype(np.float32)
        samples.append(sample)
    return samples


def image_side(sample: JacquardSample, rgb: bool = True) -> int:
    """Side of a sample's square images (read from the colour PNG header or the depth file)."""
    if rgb:
        height, width = png_size(sample.rgb_path)
        path = sample.rgb_path
    else:
        height, width = read_depth(sample.depth_path).shape
        path = sample.depth_path
    if height != width:
        raise DataError(f"{path} is {width}x{height}; Jacquard images must be square")
    return height


def labelled_image_side(label: Path | str, depth: str = "perfect") -> int:
    """Side of the square images of the sample whose grasps file is ``label``
    (``<n>_<object>_grasps.txt``): its colour image's, or its depth image's when it has no
    colour image (pixels of the original image, before any resizing)."""
    sample = _sample(Path(label), check_depth_kind(depth))
    return image_side(sample, rgb=sample.rgb_path.is_file())


class JacquardDataset(GraspDataset[JacquardSample]):
    """Jacquard samples resized to ``input_size`` (see the module docstring).

    Args:
        root: dataset folder (``ROOT/<part>/<object>/``).
        input_size: side of the network input, pixels (at most the images' side).
        modality: ``d``, ``rgb`` or ``rgbd``.
        depth: ``perfect`` or ``stereo`` depth images.
        augment: random rotation and zoom (training only).
        seed: seed of the per-sample augmentation.
        limit: use only the first ``limit`` sorted samples.
    """

    def __init__(
        self,
        root: Path | str,
        input_size: int = 224,
        modality: str = "rgbd",
        depth: str = "perfect",
        augment: bool = False,
        seed: int = 0,
        limit: int | None = None,
        holes: str = "fill",
    ) -> None:
        self.root = Path(root).expanduser()
        self.depth = check_depth_kind(depth)
        try:
            self.holes = check_hole_rule(holes)
        except ValueError as error:
            raise ConfigError(f"data.holes: {error}") from None
        samples = find_jacquard_samples(
            self.root, depth, limit, need_rgb=needs_rgb(modality), need_depth=needs_depth(modality)
        )
        super().__init__(samples, input_size, modality, augment, seed)
        if not self.samples:
            raise DataError(
                f"{self.root}: none of its {len(samples)} label files (*_grasps.txt) holds a "
                "valid grasp (grasps with a non-finite value are dropped); no sample to use"
            )
        side = image_side(self.samples[0], rgb=needs_rgb(modality))
        check_fits(
            input_size,
            side,
            f"the images of {self.root} ({side}x{side}, e.g. {self.samples[0].label_path})",
        )

    def view(self, index: int, depth: bool, rgb: bool) -> View:
        sample: JacquardSample = self.samples[index]
        images = {}
        if rgb:
            images[sample.rgb_path] = read_rgb(sample.rgb_path)
        if depth:
            images[sample.depth_path] = read_network_depth(sample.depth_path, self.holes)
        sides = {path: image.shape[:2] for path, image in images.items()}
        first_path, (height, width) = next(iter(sides.items()))
        for path, shape in sides.items():
            if shape[0] != shape[1] or shape != (height, width):
                raise DataError(
                    f"{path} is {shape[1]}x{shape[0]}; expected square images of one size "
                    f"({first_path} is {width}x{height})"
                )
        views = {path: resize_square(image, self.input_size) for path, image in images.items()}
        return View(
            views.get(sample.depth_path) if depth else None,
            views.get(sample.rgb_path) if rgb else None,
            scale_rectangles(sample.rects, self.input_size / height),
        )
