"""Model registry: `@register_model("name")` on a model class, `build_model("name", **options)`.

A registered class takes `in_channels` plus keyword options and exposes the class attribute
`input_multiple` (input sides must be multiples of it; 1 if any side works). The rules on a
network's inputs live here, once: :func:`check_input_size` (from ``input_multiple``) and
:func:`check_in_channels` (from the modality), both raising :class:`ModelInputError`.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable
from typing import Any, TypeVar

from torch import nn

from pegg.data.normalise import channels_for
from pegg.models.names import NETWORK_MODULES

__all__ = [
    "ModelInputError",
    "available_models",
    "build_model",
    "check_in_channels",
    "check_input_size",
    "get_model_class",
    "model_options",
    "register_model",
]

_REGISTRY: dict[str, type[nn.Module]] = {}

ModelClass = TypeVar("ModelClass", bound=type[nn.Module])


def register_model(name: str) -> Callable[[ModelClass], ModelClass]:
    """Class decorator adding a model under `name` (lower case); duplicate names are an error."""

    def decorator(cls: ModelClass) -> ModelClass:
        if name in _REGISTRY:
            raise ValueError(f"model {name!r} is already registered ({_REGISTRY[name].__name__})")
        if not isinstance(getattr(cls, "input_multiple", None), int):
            raise TypeError(f"{cls.__name__} must define an int class attribute `input_multiple`")
        _REGISTRY[name] = cls
        return cls

    return decorator


def _register_networks() -> None:
    """Import the built-in networks (:data:`pegg.models.names.NETWORK_MODULES`), whose class
    decorators register them: importing :mod:`pegg.models` does not, so that its light modules
    load without torch."""
    for module in NETWORK_MODULES.values():
        importlib.import_module(f"pegg.models.{module}")


def available_models() -> list[str]:
    """Registered model names, sorted."""
    _register_networks()
    return sorted(_REGISTRY)


def get_model_class(name: str) -> type[nn.Module]:
    """The class registered as `name` (to read `input_multiple` before building)."""
    _register_networks()
    if name not in _REGISTRY:
        raise ValueError(f"unknown model {name!r}; available: {', '.join(available_models())}")
    return _REGISTRY[name]


class ModelInputError(ValueError):
    """An input a model cannot take (a side, a number of channels). The message is the reason
    without the setting's name (``100 does not suit model 'pegg': ...``): callers prefix the key
    they read the value from and raise it in their own error family."""


def check_input_size(name: str, size: Any) -> int:
    """``size`` (pixels), if model ``name`` takes square inputs of that side: a positive int
    multiple of the model's ``input_multiple``; else :class:`ModelInputError` naming the two
    nearest sides that fit. An unknown ``name`` is a ``ValueError`` (:func:`get_model_class`)."""
    multiple = int(getattr(get_model_class(name), "input_multiple", 1))
    if isinstance(size, bool) or not isinstance(size, int) or size <= 0:
        raise ModelInputError(f"{size!r} must be a positive integer number of pixels")
    if size % multiple:
        lower = size - size % multiple
        raise ModelInputError(
            f"{size} does not suit model {name!r}: input sides must be multiples of "
            f"{multiple} (try {lower or multiple} or {lower + multiple})"
        )
    return size


def check_in_channels(in_channels: Any, modality: str, modality_key: str = "modality") -> int:
    """The input channels of a network for ``modality`` (:func:`pegg.data.normalise.channels_for`:
    d 1, rgb 3, rgbd 4); an explicit ``in_channels`` (``None``: unset) must agree with it, else
    :class:`ModelInputError` naming ``modality_key``, the setting ``modality`` was read from."""
    channels = channels_for(modality)
    if in_channels is not None and in_channels != channels:
        raise ModelInputError(
            f"{in_channels!r} contradicts {modality_key}={modality!r} ({channels} input "
            "channels); leave it unset, it follows from the modality"
        )
    return channels


def model_options(name: str) -> list[str]:
    """Keyword options that model `name` accepts besides `in_channels`."""
    params = inspect.signature(get_model_class(name).__init__).parameters
    return [p for p in params if p not in ("self", "in_channels")]


def build_model(name: str, in_channels: int = 4, **options: Any) -> nn.Module:
    """Build model `name` for `in_channels` input channels (1 = depth, 3 = RGB, 4 = RGB-D).

    Raises ValueError for an unknown name or an option the model does not accept.
    """
    cls = get_model_class(name)
    accepted = model_options(name)
    unknown = sorted(set(options) - set(accepted))
    if unknown:
        raise ValueError(
            f"model {name!r} got unknown option(s) {', '.join(unknown)}; "
            f"accepted: {', '.join(accepted) or 'none'}"
        )
    return cls(in_channels=in_channels, **options)
