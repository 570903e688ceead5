"""``python -m pegg.sweeps <sweep folder>``: rebuild an existing sweep's table and chart (the
library: :func:`pegg.sweeps.rebuild.rebuild_results`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from pegg.cli.arguments import CommandParser
from pegg.errors import ConfigError, one_line_errors
from pegg.sweeps.options import OVERRIDABLE

__all__ = ["main"]


@one_line_errors
def main(argv: Sequence[str] | None = None) -> int:
    parser = CommandParser(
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
    from pegg.sweeps.rebuild import rebuild_results  # Hydra's callback and matplotlib

    try:
        rebuild_results(args.sweep_dir, **{k: getattr(args, k) for k in OVERRIDABLE})
    except (FileNotFoundError, ValueError) as error:
        raise ConfigError(f"{args.sweep_dir}: {error}") from None
    return 0
