"""What the argparse commands share: a bad flag is a :class:`~pegg.errors.ConfigError`, which
the command's :func:`~pegg.errors.one_line_errors` prints as one ``pegg: configuration error``
line (exit status 2) instead of argparse's usage block, and the checks of the common flags."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import NoReturn

from pegg.errors import ConfigError

__all__ = ["CommandParser", "check_at_least", "check_output_folder", "make_output_folder"]


class CommandParser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` whose errors (an unknown flag, a value of the wrong type, a
    choice not offered) raise :class:`~pegg.errors.ConfigError` naming the flag and pointing
    to ``--help``."""

    def error(self, message: str) -> NoReturn:
        raise ConfigError(f"{message.removeprefix('argument ')} (see {self.prog} --help)")


def check_at_least(flag: str, value: int, least: int, what: str) -> None:
    """Refuse ``flag``'s ``value`` below ``least``; ``what`` says what the number counts."""
    if value < least:
        raise ConfigError(f"{flag} {value}: expected a whole number >= {least} ({what})")


def check_output_folder(flag: str, folder: Path) -> None:
    """Refuse an output ``folder`` that is a file, lies under a file, or cannot be created or
    written by this user (its nearest existing parent is not writable), before any work."""
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if existing.exists() and not existing.is_dir():
        where = "is a file" if existing == folder else f"lies under {existing}, a file"
        raise ConfigError(f"{flag} {folder}: {where}, expected a folder (a new or an empty one)")
    if not os.access(existing if existing.exists() else Path.cwd(), os.W_OK | os.X_OK):
        raise ConfigError(
            f"{flag} {folder}: {existing} is not writable here, expected a folder you can write"
        )


def make_output_folder(flag: str, folder: Path) -> Path:
    """Create ``folder`` (and its parents) once the flags are checked, before the work: a
    folder that cannot be made (a read-only or special filesystem) is a ``ConfigError``."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ConfigError(
            f"{flag} {folder}: cannot create the folder ({error.strerror or error}), expected "
            "a folder you can write"
        ) from None
    return folder
