"""The transfer benchmark's held-out sets: ``pegg-synth`` presets generated once, then reused.

Each set is the :data:`pegg.data.synthetic.generator.PRESETS` entry of its name with the
benchmark's scene count, seed and (optionally) image side. ``realistic`` is the training ranges
themselves at the benchmark's seed (the in-distribution reference); each ``transfer_*`` preset
moves one setting outside them (``docs/synthetic.md``). A folder is reused only when its
manifest records exactly the generation arguments asked for (the same check as
``SyntheticDataModule``); a stopped generation is generated again, and a folder holding another
set is refused.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pegg.data.manifest import IncompleteDatasetError, check_complete, read_manifest
from pegg.data.synthetic import generate_dataset, generation_arguments
from pegg.data.synthetic.generator import PRESETS
from pegg.errors import UserError
from pegg.transfer.options import BENCHMARK_SEED, DEFAULT_SCENES, SETS

__all__ = [
    "BENCHMARK_SEED",
    "DEFAULT_SCENES",
    "SETS",
    "BenchmarkSet",
    "SetError",
    "ensure_set",
    "set_arguments",
]


class SetError(UserError):
    """A benchmark set folder holding another set."""

    kind = "transfer benchmark"


@dataclass(frozen=True)
class BenchmarkSet:
    """A set on disk: its preset ``name``, folder ``root`` and whether this run ``generated``
    it (else it was reused)."""

    name: str
    root: Path
    generated: bool


def set_arguments(name: str, scenes: int, seed: int, size: int | None = None) -> dict[str, Any]:
    """The :func:`~pegg.data.synthetic.generate_dataset` arguments (without ``out``) of set
    ``name``: its preset with ``scenes``, ``seed`` and, if given, the image side ``size``."""
    if name not in SETS:
        raise SetError(f"set {name!r}: expected one of {', '.join(SETS)}")
    arguments = dict(PRESETS[name])
    arguments.update(scenes=int(scenes), seed=int(seed))
    if size is not None:
        arguments["size"] = int(size)
    return arguments


def set_folder(data_dir: Path, arguments: dict[str, Any], name: str) -> Path:
    """Where set ``name`` with ``arguments`` lives under ``data_dir`` (named for its size,
    scene count and seed, so other sizes do not collide)."""
    side = arguments.get("size", 1024)
    return Path(data_dir) / f"{name}_{side}px_{arguments['scenes']}_seed{arguments['seed']}"


def ensure_set(
    name: str,
    data_dir: Path,
    scenes: int,
    seed: int = BENCHMARK_SEED,
    size: int | None = None,
    workers: int = 1,
    progress: bool = True,
) -> BenchmarkSet:
    """Set ``name`` under ``data_dir``: reused when its manifest records these arguments,
    generated when missing or stopped; :class:`SetError` when the folder holds another set."""
    arguments = set_arguments(name, scenes, seed, size)
    root = set_folder(data_dir, arguments, name)
    manifest = read_manifest(root)
    stopped = False
    if manifest is not None:
        try:
            check_complete(root)
        except IncompleteDatasetError:
            stopped = True
        if not stopped:
            wanted = generation_arguments(**arguments)
            differences = [k for k, v in wanted.items() if manifest.get(k) != v]
            if differences:
                raise SetError(
                    f"{root} holds a pegg-synth set generated with other settings "
                    f"({', '.join(differences)}); delete it or give another --data-dir"
                )
            return BenchmarkSet(name, root, generated=False)
    elif root.exists() and any(root.iterdir()):
        raise SetError(f"{root} exists and holds no pegg-synth set; give another --data-dir")
    generate_dataset(out=root, overwrite=stopped, progress=progress, workers=workers, **arguments)
    return BenchmarkSet(name, root, generated=True)
