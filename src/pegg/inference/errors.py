"""The errors prediction and export raise for what a user gave them (``pegg.errors`` family:
the entry points print them as one line, ``pegg: <kind>: <message>``, and exit with status 2)."""

from __future__ import annotations

from pegg.errors import UserError

__all__ = [
    "BackendUnavailable",
    "FrameSizeError",
    "InputError",
    "IntrinsicsError",
    "PlaneDistanceError",
    "RegionError",
]


class InputError(UserError, ValueError):
    """A file, flag or array that cannot be used; the message names it and what was expected."""

    kind = "input error"


class BackendUnavailable(InputError, ImportError):
    """An inference backend whose runtime is not installed; the message says what to install."""

    kind = "missing backend"


class IntrinsicsError(InputError):
    """Camera intrinsics that cannot be: a focal length <= 0, a principal point outside the
    frame, or a camera of another image size."""

    kind = "intrinsics error"


class PlaneDistanceError(InputError):
    """A working plane fitted at an implausible distance (usually a wrong depth scale)."""

    kind = "depth scale error"


class RegionError(InputError):
    """A region of interest outside the frame, or a workspace mask of another size."""

    kind = "region error"


class FrameSizeError(InputError):
    """A depth image of another size than the colour image of the same frame."""

    kind = "frame size error"
