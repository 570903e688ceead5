"""Model registry: `@register_model("name")` on a model class, `build_model("name", **options)`.

A registered class takes `in_channels` plus keyword options and exposes the class attribute
`input_multiple` (input sides must be multiples of it; 1 if any side works).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any, TypeVar

from torch import nn

__all__ = [
    "available_models",
    "build_model",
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


def available_models() -> list[str]:
    """Registered model names, sorted."""
    return sorted(_REGISTRY)


def get_model_class(name: str) -> type[nn.Module]:
    """The class registered as `name` (to read `input_multiple` before building)."""
    if name not in _REGISTRY:
        raise ValueError(f"unknown model {name!r}; available: {', '.join(available_models())}")
    return _REGISTRY[name]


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
