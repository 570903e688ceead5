"""What the Hydra entry points share: the config folder and the error report."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pegg.training.checks import ConfigError

__all__ = ["CONFIG_DIR", "config_dir", "report_config_errors"]


def config_dir() -> Path:
    """The Hydra config root: ``$PEGG_CONFIG_DIR`` if set; else the configs an installed wheel
    ships as package data (``pegg/conf/``); else the source checkout's ``conf/``."""
    if override := os.environ.get("PEGG_CONFIG_DIR"):
        return Path(override).resolve()
    installed = Path(__file__).parents[1] / "conf"
    if installed.is_dir():
        return installed.resolve()
    return (Path(__file__).parents[3] / "conf").resolve()


#: The folder holding ``train.yaml``, ``eval.yaml`` and one sub-folder per config group.
CONFIG_DIR = str(config_dir())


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
