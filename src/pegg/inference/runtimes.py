"""Inference backends: one grasp network run by eager PyTorch, ONNX Runtime or OpenVINO.

Every runtime maps a network input ``x`` ``(B, C, H, W)`` float32 (``make_input``'s channels)
to the raw maps ``GraspMaps`` ``(B, 1, H, W)`` as float32 CPU tensors, whatever runs it:

- ``torch``: the ``nn.Module`` itself, ``bf16`` = CPU/CUDA autocast with channels-last memory;
- ``onnxruntime``: an ONNX graph (fp32; ONNX Runtime has no bf16 convolutions on CPU);
- ``openvino``: an OpenVINO model compiled for the CPU with the inference precision hint
  ``f32`` or ``bf16`` (AMX / AVX512-BF16 where the CPU has them), or an INT8 model quantised
  by NNCF (``pegg-export --precision int8``: :mod:`pegg.inference.export.quantise`).

The networks are fully convolutional: the graphs converted here have a free batch, height and
width (sides multiples of the model's ``input_multiple``), so one frame of any size runs in one
pass. OpenVINO compiles the model once per input shape and keeps the last
:data:`COMPILED_SHAPES` compiled; a graph exported with a fixed side (an older export) takes
that side only (:attr:`Runtime.input_shape`).

ONNX Runtime and OpenVINO are optional (``pip install 'pegg[deploy]'``); asking for one that is
not installed raises :class:`~pegg.inference.errors.BackendUnavailable` saying so.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import logging
import threading
import warnings
from collections import OrderedDict
from pathlib import Path
from types import ModuleType
from typing import Any, cast

import numpy as np
import torch
from torch import nn

from pegg.encoding import MAP_NAMES
from pegg.inference.errors import BackendUnavailable, InputError
from pegg.inference.options import BACKENDS, PRECISION_CHOICES, PRECISIONS
from pegg.models import GraspMaps
from pegg.native_stderr import held_native_stderr

__all__ = [
    "BACKENDS",
    "COMPILED_SHAPES",
    "PRECISION_CHOICES",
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
COMPILED_SHAPES = 8
"""Input shapes an OpenVINO runtime keeps compiled (the least recently used goes first)."""
_OV_PRECISION = {"fp32": "f32", "bf16": "bf16", "int8": "f32"}  # int8: the quantised ops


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
    say what runs, ``input_shape`` the ``(C, H, W)`` a graph takes (``None`` for the whole
    shape or a side: any; sides must be multiples of ``multiple``)."""

    backend: str = ""
    precision: str = "fp32"
    device: str = "cpu"
    input_shape: tuple[int | None, int | None, int | None] | None = None
    multiple: int = 1

    def __call__(self, x: torch.Tensor | np.ndarray) -> GraspMaps:
        raise NotImplementedError

    @property
    def fixed_size(self) -> int | None:
        """The one square side a graph exported with a fixed side takes (``None``: any)."""
        shape = self.input_shape
        return None if shape is None or shape[1] is None else int(shape[1])

    def _checked(self, x: torch.Tensor | np.ndarray) -> np.ndarray:
        x = x.detach().cpu().numpy() if isinstance(x, torch.Tensor) else np.asarray(x)
        want = self.input_shape or (None, None, None)
        if (
            x.ndim != 4
            or any(w is not None and int(n) != w for n, w in zip(x.shape[1:], want, strict=True))
            or x.shape[2] % self.multiple
            or x.shape[3] % self.multiple
        ):
            sides = ", ".join(n if w is None else str(w) for n, w in zip("CHW", want, strict=True))
            rule = "" if self.multiple == 1 else f", sides multiples of {self.multiple}"
            raise InputError(
                f"{self.backend} runtime: input {tuple(x.shape)}, expected (B, {sides}){rule}"
            )
        return np.ascontiguousarray(x, dtype=np.float32)


class TorchRuntime(Runtime):
    """Eager PyTorch: ``net`` in evaluation mode under ``inference_mode`` on ``device``; bf16 =
    ``torch.autocast`` to bfloat16 with channels-last network and input."""

    backend = "torch"

    def __init__(self, net: nn.Module, precision: str = "fp32", device: str = "cpu") -> None:
        self.precision = check_precision(precision)
        if self.precision == "int8":
            raise InputError(
                "precision int8 runs an NNCF-quantised OpenVINO export (pegg-export --format "
                "openvino --precision int8), not an eager network"
            )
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


def input_multiple(net: nn.Module) -> int:
    """Input sides ``net`` takes are multiples of this (its class's ``input_multiple``)."""
    return int(getattr(net, "input_multiple", 1))


def _side(name: str, multiple: int) -> Any:
    """A free side of ``torch.export``: any multiple of ``multiple`` from 2 of them."""
    if multiple == 1:
        return torch.export.Dim(name, min=2 * 8, max=8192)
    return multiple * torch.export.Dim(f"{name}_{multiple}", min=2, max=8192 // multiple)


def onnx_model(net: nn.Module, input_size: int) -> Any:
    """``net`` as an ``onnx.ModelProto`` (torch's exporter, traced at ``input_size``; input
    ``x`` ``(batch, C, height, width)`` with free sides, outputs named after ``GraspMaps``'
    fields)."""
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
                dynamic_shapes=(
                    {
                        0: torch.export.Dim("batch"),
                        2: _side("height", input_multiple(net)),
                        3: _side("width", input_multiple(net)),
                    },
                ),
                verbose=False,
            )
    finally:
        exporter_log.setLevel(level)
    assert program is not None, "the dynamo exporter returns its ONNXProgram"
    return program.model_proto


def openvino_model(net: nn.Module, input_size: int) -> Any:
    """``net`` as an ``openvino.Model`` (traced at ``input_size``; input ``x`` ``(?, C, ?, ?)``,
    outputs named after ``GraspMaps``' fields). The trace is made here without
    ``torch.jit.trace``'s check (two more runs of the network to compare, three quarters of the
    conversion's time): the networks have no data-dependent control flow."""
    ov = require("openvino", "OpenVINO conversion")
    x = _example(net, input_size)
    with warnings.catch_warnings(), held_native_stderr():
        warnings.simplefilter("ignore")
        with torch.no_grad():
            traced = torch.jit.trace(net.eval(), x, check_trace=False)
        model = ov.convert_model(traced, example_input=x, input=[(-1, x.shape[1], -1, -1)])
    model.inputs[0].get_tensor().set_names({INPUT_NAME})
    for output, name in zip(model.outputs, MAP_NAMES, strict=True):
        output.get_tensor().set_names({name})
    return model


class OnnxRuntime(Runtime):
    """An ONNX graph (a file or serialised bytes) in an ONNX Runtime session: fp32 on the CPU,
    or on CUDA (TensorRT first where onnxruntime-gpu provides it); ``threads`` = intra-op
    threads (``None``: ONNX Runtime's default); ``multiple``: the sides the network takes are
    multiples of it. A graph with free sides takes any frame size (ONNX Runtime plans each new
    shape on its first run)."""

    backend = "onnxruntime"

    def __init__(
        self,
        model: str | Path | bytes,
        precision: str = "fp32",
        device: str = "cpu",
        threads: int | None = None,
        multiple: int = 1,
    ) -> None:
        ort = require("onnxruntime", "backend 'onnxruntime'")
        if check_precision(precision) != "fp32":
            raise InputError(
                "onnxruntime runs fp32 only (no bf16 convolutions on CPU); for bf16 use "
                "backend='openvino' (it reads .onnx files too)"
            )
        self.precision, self.device = precision, str(torch.device(device))
        self.multiple = int(multiple)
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
        channels, rows, cols = (s if isinstance(s, int) else None for s in shape[1:])
        self.input_shape = (channels, rows, cols)

    def __call__(self, x: torch.Tensor | np.ndarray) -> GraspMaps:
        return _maps(self.session.run(list(MAP_NAMES), {self.input_name: self._checked(x)}))


class OpenVINORuntime(Runtime):
    """An OpenVINO model (IR ``.xml``, ``.onnx`` file or ``openvino.Model``) compiled for the
    CPU with inference precision ``f32`` (fp32 and the float parts of an int8 model) or
    ``bf16``, for latency (``PERFORMANCE_HINT`` ``LATENCY``, one stream); ``threads`` =
    inference threads (``None``: OpenVINO's default); ``multiple``: the sides the network takes
    are multiples of it.

    Each input shape ``(B, C, H, W)`` runs a copy of the model reshaped to it and compiled on
    its first use, through one infer request whose input tensor is reused; the last
    :data:`COMPILED_SHAPES` shapes stay compiled. Calls from several threads take turns (a
    lock), as they share the requests. A model with a fixed side (an older export)
    is reshaped too: its convolutions take any multiple of ``multiple``.
    """

    backend = "openvino"

    def __init__(
        self,
        model: Any,
        precision: str = "fp32",
        device: str = "cpu",
        threads: int | None = None,
        multiple: int = 1,
    ) -> None:
        self.ov = require("openvino", "backend 'openvino'")
        self.precision = check_precision(precision)
        if torch.device(device).type != "cpu":
            raise InputError(f"openvino backend: device {device!r}; this backend runs on the CPU")
        self.device = "cpu"
        self.multiple = int(multiple)
        self.core = self.ov.Core()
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
        shape = list(model.inputs[0].get_partial_shape())
        channels = int(shape[1].get_length())
        self.input_shape = (channels, None, None)
        self.model = model
        self._compiled: OrderedDict[tuple[int, ...], tuple[Any, Any, np.ndarray, list[str]]]
        self._compiled = OrderedDict()
        self._lock = threading.Lock()
        if all(d.is_static for d in shape[2:]):  # a fixed-side export: ready for batch 1
            self._request((1, channels, int(shape[2].get_length()), int(shape[3].get_length())))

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

    @property
    def compiled(self) -> Any:
        """The most recently used compiled model."""
        return next(reversed(self._compiled.values()))[0]

    def _request(self, shape: tuple[int, ...]) -> tuple[Any, Any, np.ndarray, list[str]]:
        """The compiled model, infer request, input array and output names for ``shape``
        (compiled on first use, least recently used dropped beyond :data:`COMPILED_SHAPES`)."""
        if shape in self._compiled:
            self._compiled.move_to_end(shape)
            return self._compiled[shape]
        model = self.model.clone()
        model.reshape({0: list(shape)})
        compiled = self._openvino(
            self.core.compile_model, "compile it for the CPU", model, "CPU", self.config
        )
        request = compiled.create_infer_request()
        names = [_map_name(o) for o in compiled.outputs]
        entry = (compiled, request, request.get_input_tensor(0).data, names)
        self._compiled[shape] = entry
        while len(self._compiled) > COMPILED_SHAPES:
            self._compiled.popitem(last=False)
        return entry

    def __call__(self, x: torch.Tensor | np.ndarray) -> GraspMaps:
        x = self._checked(x)
        with self._lock:
            _, request, data, names = self._request(tuple(int(n) for n in x.shape))
            np.copyto(data, x)
            request.infer()
            by_name = {name: request.get_output_tensor(i).data for i, name in enumerate(names)}
            return _maps([np.array(by_name[name]) for name in MAP_NAMES])
