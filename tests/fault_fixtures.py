"""Real faults for the data-loss tests: a small real filesystem, and a callback that fills it."""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import lightning as L
import pytest


@contextmanager
def small_filesystem(folder: Path, size_kib: int) -> Iterator[Path]:
    """A tmpfs of ``size_kib`` KiB mounted at ``folder`` for the ``with`` block; skips the test
    (with the reason) where it cannot be mounted (not root, no ``mount``, a container without
    the capability)."""
    folder.mkdir(parents=True, exist_ok=True)
    try:
        proc = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={size_kib}k", "tmpfs", str(folder)],
            capture_output=True,
            text=True,
            timeout=30,
        )
    except (OSError, subprocess.TimeoutExpired) as error:
        pytest.skip(f"cannot mount a tmpfs at {folder}: {error}")
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs at {folder}: {proc.stderr.strip() or 'mount failed'}")
    try:
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], capture_output=True, timeout=30)


class FillDisk(L.Callback):
    """Fill the filesystem of ``folder`` (a ``ballast`` file there) when training epoch
    ``epoch`` starts, leaving ``leave_bytes`` free: the disk fills after the previous epoch's
    checkpoints were written."""

    def __init__(self, folder: str, epoch: int = 1, leave_bytes: int = 8192) -> None:
        self.folder, self.epoch, self.leave_bytes = Path(folder), epoch, leave_bytes

    def on_train_epoch_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if trainer.current_epoch == self.epoch:
            free = shutil.disk_usage(self.folder).free
            with open(self.folder / "ballast", "wb") as f:
                f.write(bytes(max(0, free - self.leave_bytes)))
