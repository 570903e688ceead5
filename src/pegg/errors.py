"""The errors a user can fix: bad configuration values, data files and checkpoints.

Every error of this family carries a message that names the file, key or flag and says what was
expected. The entry points (``train.py``, ``eval.py``, ``pegg-synth``, ``python -m pegg.sim``)
print it as one line, ``pegg: <kind>: <message>``, on stderr and exit with status 2; the
traceback only with ``HYDRA_FULL_ERROR=1`` or ``--debug``. Anything else is a bug and keeps its
traceback.
"""

from __future__ import annotations

import difflib
import functools
import os
import signal
import sys
import threading
import warnings
from collections.abc import Callable, Iterable
from typing import Any, NoReturn, TypeVar

__all__ = [
    "EXIT_DIVERGED",
    "EXIT_USER_ERROR",
    "CheckpointError",
    "ConfigError",
    "DataError",
    "Terminated",
    "TrainingDiverged",
    "UserError",
    "closest_names",
    "full_tracebacks",
    "note",
    "one_line_errors",
    "report_and_exit",
    "user_error_in",
]

#: The exit status of a run stopped by a :class:`UserError` (argparse's for bad arguments).
EXIT_USER_ERROR = 2
#: The exit status of a training stopped by a non-finite loss (:class:`TrainingDiverged`).
EXIT_DIVERGED = 3

_WORKER_TRACEBACK = "Original Traceback (most recent call last):"

F = TypeVar("F", bound=Callable)


class UserError(Exception):
    """Bad input a user can fix; the message names the file, key or flag and what is expected."""

    #: The words after ``pegg:`` in the one-line report.
    kind = "error"
    #: The status an entry point exits with.
    exit_status = EXIT_USER_ERROR

    def one_line(self) -> str:
        """The message on one line. An error raised in a DataLoader worker process arrives
        re-raised with the worker's traceback as its text: its last line holds the message."""
        text = str(self)
        if _WORKER_TRACEBACK in text:
            text = text.rstrip().splitlines()[-1].partition(": ")[2]
        return " ".join(text.split())

    def report(self) -> str:
        """The one line an entry point prints: ``pegg: <kind>: <message>``."""
        return f"pegg: {self.kind}: {self.one_line()}"


class ConfigError(UserError, ValueError):
    """A configuration value that cannot work; the message names the key and what is expected."""

    kind = "configuration error"


class DataError(UserError, ValueError):
    """A dataset file or folder that cannot be read as its format; the message names the file."""

    kind = "data error"


class CheckpointError(UserError, ValueError):
    """A file that is not a readable checkpoint of a ``GraspModule``; the message names it."""

    kind = "checkpoint error"


class TrainingDiverged(UserError, RuntimeError):
    """A non-finite loss stopped training; the message names the step and the batch's samples.

    Usually a learning rate too high for the data (``module.lr``); the run's folder keeps the
    last finite checkpoint, never the diverged weights.
    """

    kind = "training diverged"
    exit_status = EXIT_DIVERGED


def closest_names(word: str, choices: Iterable[str], prefix: str = "") -> str:
    """``"; closest: a, b"`` naming the (at most three) ``choices`` most like ``word``
    (:func:`difflib.get_close_matches`, each with ``prefix``), or ``""`` when none is close."""
    names = difflib.get_close_matches(word, [str(c) for c in choices], n=3, cutoff=0.6)
    return f"; closest: {', '.join(prefix + n for n in names)}" if names else ""


def user_error_in(error: BaseException) -> UserError | None:
    """``error`` if it is a :class:`UserError`, else the first one it was raised from (Hydra's
    ``instantiate`` wraps what a constructor raises in an ``InstantiationException``)."""
    seen: set[int] = set()
    current: BaseException | None = error
    while current is not None and id(current) not in seen:
        if isinstance(current, UserError):
            return current
        seen.add(id(current))
        current = current.__cause__ or current.__context__
    return None


def full_tracebacks() -> bool:
    """Whether tracebacks are wanted: ``HYDRA_FULL_ERROR=1`` (what ``--debug`` sets)."""
    return os.environ.get("HYDRA_FULL_ERROR") == "1"


def note(message: str) -> None:
    """Print ``pegg: note: <message>`` on stderr: something a user should know that is not an
    error (the run goes on)."""
    print(f"pegg: note: {' '.join(message.split())}", file=sys.stderr)


def report_and_exit(error: UserError) -> NoReturn:
    """Print ``error`` as its one line on stderr and exit with its status."""
    print(error.report(), file=sys.stderr)
    sys.exit(error.exit_status)


def one_line_errors(main: F) -> F:
    """Decorate an entry point: a :class:`UserError` (also one wrapped in another exception,
    :func:`user_error_in`) ends it with one line on stderr and the error's exit status (the
    traceback stays when :func:`full_tracebacks`).

    The Python warnings raised while it runs are held back: shown when it returns or fails
    with a traceback, dropped when it ends with the one line, so that line is all a user sees
    (a warning that came before it, e.g. torch's or the predictor's :class:`ScaleWarning`,
    is about a run that did not happen)."""

    @functools.wraps(main)
    def wrapped(*args, **kwargs):
        held: list[warnings.WarningMessage] = []
        previous = _terminate_as_interrupt()
        try:
            with warnings.catch_warnings(record=True) as held:
                try:
                    return main(*args, **kwargs)
                except Exception as error:
                    user_error = user_error_in(error)
                    if user_error is None or full_tracebacks():
                        raise
                    held.clear()
                    report_and_exit(user_error)
                except KeyboardInterrupt as stop:
                    if full_tracebacks():
                        raise
                    held.clear()
                    number, name = (
                        (signal.SIGTERM, "SIGTERM")
                        if isinstance(stop, Terminated)
                        else (signal.SIGINT, "SIGINT (Ctrl-C)")
                    )
                    print(f"pegg: interrupted: stopped by {name}", file=sys.stderr)
                    sys.exit(128 + number)
        finally:
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)
            _show_again(held)

    return wrapped  # type: ignore[return-value]


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C's ``KeyboardInterrupt`` so that ``finally`` blocks (staging
    folders, temporary files) run before the process ends."""


def _raise_terminated(signum: int, frame: object) -> None:
    raise Terminated()


def _terminate_as_interrupt() -> Any:
    """Make SIGTERM raise :class:`Terminated` (main thread, default handler only); returns the
    handler to restore, or ``None`` when none was installed."""
    if threading.current_thread() is not threading.main_thread():
        return None
    if signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
        return None  # an outer entry point or the host application handles it
    return signal.signal(signal.SIGTERM, _raise_terminated)


def _show_again(held: list[warnings.WarningMessage]) -> None:
    """Issue the warnings recorded by ``catch_warnings(record=True)`` again, as they were
    (they passed the filters once; a recorder around the caller, e.g. ``pytest.warns``, gets
    them)."""
    for message in held:
        with warnings.catch_warnings():
            warnings.simplefilter("always")
            warnings.warn_explicit(
                message.message,
                message.category,
                message.filename,
                message.lineno,
                source=message.source,
            )
