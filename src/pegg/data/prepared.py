"""Prepared datasets: every sample decoded, derived, cropped or resized and normalised once, kept in
memory-mapped arrays and read back by :class:`PreparedDataset`.

A prepared dataset is a folder (see :func:`prepared_location`) holding

- ``x.npy`` ``(N, C, S, S)`` float32: each sample's unaugmented network input exactly as
  :meth:`pegg.data.dataset.GraspDataset.network_input` builds it (the crop or resize of
  ``docs/protocol.md`` section 4, then the normalisation of section 5);
- ``rects.npy`` ``(M, 4, 2)`` and ``offsets.npy`` ``(N + 1,)`` int64: the rectangles of the views,
  sample ``i`` owning ``rects[offsets[i]:offsets[i + 1]]`` (row, col) px, kept as they are;
- ``manifest.json``: the settings (dataset, input size, modality and channels, depth kind, crop
  policy), the pegg version, the label files in sample order and every source file read, with
  its size, modification time and content hash (:func:`content_hash`).

Augmentation and target drawing stay at load time, in the code the raw loader runs, so a prepared
dataset yields the same items as the raw one for the same seed. The folder is written under a
temporary name, synced to disk and renamed into place with the manifest written last, so an
interrupted preparation never leaves a folder that :func:`check_prepared` accepts.
"""

from __future__ import annotations

import hashlib
import json
import logging
import multiprocessing
import os
import secrets
import shutil
import socket
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from tqdm.auto import tqdm

from pegg import atomic
from pegg.data.cornell import (
    CornellDataset,
    CornellSample,
    cornell_label_files,
    default_cache_dir,
    depth_path,
)
from pegg.data.dataset import GraspDataset, GraspSample, View
from pegg.data.jacquard import JacquardDataset, JacquardSample, jacquard_label_files
from pegg.data.normalise import channels_for, needs_depth, needs_rgb
from pegg.errors import DataError
from pegg.provenance import pegg_version

__all__ = [
    "FORMAT_VERSION",
    "PREPARED_MANIFEST",
    "PreparedDataset",
    "PreparedMismatchError",
    "PreparedSample",
    "PreparedSettings",
    "check_prepared",
    "check_prepared_mode",
    "content_hash",
    "describe_differences",
    "prepare_dataset",
    "prepared_location",
    "raw_dataset",
    "source_labels",
]

log = logging.getLogger(__name__)

FORMAT_VERSION = 3
"""Layout version of the prepared folder; a folder of another version is rebuilt (3: depth holes
filled, :mod:`pegg.data.holes`)."""

PREPARED_MANIFEST = "manifest.json"
"""File name of a prepared dataset's manifest, written last (a ``pegg-synth`` dataset's is
:data:`pegg.data.manifest.SYNTH_MANIFEST`)."""

#: How each dataset's view is made (recorded in the manifest; a change of policy in the code must
#: change this text, so that older folders no longer match).
VIEWS = {
    "cornell": "crop of input_size centred on the mean rectangle corner, kept inside the image",
    "jacquard": "whole image resized to input_size (area averaging when shrinking)",
}
_CHANNELS = {"depth": ("depth",), "rgb": ("R", "G", "B")}


class PreparedMismatchError(DataError):
    """A prepared dataset was asked for (``prepared=true``) but the folder does not match."""


def check_prepared_mode(prepared: Any) -> bool | str:
    """``prepared`` if it is ``True`` (read the prepared dataset, built by ``prepare_data`` when
    missing or stale), ``False`` (read the raw files) or ``"auto"`` (read a prepared dataset when
    one matches, else the raw files); ``ValueError`` otherwise."""
    if prepared is True or prepared is False or prepared == "auto":
        return prepared
    raise ValueError(
        f"prepared must be true, false or auto; got {prepared!r} (true: build the prepared "
        "dataset when missing or stale and read it; auto: read it when one matches)"
    )


@dataclass(frozen=True)
class PreparedSettings:
    """What a prepared dataset holds: the dataset kind (``cornell`` or ``jacquard``), the input
    side ``S`` in pixels, the modality, Jacquard's depth kind (``perfect`` or ``stereo``) and
    hole rule (``fill`` or ``keep``, :mod:`pegg.data.holes`)."""

    dataset: str
    input_size: int
    modality: str
    depth: str | None = None
    holes: str | None = None

    def __post_init__(self) -> None:
        if self.dataset == "jacquard" and self.holes is None:  # the data configs' default rule
            object.__setattr__(self, "holes", "fill")

    @property
    def tag(self) -> str:
        """Folder name, e.g. ``jacquard-224-rgbd-perfect`` or ``cornell-480-d``."""
        kept = "holes" if self.holes == "keep" else None  # the default rule adds nothing
        parts = [self.dataset, str(self.input_size), self.modality, self.depth, kept]
        return "-".join(part for part in parts if part)

    def record(self) -> dict[str, Any]:
        """The settings as the manifest stores them (with the channels and the crop policy)."""
        channels = [
            *(_CHANNELS["depth"] if needs_depth(self.modality) else ()),
            *(_CHANNELS["rgb"] if needs_rgb(self.modality) else ()),
        ]
        return {**asdict(self), "channels": channels, "view": VIEWS[self.dataset]}


def source_labels(
    settings: PreparedSettings, root: Path | str, limit: int | None = None
) -> list[Path]:
    """The label files the raw loader reads for ``settings`` under ``root``, in sample order
    (``limit``: Jacquard's first ``limit``)."""
    if settings.dataset == "cornell":
        return cornell_label_files(root)
    return jacquard_label_files(root, limit)


def raw_dataset(
    settings: PreparedSettings,
    root: Path | str,
    limit: int | None = None,
    depth_cache: Path | str | None = None,
) -> GraspDataset:
    """The raw, unaugmented dataset a prepared one is made from (``limit``: Jacquard's,
    ``depth_cache``: Cornell's folder of derived depth images)."""
    if settings.dataset == "cornell":
        return CornellDataset(root, settings.input_size, settings.modality, depth_cache=depth_cache)
    depth = settings.depth or "perfect"
    return JacquardDataset(
        root,
        settings.input_size,
        settings.modality,
        depth,
        limit=limit,
        holes=settings.holes or "fill",
    )


def prepared_location(
    root: Path | str, settings: PreparedSettings, prepared_dir: Path | str | None = None
) -> Path:
    """Folder of the prepared dataset: ``prepared_dir/<tag>`` if given; else
    ``ROOT/.pegg-prepared/<tag>`` when that exists or ``ROOT`` is writable; else
    ``$XDG_CACHE_HOME/pegg/prepared/<name of ROOT>-<hash of its path>/<tag>``."""
    if prepared_dir is not None:
        return Path(prepared_dir).expanduser() / settings.tag
    root = Path(root).expanduser().resolve()
    beside = root / ".pegg-prepared" / settings.tag
    if beside.exists() or os.access(root, os.W_OK):
        return beside
    tag = hashlib.sha1(str(root).encode()).hexdigest()[:12]
    return default_cache_dir().parent / "prepared" / f"{root.name}-{tag}" / settings.tag


def _relative(path: Path, root: Path) -> str:
    """``path`` relative to ``root`` when inside it, else absolute (POSIX separators)."""
    path = Path(path).expanduser().resolve()
    try:
        return path.relative_to(root).as_posix()
    except ValueError:
        return path.as_posix()


def _stat(path: Path) -> tuple[int, int]:
    info = os.stat(path)
    return info.st_size, info.st_mtime_ns


HASHED_ALWAYS_BYTES = 64 * 1024
"""Source files up to this size (grasp labels, masks) are compared by content at every check,
``verify`` or not: a label edit keeps its file's size more often than not, and reading a few
kilobytes costs about what the ``stat`` does. Larger files (images, depth) are compared by size
and modification time unless ``verify``."""


def content_hash(path: Path | str) -> str:
    """A fast hash of the bytes of ``path`` (BLAKE2b, 128 bits, hex; about 1 GB/s a core)."""
    digest = hashlib.blake2b(digest_size=16)
    with open(path, "rb") as f:
        while block := f.read(1 << 20):
            digest.update(block)
    return digest.hexdigest()


def _record(path: Path, root: Path) -> list[Any]:
    """``[path relative to root, size, mtime_ns, content hash]`` of a source file."""
    size, mtime = _stat(path)
    return [_relative(path, root), size, mtime, content_hash(path)]


def _sample_files(dataset: GraspDataset, sample: GraspSample) -> list[Path]:
    """The files the raw loader reads for ``sample`` (label first)."""
    files = [sample.label_path]
    use_depth, use_rgb = needs_depth(dataset.modality), needs_rgb(dataset.modality)
    if isinstance(sample, CornellSample):
        if use_rgb:
            files.append(sample.rgb_path)
        if use_depth:
            assert isinstance(dataset, CornellDataset), "Cornell samples come from CornellDataset"
            files.append(depth_path(sample.pcd_path, dataset.root, dataset.depth_cache))
            if sample.pcd_path.exists():
                files.append(sample.pcd_path)
    elif isinstance(sample, JacquardSample):
        pairs = ((use_rgb, sample.rgb_path), (use_depth, sample.depth_path))
        files += [path for use, path in pairs if use]
    return files


# --- writing -----------------------------------------------------------------------------------

_WORKER: dict[str, Any] = {}


def _start_worker(dataset: GraspDataset, x_path: Path, root: Path) -> None:
    cv2.setNumThreads(1)  # the workers already run in parallel
    _WORKER.update(dataset=dataset, x_path=x_path, root=root)


def _prepare_chunk(start: int, stop: int) -> tuple[int, list[np.ndarray], list[list[Any]]]:
    """Write the inputs of samples ``start .. stop - 1`` into ``x.npy``; return their rectangles
    and, per sample, its source files ``[path, size, mtime_ns, hash]`` as they were before
    reading."""
    dataset: GraspDataset = _WORKER["dataset"]
    inputs = np.load(_WORKER["x_path"], mmap_mode="r+")
    rects, sources = [], []
    for index in range(start, stop):
        sample = dataset.samples[index]
        files = [_record(p, _WORKER["root"]) for p in _sample_files(dataset, sample)]
        x, view_rects = dataset.network_input(index)
        if x.shape != inputs.shape[1:] or x.dtype != inputs.dtype:
            raise ValueError(
                f"{sample.label_path}: the input is {x.dtype} {x.shape}; expected "
                f"{inputs.dtype} {inputs.shape[1:]}"
            )
        inputs[index] = x
        rects.append(np.asarray(view_rects))
        sources.append(files)
    inputs.flush()
    return start, rects, sources


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _scratch(location: Path, kind: str) -> Path:
    """A unique temporary sibling of ``location`` naming this host and process."""
    token = secrets.token_hex(4)
    return location.with_name(
        f".{location.name}.{kind}-{socket.gethostname()}-{os.getpid()}-{token}"
    )


def _remove_abandoned(location: Path) -> None:
    """Delete temporary siblings of ``location`` left by dead processes of this host."""
    for kind in ("tmp", "old"):
        prefix = f".{location.name}.{kind}-"
        for path in location.parent.glob(f"{prefix}*"):
            parts = path.name[len(prefix) :].rsplit("-", 2)  # host, pid, token
            if len(parts) != 3 or not parts[1].isdigit():
                continue
            if parts[0] == socket.gethostname() and not _alive(int(parts[1])):
                log.info("removing %s, left by an interrupted preparation", path)
                shutil.rmtree(path, ignore_errors=True)


def _chunks(n: int, size: int) -> list[tuple[int, int]]:
    return [(start, min(start + size, n)) for start in range(0, n, size)]


def prepare_dataset(
    settings: PreparedSettings,
    root: Path | str,
    location: Path | str,
    limit: int | None = None,
    depth_cache: Path | str | None = None,
    workers: int = 1,
    progress: bool = True,
    chunk: int = 16,
) -> Path:
    """Prepare the raw dataset under ``root`` with ``settings`` (see :func:`raw_dataset` for
    ``limit`` and ``depth_cache``) into the folder ``location``; returns ``location``.

    Every source file is looked at (size, modification time) before it is read: the label files
    before the dataset is built, the images before each sample is. ``workers`` processes write
    the samples into a temporary sibling folder, which is synced to disk, given its manifest last
    and renamed to ``location`` (replacing an older folder there). An interrupted preparation
    leaves only the temporary folder, which is never read and which the next one removes.
    """
    location = Path(location).expanduser()
    root = Path(root).expanduser().resolve()
    labels = source_labels(settings, root, limit)
    label_files = {_relative(p, root): _record(p, root) for p in labels}
    dataset = raw_dataset(settings, root, limit, depth_cache)
    n = len(dataset)
    if n == 0:
        raise ValueError(f"{root}: no sample with a grasp rectangle to prepare")
    location.parent.mkdir(parents=True, exist_ok=True)
    _remove_abandoned(location)
    if isinstance(dataset, CornellDataset) and needs_depth(dataset.modality):
        dataset.prepare_depth(progress=progress, workers=workers)
    temp = _scratch(location, "tmp")
    temp.mkdir()
    try:
        shape = (n, channels_for(settings.modality), settings.input_size, settings.input_size)
        np.lib.format.open_memmap(temp / "x.npy", mode="w+", dtype=np.float32, shape=shape).flush()
        rects, sources = _run_chunks(
            dataset, temp / "x.npy", root, workers, chunk, progress and location.name
        )
        _write_rects(temp, rects)
        manifest = _manifest(dataset, settings, root, label_files, rects, sources)
        for path in temp.iterdir():
            atomic.fsync_file(path)
        atomic.write_text(temp / PREPARED_MANIFEST, json.dumps(manifest, separators=(",", ":")))
        atomic.fsync_folder(temp)
        _swap_in(temp, location)
    except BaseException:
        shutil.rmtree(temp, ignore_errors=True)
        raise
    size = sum(p.stat().st_size for p in location.iterdir())
    log.info("prepared %d samples of %s into %s (%.2f GB)", n, root, location, size / 1e9)
    return location


def _run_chunks(
    dataset: GraspDataset, x_path: Path, root: Path, workers: int, chunk: int, progress: str | bool
) -> tuple[list[np.ndarray], list[list[Any]]]:
    """Run :func:`_prepare_chunk` over the dataset; ``progress``: the bar's name (or ``False``)."""
    n = len(dataset)
    jobs = _chunks(n, chunk)
    rects: list[np.ndarray] = [np.zeros((0, 4, 2))] * n
    sources: list[list[Any]] = [[]] * n
    bar = tqdm(total=n, desc=f"preparing {progress}", disable=not progress)

    def keep(start: int, chunk_rects: list[np.ndarray], chunk_sources: list[list[Any]]) -> None:
        rects[start : start + len(chunk_rects)] = chunk_rects
        sources[start : start + len(chunk_sources)] = chunk_sources
        bar.update(len(chunk_rects))

    with bar:
        if workers <= 1 or len(jobs) == 1:
            _start_worker(dataset, x_path, root)
            try:
                for start, stop in jobs:
                    keep(*_prepare_chunk(start, stop))
            finally:
                _WORKER.clear()
        else:
            context = multiprocessing.get_context("spawn")  # safe whatever the parent holds
            with ProcessPoolExecutor(
                min(workers, len(jobs)),
                mp_context=context,
                initializer=_start_worker,
                initargs=(dataset, x_path, root),
            ) as pool:
                for job in [pool.submit(_prepare_chunk, *job) for job in jobs]:
                    keep(*job.result())
    return rects, sources


def _write_rects(folder: Path, rects: list[np.ndarray]) -> None:
    dtypes = {r.dtype for r in rects}
    if len(dtypes) != 1:
        raise ValueError(f"the views' rectangles mix dtypes {sorted(map(str, dtypes))}")
    counts = np.array([len(r) for r in rects], dtype=np.int64)
    np.save(folder / "offsets.npy", np.concatenate([[0], np.cumsum(counts)]).astype(np.int64))
    np.save(folder / "rects.npy", np.concatenate(rects).reshape(-1, 4, 2))


def _manifest(
    dataset: GraspDataset,
    settings: PreparedSettings,
    root: Path,
    label_files: dict[str, list[Any]],
    rects: list[np.ndarray],
    sources: list[list[Any]],
) -> dict[str, Any]:
    label_names = list(label_files)
    position = {name: i for i, name in enumerate(label_names)}
    kept = [position[_relative(s.label_path, root)] for s in dataset.samples]
    # the labels of skipped samples count too: a change may give them a rectangle
    files = {name: [*entry[:3], position[name], entry[3]] for name, entry in label_files.items()}
    for label, sample_files in zip(kept, sources, strict=True):
        for path, size, mtime, digest in sample_files:
            files.setdefault(path, [path, size, mtime, label, digest])
    n = len(dataset)
    return {
        "format": "pegg prepared dataset",
        "format_version": FORMAT_VERSION,
        "pegg_version": pegg_version(),
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "settings": settings.record(),
        "root": root.as_posix(),
        "arrays": {
            "x": [n, channels_for(settings.modality), settings.input_size, settings.input_size],
            "rects": [int(sum(len(r) for r in rects)), 4, 2],
            "offsets": [n + 1],
        },
        "labels": label_names,
        "samples": {"names": [s.name for s in dataset.samples], "labels": kept},
        "sources": list(files.values()),
    }


def _swap_in(temp: Path, location: Path) -> None:
    """Rename ``temp`` to ``location``, moving an older ``location`` aside first."""
    old = None
    if location.exists():
        old = _scratch(location, "old")
        os.replace(location, old)
    os.replace(temp, location)
    atomic.fsync_folder(location.parent)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


# --- checking ----------------------------------------------------------------------------------


def _time(ns: int) -> str:
    return time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(ns / 1e9)) + f".{ns % 10**9:09d}"


def _read_manifest(location: Path) -> dict[str, Any]:
    with open(location / PREPARED_MANIFEST) as f:
        return json.load(f)


def check_prepared(
    location: Path | str,
    settings: PreparedSettings,
    root: Path | str,
    limit: int | None = None,
    verify: bool = False,
) -> list[str]:
    """What differs between the prepared folder ``location`` and the raw dataset under ``root``
    with ``settings`` (one line per difference; empty: it matches).

    Compared: the folder's completeness, its format and pegg versions, every setting, the
    dataset root, the list of label files (with Jacquard's ``limit``, a folder holding more
    samples after the first ``limit`` serves too) and the size and modification time of every
    source file the samples in use were made from; with ``verify``, also each file's content
    hash (reads every file: catches an edit that kept the size and modification time). Nothing
    but the manifest's presence is looked at when there is none.
    """
    location = Path(location).expanduser()
    root = Path(root).expanduser().resolve()
    if not (location / PREPARED_MANIFEST).is_file():
        left = list(location.parent.glob(f".{location.name}.tmp-*"))
        note = f" ({len(left)} unfinished preparation folder(s) beside it)" if left else ""
        return [f"no prepared dataset at {location}{note}"]
    try:
        manifest = _read_manifest(location)
    except (OSError, ValueError) as error:
        return [f"{location / PREPARED_MANIFEST} cannot be read: {error}"]
    if manifest.get("format_version") != FORMAT_VERSION:
        return [
            f"format version: {manifest.get('format_version')!r} in the folder, this pegg "
            f"writes {FORMAT_VERSION}"
        ]
    differences = []
    if manifest["pegg_version"] != pegg_version():
        differences.append(
            f"pegg version: prepared by {manifest['pegg_version']}, this is {pegg_version()}"
        )
    for key, wanted in settings.record().items():
        if manifest["settings"].get(key) != wanted:
            differences.append(
                f"{key}: {manifest['settings'].get(key)!r} in the folder, {wanted!r} asked"
            )
    if manifest["root"] != root.as_posix():
        differences.append(f"root: prepared from {manifest['root']}, {root.as_posix()} asked")
    differences += _check_arrays(location, manifest)
    current = [_relative(p, root) for p in source_labels(settings, root, limit)]
    cached = manifest["labels"][: len(current)] if limit is not None else manifest["labels"]
    if cached != current:
        new = sorted(set(current) - set(cached))
        gone = sorted(set(cached) - set(current))
        differences += [f"sample file {name} is new" for name in new]
        differences += [f"sample file {name} is no longer there" for name in gone]
        if not new and not gone:
            differences.append("the samples are in another order")
        return differences
    differences += _check_sources(manifest["sources"], root, len(current), verify)
    return differences


def _check_arrays(location: Path, manifest: dict[str, Any]) -> list[str]:
    problems = []
    for name, shape in manifest["arrays"].items():
        path = location / f"{name}.npy"
        try:
            array = np.load(path, mmap_mode="r")
        except (OSError, ValueError) as error:
            problems.append(f"{path} is missing or damaged ({error})")
            continue
        if list(array.shape) != shape:
            problems.append(f"{path} holds {list(array.shape)}; the manifest says {shape}")
    return problems


def _check_sources(
    sources: list[list[Any]], root: Path, labels_in_use: int, verify: bool = False
) -> list[str]:
    problems = []
    for path, size, mtime, label, digest in sources:
        if label >= labels_in_use:
            continue
        try:
            now_size, now_mtime = _stat(root / path)
        except OSError:
            problems.append(f"source file {path} is missing")
            continue
        if now_size != size:
            problems.append(f"source file {path} changed (size {size} -> {now_size} bytes)")
        elif now_mtime != mtime:
            problems.append(
                f"source file {path} changed (modified {_time(mtime)} -> {_time(now_mtime)})"
            )
        elif (verify or size <= HASHED_ALWAYS_BYTES) and content_hash(root / path) != digest:
            problems.append(
                f"source file {path} changed (its content, at the same size and modification time)"
            )
    return problems


def describe_differences(differences: Sequence[str], shown: int = 3) -> str:
    """The first ``shown`` differences joined by ``; `` and how many more there are."""
    more = len(differences) - shown
    return "; ".join(differences[:shown]) + (f"; and {more} more" if more > 0 else "")


# --- reading -----------------------------------------------------------------------------------


@dataclass
class PreparedSample(GraspSample):
    """A sample of a prepared dataset: ``rects`` are those of its ``S x S`` view (the cache keeps
    no source image) and ``row`` is its position in the arrays."""

    row: int


class PreparedDataset(GraspDataset[PreparedSample]):
    """The samples of a prepared folder (see the module docstring), augmented and encoded at load
    time like the raw dataset they were made from.

    Args:
        location: the prepared folder (check it first with :func:`check_prepared`).
        augment: random rotation and zoom (training only).
        seed: seed of the per-sample augmentation.
        limit: use only the samples of the first ``limit`` label files (Jacquard's ``limit``).
    """

    def __init__(
        self,
        location: Path | str,
        augment: bool = False,
        seed: int = 0,
        limit: int | None = None,
    ) -> None:
        self.location = Path(location).expanduser()
        manifest = _read_manifest(self.location)
        settings = manifest["settings"]
        self.root = Path(manifest["root"])
        offsets = np.load(self.location / "offsets.npy")
        rects = np.load(self.location / "rects.npy")
        names, label_index = manifest["samples"]["names"], manifest["samples"]["labels"]
        samples = [
            PreparedSample(
                name,
                self.root / manifest["labels"][label],
                rects[offsets[row] : offsets[row + 1]],
                row,
            )
            for row, (name, label) in enumerate(zip(names, label_index, strict=True))
            if limit is None or label < limit
        ]
        super().__init__(samples, settings["input_size"], settings["modality"], augment, seed)
        self._inputs: np.ndarray | None = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_inputs"] = None  # each process maps the file itself
        return state

    def network_input(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        if self._inputs is None:
            self._inputs = np.load(self.location / "x.npy", mmap_mode="r")
        sample: PreparedSample = self.samples[index]
        return self._inputs[sample.row], sample.rects

    def view(self, index: int, depth: bool, rgb: bool) -> View:
        raise NotImplementedError(
            f"{self.location} holds normalised network inputs, not the source images; read "
            "pictures from the raw dataset (prepared=false)"
        )
