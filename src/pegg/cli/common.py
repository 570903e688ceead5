"""What the Hydra entry points share: the config folder and the error report."""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pegg.training.checks import ConfigError

#: ``conf/`` of the repository (reached through the package so console scripts find it too);
#: ``PEGG_CONFIG_DIR`` points the entry points at another copy.
CONFIG_DIR = str(
    Path(os.environ.get("PEGG_CONFIG_DIR", Path(__file__).parents[1] / "conf")).resolve()
)


def report_config_errors(task: Callable[[Any], Any]) -> Callable[[Any], Any]:
    """Run ``task``; a :class:`ConfigError` prints one clear line and exits with status 2."""

    def wrapped(cfg: Any) -> Any:
        try:
            return task(cfg)
        except ConfigError as error:
            print(f"pegg: configuration error: {error}", file=sys.stderr)
            sys.exit(2)

    wrapped.__name__ = task.__name__
    wrapped.__doc__ = task.__doc__
    return wrapped


#: Config groups whose options are numbers (``conf/input_size/480.yaml``). Hydra reads
#: ``input_size=480`` as an integer, which cannot name a group option, so the entry points quote
#: such values (``input_size='480'``, ``input_size='224','480'`` in a sweep) before Hydra
#: parses them.
NUMERIC_GROUPS = ("input_size",)
_NUMERIC_CHOICE = re.compile(rf"^(\+{{0,2}}(?:{'|'.join(NUMERIC_GROUPS)}))=(\d+(?:,\d+)*)$")


def quote_numeric_choices(argv: list[str]) -> list[str]:
    """``input_size=480`` -> ``input_size='480'`` (and comma lists for sweeps); others unchanged."""

    def quote(arg: str) -> str:
        match = _NUMERIC_CHOICE.match(arg)
        if not match:
            return arg
        return f"{match[1]}=" + ",".join(f"'{v}'" for v in match[2].split(","))

    return [quote(arg) for arg in argv]


def hydra_entry(main: Callable[[], Any]) -> Callable[[], Any]:
    """Wrap a ``@hydra.main`` function so that numeric group choices work on the command line."""

    def run() -> Any:
        sys.argv[1:] = quote_numeric_choices(sys.argv[1:])
        return main()

    run.__doc__ = main.__doc__
    return run
