"""What the Hydra entry points share: the config folder, the error report and the run-folder
guard (a Hydra callback, ``hydra.callbacks.fresh_run_folder`` in ``conf/hydra/default.yaml``)."""

from __future__ import annotations

import os
import sys
import warnings
from collections.abc import Callable
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from hydra import compose, initialize_config_dir
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException, MissingConfigException
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from pegg.cli.config_help import config_dir
from pegg.errors import (
    ConfigError,
    UserError,
    closest_names,
    full_tracebacks,
    one_line_errors,
    report_and_exit,
)
from pegg.training.results import check_run_folder, first_process
from pegg.training.run_lock import claimed_run_folder

__all__ = [
    "CONFIG_DIR",
    "FreshRunFolder",
    "check_command_line",
    "config_dir",
    "report_user_errors",
    "take_debug_flag",
]


#: The folder holding ``train.yaml``, ``eval.yaml`` and one sub-folder per config group.
CONFIG_DIR = str(config_dir())


def take_debug_flag(argv: list[str] = sys.argv) -> None:
    """``--debug`` on the command line: removed (Hydra does not know it) and turned into
    ``HYDRA_FULL_ERROR=1``, so errors keep their tracebacks."""
    if "--debug" in argv:
        argv.remove("--debug")
        os.environ["HYDRA_FULL_ERROR"] = "1"


#: Hydra's options besides ``-m`` / ``--multirun``: a command line with one is left to Hydra.
_MULTIRUN = ("-m", "--multirun")
#: Every option Hydra's own parser takes (``--help``); anything else starting with ``-`` is a
#: bad argument.
HYDRA_OPTIONS = (
    "-h", "--help", "--hydra-help", "--version", "-c", "--cfg", "--resolve", "-p", "--package",
    "-r", "--run", "-m", "--multirun", "-sc", "--shell-completion", "-cp", "--config-path",
    "-cn", "--config-name", "-cd", "--config-dir", "--experimental-rerun", "-i", "--info",
)  # fmt: skip


def check_options(args: list[str], prog: str) -> None:
    """Refuse (``ConfigError``) an argument that starts with ``-`` and is none of Hydra's
    options (:data:`HYDRA_OPTIONS`, also as ``--option=value``)."""
    for arg in args:
        if arg.startswith("-") and arg.partition("=")[0] not in HYDRA_OPTIONS:
            raise ConfigError(
                f"{arg}: not an option of {prog}; expected KEY=VALUE overrides or one of "
                f"Hydra's options{closest_names(arg, HYDRA_OPTIONS)} (see {prog} --help)"
            )


def check_command_line(
    config_name: str,
    check_values: Callable[[DictConfig], None] | None = None,
    argv: list[str] | None = None,
) -> None:
    """Compose ``config_name`` with the overrides of ``argv`` as Hydra will, before it runs:
    a missing config folder, an unknown key or group option, an override Hydra cannot parse, a
    run folder that is a file or a value ``check_values`` refuses ends the command with one
    ``pegg: configuration error`` line naming the closest valid names, exit status 2.

    An argument starting with ``-`` that is none of Hydra's options is the same one line
    (:func:`check_options`). A sweep's swept values are left to each job's own checks; a
    command line with other Hydra options (``--cfg``, ``-cn`` ...) is left to Hydra. ``argv``:
    ``sys.argv`` if ``None``."""
    argv = sys.argv if argv is None else argv
    args = argv[1:]
    try:
        check_options(args, Path(argv[0]).name if argv else config_name)
    except ConfigError as error:
        report_and_exit(error)
    if any(a.startswith("-") and a not in _MULTIRUN for a in args):
        return
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            _check_command_line(config_name, check_values, args)
    except UserError as error:
        if full_tracebacks():
            raise
        report_and_exit(error)


def _check_command_line(
    config_name: str, check_values: Callable[[DictConfig], None] | None, args: list[str]
) -> None:
    folder = Path(CONFIG_DIR)
    if not (folder / f"{config_name}.yaml").is_file():
        given = os.environ.get("PEGG_CONFIG_DIR")
        key = f"PEGG_CONFIG_DIR: {given!r}" if given is not None else f"config folder {folder}"
        raise ConfigError(
            f"{key}, expected a folder holding {config_name}.yaml and the config groups "
            "(unset PEGG_CONFIG_DIR to use the shipped configs)"
        )
    multirun = any(a in _MULTIRUN for a in args)
    overrides = [a for a in args if a not in _MULTIRUN]
    try:
        parsed = OverridesParser.create().parse_overrides(overrides)
    except HydraException as error:
        raise ConfigError(f"{' '.join(overrides)}: {_first_line(error)}") from None
    if multirun:
        # The parser sets every override's input_line; the stubs allow None.
        overrides = [
            o.input_line for o in parsed if not o.is_sweep_override() and o.input_line is not None
        ]
    cfg = _compose(config_name, overrides)
    run = "sweep" if multirun else "run"
    folder_value = OmegaConf.select(cfg, f"hydra.{run}.dir", throw_on_resolution_failure=False)
    if folder_value is not None and Path(str(folder_value)).exists():
        if not Path(str(folder_value)).is_dir():
            raise ConfigError(
                f"hydra.{run}.dir: {str(folder_value)!r} is a file, expected a folder (a new "
                "one, or the run's own folder to resume it)"
            )
    if folder_value is not None:
        _check_writable(Path(str(folder_value)), f"hydra.{run}.dir")
    if check_values is not None:
        check_values(cfg)


def _check_writable(folder: Path, key: str) -> None:
    """Refuse a run folder that cannot be created or written: on a read-only filesystem or
    without permission, Hydra and the run's log would fail with a traceback after composing."""
    existing = folder.absolute()
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if os.access(existing, os.W_OK | os.X_OK):
        return
    read_only = bool(os.statvfs(existing).f_flag & os.ST_RDONLY)
    why = "is on a read-only filesystem" if read_only else "is not writable by this user"
    raise ConfigError(
        f"{key}: {str(folder)!r} cannot be written ({existing} {why}), expected a folder "
        f"this user can write (e.g. {key}=runs/<name>)"
    )


def _first_line(error: BaseException) -> str:
    return str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__


def _compose(config_name: str, overrides: list[str]) -> DictConfig:
    """The config Hydra composes, its ``hydra`` node kept; Hydra's errors as a ConfigError."""
    try:
        with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
            return compose(config_name, overrides=overrides, return_hydra_config=True)
    except MissingConfigException as error:
        group, _, option = str(error.missing_cfg_file or "").rpartition("/")
        given = next((o for o in overrides if o.lstrip("+~").split("=")[0] == group), option)
        options = sorted(error.options or [])
        if not group or not options:
            raise ConfigError(_first_line(error)) from None
        raise ConfigError(
            f"{given}: no {group} config {option!r}, expected one of {', '.join(options)}"
            f"{closest_names(option, options)}"
        ) from None
    except HydraException as error:
        message = _first_line(error)
        unknown = _unknown_key(config_name, overrides, message)
        raise ConfigError(unknown or message) from None


def _unknown_key(config_name: str, overrides: list[str], message: str) -> str | None:
    """For Hydra's ``Could not override 'a.b'``: the line naming the keys closest to ``b``
    under ``a`` (in the config composed with the command line's group choices only)."""
    prefix = "Could not override '"
    if not message.startswith(prefix):
        return None
    key = message[len(prefix) :].partition("'")[0]
    rest = [o for o in overrides if "." not in o.split("=")[0]]
    given = next((o for o in overrides if o.split("=")[0] == key), key)
    parent, _, leaf = key.rpartition(".")
    try:
        with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
            cfg = compose(config_name, overrides=rest)
        node = OmegaConf.select(cfg, parent) if parent else cfg
    except HydraException:
        return None
    if not isinstance(node, DictConfig):
        return f"{given}: {parent or 'the config'} has no key {leaf!r}"
    return (
        f"{given}: no key {leaf!r} in {parent or 'the config'}"
        f"{closest_names(leaf, [str(k) for k in node.keys()], f'{parent}.' if parent else '')} "
        f"(+{key}=... adds a new key)"
    )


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
