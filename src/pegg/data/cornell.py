"""The Cornell grasping dataset (``docs/protocol.md`` sections 2.1 and 4).

Layout: ``ROOT/NN/`` (any two-digit folder) holding, per sample ``XXXX``, ``pcdXXXXr.png``
(colour), ``pcdXXXX.txt`` (point cloud, PCD v0.7 ASCII) and ``pcdXXXXcpos.txt`` (positive
rectangles). The depth image ``pcdXXXXd.tiff`` (float32, metres) is derived once from the point
cloud: beside it when the folder is writable, otherwise under the cache folder
(``$XDG_CACHE_HOME/pegg/cornell`` or ``~/.cache/pegg/cornell``, or ``depth_cache``) in a subfolder
named by a hash of the dataset root. Points with a non-finite coordinate are holes, inpainted like
the pixels without a point. A derived file records its point cloud's size and modification time
(TIFF tag ImageDescription) and is derived again when they change or when it holds a non-finite
value; it gets a normal file's mode (``0o666`` less the umask). An existing ``pcdXXXXd.tiff``
beside the point cloud without that record (e.g. from the lineage's ``generate_cornell_depth.py``)
is used as is, and refused (naming it) if it holds a non-finite value; one in the cache without a
record is derived again.

Each sample is cropped to the ``S x S`` window centred on the mean of all its positive
rectangles' corners, clamped to stay inside the image (640x480 in the real dataset; the size is
read from the colour image, and the point-cloud index maps to ``(index // W, index % W)``).
"""

from __future__ import annotations

import hashlib
import json
import logging
import multiprocessing
import os
import re
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, overload

import numpy as np
from PIL import Image
from tqdm.auto import tqdm

from pegg.data.dataset import (
    GraspDataset,
    GraspSample,
    View,
    check_fits,
    png_size,
    read_depth,
    read_rgb,
)
from pegg.data.files import read_text, write_atomically
from pegg.data.holes import inpaint_holes
from pegg.data.manifest import check_complete
from pegg.data.normalise import needs_depth
from pegg.errors import DataError
from pegg.geometry import offset_rectangles

__all__ = [
    "CORNELL_LAYOUT",
    "CornellDataset",
    "CornellSample",
    "PointCloud",
    "cornell_label_files",
    "crop_window",
    "default_cache_dir",
    "depth_path",
    "derive_depth",
    "derived_source",
    "find_cornell_samples",
    "first_cornell_image",
    "pcd_to_depth",
    "prepare_cornell_depth",
    "read_cornell_grasps",
    "read_derived_depth",
    "read_pcd",
]

log = logging.getLogger(__name__)

CORNELL_LAYOUT = """\
  ROOT/
    01/                   (two-digit folders 01 .. 10)
      pcd0100r.png        colour image, 640x480
      pcd0100.txt         point cloud, PCD v0.7 ASCII (FIELDS x y z rgb index)
      pcd0100cpos.txt     positive rectangles: 4 lines 'x y' (column row) each
      pcd0100d.tiff       depth derived from the point cloud (written on first use)
    02/
      ..."""

_FOLDER = re.compile(r"\d\d")
_CPOS = re.compile(r"pcd(\d+)cpos\.txt")
_PCD_FIELDS = ("x", "y", "z", "index")


# --- rectangles --------------------------------------------------------------------------------


@overload
def read_cornell_grasps(path: Path | str, return_dropped: Literal[False] = ...) -> np.ndarray: ...


@overload
def read_cornell_grasps(
    path: Path | str, return_dropped: Literal[True]
) -> tuple[np.ndarray, int]: ...


def read_cornell_grasps(
    path: Path | str, return_dropped: bool = False
) -> np.ndarray | tuple[np.ndarray, int]:
    """Rectangles ``(N, 4, 2)`` float64 (row, col) px from a ``pcdXXXXc{pos,neg}.txt`` file.

    Each line is ``x y`` = column, row; four lines make a rectangle (corner 0 -> 1 is the grasp
    axis). Rectangles with a NaN coordinate are dropped; with ``return_dropped`` the result is
    ``(rects, number_dropped)``. Blank lines are ignored. A malformed line or a number of corner
    lines that is not a multiple of 4 raises :class:`~pegg.errors.DataError` naming the file (and
    line).
    """
    path = Path(path)
    points = []
    for number, line in enumerate(read_text(path).splitlines(), start=1):
        if not line.strip():
            continue
        parts = line.split()
        try:
            if len(parts) != 2:
                raise ValueError
            col, row = float(parts[0]), float(parts[1])
        except ValueError:
            raise DataError(
                f"{path} line {number}: expected two numbers 'x y' (column row), got {line!r}"
            ) from None
        points.append((row, col))
    if len(points) % 4:
        raise DataError(
            f"{path}: {len(points)} corner lines is not a multiple of 4 "
            "(each rectangle is 4 lines 'x y')"
        )
    rects = np.asarray(points, dtype=np.float64).reshape(-1, 4, 2)
    valid = np.isfinite(rects).all(axis=(1, 2))
    rects = rects[valid]
    return (rects, int((~valid).sum())) if return_dropped else rects


def crop_window(rects: np.ndarray, shape: tuple[int, int], size: int) -> tuple[int, int]:
    """``(top, left)`` of the ``size x size`` window centred on the mean of all corners of
    ``rects`` ``(N, 4, 2)`` (row, col), clamped to stay inside an image of ``shape`` (H, W)."""
    height, width = shape
    if size > min(height, width):
        raise ValueError(f"crop of {size} px does not fit a {width}x{height} image")
    center = np.asarray(rects, dtype=np.float64).reshape(-1, 2).mean(axis=0)
    top = int(np.floor(center[0] - (size - 1) / 2 + 0.5))
    left = int(np.floor(center[1] - (size - 1) / 2 + 0.5))
    return min(max(top, 0), height - size), min(max(left, 0), width - size)


# --- point clouds and depth --------------------------------------------------------------------


@dataclass
class PointCloud:
    """Points of a PCD file: ``data`` ``(P, K)`` float64, one column per field element."""

    fields: tuple[str, ...]
    counts: tuple[int, ...]
    data: np.ndarray

    def column(self, name: str) -> np.ndarray:
        """The values ``(P,)`` of field ``name`` (its first element)."""
        offset = 0
        for field, count in zip(self.fields, self.counts, strict=True):
            if field == name:
                return self.data[:, offset]
            offset += count
        raise KeyError(f"point cloud has no field {name!r}; fields: {' '.join(self.fields)}")


_PCD_KEYS = {"VERSION", "FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS"}


def read_pcd(path: Path | str) -> PointCloud:
    """Read an ASCII PCD v0.7 point cloud (Cornell's ``pcdXXXX.txt``).

    The header (``# ...`` comments, ``FIELDS``, ``SIZE``, ``TYPE``, ``COUNT``, ``WIDTH``,
    ``HEIGHT``, ``VIEWPOINT``, ``POINTS``, ending with ``DATA ascii``) must declare the fields
    ``x y z`` and ``index``. Errors (:class:`~pegg.errors.DataError`) name the file, the line and
    what was expected.
    """
    path = Path(path)
    lines = read_text(path).splitlines()
    header: dict[str, list[str]] = {}
    for number, line in enumerate(lines, start=1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        key, *values = text.split()
        if key == "DATA":
            header[key] = values
            break
        if key not in _PCD_KEYS:
            raise DataError(
                f"{path} line {number}: expected a PCD header field "
                f"({', '.join(sorted(_PCD_KEYS))} or DATA), got {text[:40]!r}"
            )
        header[key] = values
    else:
        raise DataError(f"{path}: no 'DATA ascii' header line; not a PCD v0.7 file")
    cloud = _check_pcd_header(path, header)
    expected = sum(cloud.counts)
    try:
        data = np.loadtxt(lines[number:], dtype=np.float64, ndmin=2)
    except ValueError:
        raise _bad_point_line(path, lines, number, cloud) from None
    if data.size == 0:
        data = np.zeros((0, expected))
    if data.shape[1] != expected:
        raise _bad_point_line(path, lines, number, cloud)
    points = header.get("POINTS")
    if points and int(points[0]) != len(data):
        raise DataError(
            f"{path}: POINTS says {points[0]} but the file has {len(data)} points (it ends at "
            f"line {len(lines)}; truncated?)"
        )
    cloud.data = data
    return cloud


def _bad_point_line(path: Path, lines: list[str], header_end: int, cloud: PointCloud) -> DataError:
    """The error naming the first point line after line ``header_end`` that is not
    ``sum(cloud.counts)`` numbers."""
    expected = sum(cloud.counts)
    for number, line in enumerate(lines[header_end:], start=header_end + 1):
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        values = text.split()
        try:
            [float(v) for v in values]
        except ValueError:
            values = []
        if len(values) != expected:
            return DataError(
                f"{path} line {number}: expected a point of {expected} numbers "
                f"(FIELDS {' '.join(cloud.fields)}), got {text[:60]!r}"
            )
    return DataError(f"{path}: bad point data after header line {header_end}")


def _check_pcd_header(path: Path, header: dict[str, list[str]]) -> PointCloud:
    version = header.get("VERSION")
    if version is not None and version[:1] not in (["0.7"], [".7"]):
        raise DataError(f"{path}: VERSION {' '.join(version)} is not supported; expected 0.7")
    if header["DATA"][:1] != ["ascii"]:
        raise DataError(
            f"{path}: DATA {' '.join(header['DATA'])} is not supported; expected DATA ascii"
        )
    if "FIELDS" not in header:
        raise DataError(
            f"{path}: the header has no FIELDS line; expected e.g. 'FIELDS x y z rgb index'"
        )
    fields = tuple(header["FIELDS"])
    missing = [name for name in _PCD_FIELDS if name not in fields]
    if missing:
        raise DataError(
            f"{path}: FIELDS '{' '.join(fields)}' lacks field {', '.join(missing)}; "
            "expected x, y, z and index (e.g. 'FIELDS x y z rgb index')"
        )
    try:
        counts = tuple(int(c) for c in header.get("COUNT", ["1"] * len(fields)))
    except ValueError:
        raise DataError(
            f"{path}: COUNT {' '.join(header['COUNT'])} must be whole numbers, one per field"
        ) from None
    if len(counts) != len(fields):
        raise DataError(f"{path}: COUNT has {len(counts)} entries for {len(fields)} FIELDS")
    return PointCloud(fields, counts, np.zeros((0, sum(counts))))


def pcd_to_depth(path: Path | str, shape: tuple[int, int] = (480, 640)) -> np.ndarray:
    """Depth image ``shape`` (H, W) float32 in metres from a Cornell point cloud.

    The point with index ``i`` lies at ``(i // W, i % W)``; its depth is the Euclidean norm of
    ``(x, y, z)`` (millimetres in the file). Pixels without a point, and points with a
    non-finite coordinate (``nan nan nan``), are holes, inpainted from the others.
    """
    path = Path(path)
    cloud = read_pcd(path)
    height, width = shape
    index = cloud.column("index")
    if len(index) == 0:
        raise DataError(f"{path}: the point cloud has no points")
    if not np.all(index == np.round(index)) or index.min() < 0 or index.max() >= height * width:
        raise DataError(
            f"{path}: field index must hold integer pixel indices in [0, {height * width}) "
            f"for a {width}x{height} image; found values in [{index.min()}, {index.max()}]"
        )
    xyz = np.stack([cloud.column("x"), cloud.column("y"), cloud.column("z")], axis=1)
    finite = np.isfinite(xyz).all(axis=1)
    if not finite.all():
        log.debug("%s: %d points with a non-finite coordinate read as holes", path, (~finite).sum())
    depth = np.zeros(height * width, dtype=np.float64)
    depth[index[finite].astype(np.int64)] = np.linalg.norm(xyz[finite], axis=1) / 1000.0
    try:
        return inpaint_holes(depth.reshape(height, width))
    except ValueError as error:
        raise DataError(f"{path}: {error}") from None


def default_cache_dir() -> Path:
    """Base folder of derived depth images when a dataset folder is read-only."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join("~", ".cache")
    return Path(base).expanduser() / "pegg" / "cornell"


def _cached(pcd_path: Path, root: Path, cache: Path | None) -> Path:
    root = root.expanduser().resolve()
    tag = hashlib.sha1(str(root).encode()).hexdigest()[:12]
    relative = pcd_path.expanduser().resolve().relative_to(root)
    name = relative.with_name(f"{pcd_path.stem}d.tiff")
    return (Path(cache).expanduser() if cache else default_cache_dir()) / tag / name


def depth_path(pcd_path: Path, root: Path, depth_cache: Path | str | None = None) -> Path:
    """Where the depth image derived from ``pcd_path`` is (or will be written).

    An existing ``pcdXXXXd.tiff`` beside the point cloud wins; then the cache (``depth_cache``
    if given); else beside the point cloud if its folder is writable, else the default cache.
    """
    pcd_path = Path(pcd_path)
    beside = pcd_path.with_name(f"{pcd_path.stem}d.tiff")
    if beside.exists():
        return beside
    cached = _cached(pcd_path, Path(root), Path(depth_cache) if depth_cache else None)
    if depth_cache is not None or cached.exists() or not os.access(pcd_path.parent, os.W_OK):
        return cached
    return beside


#: The TIFF tag (ImageDescription) in which a derived depth image records its point cloud.
_SOURCE_TAG = 270


def _source_record(pcd_path: Path) -> dict:
    """What a derived depth image records of its point cloud: name, size (bytes) and
    modification time (nanoseconds)."""
    stat = pcd_path.stat()
    return {"source": pcd_path.name, "size": stat.st_size, "mtime_ns": stat.st_mtime_ns}


def derived_source(path: Path) -> dict | None:
    """The point-cloud record of a depth image derived here, or ``None`` for a file without one
    (made elsewhere) or an unreadable one."""
    try:
        with Image.open(path) as image:
            record = json.loads(image.tag_v2.get(_SOURCE_TAG, "null"))
    except (OSError, ValueError, AttributeError):
        return None
    return record if isinstance(record, dict) else None


def _write_depth(path: Path, depth: np.ndarray, source: dict) -> None:
    """Write ``depth`` (float32 metres) as a TIFF recording ``source``, atomically, with a normal
    file's mode."""
    description = json.dumps(source)

    def write(temp: str) -> None:
        Image.fromarray(depth.astype(np.float32)).save(
            temp, format="TIFF", tiffinfo={_SOURCE_TAG: description}
        )

    write_atomically(path, write)


def _is_current(target: Path, pcd_path: Path) -> bool:
    """Whether ``target`` exists and is up to date: derived from ``pcd_path`` as it is now, or
    made elsewhere (no record, beside the point cloud: used as is), or the point cloud is absent.
    A file in the cache without a record (written by an earlier version) is stale."""
    if not target.exists():
        return False
    if not pcd_path.exists():
        return True
    record = derived_source(target)
    if record is None:
        return target == pcd_path.with_name(f"{pcd_path.stem}d.tiff")
    return record == _source_record(pcd_path)


def derive_depth(
    pcd_path: Path,
    shape: tuple[int, int],
    root: Path,
    depth_cache: Path | str | None = None,
    force: bool = False,
) -> Path:
    """Path of the depth image of ``pcd_path``, deriving it first if it does not exist yet, or
    is stale (its point cloud changed since), or ``force`` (written atomically; falls back to the
    cache if writing beside the point cloud fails)."""
    pcd_path = Path(pcd_path)
    target = depth_path(pcd_path, root, depth_cache)
    if not force and _is_current(target, pcd_path):
        return target
    if target.exists():
        log.info("deriving %s again from %s (the point cloud changed)", target, pcd_path)
    source = _source_record(pcd_path)
    depth = pcd_to_depth(pcd_path, shape)
    try:
        _write_depth(target, depth, source)
    except OSError:
        if target.parent != pcd_path.parent:
            raise
        target = _cached(pcd_path, Path(root), Path(depth_cache) if depth_cache else None)
        log.warning("cannot write beside %s; writing the derived depth to %s", pcd_path, target)
        _write_depth(target, depth, source)
    return target


def read_derived_depth(
    pcd_path: Path,
    shape: tuple[int, int],
    root: Path,
    depth_cache: Path | str | None = None,
) -> tuple[np.ndarray, Path]:
    """The depth image ``(H, W)`` float32 metres of ``pcd_path`` and its file, derived when
    missing or stale. A derived file holding a non-finite value is derived again; one made
    elsewhere (no record of its point cloud) is refused with :class:`~pegg.errors.DataError`."""
    path = derive_depth(pcd_path, shape, root, depth_cache)
    try:
        depth = read_depth(path)
    except DataError as error:
        if not Path(pcd_path).exists():
            raise
        raise DataError(f"{error} (delete it to derive it again from {pcd_path})") from None
    if np.isfinite(depth).all():
        return depth, path
    if derived_source(path) is not None and Path(pcd_path).exists():
        log.warning("%s holds non-finite values; deriving it again from %s", path, pcd_path)
        path = derive_depth(pcd_path, shape, root, depth_cache, force=True)
        depth = read_depth(path)
        if np.isfinite(depth).all():
            return depth, path
    raise DataError(
        f"{path}: {int((~np.isfinite(depth)).sum())} non-finite depth values; a depth image must "
        f"be finite (delete it to derive it again from {pcd_path})"
    )


# --- samples -----------------------------------------------------------------------------------


@dataclass
class CornellSample(GraspSample):
    """A Cornell sample: colour image, point cloud and image shape ``(H, W)``."""

    rgb_path: Path
    pcd_path: Path
    shape: tuple[int, int]


def _missing_root(root: Path, problem: str) -> DataError:
    return DataError(
        f"Cornell dataset root {root} {problem}; expected {root}/NN/pcdXXXXr.png, pcdXXXX.txt and "
        "pcdXXXXcpos.txt (NN two digits; see docs/datasets.md, 'The datasets')"
    )


def _iter_label_files(root: Path) -> Iterator[tuple[int, Path]]:
    if not root.is_dir():
        raise _missing_root(root, "does not exist or is not a folder")
    check_complete(root)
    for folder in sorted(p for p in root.iterdir() if p.is_dir() and _FOLDER.fullmatch(p.name)):
        for label in sorted(folder.iterdir()):
            match = _CPOS.fullmatch(label.name)
            if match:
                yield int(match.group(1)), label


def first_cornell_image(root: Path | str) -> Path:
    """The colour image of the first sample under ``root`` (to check sizes without a full scan);
    raises :class:`~pegg.errors.DataError` with the expected layout if there is none, or if
    ``root`` holds an incomplete ``pegg-synth`` dataset."""
    root = Path(root).expanduser()
    for _, label in _iter_label_files(root):
        return label.with_name(label.name.replace("cpos.txt", "r.png"))
    raise _missing_root(root, "holds no sample (no NN/pcdXXXXcpos.txt)")


def cornell_label_files(root: Path | str) -> list[Path]:
    """The label files ``NN/pcdXXXXcpos.txt`` under ``root`` in sample order (by number), as
    :func:`find_cornell_samples` reads them, without opening them."""
    labels = sorted(_iter_label_files(Path(root).expanduser()), key=lambda i: (i[0], str(i[1])))
    return [label for _, label in labels]


def find_cornell_samples(root: Path | str, need_point_cloud: bool = True) -> list[CornellSample]:
    """All samples under ``root`` sorted by number, with their positive rectangles parsed.

    Rectangles with NaN are dropped (the total is logged); samples left without a rectangle are
    kept here (the dataset skips them). A missing colour image (or point cloud, when
    ``need_point_cloud`` and no derived depth exists beside it) raises
    :class:`~pegg.errors.DataError`.
    """
    root = Path(root).expanduser()
    labels = cornell_label_files(root)
    if not labels:
        raise _missing_root(root, "holds no sample (no NN/pcdXXXXcpos.txt)")
    samples, dropped, files_with_nan = [], 0, 0
    for label in labels:
        stem = label.name[: -len("cpos.txt")]
        rgb_path = label.with_name(f"{stem}r.png")
        pcd_path = label.with_name(f"{stem}.txt")
        if not rgb_path.is_file():
            raise DataError(f"{label} has no colour image: {rgb_path} is missing")
        has_depth = pcd_path.is_file() or pcd_path.with_name(f"{stem}d.tiff").is_file()
        if need_point_cloud and not has_depth:
            raise DataError(f"{label} has no point cloud: {pcd_path} is missing")
        rects, bad = read_cornell_grasps(label, return_dropped=True)
        dropped += bad
        files_with_nan += bad > 0
        samples.append(
            CornellSample(
                stem, label, rects.astype(np.float32), rgb_path, pcd_path, png_size(rgb_path)
            )
        )
    if dropped:
        log.info(
            "Cornell: dropped %d rectangles containing NaN in %d files under %s",
            dropped,
            files_with_nan,
            root,
        )
    return samples


def prepare_cornell_depth(
    samples: Sequence[CornellSample],
    root: Path | str,
    depth_cache: Path | str | None = None,
    progress: bool = True,
    workers: int = 1,
) -> int:
    """Derive the depth image of every sample that lacks one or whose one is stale (in
    ``workers`` processes); returns how many were written."""
    root = Path(root).expanduser()
    todo = [
        s for s in samples if not _is_current(depth_path(s.pcd_path, root, depth_cache), s.pcd_path)
    ]
    bar = tqdm(total=len(todo), desc="Cornell depth from point clouds", disable=not progress)
    with bar:
        if workers <= 1 or len(todo) <= 1:
            for sample in todo:
                derive_depth(sample.pcd_path, sample.shape, root, depth_cache)
                bar.update()
            return len(todo)
        context = multiprocessing.get_context("spawn")  # safe whatever the parent holds
        with ProcessPoolExecutor(min(workers, len(todo)), mp_context=context) as pool:
            jobs = [pool.submit(derive_depth, s.pcd_path, s.shape, root, depth_cache) for s in todo]
            for job in as_completed(jobs):
                job.result()
                bar.update()
    return len(todo)


class CornellDataset(GraspDataset[CornellSample]):
    """Cornell samples cropped to ``input_size`` around their rectangles (see the module doc).

    Args:
        root: dataset folder (``ROOT/01 .. ROOT/10``).
        input_size: side of the crop, pixels (at most the image's smaller side, 480).
        modality: ``d``, ``rgb`` or ``rgbd``.
        augment: random rotation and zoom (training only).
        seed: seed of the per-sample augmentation.
        depth_cache: base folder for derived depth images (default: beside the point clouds, or
            ``~/.cache/pegg/cornell`` when the dataset folder is read-only).
    """

    def __init__(
        self,
        root: Path | str,
        input_size: int = 224,
        modality: str = "rgbd",
        augment: bool = False,
        seed: int = 0,
        depth_cache: Path | str | None = None,
    ) -> None:
        self.root = Path(root).expanduser()
        self.depth_cache = depth_cache
        samples = find_cornell_samples(self.root, need_point_cloud=needs_depth(modality))
        super().__init__(samples, input_size, modality, augment, seed)
        if not self.samples:
            raise DataError(
                f"{self.root}: none of its {len(samples)} label files (NN/pcdXXXXcpos.txt) holds "
                "a valid grasp rectangle (rectangles with NaN are dropped); no sample to use"
            )
        small = min(self.samples, key=lambda s: min(s.shape), default=None)
        if small is not None:
            check_fits(
                input_size,
                min(small.shape),
                f"the image {small.rgb_path} ({small.shape[1]}x{small.shape[0]})",
            )

    def prepare_depth(self, progress: bool = True, workers: int = 1) -> int:
        """Derive the missing depth images (see :func:`prepare_cornell_depth`)."""
        return prepare_cornell_depth(self.samples, self.root, self.depth_cache, progress, workers)

    def view(self, index: int, depth: bool, rgb: bool) -> View:
        sample: CornellSample = self.samples[index]
        size = self.input_size
        top, left = crop_window(sample.rects, sample.shape, size)
        window = (slice(top, top + size), slice(left, left + size))
        rgb_view = depth_view = None
        if rgb:
            image = read_rgb(sample.rgb_path)
            _check_shape(image, sample.shape, sample.rgb_path)
            rgb_view = np.ascontiguousarray(image[window])
        if depth:
            image, path = read_derived_depth(
                sample.pcd_path, sample.shape, self.root, self.depth_cache
            )
            _check_shape(image, sample.shape, path)
            depth_view = np.ascontiguousarray(image[window])
        return View(depth_view, rgb_view, offset_rectangles(sample.rects, (-top, -left)))


def _check_shape(image: np.ndarray, shape: tuple[int, int], path: Path) -> None:
    if image.shape[:2] != tuple(shape):
        raise DataError(
            f"{path} is {image.shape[1]}x{image.shape[0]} but the sample's colour image is "
            f"{shape[1]}x{shape[0]}"
        )
