"""Where a file came from: the sha256 of its bytes and the pegg version that wrote it.

The one home of both lookups: shipped checkpoints, imported released weights, exported networks
and prepared datasets all record them through these functions.
"""

from __future__ import annotations

import hashlib
from importlib import metadata
from pathlib import Path

__all__ = ["pegg_version", "sha256_of"]


def sha256_of(source: Path | str | bytes) -> str:
    """Hex sha256 of a file's bytes (``source`` a path, read in 1 MiB blocks) or of ``bytes``."""
    digest = hashlib.sha256()
    if isinstance(source, bytes):
        digest.update(source)
        return digest.hexdigest()
    with open(source, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def pegg_version() -> str:
    """The installed pegg distribution's version, ``"unknown"`` when it is not installed."""
    try:
        return metadata.version("pegg")
    except metadata.PackageNotFoundError:
        return "unknown"
