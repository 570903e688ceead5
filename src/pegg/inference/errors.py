"""The errors prediction and export raise for what a user gave them (``pegg.errors`` family:
the entry points print them as one line, ``pegg: <kind>: <message>``, and exit with status 2)."""

from __future__ import annotations

from pegg.errors import UserError

__all__ = ["BackendUnavailable", "InputError"]


class InputError(UserError, ValueError):
    """A file, flag or array that cannot be used; the message names it and what was expected."""

    kind = "input error"


class BackendUnavailable(InputError, ImportError):
    """An inference backend whose runtime is not installed; the message says what to install."""

    kind = "missing backend"
