"""The card of any network file a command takes: a checkpoint, ``pretrained:<name>`` or an export.

:func:`read_network_card` reads the card without building the network (the simulator chooses
its camera's depth from it before the network loads); :func:`choose_depth` turns a command's
``--depth`` choice (``auto``, ``perfect``, ``stereo``) into a depth kind.
"""

from __future__ import annotations

from pathlib import Path

from pegg.card import NetworkCard
from pegg.data.modalities import DEPTH_KINDS
from pegg.inference.errors import InputError
from pegg.inference.export.writer import exported_card, find_exported, is_exported, read_metadata
from pegg.inference.options import DEPTH_CHOICES

__all__ = ["DEPTH_CHOICES", "choose_depth", "read_network_card"]


def read_network_card(source: str | Path, key: str = "--ckpt") -> NetworkCard:
    """The card of the network file ``source`` names (an export: its metadata's; a checkpoint
    or ``pretrained:<name>``: :func:`pegg.training.checkpoint.read_card`); ``key`` is the flag
    a bad checkpoint's message names."""
    if is_exported(source):
        path = find_exported(source)
        return exported_card(read_metadata(path), path)
    from pegg.training.checkpoint import read_card  # lazily: training loads Lightning

    return read_card(source, key)


def choose_depth(choice: str, card: NetworkCard | None) -> str:
    """The depth to run a network with: ``choice`` (``perfect`` / ``stereo``), or for ``auto``
    the card's (``perfect`` without a card: the simulated oracle)."""
    if choice == "auto":
        return card.depth if card is not None else "perfect"
    if choice not in DEPTH_KINDS:
        raise InputError(f"depth {choice!r}: expected {', '.join(DEPTH_CHOICES)}")
    return choice
