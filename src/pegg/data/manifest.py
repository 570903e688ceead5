"""The files that mark a ``pegg-synth`` dataset and whether its generation finished.

``pegg_synth.json`` (the manifest: the generator's arguments, ``complete`` and every file it
writes) is written first, with ``complete: false``; ``camera.json`` is written last and the
manifest then says ``complete: true``. A folder whose manifest is incomplete, or that lacks
``camera.json``, holds a generation that was stopped (killed, or still running): every loader
refuses it (:func:`check_complete`). Kept free of pybullet so that the loaders can import it.
"""

from __future__ import annotations

import json
from pathlib import Path

from pegg.errors import DataError

__all__ = [
    "CAMERA_FILE",
    "SYNTH_MANIFEST",
    "IncompleteDatasetError",
    "check_complete",
    "read_manifest",
]

SYNTH_MANIFEST = "pegg_synth.json"
"""File name of a ``pegg-synth`` dataset's manifest (a prepared dataset's is
:data:`pegg.data.prepared.PREPARED_MANIFEST`)."""
CAMERA_FILE = "camera.json"


class IncompleteDatasetError(DataError):
    """A ``pegg-synth`` dataset whose generation did not finish."""


def read_manifest(root: Path | str) -> dict | None:
    """The generator's manifest in ``root``, or ``None`` when there is none."""
    path = Path(root) / SYNTH_MANIFEST
    if not path.is_file():
        return None
    try:
        manifest = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise DataError(f"{path}: not valid JSON ({err}); remove it by hand") from None
    if not isinstance(manifest, dict) or manifest.get("generator") != "pegg-synth":
        raise DataError(f"{path}: field 'generator' must be 'pegg-synth'; remove it by hand")
    return manifest


def check_complete(root: Path | str) -> dict | None:
    """The manifest of ``root`` (``None`` for a folder not written by ``pegg-synth``); raises
    :class:`IncompleteDatasetError` naming the folder when its generation did not finish."""
    root = Path(root)
    manifest = read_manifest(root)
    if manifest is None:
        return None
    missing = not (root / CAMERA_FILE).is_file()
    if not manifest.get("complete") or missing:
        why = "its manifest says complete: false" if not manifest.get("complete") else ""
        why = why or f"{CAMERA_FILE} is missing"
        raise IncompleteDatasetError(
            f"{root} holds an incomplete pegg-synth dataset ({why}: its generation was stopped "
            "before the end); generate it again with pegg-synth --overwrite (only its own files "
            "are replaced) or point data.root at a complete dataset"
        )
    return manifest
