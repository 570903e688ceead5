"""The trained networks shipped with pegg: ``pretrained(name)`` returns a checkpoint's file.

Each shipped network is ``pegg/pretrained/<name>.ckpt`` (package data: weights and the
``GraspModule`` hyperparameters, no optimizer state, so any checkpoint loader reads it) with a
sidecar ``<name>.json``: the command that trained it, its config, the data command, its held-out
accuracy, the git commit and the checkpoint's sha256. ``ckpt_path=pretrained:<name>`` names one
wherever a checkpoint path is accepted (:func:`resolve_checkpoint`). This module only finds and
checks files; loading them is ``pegg.training.checkpoint.load_module``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from pegg.errors import CheckpointError
from pegg.provenance import sha256_of

__all__ = [
    "PRETRAINED_DIR",
    "PREFIX",
    "PretrainedError",
    "available_pretrained",
    "pretrained",
    "pretrained_sidecar",
    "resolve_checkpoint",
]

PRETRAINED_DIR = Path(__file__).resolve().parent.parent / "pretrained"
"""Where the shipped checkpoints and their sidecars live (``pegg/pretrained/``)."""

PREFIX = "pretrained:"
"""A checkpoint path ``pretrained:<name>`` names a shipped network."""


class PretrainedError(CheckpointError):
    """An unknown shipped network, or a shipped file that is missing or damaged."""


def available_pretrained(root: Path | None = None) -> list[str]:
    """The names of the shipped networks (those with a sidecar in ``root``, default
    :data:`PRETRAINED_DIR`), sorted."""
    return sorted(p.stem for p in (root or PRETRAINED_DIR).glob("*.json"))


def pretrained_sidecar(name: str, root: Path | None = None) -> dict[str, Any]:
    """The sidecar of shipped network ``name`` (command, config, accuracy, sha256, ...)."""
    root = root or PRETRAINED_DIR
    names = available_pretrained(root)
    if name not in names:
        listed = ", ".join(names) if names else "none are installed"
        raise PretrainedError(
            f"pretrained:{name} is not a shipped network; expected one of: {listed}"
        )
    sidecar = root / f"{name}.json"
    try:
        card = json.loads(sidecar.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise PretrainedError(
            f"pretrained:{name}: its sidecar {sidecar} is unreadable ({err})"
        ) from err
    if not isinstance(card, dict) or "sha256" not in card:
        raise PretrainedError(f"pretrained:{name}: its sidecar {sidecar} has no 'sha256' field")
    return card


def pretrained(name: str, root: Path | None = None) -> Path:
    """The checkpoint file of shipped network ``name``, after checking it against the sha256 in
    its sidecar. Raises :class:`PretrainedError` naming the known networks for an unknown
    ``name``, and saying so for a missing or damaged file."""
    root = root or PRETRAINED_DIR
    sidecar = pretrained_sidecar(name, root)
    path = root / f"{name}.ckpt"
    if not path.is_file():
        raise PretrainedError(
            f"pretrained:{name}: the checkpoint {path} is missing; reinstall pegg"
        )
    actual = sha256_of(path)
    if actual != sidecar["sha256"]:
        raise PretrainedError(
            f"pretrained:{name}: the checkpoint {path} is damaged (sha256 {actual[:12]}..., "
            f"expected {str(sidecar['sha256'])[:12]}... from {name}.json); reinstall pegg or "
            "restore the file (git checkout)"
        )
    return path


def resolve_checkpoint(path: str | Path, root: Path | None = None) -> Path:
    """``pretrained:<name>`` -> the shipped file (:func:`pretrained`); any other path as a
    ``Path`` (``~`` expanded), unchecked."""
    text = str(path)
    if text.startswith(PREFIX):
        return pretrained(text[len(PREFIX) :], root)
    return Path(text).expanduser()
