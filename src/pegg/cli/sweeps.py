"""``python -m pegg.sweeps <sweep folder>``: rebuild an existing sweep's table and chart (the
library: :func:`pegg.sweeps.rebuild.rebuild_results`)."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from pegg.sweeps.rebuild import OVERRIDABLE, rebuild_results

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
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
    try:
        rebuild_results(args.sweep_dir, **{k: getattr(args, k) for k in OVERRIDABLE})
    except (FileNotFoundError, ValueError) as error:
        parser.exit(2, f"pegg.sweeps: {error}\n")
    return 0
