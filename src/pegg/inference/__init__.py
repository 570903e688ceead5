"""Prediction and deployment: one predictor for every consumer, export to ONNX / OpenVINO.

- :class:`GraspPredictor` (:mod:`~pegg.inference.predictor`): RGB-D frames in, grasps out, on
  eager PyTorch, ONNX Runtime or OpenVINO, fp32 or bf16;
- :func:`export_model` (:mod:`~pegg.inference.export.writer`): BatchNorm-folded ONNX / OpenVINO
files with their metadata; :func:`read_metadata` reads it back;
- :class:`InputCrop`: training's crop and resize policy, both ways.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pegg.lazy import lazy_exports

if TYPE_CHECKING:
    from pegg.inference.crop import InputCrop
    from pegg.inference.errors import BackendUnavailable, InputError
    from pegg.inference.export.folding import fold_batchnorm
    from pegg.inference.export.writer import EXPORT_FORMATS, export_model, read_metadata
    from pegg.inference.network import Network, load_network
    from pegg.inference.predictor import (
        PREDICTION_STAGES,
        GraspPredictor,
        prepare_input,
    )
    from pegg.inference.result import Prediction
    from pegg.inference.runtimes import BACKENDS, PRECISIONS

#: Each public name and the module it is imported from on first use (:mod:`pegg.lazy`).
_EXPORTS = {
    "BACKENDS": "pegg.inference.options",
    "EXPORT_FORMATS": "pegg.inference.options",
    "PRECISIONS": "pegg.inference.options",
    "PREDICTION_STAGES": "pegg.inference.predictor",
    "BackendUnavailable": "pegg.inference.errors",
    "GraspPredictor": "pegg.inference.predictor",
    "InputCrop": "pegg.inference.crop",
    "InputError": "pegg.inference.errors",
    "Network": "pegg.inference.network",
    "Prediction": "pegg.inference.result",
    "export_model": "pegg.inference.export.writer",
    "fold_batchnorm": "pegg.inference.export.folding",
    "load_network": "pegg.inference.network",
    "prepare_input": "pegg.inference.predictor",
    "read_metadata": "pegg.inference.export.writer",
}

__all__ = [
    "BACKENDS",
    "EXPORT_FORMATS",
    "PRECISIONS",
    "PREDICTION_STAGES",
    "BackendUnavailable",
    "GraspPredictor",
    "InputCrop",
    "InputError",
    "Network",
    "Prediction",
    "export_model",
    "fold_batchnorm",
    "load_network",
    "prepare_input",
    "read_metadata",
]

__getattr__ = lazy_exports(__name__, _EXPORTS)
