"""A run's ``result.json``: written by training, read by the sweep tables.

The file holds ``status`` (``"ok"``, ``"diverged"`` or ``"failed"``), ``overrides`` (the run's
command-line overrides), ``best_checkpoint`` and ``last_checkpoint`` (paths, ``null`` when none
was written), and ``metrics`` (name -> value; accuracies are fractions in [0, 1]) or ``error``
(and for a failure ``traceback``). This module imports no torch, so the sweep tables can be
rebuilt without it.

A run never replaces another run's records: :func:`check_run_folder` refuses a folder that
already holds them (resuming in place, from a checkpoint inside the folder, is allowed).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from pegg import atomic
from pegg.errors import ConfigError

__all__ = [
    "RESULT_FILE",
    "RUN_RECORDS",
    "RunFolderInUse",
    "check_run_folder",
    "first_process",
    "output_dir",
    "read_result",
    "write_result",
]

RESULT_FILE = "result.json"

#: What a run writes into its folder (Hydra writes ``.hydra/``, a multirun ``multirun.yaml``).
RUN_RECORDS = (
    RESULT_FILE,
    "config.yaml",
    "checkpoints",
    "summary.json",
    "results.csv",
    ".hydra",
    "multirun.yaml",
)


def output_dir(cfg: DictConfig) -> Path:
    """The run's output folder, ``cfg.paths.output_dir`` (Hydra's run or job folder)."""
    return Path(str(cfg.paths.output_dir))


def write_result(folder: str | Path, payload: dict[str, Any]) -> Path:
    """Write ``payload`` as ``folder/result.json`` (values JSON cannot hold become strings),
    atomically (:mod:`pegg.atomic`)."""
    return atomic.write_json(Path(folder) / RESULT_FILE, payload, indent=2, default=str)


def read_result(folder: str | Path) -> Any:
    """The parsed ``folder/result.json``, or ``None`` when the run wrote none (it crashed).

    Raises ``json.JSONDecodeError`` when the file is not JSON.
    """
    path = Path(folder) / RESULT_FILE
    return json.loads(path.read_text()) if path.exists() else None


def first_process() -> bool:
    """Whether this is the first process of a job: the one that writes the run's records
    (the rank variables of DDP, SLURM and LSF, as Lightning reads them)."""
    names = ("RANK", "LOCAL_RANK", "SLURM_PROCID", "JSM_NAMESPACE_RANK")
    return next((os.environ[n] for n in names if n in os.environ), "0") == "0"


class RunFolderInUse(ConfigError):
    """The run's folder already holds another run's records."""


def check_run_folder(
    folder: str | Path,
    ckpt_path: Any = None,
    key: str = "hydra.run.dir",
    ignore: tuple[str, ...] = (),
    resumable: bool = True,
) -> None:
    """Refuse (:class:`RunFolderInUse` naming ``key``) a run into ``folder`` when it already holds
    another run's :data:`RUN_RECORDS` (those in ``ignore`` aside). Resuming in place, from a
    ``ckpt_path`` inside ``folder``, is allowed: the run continues its own records (the message
    suggests it when ``resumable``)."""
    folder = Path(folder)
    found = [name for name in RUN_RECORDS if name not in ignore and (folder / name).exists()]
    if not found:
        return
    if ckpt_path and folder.resolve() in Path(str(ckpt_path)).expanduser().resolve().parents:
        return
    resume = f", or resume it in place with ckpt_path={folder}/checkpoints/last.ckpt"
    raise RunFolderInUse(
        f"{key}={str(folder)!r} already holds a run ({', '.join(found)}); a run never replaces "
        f"another's records: choose a new folder or remove that one{resume if resumable else ''}"
    )
