"""``python -m pegg.sweeps <sweep folder>``: rebuild an existing sweep's table and chart.

Settings not given on the command line come from the sweep's ``multirun.yaml`` (its
``SweepResults`` callback), so an interrupted sweep gets the table it would have had.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from pegg.sweeps.callback import SweepResults

__all__ = ["main"]

#: How sweep configs name the callback (its public path, re-exported by ``pegg.sweeps``).
CALLBACK_TARGET = "pegg.sweeps.SweepResults"


def _saved_settings(sweep_dir: Path) -> dict[str, Any]:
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


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m pegg.sweeps",
        description="Rebuild results.csv/.md/.png of an existing sweep directory. Settings not "
        "given come from the sweep's multirun.yaml (its SweepResults callback).",
    )
    parser.add_argument("sweep_dir", type=Path)
    parser.add_argument("--rows", help="override key whose values are the table's rows")
    parser.add_argument("--columns", help="override key whose values are the table's columns")
    parser.add_argument("--metric", help="metric of result.json to show (default test/acc)")
    parser.add_argument("--title")
    args = parser.parse_args(argv)
    settings = _saved_settings(args.sweep_dir)
    if any(getattr(args, k) not in (None, settings.get(k)) for k in ("rows", "columns")):
        settings.pop("published", None)  # the saved figures belong to the saved layout
    settings.update(
        {
            k: v
            for k in ("rows", "columns", "metric", "title")
            if (v := getattr(args, k)) is not None
        }
    )
    try:
        SweepResults(**settings).report(args.sweep_dir)
    except (FileNotFoundError, ValueError) as error:
        parser.exit(2, f"pegg.sweeps: {error}\n")
