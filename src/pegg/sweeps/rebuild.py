"""Rebuilding an existing (e.g. interrupted) sweep's table and chart (``python -m pegg.sweeps``).

Settings not given come from the sweep's ``multirun.yaml`` (its ``SweepResults`` callback), so
an interrupted sweep gets the table it would have had.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from pegg.sweeps.callback import SweepResults
from pegg.sweeps.options import OVERRIDABLE

__all__ = ["CALLBACK_TARGET", "rebuild_results", "saved_settings"]

#: How sweep configs name the callback (its public path, re-exported by ``pegg.sweeps``).
CALLBACK_TARGET = "pegg.sweeps.SweepResults"


def saved_settings(sweep_dir: Path) -> dict[str, Any]:
    """The SweepResults arguments in the sweep's ``multirun.yaml`` (empty when there are none)."""
    path = sweep_dir / "multirun.yaml"
    if not path.exists():
        return {}
    config = yaml.safe_load(path.read_text()) or {}
    callbacks = (config.get("hydra") or {}).get("callbacks") or {}
    for settings in callbacks.values():
        if isinstance(settings, dict) and settings.get("_target_") == CALLBACK_TARGET:
            return {k: v for k, v in settings.items() if k != "_target_"}
    return {}


def rebuild_results(sweep_dir: Path, **overrides: str | None) -> dict[str, Path]:
    """Write ``results.csv/.md/.png`` of ``sweep_dir`` with its saved settings, each of
    :data:`OVERRIDABLE` given (not ``None``) replacing the saved one; a new ``rows`` or
    ``columns`` drops the saved published figures (they belong to the saved layout). Returns
    the paths written; ``FileNotFoundError`` / ``ValueError`` for a folder without jobs or bad
    settings."""
    unknown = set(overrides) - set(OVERRIDABLE)
    if unknown:
        raise TypeError(f"rebuild_results: unknown settings {sorted(unknown)}")
    settings = saved_settings(sweep_dir)
    if any(overrides.get(k) not in (None, settings.get(k)) for k in ("rows", "columns")):
        settings.pop("published", None)
    settings.update({k: v for k, v in overrides.items() if v is not None})
    return SweepResults(**settings).report(sweep_dir)
