"""What the Hydra entry points share: the config folder, the error report and the run-folder
guard (a Hydra callback, ``hydra.callbacks.fresh_run_folder`` in ``conf/hydra/default.yaml``)."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from pegg.errors import UserError, full_tracebacks, one_line_errors, report_and_exit
from pegg.training.results import check_run_folder, first_process
from pegg.training.run_lock import claimed_run_folder

__all__ = [
    "CONFIG_DIR",
    "FreshRunFolder",
    "config_dir",
    "report_user_errors",
    "take_debug_flag",
]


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


def take_debug_flag(argv: list[str] = sys.argv) -> None:
    """``--debug`` on the command line: removed (Hydra does not know it) and turned into
    ``HYDRA_FULL_ERROR=1``, so errors keep their tracebacks."""
    if "--debug" in argv:
        argv.remove("--debug")
        os.environ["HYDRA_FULL_ERROR"] = "1"


def report_user_errors(task: Callable[[Any], Any]) -> Callable[[Any], Any]:
    """Run the Hydra task ``task``; a :class:`~pegg.errors.UserError` (a configuration value,
    a data file, a checkpoint; also one raised in a loader worker or wrapped by Hydra's
    ``instantiate``) prints one line on stderr and exits with status 2 (3 for a diverged
    training). ``HYDRA_FULL_ERROR=1`` or ``--debug`` keeps the traceback (see
    :func:`pegg.errors.one_line_errors`)."""

    wrapped = one_line_errors(task)
    wrapped.__name__ = task.__name__
    wrapped.__doc__ = task.__doc__
    return wrapped


class FreshRunFolder(Callback):
    """Hydra callback: claim ``hydra.run.dir`` (or a multirun's ``hydra.sweep.dir``) with the
    run lock (:mod:`pegg.training.run_lock`) for the run's life, refusing, before Hydra writes
    anything, a folder that a running run holds or that already holds a run's records, with one
    line and exit status 2. Resuming in place (``ckpt_path`` inside that folder) is allowed;
    evaluation sets ``resume_key: null`` (its ``ckpt_path`` is what it scores, not a run it
    continues)."""

    def __init__(self, resume_key: str | None = "ckpt_path") -> None:
        self.resume_key = resume_key
        self._claims = ExitStack()

    def _check(self, config: DictConfig, key: str) -> None:
        if not first_process():
            return
        folder = Path(str(config.hydra[key].dir))

        def check() -> None:
            check_run_folder(
                folder,
                config.get(self.resume_key) if self.resume_key else None,
                f"hydra.{key}.dir",
                resumable=key == "run" and self.resume_key is not None,
            )

        try:
            self._claims.enter_context(claimed_run_folder(folder, check, f"hydra.{key}.dir"))
        except UserError as error:
            if full_tracebacks():
                raise
            report_and_exit(error)

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        self._check(config, "run")

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        self._check(config, "sweep")

    def on_run_end(self, config: DictConfig, **kwargs: Any) -> None:
        self._claims.close()

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        self._claims.close()
