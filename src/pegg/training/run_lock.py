"""One run at a time in a run folder: an OS lock on ``<folder>/.pegg-run.lock``.

The lock is ``fcntl.flock`` on that file, taken before the run writes anything and held for the
process's life (or until released): the kernel drops it when the process ends however it ends,
``kill -9`` included, so a lock file left by a dead run never blocks the next one. The holder
writes its process id into the file; a second run into the folder is refused
(:class:`RunFolderBusy`) with that id, without writing anything there.
"""

from __future__ import annotations

import fcntl
import os
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from pegg import atomic
from pegg.training.results import RunFolderInUse

__all__ = [
    "LOCK_FILE",
    "RunFolderBusy",
    "claimed_run_folder",
    "created_by_this_process",
    "lock_holder",
]

#: The lock file in a run folder (it stays after the run; only a live process's lock counts).
LOCK_FILE = ".pegg-run.lock"

#: The folders this process holds: resolved folder -> [lock file descriptor, claims].
_HELD: dict[Path, list[int]] = {}

#: The folders a claim of this process created (they did not exist before it).
_CREATED: set[Path] = set()


def created_by_this_process(folder: str | Path) -> bool:
    """Whether a claim in this process created ``folder``: a run refused for bad input removes
    such a folder whole instead of leaving its first records behind."""
    return Path(folder).expanduser().resolve() in _CREATED


class RunFolderBusy(RunFolderInUse):
    """Another live process holds the run folder's lock."""


def lock_holder(lock: Path, wait_s: float = 1.0) -> int | None:
    """The process id written in ``lock`` (``None`` when it holds none yet after ``wait_s``
    seconds: the holder writes it just after taking the lock)."""
    deadline = time.monotonic() + wait_s
    while True:
        try:
            return int(lock.read_text().strip())
        except (OSError, ValueError):
            if time.monotonic() >= deadline:
                return None
            time.sleep(0.05)


def _lock(folder: Path, key: str) -> int:
    """A descriptor of ``folder``'s lock file holding its exclusive lock; raises
    :class:`RunFolderBusy` naming the holder when a live process has it."""
    lock = folder / LOCK_FILE
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666)  # the umask applies
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        pid = lock_holder(lock)
        holder = f"process {pid}" if pid is not None else "another process"
        raise RunFolderBusy(
            f"{key}={str(folder)!r} is in use by a running run ({holder}, lock {lock}); two "
            "runs never share a folder: wait for it to end or choose a new folder"
        ) from None
    except BaseException:
        os.close(fd)
        raise
    return fd


@contextmanager
def claimed_run_folder(
    folder: str | Path, check: Callable[[], None] = lambda: None, key: str = "hydra.run.dir"
) -> Iterator[Path]:
    """Hold ``folder``'s run lock for the ``with`` block (created with the folder if needed);
    yields the folder. ``check`` runs under the lock (``pegg.training.results.check_run_folder``:
    the folder holds no other run's records), and first too when the folder has no lock file
    (an older run's), so a refused run writes nothing. Re-entrant within a process: an inner
    claim of a folder this process holds only runs ``check``.
    """
    folder = Path(folder).expanduser()
    held = _HELD.get(folder.resolve())
    if held is None:
        if not (folder / LOCK_FILE).exists():
            check()
        if not folder.exists():
            folder.mkdir(parents=True)
            _CREATED.add(folder.resolve())
        fd = _lock(folder, key)
        try:
            check()
        except BaseException:
            os.close(fd)
            raise
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        held = _HELD[folder.resolve()] = [fd, 0]
        for place in (folder, folder / "checkpoints"):  # a killed run's half-written files
            atomic.remove_temporaries(place)
    else:
        check()
    held[1] += 1
    try:
        yield folder
    finally:
        held[1] -= 1
        if held[1] == 0:
            del _HELD[folder.resolve()]
            os.close(held[0])  # releases the lock
