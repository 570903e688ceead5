"""Reading and writing dataset files: text decoded with errors that name the file and line, and
derived files written atomically with the mode a normal new file gets."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

from pegg import atomic
from pegg.errors import DataError

__all__ = ["imread_quietly", "read_text", "write_atomically"]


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


def write_atomically(path: Path, write: Callable[[str], None]) -> None:
    """Create ``path`` through ``write(temporary_path)`` in its folder, then rename it into
    place (:func:`pegg.atomic.staged_file`), so readers never see a partial file; the file gets
    the mode a new file gets under the umask."""
    with atomic.staged_file(path) as temp:
        write(str(temp))
