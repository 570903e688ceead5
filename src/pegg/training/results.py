"""A run's ``result.json``: written by training, read by the sweep tables.

The file holds ``status`` (``"ok"`` or ``"failed"``), ``overrides`` (the run's command-line
overrides), and either ``metrics`` (name -> value; accuracies are fractions in [0, 1]) and the
checkpoint paths, or ``error`` and ``traceback``. This module imports no torch, so the sweep
tables can be rebuilt without it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

__all__ = ["RESULT_FILE", "output_dir", "read_result", "write_result"]

RESULT_FILE = "result.json"


def output_dir(cfg: DictConfig) -> Path:
    """The run's output folder, ``cfg.paths.output_dir`` (Hydra's run or job folder)."""
    return Path(str(cfg.paths.output_dir))


def write_result(folder: str | Path, payload: dict[str, Any]) -> Path:
    """Write ``payload`` as ``folder/result.json`` (values JSON cannot hold become strings)."""
    path = Path(folder) / RESULT_FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(payload, indent=2, default=str))
    return path


def read_result(folder: str | Path) -> Any:
    """The parsed ``folder/result.json``, or ``None`` when the run wrote none (it crashed).

    Raises ``json.JSONDecodeError`` when the file is not JSON.
    """
    path = Path(folder) / RESULT_FILE
    return json.loads(path.read_text()) if path.exists() else None
