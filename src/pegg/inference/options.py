"""The names of the choices inference offers: backends, precisions, export formats and depth
inputs. Plain data, so a command can list them in its ``--help`` and check its
arguments before it loads torch or a runtime."""

from __future__ import annotations

from pegg.data.modalities import DEPTH_KINDS

__all__ = [
    "BACKENDS",
    "CALIBRATION_FRAMES",
    "DEPTH_CHOICES",
    "DEPTH_INPUTS",
    "EXPORT_FORMATS",
    "FLOAT_LAYERS",
    "PRECISIONS",
    "PRECISION_CHOICES",
]

BACKENDS = ("torch", "onnxruntime", "openvino")
"""The runtimes a network runs on (:mod:`pegg.inference.runtimes`)."""
PRECISIONS = ("fp32", "bf16", "int8")
"""The precisions a runtime runs in (int8: an NNCF-quantised OpenVINO export)."""
PRECISION_CHOICES = ("auto", *PRECISIONS)
"""What a user may ask for: ``auto`` (:func:`pegg.cpu.resolve_precision`) or one precision."""
CALIBRATION_FRAMES = 128
"""The synthetic frames that calibrate an int8 export by default."""
FLOAT_LAYERS = ("stem", "dec2", "dec3", "dec4", "heads")
"""Modules whose convolutions an int8 export keeps in fp32 by default
(:mod:`pegg.inference.export.quantise`)."""
EXPORT_FORMATS = {"onnx": (".onnx",), "openvino": (".xml", ".bin")}
"""Export formats and the files each writes (besides the ``.json`` metadata)."""
DEPTH_INPUTS = ("depth", "height")
"""What the depth channel holds: the z-depth (as in training) or the height above the plane."""
DEPTH_CHOICES = ("auto", *DEPTH_KINDS)
"""A command's ``--depth`` values: the card's depth (``auto``) or one of the depth kinds."""
