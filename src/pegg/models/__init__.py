"""Grasp networks: PEGG-Net and the GG-CNN, GG-CNN2, GR-ConvNet baselines, built by name.

`build_model("pegg", in_channels=4, activation="mish")(x)` returns `GraspMaps(quality, cos, sin,
opening)`, each `(B, 1, H, W)`.
"""

from . import ggcnn, ggcnn2, grconvnet, pegg_net  # noqa: F401  (register the models)
from .blocks import GraspMaps, make_activation
from .registry import (
    ModelInputError,
    available_models,
    build_model,
    check_in_channels,
    check_input_size,
    get_model_class,
    model_options,
    register_model,
)
from .released import ReleasedWeights, ReleasedWeightsError, read_released
from .shipped import PretrainedError, available_pretrained, pretrained
from .summary import count_flops, count_parameters, model_summary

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
