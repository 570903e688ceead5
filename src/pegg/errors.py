"""The errors a user can fix: bad configuration values, data files and checkpoints.

Every error of this family carries a message that names the file, key or flag and says what was
expected. The entry points (``train.py``, ``eval.py``, ``pegg-synth``, ``python -m pegg.sim``)
print it as one line, ``pegg: <kind>: <message>``, on stderr and exit with status 2; the
traceback only with ``HYDRA_FULL_ERROR=1`` or ``--debug``. Anything else is a bug and keeps its
traceback.
"""

from __future__ import annotations

__all__ = ["EXIT_USER_ERROR", "CheckpointError", "ConfigError", "DataError", "UserError"]

#: The exit status of a run stopped by a :class:`UserError` (argparse's for bad arguments).
EXIT_USER_ERROR = 2


class UserError(Exception):
    """Bad input a user can fix; the message names the file, key or flag and what is expected."""

    #: The words after ``pegg:`` in the one-line report.
    kind = "error"

    def report(self) -> str:
        """The one line an entry point prints: ``pegg: <kind>: <message>``."""
        return f"pegg: {self.kind}: {' '.join(str(self).split())}"


class ConfigError(UserError, ValueError):
    """A configuration value that cannot work; the message names the key and what is expected."""

    kind = "configuration error"


class DataError(UserError, ValueError):
    """A dataset file or folder that cannot be read as its format; the message names the file."""

    kind = "data error"


class CheckpointError(UserError, ValueError):
    """A file that is not a readable checkpoint of a ``GraspModule``; the message names it."""

    kind = "checkpoint error"
