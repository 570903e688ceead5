"""``GraspPredictor``: RGB-D frames in, grasps out, with any backend, as in training.

One predictor serves every consumer (the closed-loop controller, the simulator, evaluation and
``pegg-predict``). A frame of any size goes through the stages of training and evaluation:

1. ``input``: the largest centred square, resized to the network's input
   (:class:`~pegg.inference.crop.InputCrop`, ``pegg.data.dataset.resize_square``) and
   normalised by ``pegg.data.normalise.make_input``;
2. ``network``: the raw maps ``GraspMaps`` from the chosen runtime
   (:mod:`pegg.inference.runtimes`: eager ``torch``, ``onnxruntime``, ``openvino``; fp32 or
   bf16);
3. ``postprocess``: :func:`pegg.encoding.postprocess` (angle, opening in pixels,
   Gaussian smoothing);
4. ``detect``: :func:`pegg.detection.detect_grasps` (the best ``k`` peaks), mapped back
   to the frame's pixels.

The predictor runs a network as its card says (:mod:`pegg.card`, :attr:`GraspPredictor.card`):
depth holes (zero, negative, NaN) are treated first by the network's own rule (filled, or left
at zero for networks trained so: :mod:`pegg.data.holes`, :attr:`GraspPredictor.holes`), peaks
are found with its detection settings and metric-scale prediction uses its training scale. Given
the frame's ``intrinsics``, :meth:`GraspPredictor.predict` instead works at the network's
training scale (:mod:`pegg.inference.metric.grasps`: plane fit, resampling, batched tiles, grasps in
metres); without them it warns once (:class:`ScaleWarning`) that the centred crop ignores the scale.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
from torch import nn

from pegg.camera import PinholeCamera
from pegg.card import NetworkCard
from pegg.cpu import AUTO, auto_precision
from pegg.data.holes import check_hole_rule
from pegg.data.normalise import make_input, needs_depth, needs_rgb
from pegg.detection import detect_grasps
from pegg.encoding import postprocess
from pegg.executability import Checks
from pegg.inference.crop import InputCrop
from pegg.inference.errors import InputError
from pegg.inference.export.folding import deploy_copy
from pegg.inference.export.writer import (
    exported_card,
    find_exported,
    format_of,
    is_exported,
    read_metadata,
)
from pegg.inference.files.images import apply_depth_holes, check_frame_size
from pegg.inference.files.limits import check_frame_pixels
from pegg.inference.metric.grasps import check_intrinsics, predict_metric
from pegg.inference.metric.jaws import JawCheck
from pegg.inference.metric.plane import Plane
from pegg.inference.metric.tiling import MAX_PASS_PIXELS
from pegg.inference.network import Network, load_network
from pegg.inference.result import InputMaps, Prediction
from pegg.inference.runtimes import (
    OnnxRuntime,
    OpenVINORuntime,
    Runtime,
    TorchRuntime,
    check_backend,
    check_precision,
    onnx_model,
    openvino_model,
)
from pegg.models import GraspMaps, get_model_class
from pegg.sanity import (
    ColourOrderWarning,
    SanityError,
    check_colour_order,
    check_frame,
    colour_as_rgb,
    warn_frame,
)
from pegg.scale import TrainingScale

__all__ = [
    "PREDICTION_STAGES",
    "GraspPredictor",
    "ScaleWarning",
    "choose_precision",
    "prepare_input",
]

PREDICTION_STAGES = ("input", "network", "postprocess", "detect")
"""The timed stages of :meth:`GraspPredictor.predict` (module docstring)."""
_NATIVE = {"onnx": "onnxruntime", "openvino": "openvino"}
NO_SCALE = (
    "no intrinsics: the frame's largest centred square is resized to the network's input "
    "whatever the camera's distance, so the grasps are not at the scale the network was trained "
    "at, and openings are in pixels only (give intrinsics= for metric-scale grasps)"
)


class ScaleWarning(UserWarning):
    """A prediction without intrinsics: no metric scale (see :data:`NO_SCALE`)."""


def _checks(checks: bool | Checks) -> Checks | None:
    if isinstance(checks, Checks):
        return checks
    if isinstance(checks, bool):
        return Checks() if checks else None
    raise InputError(f"checks={checks!r}: expected True, False or a Checks")


def _jaw_check(jaws: bool | JawCheck) -> JawCheck | None:
    if isinstance(jaws, JawCheck):
        return jaws
    if isinstance(jaws, bool):
        return JawCheck() if jaws else None
    raise InputError(f"jaws={jaws!r}: expected True, False or a JawCheck")


def prepare_input(
    rgb: np.ndarray | None,
    depth: np.ndarray | None,
    modality: str,
    input_size: int,
    holes: str = "fill",
) -> tuple[torch.Tensor, InputCrop]:
    """The network input ``(1, C, S, S)`` of a frame and its crop: ``rgb`` ``(H, W, 3)`` uint8
    and ``depth`` ``(H, W)`` metres (the ones ``modality`` needs; holes, zero or NaN, are
    treated by the network's rule ``holes``, :func:`pegg.data.holes.apply_hole_rule`), cut to
    the largest centred square, resized to ``input_size`` and normalised."""
    for given in (rgb, depth):
        if given is not None:
            check_frame_pixels(*given.shape[:2])
    if depth is not None and needs_depth(modality):
        depth = apply_depth_holes(depth, holes)
    image = depth if needs_depth(modality) else rgb
    if image is None:
        need = "depth" if needs_depth(modality) else "rgb"
        raise InputError(f"modality {modality!r} needs {need}=; got None")
    check_frame_size(rgb, depth)
    crop = InputCrop.centred(image.shape[:2], input_size)
    x = make_input(
        crop.image(depth) if needs_depth(modality) and depth is not None else None,
        crop.image(rgb) if needs_rgb(modality) and rgb is not None else None,
        modality,
    )
    return torch.from_numpy(x)[None], crop


def choose_precision(
    precision: str | None, backend: str, device: str = "cpu", exported: str | None = None
) -> str:
    """The precision a predictor runs in: ``precision`` itself, or for ``auto`` (and ``None``)
    an int8 export's int8, fp32 on ONNX Runtime (no bf16 convolutions), on CUDA bf16 where
    the GPU supports it, and on the CPU bf16 only where it computes bf16 natively
    (:func:`pegg.cpu.auto_precision`)."""
    if precision not in (None, AUTO):
        return check_precision(str(precision))
    if exported == "int8":
        return "int8"
    if backend == "onnxruntime":
        return "fp32"
    if torch.device(device).type == "cuda":
        return "bf16" if torch.cuda.is_bf16_supported() else "fp32"
    return auto_precision()


class GraspPredictor:
    """Grasp detection on RGB-D frames with a trained network and a choice of runtime.

    Args:
        source: a ``GraspModule`` checkpoint path, a ``GraspModule``, a registered network
            (``pegg.models.build_model``; give ``input_size``), or an exported model
            (``.onnx``, OpenVINO ``.xml``, or the folder ``pegg-export`` wrote).
        backend: ``torch``, ``onnxruntime`` or ``openvino`` (default: ``torch`` for torch
            sources; ``onnxruntime`` for ``.onnx`` and ``openvino`` for ``.xml`` files). A torch
            source runs on the other backends by converting it in memory (BatchNorm folded,
            heads fused).
        precision: ``auto`` (the default: :func:`choose_precision`), ``fp32``, ``bf16`` or
            ``int8`` (an int8 export only).
        device: ``cpu`` or ``cuda`` (torch and onnxruntime).
        threads: CPU threads of the onnxruntime/openvino runtime (``None``: its default; the
            torch backend uses the process's ``torch.set_num_threads``).
        modality, input_size: override or supply the network's (see ``load_network``); an
            export runs at the input size it was exported for.
        k, min_distance, threshold, tie_tolerance: ``detect_grasps`` options (default: the
            card's detection settings, :class:`pegg.detection.PeakSettings`, and 0 for
            ``tie_tolerance``: no tie rule).
        scale: metres per input pixel the network was trained at (a
            :class:`~pegg.scale.TrainingScale` or a number), overriding the card's
            (:attr:`scale`); metric-scale prediction needs one.
        holes: the depth hole rule (``fill`` or ``keep``, :mod:`pegg.data.holes`), overriding
            the card's (:attr:`holes`).
        pass_pixels: the most input pixels of one run of the network in the metric path
            (:data:`pegg.inference.metric.tiling.MAX_PASS_PIXELS`; a larger canvas is tiled).
        colour_order: the channel order of the colour images this predictor is given, ``rgb``
            or ``bgr`` (``cv2.imread``'s; reversed before use), unless a call of
            :meth:`predict` states its own; ``None``: not stated, so colour is read as R, G, B
            after one :class:`~pegg.sanity.ColourOrderWarning` (:mod:`pegg.sanity`).
    """

    def __init__(
        self,
        source: str | Path | nn.Module,
        backend: str | None = None,
        precision: str | None = AUTO,
        device: str = "cpu",
        threads: int | None = None,
        modality: str | None = None,
        input_size: int | None = None,
        k: int | None = None,
        min_distance: int | None = None,
        threshold: float | None | Literal["card"] = "card",
        scale: TrainingScale | float | None = None,
        tie_tolerance: float = 0.0,
        holes: str | None = None,
        pass_pixels: int = MAX_PASS_PIXELS,
        colour_order: str | None = None,
    ) -> None:
        self._warned = False
        self._colour_warned = False
        check_colour_order(colour_order, "off")
        #: The stated channel order of colour images (``None``: not stated).
        self.colour_order = colour_order
        self.pass_pixels = int(pass_pixels)
        #: How the network was trained and must be run (:mod:`pegg.card`).
        self.card: NetworkCard
        if isinstance(source, (str, Path)) and is_exported(source):
            path = find_exported(source)
            meta = read_metadata(path)
            fmt = format_of(path)
            backend = check_backend(backend or _NATIVE[fmt])
            precision = choose_precision(precision, backend, device, str(meta["precision"]))
            if (precision == "int8") != (meta["precision"] == "int8"):
                raise InputError(
                    f"{path}: exported for {meta['precision']}; precision {precision} "
                    + (
                        "runs an int8 export only (pegg-export --precision int8)"
                        if precision == "int8"
                        else "cannot run its quantised graph (give precision='int8' or 'auto')"
                    )
                )
            if modality is not None and modality != meta["modality"]:
                raise InputError(
                    f"{path}: exported for modality {meta['modality']!r}, not {modality!r}"
                )
            if input_size is not None and int(input_size) != int(meta["input_size"]):
                raise InputError(
                    f"{path}: exported for {meta['input_size']} px inputs, not {input_size}; "
                    "export again with --input-size"
                )
            if backend == "torch":
                raise InputError(
                    f"{path}: an exported model runs with backend 'onnxruntime' or 'openvino', "
                    "not 'torch' (give the checkpoint for torch)"
                )
            if backend == "onnxruntime" and fmt != "onnx":
                raise InputError(f"{path}: onnxruntime reads .onnx files; use backend='openvino'")
            self.metadata, self.card = meta, exported_card(meta, path)
            self.model, self.modality = str(meta["model"]), str(meta["modality"])
            self.input_size, self.source = int(meta["input_size"]), str(path)
            self.network: Network | None = None
            self.runtime = self._runtime(backend, path, precision, device, threads)
        else:
            network = load_network(source, modality, input_size)
            backend = check_backend(backend or "torch")
            precision = choose_precision(precision, backend, device)
            self.network, self.metadata = network, {}
            self.model, self.modality = network.model, network.modality
            self.input_size, self.source = network.input_size, network.source
            self.card = network.card
            self.runtime = self._runtime(backend, network, precision, device, threads)
        #: Metres per input pixel the network was trained at: the card's unless ``scale``.
        self.scale: TrainingScale | None = self.card.scale
        if scale is not None:
            self.scale = (
                scale if isinstance(scale, TrainingScale) else TrainingScale.given(scale, "given")
            )
        #: How the network sees depth holes (:mod:`pegg.data.holes`): the card's rule unless
        #: ``holes`` is given.
        self.holes = check_hole_rule(holes if holes is not None else self.card.holes)
        peaks = self.card.detection
        self.detection: dict[str, Any] = {
            "k": int(peaks.k if k is None else k),
            "min_distance": int(peaks.min_distance if min_distance is None else min_distance),
            "threshold": peaks.threshold if threshold == "card" else threshold,
            "tie_tolerance": float(tie_tolerance),
        }

    @property
    def depth(self) -> str:
        """The depth images (``perfect`` or ``stereo``) the network was trained on (its card)."""
        return self.card.depth

    @property
    def input_multiple(self) -> int:
        """The network's input sides are multiples of this (its model's ``input_multiple``)."""
        return int(getattr(get_model_class(self.model), "input_multiple", 1))

    def _runtime(
        self, backend: str, model: Path | Network, precision: str, device: str, threads: int | None
    ) -> Runtime:
        if precision == "int8" and isinstance(model, Network):
            raise InputError(
                f"{model.source}: precision int8 runs an int8 export; write one with "
                "pegg-export --format openvino --precision int8"
            )
        if backend == "torch":
            assert isinstance(model, Network)
            return TorchRuntime(model.net, precision, device)
        multiple = self.input_multiple
        if isinstance(model, Network):
            folded = deploy_copy(model.net)
            if backend == "onnxruntime":
                graph = onnx_model(folded, model.input_size).SerializeToString()
                return OnnxRuntime(graph, precision, device, threads, multiple)
            return OpenVINORuntime(
                openvino_model(folded, model.input_size), precision, device, threads, multiple
            )
        if backend == "onnxruntime":
            return OnnxRuntime(model, precision, device, threads, multiple)
        return OpenVINORuntime(model, precision, device, threads, multiple)

    @property
    def backend(self) -> str:
        return self.runtime.backend

    @property
    def precision(self) -> str:
        return self.runtime.precision

    def __repr__(self) -> str:
        return (
            f"GraspPredictor({self.model}, {self.modality}, {self.input_size} px, "
            f"{self.backend} {self.precision} on {self.runtime.device})"
        )

    def prepare(
        self, rgb: np.ndarray | None = None, depth: np.ndarray | None = None
    ) -> tuple[torch.Tensor, InputCrop]:
        """The network input ``(1, C, S, S)`` of a frame and its crop (:func:`prepare_input`)."""
        return prepare_input(rgb, depth, self.modality, self.input_size, self.holes)

    def maps(self, x: torch.Tensor | np.ndarray) -> GraspMaps:
        """Raw network maps ``(B, 1, S, S)`` float32 (CPU) of inputs ``x`` ``(B, C, S, S)``."""
        return self.runtime(x)

    def predict(
        self,
        rgb: np.ndarray | None = None,
        depth: np.ndarray | None = None,
        k: int | None = None,
        intrinsics: PinholeCamera | None = None,
        roi: tuple[int, int, int, int] | None = None,
        workspace_mask: np.ndarray | None = None,
        depth_input: str = "depth",
        jaws: bool | JawCheck = True,
        sanity: str = "warn",
        checks: bool | Checks = True,
        plane: Plane | None = None,
        colour_order: str | None = None,
    ) -> Prediction:
        """The best ``k`` (default: the predictor's) grasps of one frame.

        With ``intrinsics`` (the frame's camera): at the network's training scale, over the
        ``roi`` ``(x, y, w, h)`` and/or boolean ``workspace_mask``, with the jaw clearance
        check unless ``jaws=False`` and the executability checks unless ``checks=False``
        (:meth:`predict_metric`). Without: the centred crop (:meth:`prepare`), after a
        :class:`ScaleWarning` (once); ``jaws`` and ``checks`` are unused there (no metres, no
        plane). ``sanity``: the input sanity rules (:mod:`pegg.sanity`), ``warn`` (the
        default: a :class:`~pegg.sanity.SanityWarning` per line), ``strict`` (an error) or
        ``off``. ``plane``: the working plane (camera frame) where it is known or already
        fitted; the metric path fits it to the depth when ``None``. ``colour_order``: ``rgb``
        or ``bgr`` (``cv2.imread``'s order, reversed here), else the predictor's
        (:attr:`colour_order`); colour with neither is read as R, G, B after one
        :class:`~pegg.sanity.ColourOrderWarning`, or refused when ``sanity="strict"``.
        """
        if intrinsics is not None and depth is not None:  # refusals first, then the warnings
            check_frame_size(rgb, depth)
            check_intrinsics(intrinsics, depth.shape[:2])
        rgb, unstated = self._colour(rgb, colour_order, sanity)
        if sanity == "strict" and unstated is not None:
            raise SanityError("; ".join([unstated, *check_frame(rgb, depth, intrinsics)]))
        warn_frame(rgb, depth, intrinsics, sanity)
        if intrinsics is not None:
            return self.predict_metric(
                rgb, depth, intrinsics, k, roi, workspace_mask, depth_input, jaws, checks, plane
            )
        if roi is not None or workspace_mask is not None or plane is not None:
            raise InputError(
                "roi=, workspace_mask= and plane= need intrinsics= (metric-scale prediction)"
            )
        if not self._warned:
            warnings.warn(NO_SCALE, ScaleWarning, stacklevel=2)
            self._warned = True
        t0 = time.perf_counter()
        x, crop = self.prepare(rgb, depth)
        t1 = time.perf_counter()
        raw = self.maps(x)
        t2 = time.perf_counter()
        post = postprocess(*raw)
        t3 = time.perf_counter()
        options = {**self.detection, **({} if k is None else {"k": int(k)})}
        (found,) = detect_grasps(*post, **options)
        t4 = time.perf_counter()
        timings = dict(zip(PREDICTION_STAGES, (t1 - t0, t2 - t1, t3 - t2, t4 - t3), strict=True))
        in_image = crop.grasps_to_camera(found) if len(found) else found
        quality, angle, opening_px = (m[0] for m in post)
        return Prediction(
            in_image.numpy(),
            timings,
            input=InputMaps(found, raw, quality, angle, opening_px, crop),
        )

    def _colour(
        self, rgb: np.ndarray | None, order: str | None, sanity: str
    ) -> tuple[np.ndarray | None, str | None]:
        """``rgb`` in R, G, B order for the network, by the stated ``order`` (else the
        predictor's), and the line of an unstated order where the network reads the colour
        (warned about here once in ``warn`` mode; ``strict`` mode refuses it)."""
        if order is None:
            order = self.colour_order
        line = check_colour_order(order, sanity)  # a misspelt order is refused in any case
        if rgb is None or not needs_rgb(self.modality):
            return rgb, None
        if line is not None and sanity == "warn" and not self._colour_warned:
            warnings.warn(line, ColourOrderWarning, stacklevel=3)
            self._colour_warned = True
        return colour_as_rgb(rgb, order), line

    def predict_metric(
        self,
        rgb: np.ndarray | None,
        depth: np.ndarray | None,
        intrinsics: PinholeCamera,
        k: int | None = None,
        roi: tuple[int, int, int, int] | None = None,
        workspace_mask: np.ndarray | None = None,
        depth_input: str = "depth",
        jaws: bool | JawCheck = True,
        checks: bool | Checks = True,
        plane: Plane | None = None,
        rescue: bool | Checks = False,
    ) -> Prediction:
        """The best ``k`` grasps of a frame at the network's training scale, in frame pixels
        and metres (:func:`pegg.inference.metric.grasps.predict_metric`); ``jaws``: ``True`` for the
        default jaw clearance check (:class:`pegg.inference.metric.jaws.JawCheck`), a
        :class:`JawCheck` of other settings, or ``False`` for the network's openings alone;
        ``checks``: ``True`` for the default executability checks
        (:class:`pegg.executability.Checks`: finger footprints, palm, antipodal contacts,
        clearance, and the ranking by their margins), a :class:`Checks` of other settings, or
        ``False`` for the ranking without them.
        ``plane``: the known working plane (camera frame), fitted to the depth when ``None``.
        ``rescue``: with ``checks=False``, a frame none of whose candidates passes the jaw
        check is searched again with the checks (``True``: the default :class:`Checks`), on
        the same maps."""
        if self.scale is None:
            raise InputError(
                f"{self.source}: records no training scale (metres per input pixel); give "
                "GraspPredictor(..., scale=M_PER_PX)"
            )
        options = {**self.detection, **({} if k is None else {"k": int(k)})}
        return predict_metric(
            self.maps,
            self.modality,
            self.input_size,
            self.scale,
            rgb,
            depth,
            intrinsics,
            roi,
            workspace_mask,
            depth_input=depth_input,
            jaws=_jaw_check(jaws),
            checks=_checks(checks),
            holes=self.holes,
            multiple=self.input_multiple,
            # a graph of one fixed side (an older ONNX export) is run in tiles of that side
            pass_pixels=self.pass_pixels if self.runtime.fixed_size is None else 0,
            plane=plane,
            rescue=_checks(rescue),
            **options,
        )

    __call__ = predict
