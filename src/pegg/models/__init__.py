"""Grasp networks: PEGG-Net and the GG-CNN, GG-CNN2, GR-ConvNet baselines, built by name.

`build_model("pegg", in_channels=4, activation="mish")(x)` returns `GraspMaps(quality, cos, sin,
opening)`, each `(B, 1, H, W)`.

Every name loads on first use (:mod:`pegg.lazy`), so :mod:`pegg.models.names` and
:mod:`pegg.models.shipped` can be read without torch; the registry imports the networks when it
is first asked for one.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pegg.lazy import lazy_exports

if TYPE_CHECKING:
    from pegg.models.blocks import GraspMaps, make_activation
    from pegg.models.registry import (
        ModelInputError,
        available_models,
        build_model,
        check_in_channels,
        check_input_size,
        get_model_class,
        model_options,
        register_model,
    )
    from pegg.models.released import ReleasedWeights, ReleasedWeightsError, read_released
    from pegg.models.shipped import PretrainedError, available_pretrained, pretrained
    from pegg.models.summary import count_flops, count_parameters, model_summary

#: Each public name and the module it is imported from on first use (:mod:`pegg.lazy`).
_EXPORTS = {
    "GraspMaps": "pegg.models.blocks",
    "ModelInputError": "pegg.models.registry",
    "PretrainedError": "pegg.models.shipped",
    "ReleasedWeights": "pegg.models.released",
    "ReleasedWeightsError": "pegg.models.released",
    "available_models": "pegg.models.registry",
    "available_pretrained": "pegg.models.shipped",
    "build_model": "pegg.models.registry",
    "check_in_channels": "pegg.models.registry",
    "check_input_size": "pegg.models.registry",
    "count_flops": "pegg.models.summary",
    "count_parameters": "pegg.models.summary",
    "get_model_class": "pegg.models.registry",
    "make_activation": "pegg.models.blocks",
    "model_options": "pegg.models.registry",
    "model_summary": "pegg.models.summary",
    "pretrained": "pegg.models.shipped",
    "read_released": "pegg.models.released",
    "register_model": "pegg.models.registry",
}

__all__ = [
    "GraspMaps",
    "ModelInputError",
    "PretrainedError",
    "ReleasedWeights",
    "ReleasedWeightsError",
    "available_models",
    "available_pretrained",
    "build_model",
    "check_in_channels",
    "check_input_size",
    "count_flops",
    "count_parameters",
    "get_model_class",
    "make_activation",
    "model_options",
    "model_summary",
    "pretrained",
    "read_released",
    "register_model",
]

__getattr__ = lazy_exports(__name__, _EXPORTS)
