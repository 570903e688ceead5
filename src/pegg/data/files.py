"""Reading and writing dataset files: text decoded with errors that name the file and line, and
derived files written atomically with the mode a normal new file gets."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

from pegg.errors import DataError

__all__ = ["imread_quietly", "new_file_mode", "read_text", "write_atomically"]


def read_text(path: Path | str) -> str:
    """The text of ``path`` (UTF-8); a byte that is not UTF-8 raises :class:`DataError` naming
    the file, the line and the byte."""
    path = Path(path)
    raw = path.read_bytes()
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as err:
        line = raw.count(b"\n", 0, err.start) + 1
        raise DataError(
            f"{path} line {line}: byte {raw[err.start]:#04x} is not UTF-8 text; "
            "expected a text file"
        ) from None


def imread_quietly(path: Path | str, flags: int) -> np.ndarray | None:
    """``cv2.imread(path, flags)`` without the log lines OpenCV's decoders print on a damaged
    file (libtiff's ``TIFFReadDirectory`` ...): ``None`` for a missing or undecodable file."""
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    try:
        return cv2.imread(str(path), flags)
    finally:
        cv2.utils.logging.setLogLevel(level)


def new_file_mode() -> int:
    """The permission bits a newly created file gets here: ``0o666`` less the umask."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def write_atomically(path: Path, write: Callable[[str], None]) -> None:
    """Create ``path`` through ``write(temporary_path)`` in its folder, then rename it into
    place, so readers never see a partial file; the file gets :func:`new_file_mode`, like one
    created directly (a temporary file's own mode is 600)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(handle)
    try:
        write(temp)
        os.chmod(temp, new_file_mode())
        os.replace(temp, path)
    except BaseException:
        Path(temp).unlink(missing_ok=True)
        raise
