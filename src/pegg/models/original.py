"""What each network file says about its released original, timm's ``checkpoint_filter_fn``
idea: a reader of one network finds the original's names next to it.

An :class:`Original` names the original network, how to recognise its tensors, which pegg module
holds each original layer and how the original's options are read; :mod:`pegg.models.released`
reads the files, checks them and applies these declarations.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import torch

from .blocks import GraspMaps

__all__ = ["ORIGINAL_HEADS", "Original", "no_options"]

#: The four heads of every original network, in pegg's ``GraspMaps`` order.
ORIGINAL_HEADS: list[tuple[str, str]] = list(
    zip(
        ("pos_output", "cos_output", "sin_output", "width_output"),
        (f"heads.{name}" for name in GraspMaps._fields),
        strict=True,
    )
)

#: ``options(tensors, attributes)``: the ``build_model`` options the original's file implies
#: besides ``name`` and ``in_channels``, from its tensors (original names) and its pickled
#: attributes by module name (``""`` = the network; empty for a state dict).
OptionsReader = Callable[[Mapping[str, torch.Tensor], Mapping[str, Mapping[str, Any]]], dict]


def no_options(
    tensors: Mapping[str, torch.Tensor], attributes: Mapping[str, Mapping[str, Any]]
) -> dict[str, Any]:
    """The :data:`OptionsReader` of an original whose options are all pegg's defaults."""
    return {}


@dataclass(frozen=True)
class Original:
    """What is known of one released network: where it comes from and how to read it.

    ``classes``: the pickled network's class; ``signature``: original tensors that identify it;
    ``first_conv``: the tensor whose weight's dim 1 is the input channels;
    ``default_input_size``: the original training script's default side (pixels); ``layers``:
    original layer prefix -> pegg module prefix, in layer order; ``folder``: the release
    folder's name (dataset, modality, size); ``options``: see :data:`OptionsReader`.
    """

    title: str
    classes: tuple[str, ...]
    signature: tuple[str, ...]
    first_conv: str
    default_input_size: int
    layers: list[tuple[str, str]]
    folder: re.Pattern[str] | None = None
    options: OptionsReader = no_options
