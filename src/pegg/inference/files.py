"""Output folders that appear whole: files are written into a staging folder beside the output
and moved into it only when all of them are done."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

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
    rename). On an error nothing in ``out`` changes and the staging folder is removed.
    """
    out = Path(out).expanduser()
    check_free(out, names, force)
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        yield staging
        missing = [n for n in names if not (staging / n).exists()]
        if missing:
            raise RuntimeError(f"staged output lacks {', '.join(missing)}")
        if out.exists():
            for name in names:
                os.replace(staging / name, out / name)
        else:
            os.rename(staging, out)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
