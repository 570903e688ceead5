"""Output folders that appear whole: files are written into a staging folder on the output's
own filesystem and moved into it only when all of them are done and synced to the disk
(:mod:`pegg.atomic`'s guarantees, for a folder of files).

The staging folder lies inside the output folder when it exists (it may be a mount point)
and otherwise beside it, in the folder it will be created in, after following symbolic links:
a move never crosses filesystems (``EXDEV``). A read-only or unwritable destination is one
:class:`~pegg.inference.errors.InputError` line; a full disk is :mod:`pegg.atomic`'s one line.
"""

from __future__ import annotations

import errno
import os
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from pegg import atomic
from pegg.inference.errors import InputError

__all__ = ["STAGING_OWNER", "check_free", "remove_stale_staging", "staged_folder"]

_UNWRITABLE = {
    errno.EROFS: "is on a read-only file system",
    errno.EACCES: "is not writable (permission denied)",
    errno.EPERM: "is not writable (operation not permitted)",
    errno.ENOSPC: "has no space left",
    errno.EDQUOT: "is over its disk quota",
}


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


#: The file in a staging folder naming the process that stages into it.
STAGING_OWNER = ".pegg-staging-pid"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def remove_stale_staging(out: Path) -> list[Path]:
    """Remove the staging folders of ``out`` (beside it, or inside it) whose process has ended
    without cleaning up (``kill -9``, a power cut); returns them. A folder whose owner runs, or
    that names no owner, is kept."""
    removed = []
    places = [out.parent] + ([out] if out.is_dir() else [])
    for place in places:
        for folder in place.glob(f".{out.name}.*"):
            try:
                pid = int((folder / STAGING_OWNER).read_text().strip())
            except (OSError, ValueError):
                continue
            if not _alive(pid):
                shutil.rmtree(folder, ignore_errors=True)
                removed.append(folder)
    return removed


def _unwritable(flag: str, out: Path, error: OSError) -> InputError:
    why = _UNWRITABLE.get(error.errno or 0, f"cannot be written ({error.strerror or error})")
    return InputError(f"{flag} {out}: {why}; choose another folder")


def _disk_full(staging: Path, out: Path, error: OSError) -> Exception:
    written = sum(p.stat().st_size for p in staging.rglob("*") if p.is_file())
    written += error.needed if isinstance(error, atomic.DiskFull) else 0  # the file that failed
    return atomic.disk_full_error(out.parent, out.name, written, at_least=True)


def _taken_meanwhile(staging: Path, shown: Path, out: Path, flag: str) -> InputError:
    """Another process created ``out`` while this one staged its files: they move to the first
    free ``<out>-2``, ``<out>-3``, ... instead of being lost, and the error says where."""
    for n in range(2, 1000):
        kept = out.with_name(f"{out.name}-{n}")
        try:
            os.rename(staging, kept)
        except OSError as error:
            if error.errno in (errno.EEXIST, errno.ENOTEMPTY):
                continue
            raise
        atomic.fsync_folder(out.parent)
        return InputError(
            f"{flag} {shown}: another run created it while this one ran; this run's files "
            f"were kept in {kept} (one --out per run)"
        )
    return InputError(f"{flag} {shown}: another run created it while this one ran")


@contextmanager
def staged_folder(
    out: Path, names: Sequence[str], force: bool = False, flag: str = "--out"
) -> Iterator[Path]:
    """A staging folder for the files ``names`` of output folder ``out``.

    Checks ``out`` first (:func:`check_free`); when the ``with`` block ends without an error,
    the staged files move into ``out`` (created if needed; a new ``out`` appears in one
    rename). On an error nothing in ``out`` changes and the staging folder is removed. An
    ``out`` that cannot be written is an :class:`InputError` naming ``flag``.
    """
    shown = Path(out).expanduser()
    check_free(shown, names, force, flag)
    out = shown.resolve()  # a symbolic link: stage where its target lies
    fresh = not out.exists()
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        remove_stale_staging(out)
        staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent if fresh else out))
        os.chmod(staging, atomic.folder_mode())  # a new ``out`` gets the umask's mode, not 700
        (staging / STAGING_OWNER).write_text(f"{os.getpid()}\n")
    except OSError as error:
        raise _unwritable(flag, shown, error) from error
    try:
        try:
            yield staging
        except OSError as error:
            if atomic.is_disk_full(error):
                raise _disk_full(staging, out, error) from None
            if error.errno not in _UNWRITABLE:
                raise
            raise _unwritable(flag, shown, error) from error
        (staging / STAGING_OWNER).unlink()
        missing = [n for n in names if not (staging / n).exists()]
        if missing:
            raise RuntimeError(f"staged output lacks {', '.join(missing)}")
        try:
            for path in staging.rglob("*"):
                if path.is_file():
                    atomic.fsync_file(path)
            atomic.fsync_folder(staging)
            if fresh:
                try:
                    os.rename(staging, out)
                except OSError as error:
                    if error.errno not in (errno.EEXIST, errno.ENOTEMPTY):
                        raise
                    raise _taken_meanwhile(staging, shown, out, flag) from None
            else:
                for name in names:
                    os.replace(staging / name, out / name)
                atomic.fsync_folder(out)
            atomic.fsync_folder(out.parent)
        except OSError as error:
            if atomic.is_disk_full(error):
                raise _disk_full(staging, out, error) from None
            raise _unwritable(flag, shown, error) from error
    finally:
        shutil.rmtree(staging, ignore_errors=True)
