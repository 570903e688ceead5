"""The shared grasp dataset: sample records, training targets, batching and epoch sampling.

A :class:`GraspDataset` item is a dict::

    {"x": FloatTensor (C, S, S),        # normalise.make_input for the modality
     "target": FloatTensor (4, S, S),   # pegg.encoding.grasp_targets of the rects
     "rects": FloatTensor (N, 4, 2),    # positive rectangles (row, col) px after crop/augmentation
     "index": int}                      # position of the sample in this dataset

Keys are a position ``i`` or ``(i, epoch, draw)`` (what :class:`EpochSampler` yields): the
augmentation of a sample is drawn from ``(seed, i, epoch, draw)`` so it is reproducible with any
number of workers and differs between epochs. Subclasses read the files of one dataset format and
return the unaugmented view (crop or resize to ``S x S``) through ``_view``.
"""

from __future__ import annotations

import copy
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Generic, TypeVar

import cv2
import numpy as np
import torch
from torch.utils.data import Dataset, Sampler, default_collate, get_worker_info

from pegg.data.augment import Augmentation, sample_rng
from pegg.data.files import imread_quietly
from pegg.data.holes import apply_hole_rule
from pegg.data.normalise import channels_for, check_modality, make_input, needs_depth, needs_rgb
from pegg.encoding import grasp_targets
from pegg.errors import ConfigError, DataError

__all__ = [
    "EpochSampler",
    "GraspDataset",
    "GraspSample",
    "View",
    "collate_grasps",
    "png_size",
    "read_depth",
    "read_network_depth",
    "read_rgb",
    "resize_square",
]

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@dataclass
class GraspSample:
    """One sample: a name, its label file and its positive rectangles ``(N, 4, 2)`` (row, col) in
    the pixels of its source image."""

    name: str
    label_path: Path
    rects: np.ndarray


@dataclass
class View:
    """The unaugmented ``S x S`` view of a sample: depth ``(S, S)`` float32 metres, colour
    ``(S, S, 3)`` uint8 RGB (either ``None`` when not requested) and rectangles ``(N, 4, 2)``."""

    depth: np.ndarray | None
    rgb: np.ndarray | None
    rects: np.ndarray


def png_size(path: Path) -> tuple[int, int]:
    """``(height, width)`` of a PNG image from its header, without decoding it; an unreadable or
    non-PNG file raises :class:`~pegg.errors.DataError` naming it."""
    try:
        with open(path, "rb") as f:
            head = f.read(24)
    except OSError as error:
        raise DataError(f"{path}: cannot read the image ({error.strerror or error})") from None
    if len(head) < 24 or head[:8] != _PNG_SIGNATURE or head[12:16] != b"IHDR":
        raise DataError(f"{path}: not a PNG file (bad or truncated header, {len(head)} bytes)")
    return int.from_bytes(head[20:24], "big"), int.from_bytes(head[16:20], "big")


def _decode(path: Path, flags: int, what: str) -> np.ndarray:
    """:func:`~pegg.data.files.imread_quietly`; a missing, empty, truncated or foreign file
    raises :class:`~pegg.errors.DataError` naming it and saying what was expected."""
    image = imread_quietly(path, flags)
    if image is not None:
        return image
    path = Path(path)
    if not path.exists():
        state = "the file is missing"
    elif path.stat().st_size == 0:
        state = "the file is empty (0 bytes)"
    else:
        state = f"the file is corrupt, truncated or not an image ({path.stat().st_size} bytes)"
    raise DataError(f"{path}: {state}; expected {what}")


def read_rgb(path: Path) -> np.ndarray:
    """Colour image ``(H, W, 3)`` uint8 in RGB order; an unreadable file raises
    :class:`~pegg.errors.DataError` naming it."""
    image = _decode(path, cv2.IMREAD_COLOR, "a colour image (PNG)")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def read_depth(path: Path) -> np.ndarray:
    """Single-channel depth image ``(H, W)`` as float32 (a float TIFF: metres); an unreadable
    file raises :class:`~pegg.errors.DataError` naming it."""
    depth = _decode(path, cv2.IMREAD_UNCHANGED, "a one-channel depth image (float TIFF, metres)")
    if depth.ndim != 2:
        raise DataError(f"{path}: depth image of shape {depth.shape}; expected one channel (H, W)")
    return depth.astype(np.float32, copy=False)


def read_network_depth(path: Path, holes: str = "fill") -> np.ndarray:
    """:func:`read_depth` with the holes treated by ``holes``, the rule inference uses too
    (:func:`pegg.data.holes.apply_hole_rule`); a file without one valid pixel raises
    :class:`~pegg.errors.DataError` naming it (rule ``fill``)."""
    depth = read_depth(path)
    try:
        return apply_hole_rule(depth, holes)
    except ValueError:
        raise DataError(
            f"{path}: the depth image has no valid pixel; expected positive depths in metres"
        ) from None


def resize_square(image: np.ndarray, size: int) -> np.ndarray:
    """Resize an image to ``size x size`` (area averaging when shrinking, bilinear otherwise)."""
    if image.shape[:2] == (size, size):
        return image
    shrink = size < image.shape[0]
    interpolation = cv2.INTER_AREA if shrink else cv2.INTER_LINEAR
    return cv2.resize(image, (size, size), interpolation=interpolation)


def collate_grasps(batch: Sequence[dict[str, Any]] | dict[str, Any]) -> dict[str, Any]:
    """Batch dataset items: ``x`` ``(B, C, S, S)``, ``target`` ``(B, 4, S, S)``, ``index``
    ``(B,)`` int64 stacked; ``rects`` a list of ``B`` tensors ``(N_i, 4, 2)``. A batch that
    :meth:`GraspDataset.__getitems__` made already (a dict) is returned as it is. In a loader
    worker ``x`` and ``target`` are stacked straight into shared memory (``default_collate``)."""
    if isinstance(batch, dict):
        return batch
    return {
        "x": default_collate([item["x"] for item in batch]),
        "target": default_collate([item["target"] for item in batch]),
        "rects": [item["rects"] for item in batch],
        "index": torch.tensor([item["index"] for item in batch], dtype=torch.int64),
    }


class EpochSampler(Sampler):
    """Shuffling sampler yielding keys ``(index, epoch, draw)`` for augmented training.

    Each epoch draws ``num_samples`` positions (default: ``n``, one pass) from successive
    permutations of ``0 .. n-1`` seeded by ``(seed, epoch, draw)``. Lightning calls
    :meth:`set_epoch` before every epoch; without it the epoch advances by one per iteration.
    """

    def __init__(self, n: int, seed: int = 0, num_samples: int | None = None) -> None:
        if n < 1:
            raise ValueError(f"cannot sample from an empty dataset (n={n})")
        if num_samples is not None and num_samples < 1:
            raise ValueError(f"num_samples must be positive or None; got {num_samples}")
        self.n = n
        self.seed = seed
        self.num_samples = num_samples or n
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)

    def __len__(self) -> int:
        return self.num_samples

    def __iter__(self) -> Iterator[tuple[int, int, int]]:
        epoch, self.epoch = self.epoch, self.epoch + 1
        emitted, draw = 0, 0
        while emitted < self.num_samples:
            order = np.random.default_rng([self.seed, epoch, draw]).permutation(self.n)
            for index in order[: self.num_samples - emitted].tolist():
                yield (index, epoch, draw)
            emitted += min(self.n, self.num_samples - emitted)
            draw += 1


def check_fits(input_size: int, side: int, images: str, advice: str = "") -> None:
    """The data's own input-size rule: a network input of side ``input_size`` must fit in images
    whose smaller side is ``side`` (pixels), else a ``ConfigError`` that names the ``images``
    (e.g. ``the image <path> (640x480)``) and ends with ``advice``. Whether a model takes that
    side is the model registry's rule (:func:`pegg.models.check_input_size`)."""
    if input_size > side:
        raise ConfigError(
            f"input_size={input_size} is larger than {images}; use input_size <= {side}{advice}"
        )


SampleT = TypeVar("SampleT", bound=GraspSample)
"""The sample record of a dataset format (:class:`GraspSample` or a subclass)."""


class GraspDataset(Dataset, Generic[SampleT]):
    """Base of the grasp datasets (see the module docstring for the items), over sample records
    of type ``SampleT``.

    Args:
        samples: the sample records; samples without a rectangle are skipped with one warning.
        input_size: side ``S`` of the square network input, pixels.
        modality: ``d``, ``rgb`` or ``rgbd`` (see :mod:`pegg.data.normalise`).
        augment: apply :class:`~pegg.data.augment.Augmentation` (training only).
        seed: seed of the per-sample augmentation.
    """

    def __init__(
        self,
        samples: Sequence[SampleT],
        input_size: int,
        modality: str,
        augment: bool = False,
        seed: int = 0,
    ) -> None:
        if not isinstance(input_size, int) or isinstance(input_size, bool) or input_size <= 0:
            raise ValueError(f"input_size must be a positive integer (pixels); got {input_size!r}")
        self.input_size = input_size
        self.modality = check_modality(modality)
        self.augment = bool(augment)
        self.augmentation = Augmentation()
        self.seed = int(seed)
        self.samples = self._drop_empty(list(samples))

    def _drop_empty(self, samples: list[SampleT]) -> list[SampleT]:
        kept = [s for s in samples if len(s.rects)]
        empty = [s for s in samples if not len(s.rects)]
        if empty:
            shown = ", ".join(str(s.label_path) for s in empty[:3])
            more = f" and {len(empty) - 3} more" if len(empty) > 3 else ""
            warnings.warn(
                f"{type(self).__name__}: skipped {len(empty)} of {len(samples)} samples with no "
                f"valid grasp rectangle: {shown}{more}",
                stacklevel=3,
            )
        return kept

    def view(self, index: int, depth: bool, rgb: bool) -> View:
        """The unaugmented view of the sample at position ``index`` (``0 .. len - 1``): its depth
        (when ``depth``) and colour (when ``rgb``) images cropped or resized to ``S`` and its
        rectangles in those pixels; implemented by each dataset format."""
        raise NotImplementedError

    def __len__(self) -> int:
        return len(self.samples)

    def sample_name(self, index: int) -> str:
        """Name of sample ``index`` (e.g. ``pcd0100`` or ``0_<object>``)."""
        return self.samples[self._position(index)].name

    def _position(self, index: Any) -> int:
        position = int(index)
        if not 0 <= position < len(self.samples):
            raise IndexError(f"index {index} out of range for {len(self.samples)} samples")
        return position

    def network_input(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """Unaugmented network input ``(C, S, S)`` float32 and rectangles ``(N, 4, 2)`` of the
        sample at position ``index``: :func:`~pegg.data.normalise.make_input` of its
        :meth:`view` (a prepared dataset reads them from its arrays instead). What a prepared
        dataset stores and the loader augments."""
        view = self.view(index, needs_depth(self.modality), needs_rgb(self.modality))
        return make_input(view.depth, view.rgb, self.modality), view.rects

    def _fill(
        self, key: int | tuple[int, ...], x: np.ndarray, target: np.ndarray
    ) -> tuple[torch.Tensor, int]:
        """Write the input and targets of the sample at ``key`` into ``x`` ``(C, S, S)`` and
        ``target`` ``(4, S, S)``; returns its rectangles (a float32 tensor) and position."""
        index, *stream = key if isinstance(key, tuple) else (key,)
        index = self._position(index)
        image, rects = self.network_input(index)
        if self.augment:
            rng = sample_rng(self.seed, index, *stream)
            _, rects = self.augmentation(image, rects, rng, out=x)
        else:
            x[...] = image
        grasp_targets(rects, self.input_size, out=target)
        return torch.from_numpy(np.asarray(rects, dtype=np.float32)), index

    def _buffers(self, n: int) -> tuple[torch.Tensor, torch.Tensor]:
        """Uninitialised ``x`` ``(n, C, S, S)`` and ``target`` ``(n, 4, S, S)`` float32; in a
        loader worker in shared memory, which the main process then maps without a copy."""
        size = self.input_size
        x = torch.empty(n, channels_for(self.modality), size, size, dtype=torch.float32)
        target = torch.empty(n, 4, size, size, dtype=torch.float32)
        if get_worker_info() is not None:
            x.share_memory_()
            target.share_memory_()
        return x, target

    def __getitem__(self, key: int | tuple[int, ...]) -> dict[str, Any]:
        x, target = self._buffers(1)
        rects, index = self._fill(key, x[0].numpy(), target[0].numpy())
        return {"x": x[0], "target": target[0], "rects": rects, "index": index}

    def __getitems__(self, keys: Sequence[int | tuple[int, ...]]) -> dict[str, Any]:
        """The batch of ``keys`` as :func:`collate_grasps` makes it, each sample written in
        place (what a ``DataLoader`` calls for a batch: no per-sample arrays to stack)."""
        x, target = self._buffers(len(keys))
        filled = [
            self._fill(key, xs, ts)
            for key, xs, ts in zip(keys, x.numpy(), target.numpy(), strict=True)
        ]
        return {
            "x": x,
            "target": target,
            "rects": [rects for rects, _ in filled],
            "index": torch.tensor([index for _, index in filled], dtype=torch.int64),
        }

    def load_rgb(self, index: int) -> np.ndarray:
        """Colour view ``(S, S, 3)`` uint8 RGB of sample ``index`` (cropped or resized,
        unaugmented), for pictures."""
        image = self.view(self._position(index), depth=False, rgb=True).rgb
        assert image is not None, "view() returns the images it is asked for"
        return image

    def load_depth(self, index: int) -> np.ndarray:
        """Depth view ``(S, S)`` float32 metres of sample ``index`` (cropped or resized,
        unaugmented), for pictures."""
        image = self.view(self._position(index), depth=True, rgb=False).depth
        assert image is not None, "view() returns the images it is asked for"
        return image

    def subset(
        self,
        indices: Sequence[int],
        augment: bool | None = None,
        augmentation: Augmentation | None = None,
    ) -> GraspDataset[SampleT]:
        """A dataset of the samples at ``indices`` (renumbered ``0 ..``), optionally changing
        ``augment`` and the ``augmentation`` it applies; the files are not read again."""
        subset = copy.copy(self)
        subset.samples = [self.samples[self._position(i)] for i in indices]
        if augment is not None:
            subset.augment = bool(augment)
        if augmentation is not None:
            subset.augmentation = augmentation
        return subset
