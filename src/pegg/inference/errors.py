"""The errors prediction and export raise for what a user gave them (one line each)."""

from __future__ import annotations

__all__ = ["BackendUnavailable", "InputError"]


class InputError(ValueError):
    """A file, flag or array that cannot be used; the message names it and what was expected."""


class BackendUnavailable(InputError, ImportError):
    """An inference backend whose runtime is not installed; the message says what to install."""
