"""Inference backends: one grasp network run by eager PyTorch, ONNX Runtime or OpenVINO.

Every runtime maps a network input ``x`` ``(B, C, S, S)`` float32 (``make_input``'s channels) to
the raw maps ``GraspMaps`` ``(B, 1, S, S)`` as float32 CPU tensors, whatever runs it:

- ``torch``: the ``nn.Module`` itself, ``bf16`` = CPU/CUDA autocast with channels-last memory;
- ``onnxruntime``: an ONNX graph (fp32; ONNX Runtime has no bf16 convolutions on CPU);
- ``openvino``: an OpenVINO model compiled for the CPU with the inference precision hint
  ``f32`` or ``bf16`` (AMX / AVX512-BF16 where the CPU has them).

ONNX Runtime and OpenVINO are optional (``pip install 'pegg[deploy]'``); asking for one that is
not installed raises :class:`~pegg.inference.errors.BackendUnavailable` saying so. Exported
graphs have a free batch dimension and the fixed square side they were exported at.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import logging
import warnings
from pathlib import Path
from types import ModuleType
from typing import Any, cast

import numpy as np
import torch
from torch import nn

from pegg.encoding import MAP_NAMES
from pegg.inference.errors import BackendUnavailable, InputError
from pegg.inference.options import BACKENDS, PRECISIONS
from pegg.models import GraspMaps
from pegg.native_stderr import held_native_stderr

__all__ = [
    "BACKENDS",
    "DEPLOY_EXTRA",
    "PRECISIONS",
    "OnnxRuntime",
    "OpenVINORuntime",
    "Runtime",
    "TorchRuntime",
    "check_backend",
    "check_precision",
    "onnx_model",
    "openvino_model",
    "require",
]

DEPLOY_EXTRA = "pip install 'pegg[deploy]'"
INPUT_NAME = "x"
_OV_PRECISION = {"fp32": "f32", "bf16": "bf16"}


def check_backend(backend: str) -> str:
    """``backend`` if it is one of :data:`BACKENDS` (``InputError`` otherwise)."""
    if backend not in BACKENDS:
        raise InputError(f"backend {backend!r}: expected one of {', '.join(BACKENDS)}")
    return backend


def check_precision(precision: str) -> str:
    """``precision`` if it is one of :data:`PRECISIONS` (``InputError`` otherwise)."""
    if precision not in PRECISIONS:
        raise InputError(f"precision {precision!r}: expected one of {', '.join(PRECISIONS)}")
    return precision


def require(package: str, purpose: str) -> ModuleType:
    """Import an optional package, or raise ``BackendUnavailable`` naming the extra."""
    try:
        return importlib.import_module(package)
    except ImportError as error:
        raise BackendUnavailable(
            f"{purpose} needs the {package} package, which is not installed: {DEPLOY_EXTRA}"
        ) from error


def _maps(outputs: Any) -> GraspMaps:
    """Backend outputs (four arrays or tensors, in ``GraspMaps`` order) as CPU float32 maps."""
    return GraspMaps(
        *(torch.as_tensor(np.asarray(o) if not isinstance(o, torch.Tensor) else o) for o in outputs)
    )


def _map_name(port: Any) -> str:
    """The ``GraspMaps`` field an OpenVINO output port carries (compiling for a static shape
    can merge tensors, so a port may have several names; the field's is one of them)."""
    names = set(port.get_names()) & set(MAP_NAMES)
    return names.pop() if len(names) == 1 else str(port.get_any_name())


class Runtime:
    """Base of the backends: ``runtime(x) -> GraspMaps``; ``backend``, ``precision``, ``device``
    say what runs, ``input_shape`` the ``(C, S, S)`` an exported graph takes (``None``: any)."""

    backend: str = ""
    precision: str = "fp32"
    device: str = "cpu"
    input_shape: tuple[int, int, int] | None = None

    def __call__(self, x: torch.Tensor | np.ndarray) -> GraspMaps:
        raise NotImplementedError

    def _checked(self, x: torch.Tensor | np.ndarray) -> np.ndarray:
        x = x.detach().cpu().numpy() if isinstance(x, torch.Tensor) else np.asarray(x)
        if x.ndim != 4 or (self.input_shape is not None and tuple(x.shape[1:]) != self.input_shape):
            want = (
                "(B, C, S, S)"
                if self.input_shape is None
                else f"(B, {', '.join(map(str, self.input_shape))})"
            )
            raise InputError(f"{self.backend} runtime: input {tuple(x.shape)}, expected {want}")
        return np.ascontiguousarray(x, dtype=np.float32)


class TorchRuntime(Runtime):
    """Eager PyTorch: ``net`` in evaluation mode under ``inference_mode`` on ``device``; bf16 =
    ``torch.autocast`` to bfloat16 with channels-last network and input."""

    backend = "torch"

    def __init__(self, net: nn.Module, precision: str = "fp32", device: str = "cpu") -> None:
        self.precision = check_precision(precision)
        self.device = str(torch.device(device))
        self.net = net.to(self.device).eval()
        if self.precision == "bf16":
            # torch's stubs for Module.to omit the memory_format keyword it takes
            self.net = self.net.to(memory_format=torch.channels_last)  # type: ignore[call-overload]

    def __call__(self, x: torch.Tensor | np.ndarray) -> GraspMaps:
        x = torch.as_tensor(x, dtype=torch.float32).to(self.device)
        context: Any = contextlib.nullcontext()
        if self.precision == "bf16":
            x = x.contiguous(memory_format=torch.channels_last)
            context = torch.autocast(torch.device(self.device).type, dtype=torch.bfloat16)
        with torch.inference_mode(), context:
            maps = self.net(x)
        return GraspMaps(*(m.float().cpu().contiguous() for m in maps))


def _example(net: nn.Module, input_size: int) -> torch.Tensor:
    # Module.__getattr__'s stub types every attribute Tensor | Module; the models set an int
    channels = int(cast(int, net.in_channels))
    return torch.zeros(2, channels, input_size, input_size)


def onnx_model(net: nn.Module, input_size: int) -> Any:
    """``net`` as an ``onnx.ModelProto`` (torch's exporter; input ``x`` ``(batch, C, S, S)``,
    outputs named after ``GraspMaps``' fields)."""
    require("onnx", "ONNX export")
    require("onnxscript", "ONNX export")
    x = _example(net, input_size)
    exporter_log = logging.getLogger("torch.onnx")
    level = exporter_log.level
    exporter_log.setLevel(logging.ERROR)  # it reports the torchvision ops it skips
    try:
        with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
            warnings.simplefilter("ignore")
            program = torch.onnx.export(
                net.eval(),
                (x,),
                None,
                input_names=[INPUT_NAME],
                output_names=list(MAP_NAMES),
                dynamo=True,
                dynamic_shapes=({0: torch.export.Dim("batch")},),
                verbose=False,
            )
    finally:
        exporter_log.setLevel(level)
    assert program is not None, "the dynamo exporter returns its ONNXProgram"
    return program.model_proto


def openvino_model(net: nn.Module, input_size: int) -> Any:
    """``net`` as an ``openvino.Model`` (input ``x`` ``(?, C, S, S)``, outputs named after
    ``GraspMaps``' fields)."""
    ov = require("openvino", "OpenVINO conversion")
    x = _example(net, input_size)
    with warnings.catch_warnings(), held_native_stderr():
        warnings.simplefilter("ignore")
        model = ov.convert_model(net.eval(), example_input=x, input=[(-1, *x.shape[1:])])
    model.inputs[0].get_tensor().set_names({INPUT_NAME})
    for output, name in zip(model.outputs, MAP_NAMES, strict=True):
        output.get_tensor().set_names({name})
    return model


class OnnxRuntime(Runtime):
    """An ONNX graph (a file or serialised bytes) in an ONNX Runtime session: fp32 on the CPU,
    or on CUDA (TensorRT first where onnxruntime-gpu provides it); ``threads`` = intra-op
    threads (``None``: ONNX Runtime's default)."""

    backend = "onnxruntime"

    def __init__(
        self,
        model: str | Path | bytes,
        precision: str = "fp32",
        device: str = "cpu",
        threads: int | None = None,
    ) -> None:
        ort = require("onnxruntime", "backend 'onnxruntime'")
        if check_precision(precision) != "fp32":
            raise InputError(
                "onnxruntime runs fp32 only (no bf16 convolutions on CPU); for bf16 use "
                "backend='openvino' (it reads .onnx files too)"
            )
        self.precision, self.device = precision, str(torch.device(device))
        options = ort.SessionOptions()
        if threads:
            options.intra_op_num_threads = int(threads)
            options.inter_op_num_threads = 1
        providers = ["CPUExecutionProvider"]
        if torch.device(device).type == "cuda":
            available = ort.get_available_providers()
            providers = [
                p for p in ("TensorrtExecutionProvider", "CUDAExecutionProvider") if p in available
            ]
            if not providers:
                raise BackendUnavailable(
                    "onnxruntime has no CUDA provider here: install onnxruntime-gpu for "
                    "device='cuda'"
                )
        source = model if isinstance(model, bytes) else str(model)
        self.session = ort.InferenceSession(source, options, providers=providers)
        shape = self.session.get_inputs()[0].shape
        self.input_name = self.session.get_inputs()[0].name
        self.input_shape = tuple(int(s) for s in shape[1:])  # type: ignore[assignment]

    def __call__(self, x: torch.Tensor | np.ndarray) -> GraspMaps:
        return _maps(self.session.run(list(MAP_NAMES), {self.input_name: self._checked(x)}))


class OpenVINORuntime(Runtime):
    """An OpenVINO model (IR ``.xml``, ``.onnx`` file or ``openvino.Model``) compiled for the
    CPU with inference precision ``f32`` (fp32) or ``bf16``, for latency (``PERFORMANCE_HINT``
    ``LATENCY``, one stream); ``threads`` = inference threads (``None``: OpenVINO's default).

    A batch of one (the closed loop's frames) runs a copy of the model compiled for the static
    shape ``(1, C, S, S)`` through one infer request whose input tensor is reused; other batch
    sizes compile the model with its free batch dimension on first use.
    """

    backend = "openvino"

    def __init__(
        self,
        model: Any,
        precision: str = "fp32",
        device: str = "cpu",
        threads: int | None = None,
    ) -> None:
        ov = require("openvino", "backend 'openvino'")
        self.precision = check_precision(precision)
        if torch.device(device).type != "cpu":
            raise InputError(f"openvino backend: device {device!r}; this backend runs on the CPU")
        self.device = "cpu"
        self.core = ov.Core()
        self.source = str(model) if isinstance(model, (str, Path)) else None
        if isinstance(model, (str, Path)):
            model = self._openvino(self.core.read_model, "read it as a model", str(model))
        self.config: dict[str, Any] = {
            "INFERENCE_PRECISION_HINT": _OV_PRECISION[self.precision],
            "PERFORMANCE_HINT": "LATENCY",
            "NUM_STREAMS": 1,
        }
        if threads:
            self.config["INFERENCE_NUM_THREADS"] = int(threads)
        shape = model.inputs[0].get_partial_shape()
        channels, rows, cols = (int(d.get_length()) for d in list(shape)[1:])
        self.input_shape = (channels, rows, cols)
        self.model = model
        single = model.clone()
        single.reshape({0: [1, channels, rows, cols]})
        self.compiled = self._openvino(
            self.core.compile_model, "compile it for the CPU", single, "CPU", self.config
        )
        self.request = self.compiled.create_infer_request()
        self.input = self.request.get_input_tensor(0).data
        self.names = [_map_name(o) for o in self.compiled.outputs]
        self.batched: Any = None

    def _openvino(self, call: Any, doing: str, *args: Any) -> Any:
        """``call(*args)``, an OpenVINO call, with its C++ log lines held
        (:func:`~pegg.inference.native_stderr.held_native_stderr`); its failure on a user's file
        is an ``InputError`` naming the file."""
        try:
            with held_native_stderr():
                return call(*args)
        except RuntimeError as error:
            if self.source is None:
                raise
            reason = str(error).strip().splitlines()[0] if str(error).strip() else "no reason"
            raise InputError(f"{self.source}: OpenVINO cannot {doing} ({reason})") from error

    def _batched_request(self) -> Any:
        if self.batched is None:
            self.batched = self._openvino(
                self.core.compile_model, "compile it for the CPU", self.model, "CPU", self.config
            )
        return self.batched.create_infer_request()

    def __call__(self, x: torch.Tensor | np.ndarray) -> GraspMaps:
        x = self._checked(x)
        if x.shape[0] == 1:
            np.copyto(self.input, x)
            self.request.infer()
            request = self.request
        else:
            request = self._batched_request()
            request.infer({0: x})
        by_name = {
            _map_name(o): request.get_output_tensor(i).data
            for i, o in enumerate(request.model_outputs)
        }
        return _maps([np.array(by_name[name]) for name in MAP_NAMES])
