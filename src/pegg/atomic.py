"""Writing a file that a later step reads so that a reader finds the old copy or the new one,
never a part of either: checkpoints, ``result.json``, summaries, manifests, exports, predictions.

Every writer here writes a temporary file in the destination's own folder (never ``$TMPDIR``,
which may be another filesystem, where the last move becomes a copy), flushes and fsyncs it,
gives it the mode a new file gets under the umask (``0o666 & ~umask``; a temporary file's own
is ``0o600``), renames it over the destination with ``os.replace`` and fsyncs the folder. Any
failure (an exception, ``kill -9``, power loss, a full disk) leaves the previous copy as it was;
a kill leaves at most a hidden ``.<name>.*.tmp<suffix>`` file beside it. A full disk or quota
(``ENOSPC``, ``EDQUOT``) is a :class:`DiskFull` naming the folder and the bytes needed.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

from pegg.errors import UserError

__all__ = [
    "DiskFull",
    "disk_full_error",
    "file_mode",
    "folder_mode",
    "fsync_file",
    "fsync_folder",
    "is_disk_full",
    "remove_temporaries",
    "replacing",
    "staged_file",
    "write_bytes",
    "write_json",
    "write_text",
]

_FULL = {errno.ENOSPC, errno.EDQUOT}


class DiskFull(UserError, OSError):
    """A write stopped by a full disk or quota; names the folder and the bytes it needed."""

    kind = "disk full"
    #: The bytes the write needed (at least), where known; 0 otherwise.
    needed: int = 0


def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask


def file_mode() -> int:
    """The permission bits a new file gets here: ``0o666`` less the umask (``0o644`` at 022)."""
    return 0o666 & ~_umask()


def folder_mode() -> int:
    """The permission bits a new folder gets here: ``0o777`` less the umask (``0o755`` at 022)."""
    return 0o777 & ~_umask()


def is_disk_full(error: BaseException) -> bool:
    """Whether ``error`` (or an error it was raised from) is ``ENOSPC`` or ``EDQUOT``."""
    seen: set[int] = set()
    current: BaseException | None = error
    while current is not None and id(current) not in seen:
        if isinstance(current, OSError) and current.errno in _FULL:
            return True
        seen.add(id(current))
        current = current.__cause__ or current.__context__
    return False


def disk_full_error(folder: str | Path, name: str, needed: int, at_least: bool = False) -> DiskFull:
    """The :class:`DiskFull` for ``name`` of ``needed`` bytes (``at_least``: what was written
    before the disk filled) that did not fit into ``folder``."""
    try:
        free: int | None = shutil.disk_usage(folder).free
    except OSError:
        free = None
    if needed or not at_least:
        amount = f"{'at least ' if at_least else ''}{needed:,} bytes ({needed / 1e6:.3g} MB)"
        need = f"needs {amount}" + (f", {free:,} bytes free" if free is not None else "")
    else:  # the disk filled before the first byte
        need = f"needs more than the {free:,} bytes free" if free is not None else "needs space"
    error = DiskFull(
        f"{folder}: no space left to write {name}, which {need}; any previous "
        "copy is kept: free space there (or raise the quota) or write elsewhere"
    )
    error.needed = needed
    return error


def fsync_file(path: str | Path) -> None:
    """Flush ``path``'s data to the disk (``os.fsync``)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def fsync_folder(path: str | Path) -> None:
    """Flush folder ``path``'s entries (a rename into it) to the disk."""
    fsync_file(path)


def remove_temporaries(folder: str | Path) -> list[Path]:
    """Remove the temporary files that killed writers left in ``folder`` (``.<name>.*.tmp*``,
    :func:`staged_file`'s names); returns them. Only for a folder no other process writes
    into at the time, e.g. a run folder under its run lock."""
    removed = []
    for path in Path(folder).glob(".*.*.tmp*"):
        if path.is_file():
            path.unlink(missing_ok=True)
            removed.append(path)
    return removed


@contextmanager
def staged_file(path: str | Path, size: int | None = None) -> Iterator[Path]:
    """A temporary path beside ``path`` for the ``with`` block to write the whole file into;
    when the block ends without an error it is fsynced and renamed over ``path`` (module
    docstring). ``size``: the bytes being written (in a :class:`DiskFull`'s message; default:
    what the temporary file held when the disk filled)."""
    path = Path(path)
    folder = path.parent
    temp: Path | None = None
    try:
        folder.mkdir(parents=True, exist_ok=True)
        # the destination's suffix last, for writers that choose the format from it
        fd, name = tempfile.mkstemp(
            prefix=f".{path.name}.", suffix=f".tmp{path.suffix}", dir=folder
        )
        os.close(fd)
        temp = Path(name)
        yield temp
        os.chmod(temp, file_mode())
        fsync_file(temp)
        os.replace(temp, path)
        temp = None
        fsync_folder(folder)
    except BaseException as error:
        written = 0
        if temp is not None:
            written = temp.stat().st_size if temp.exists() else 0
            temp.unlink(missing_ok=True)
        if is_disk_full(error):
            raise disk_full_error(folder, path.name, size or written, size is None) from None
        raise


@contextmanager
def replacing(path: str | Path, mode: str = "w", **open_kwargs: Any) -> Iterator[IO[Any]]:
    """``open(path, mode, **open_kwargs)`` whose file replaces ``path`` whole when the block
    ends without an error (:func:`staged_file`); ``mode`` is ``"w"`` or ``"wb"``."""
    if mode not in ("w", "wb"):
        raise ValueError(f"mode {mode!r}: expected 'w' or 'wb'")
    if "b" not in mode:
        open_kwargs.setdefault("encoding", "utf-8")
    with staged_file(path) as temp, open(temp, mode, **open_kwargs) as file:
        yield file


def write_bytes(path: str | Path, data: bytes | memoryview) -> Path:
    """Replace ``path`` with ``data`` atomically (module docstring); returns ``path``."""
    with staged_file(path, size=len(data)) as temp:
        temp.write_bytes(data)
    return Path(path)


def write_text(path: str | Path, text: str) -> Path:
    """Replace ``path`` with ``text`` (UTF-8) atomically; returns ``path``."""
    return write_bytes(path, text.encode("utf-8"))


def write_json(path: str | Path, payload: Any, **dumps_kwargs: Any) -> Path:
    """Replace ``path`` with ``json.dumps(payload, **dumps_kwargs)`` and a final newline,
    atomically; returns ``path``."""
    return write_text(path, json.dumps(payload, **dumps_kwargs) + "\n")
