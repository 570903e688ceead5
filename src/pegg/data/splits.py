"""Train / held-out splits of ``n`` samples (``docs/protocol.md`` section 3).

Both rules cut an ordered list of the sample positions ``0 .. n-1`` after its first
``floor(train_fraction * n)`` entries; they differ in the order:

- ``object``: the samples' own order (sorted by number: Cornell photographed one object after
  another, Jacquard's sorted files keep an object's images together), so the held-out part is one
  contiguous block;
- ``image``: a permutation drawn with ``seed``.

Cross-validation fold ``k`` rotates the start of the list by ``k`` held-out blocks before the cut
(fold 0 holds out the last block; fold 1 the first; fold 2 the second...). The folds
``0 .. num_folds - 1`` together hold out every sample. Returned index lists are sorted.
"""

from __future__ import annotations

import math

import numpy as np

from pegg.errors import ConfigError

__all__ = ["SPLITS", "image_wise_split", "num_folds", "object_wise_split", "split_indices"]

SPLITS = ("object", "image")


def _sizes(n: int, train_fraction: float) -> tuple[int, int]:
    if not 0.0 < train_fraction < 1.0:
        raise ConfigError(f"train_fraction must be in (0, 1); got {train_fraction}")
    n_train = int(math.floor(train_fraction * n))
    if n_train < 1 or n_train >= n:
        raise ConfigError(
            f"cannot split {n} samples with train_fraction={train_fraction}: "
            f"{n_train} train and {n - n_train} held out; both parts need at least one sample"
        )
    return n_train, n - n_train


def num_folds(n: int, train_fraction: float = 0.9) -> int:
    """Number of distinct cross-validation folds of ``n`` samples."""
    _, n_held = _sizes(n, train_fraction)
    return math.ceil(n / n_held)


def _cut(order: np.ndarray, train_fraction: float, fold: int) -> tuple[list[int], list[int]]:
    n = len(order)
    n_train, n_held = _sizes(n, train_fraction)
    folds = math.ceil(n / n_held)
    if not isinstance(fold, int) or not 0 <= fold < folds:
        raise ConfigError(
            f"fold must be an integer in [0, {folds - 1}] for {n} samples with "
            f"train_fraction={train_fraction}; got {fold!r}"
        )
    rotated = np.roll(order, -fold * n_held)
    return sorted(rotated[:n_train].tolist()), sorted(rotated[n_train:].tolist())


def object_wise_split(
    n: int, train_fraction: float = 0.9, fold: int = 0
) -> tuple[list[int], list[int]]:
    """``(train, held_out)`` positions: contiguous blocks of the sorted samples."""
    return _cut(np.arange(n), train_fraction, fold)


def image_wise_split(
    n: int, train_fraction: float = 0.9, seed: int = 0, fold: int = 0
) -> tuple[list[int], list[int]]:
    """``(train, held_out)`` positions: the samples shuffled with ``seed``, then cut."""
    return _cut(np.random.default_rng(seed).permutation(n), train_fraction, fold)


def split_indices(
    n: int, split: str, train_fraction: float = 0.9, fold: int = 0, seed: int = 0
) -> tuple[list[int], list[int]]:
    """``(train, held_out)`` positions for ``split`` = ``object`` or ``image``."""
    if split == "object":
        return object_wise_split(n, train_fraction, fold)
    if split == "image":
        return image_wise_split(n, train_fraction, seed, fold)
    raise ConfigError(f"unknown split {split!r}; expected one of: {', '.join(SPLITS)}")
