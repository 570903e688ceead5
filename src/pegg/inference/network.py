"""A grasp network together with its card: the torch side of prediction and export.

:func:`load_network` accepts a ``GraspModule`` checkpoint file, a ``GraspModule`` or a bare
registered network (``pegg.models.build_model``) and returns a :class:`Network`: the
``nn.Module``, its :class:`~pegg.card.NetworkCard` (registry name, options, modality, input size,
scale, depth, hole rule, ...) and the input size it runs at, so that the predictor builds the same
inputs as training and an export records them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

from torch import nn

from pegg.card import NetworkCard
from pegg.data.normalise import MODALITIES, channels_for, check_modality
from pegg.inference.errors import InputError
from pegg.models import ModelInputError, get_model_class
from pegg.models import check_input_size as check_model_input_size
from pegg.models.registry import available_models
from pegg.scale import TrainingScale

__all__ = [
    "Network",
    "check_network_input_size",
    "load_network",
    "model_name_of",
]


@dataclass
class Network:
    """A grasp network ``net`` (evaluation mode) returning ``GraspMaps``, its ``card``
    (:mod:`pegg.card`: how it was trained and must be run), the ``input_size`` (pixels) of the
    square input it runs at (the card's unless overridden) and ``source``: where it came from
    (a checkpoint path or a description)."""

    net: nn.Module
    card: NetworkCard
    input_size: int
    source: str = "in-memory module"

    @property
    def model(self) -> str:
        return self.card.model

    @property
    def modality(self) -> str:
        return self.card.modality

    @property
    def options(self) -> dict[str, Any]:
        return dict(self.card.options)

    @property
    def scale(self) -> TrainingScale | None:
        return self.card.scale

    @property
    def in_channels(self) -> int:
        return channels_for(self.modality)

    @property
    def input_multiple(self) -> int:
        """Input sides must be multiples of this (the model's ``input_multiple``)."""
        return int(getattr(get_model_class(self.model), "input_multiple", 1))


def model_name_of(net: nn.Module) -> str:
    """The registry name of ``net``'s class (``InputError`` for an unregistered network)."""
    for name in available_models():
        if type(net) is get_model_class(name):
            return name
    raise InputError(
        f"{type(net).__name__} is not a registered grasp network; expected one of "
        f"{', '.join(available_models())} (pegg.models.build_model)"
    )


def check_network_input_size(size: Any, model: str, what: str = "input size") -> int:
    """``size`` (pixels) if ``model`` takes it (:func:`pegg.models.check_input_size`); a refusal
    is an ``InputError`` naming ``what``."""
    try:
        return check_model_input_size(model, size)
    except ModelInputError as err:
        raise InputError(f"{what} {err}") from None


def _load_checkpoint(source: str | Path) -> Any:
    """The ``GraspModule`` of a checkpoint file or ``pretrained:<name>``; a bad one is a
    ``pegg.errors.CheckpointError`` naming it."""
    from pegg.training.checkpoint import load_module  # lazily: training loads Lightning

    return load_module(source, key="checkpoint")


def load_network(
    source: str | Path | nn.Module,
    modality: str | None = None,
    input_size: int | None = None,
) -> Network:
    """The network of ``source``: a checkpoint path (or ``pretrained:<name>``), a
    ``GraspModule`` or a registered network.

    A checkpoint or ``GraspModule`` brings its card (:meth:`GraspModule.card`); ``input_size``
    overrides the size it runs at, ``modality`` must agree. A bare network has no training
    record: its card takes ``modality`` (default: the one with its number of input channels),
    ``input_size`` (required) and the defaults of :class:`~pegg.card.NetworkCard` (perfect
    depth, holes filled).
    """
    if isinstance(source, (str, Path)):
        module = _load_checkpoint(source)
        net, card, origin = module.net, module.card(), str(source)
    elif isinstance(source, nn.Module) and hasattr(source, "card") and hasattr(source, "net"):
        module = cast(Any, source)  # a GraspModule (training imports stay lazy)
        net, card, origin = module.net, module.card(), "in-memory GraspModule"
    elif isinstance(source, nn.Module):
        net, origin = source, "in-memory module"
        name = model_name_of(source)
        channels = int(getattr(source, "in_channels", 0))
        by_channels = [m for m, c in MODALITIES.items() if c == channels]
        guess = modality or (by_channels[0] if by_channels else None)
        if guess is None:
            raise InputError(f"{type(source).__name__}: give modality= (d, rgb or rgbd)")
        if input_size is None:
            raise InputError(
                f"{type(source).__name__}: give input_size= (pixels) for a bare network"
            )
        size = check_network_input_size(input_size, name)
        card = NetworkCard(model=name, modality=check_modality(guess), input_size=size)
    else:
        raise InputError(
            f"expected a checkpoint path, a GraspModule or a grasp network; got "
            f"{type(source).__name__}"
        )
    trained = card.modality
    if modality is not None and check_modality(modality) != trained:
        raise InputError(
            f"{origin}: the network takes modality {trained!r} "
            f"({channels_for(trained)} channels), not {modality!r}"
        )
    size = check_network_input_size(
        input_size if input_size is not None else card.input_size, card.model
    )
    channels = int(getattr(net, "in_channels", channels_for(trained)))
    if channels != channels_for(trained):
        raise InputError(
            f"{origin}: the network has {channels} input channels but modality {trained!r} "
            f"has {channels_for(trained)}"
        )
    return Network(net.eval(), card, size, origin)
