"""The names of the choices inference offers: backends, precisions, export formats and depth
inputs. Plain data without imports, so a command can list them in its ``--help`` and check its
arguments before it loads torch or a runtime."""

from __future__ import annotations

__all__ = ["BACKENDS", "DEPTH_INPUTS", "EXPORT_FORMATS", "PRECISIONS"]

BACKENDS = ("torch", "onnxruntime", "openvino")
"""The runtimes a network runs on (:mod:`pegg.inference.runtimes`)."""
PRECISIONS = ("fp32", "bf16")
"""The precisions a runtime runs in."""
EXPORT_FORMATS = {"onnx": (".onnx",), "openvino": (".xml", ".bin")}
"""Export formats and the files each writes (besides the ``.json`` metadata)."""
DEPTH_INPUTS = ("depth", "height")
"""What the depth channel holds: the z-depth (as in training) or the height above the plane."""
