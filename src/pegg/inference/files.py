"""Output folders that appear whole: files are written into a staging folder beside the output
and moved into it only when all of them are done and synced to the disk (:mod:`pegg.atomic`'s
guarantees, for a folder of files)."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from pegg import atomic
from pegg.inference.errors import InputError

__all__ = ["check_free", "staged_folder"]


def check_free(out: Path, names: Sequence[str], force: bool, flag: str = "--out") -> None:
    """Refuse (``InputError``) an output folder that is a file or already holds one of
    ``names``, unless ``force``."""
    if out.exists() and not out.is_dir():
        raise InputError(f"{flag} {out}: exists and is not a folder")
    existing = [n for n in names if (out / n).exists()]
    if existing and not force:
        shown = ", ".join(existing[:3]) + (
            f" and {len(existing) - 3} more" if len(existing) > 3 else ""
        )
        raise InputError(
            f"{flag} {out}: {shown} already exist(s); choose another folder or pass --force to "
            "replace"
        )


@contextmanager
def staged_folder(out: Path, names: Sequence[str], force: bool = False) -> Iterator[Path]:
    """A staging folder for the files ``names`` of output folder ``out``.

    Checks ``out`` first (:func:`check_free`); when the ``with`` block ends without an error,
    the staged files move into ``out`` (created if needed; a new ``out`` appears in one
    rename; an existing one holds the staging folder, so the moves never cross filesystems).
    On an error nothing in ``out`` changes and the staging folder is removed.
    """
    out = Path(out).expanduser()
    check_free(out, names, force)
    # staged on out's own filesystem, so every move is a rename: inside an existing out (which
    # may be a symlink to, or the mount point of, another filesystem), else beside the new one
    home = out if out.is_dir() else out.parent
    try:
        home.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=home))
    except OSError as error:  # a read-only or special filesystem, a parent that is a file
        if atomic.is_disk_full(error):
            raise atomic.disk_full_error(out.parent, out.name, 0, at_least=True) from None
        raise InputError(
            f"--out {out}: cannot create a folder in {out.parent} ({error.strerror or error}); "
            "expected a folder you can write"
        ) from None
    try:
        os.chmod(staging, atomic.folder_mode())  # a new ``out`` gets the umask's mode, not 700
        yield staging
        missing = [n for n in names if not (staging / n).exists()]
        if missing:
            raise RuntimeError(f"staged output lacks {', '.join(missing)}")
        for path in staging.rglob("*"):
            if path.is_file():
                atomic.fsync_file(path)
        atomic.fsync_folder(staging)
        if out.exists():
            for name in names:
                os.replace(staging / name, out / name)
            atomic.fsync_folder(out)
        else:
            os.rename(staging, out)
        atomic.fsync_folder(out.parent)
    except OSError as error:
        if not atomic.is_disk_full(error):
            raise
        written = sum(p.stat().st_size for p in staging.rglob("*") if p.is_file())
        written += error.needed if isinstance(error, atomic.DiskFull) else 0  # the file that failed
        raise atomic.disk_full_error(out.parent, out.name, written, at_least=True) from None
    finally:
        shutil.rmtree(staging, ignore_errors=True)
