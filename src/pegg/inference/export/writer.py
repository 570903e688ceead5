"""Export of a grasp network to ONNX or OpenVINO IR, with what its inputs must be.

:func:`export_model` rewrites the network for deployment (BatchNorms folded, heads fused, SPP
pools cascaded: :func:`~pegg.inference.export.folding.deploy_copy`),
exports the network traced at a square input of a given side (a multiple of the model's
``input_multiple``; the batch and both sides stay free, so a frame of any size runs in one
pass), checks the exported graph against eager PyTorch on a random input, and writes into the
output folder

- ``model.onnx``, or ``model.xml`` + ``model.bin`` (OpenVINO IR), and
- ``model.json``: the metadata, also embedded in the model file (ONNX ``metadata_props`` /
  OpenVINO ``rt_info`` under the key ``pegg``), so the file alone is enough.

``precision="int8"`` (OpenVINO IR only) quantises the graph with NNCF from synthetic
calibration frames (:mod:`pegg.inference.export.quantise`) and records the int8 run's largest
difference from eager fp32 on the random input and the calibration it used.

The metadata (:func:`read_metadata`) holds the network's card (``pegg_card``,
:class:`pegg.card.NetworkCard`: how it was trained and must be run, its training scale included)
and describes the file: the model and its options, the modality, input size, channel order,
normalisation and crop, the output maps and the opening scale, the precision the file is meant
to run in, the pegg version and the source checkpoint. Files appear all at once
(they are written to a temporary folder beside the output and moved into it) and existing ones
are never replaced unless ``force``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from pegg.card import CARD_KEY, NetworkCard
from pegg.data.dataset import resize_square
from pegg.data.normalise import (
    channel_names,
    channels_for,
    check_modality,
    make_input,
    normalise_depth,
    normalise_rgb,
)
from pegg.encoding import MAP_NAMES, OPENING_SCALE
from pegg.errors import note
from pegg.inference.errors import InputError
from pegg.inference.export.folding import deploy_copy
from pegg.inference.export.quantise import (
    CALIBRATION_FRAMES,
    CALIBRATION_SEED,
    DEFAULT_SETTINGS,
    QuantisationSettings,
    calibration_inputs,
    float_convolutions,
    quantise_openvino,
)
from pegg.inference.files.staging import check_free, staged_folder
from pegg.inference.network import Network, check_network_input_size, load_network
from pegg.inference.options import EXPORT_FORMATS
from pegg.inference.runtimes import (
    OnnxRuntime,
    OpenVINORuntime,
    TorchRuntime,
    check_precision,
    onnx_model,
    openvino_model,
    require,
)
from pegg.native_stderr import held_native_stderr
from pegg.provenance import pegg_version, sha256_of
from pegg.scale import SCALE_KEY, ScaleError, TrainingScale

__all__ = [
    "EXPORT_FORMATS",
    "METADATA_KEY",
    "Export",
    "export_model",
    "export_network",
    "exported_card",
    "find_exported",
    "read_metadata",
]

METADATA_KEY = "pegg"
FORMAT_NAME = "pegg-export"
FORMAT_VERSION = 1
STEM = "model"
_CHECK_ATOL = 1e-3  # exported fp32 graph vs eager fp32 on a random input (maps are O(1))
_REQUIRED = ("model", "modality", "input_size", "format", "precision")


@dataclass
class Export:
    """What :func:`export_model` wrote: the model file ``path``, every file and the metadata."""

    path: Path
    files: list[Path]
    metadata: dict[str, Any]


def _first_line(doc: str | None) -> str:
    return " ".join((doc or "").strip().split("\n\n")[0].split())


def make_metadata(
    network: Network,
    fmt: str,
    precision: str,
    max_error: float,
    bf16_error: float | None = None,
    int8_error: float | None = None,
    calibration: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The metadata of an export of ``network`` (see the module docstring): ``max_error``
    the fp32 graph's largest difference from eager fp32, ``bf16_error`` the bf16 run's (for
    a bf16 export), ``int8_error`` the int8 graph's and ``calibration`` its calibration
    frames (for an int8 export)."""
    source = Path(network.source)
    return {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "model": network.model,
        "options": network.options,
        "modality": network.modality,
        "in_channels": channels_for(network.modality),
        "input_size": network.input_size,
        "input_name": "x",
        "input_shape": ["batch", channels_for(network.modality), "height", "width"],
        "channel_order": list(channel_names(network.modality)),
        "normalisation": {
            "function": f"{make_input.__module__}.{make_input.__name__}",
            "depth": _first_line(normalise_depth.__doc__),
            "rgb": _first_line(normalise_rgb.__doc__),
        },
        "crop": "the largest centred square of the image, resized to input_size "
        f"({resize_square.__module__}.{resize_square.__name__}: "
        f"{_first_line(resize_square.__doc__)})",
        "outputs": list(MAP_NAMES),
        "opening_scale": OPENING_SCALE,
        CARD_KEY: network.card.to_json(),
        "batchnorm_folded": True,
        "export_format": fmt,
        "precision": precision,
        "max_abs_error_fp32": max_error,
        "max_abs_error_bf16": bf16_error,
        "max_abs_error_int8": int8_error,
        "calibration": calibration,
        "pegg_version": pegg_version(),
        "source": network.source,
        "source_sha256": sha256_of(source) if source.is_file() else None,
    }


def _file_names(fmt: str) -> list[str]:
    if fmt not in EXPORT_FORMATS:
        raise InputError(f"format {fmt!r}: expected one of {', '.join(EXPORT_FORMATS)}")
    return [STEM + suffix for suffix in (*EXPORT_FORMATS[fmt], ".json")]


def _check_export(
    reference: nn.Module,
    runtime: Any,
    input_size: int,
    channels: int,
    atol: float | None = _CHECK_ATOL,
) -> float:
    """Largest absolute difference of the exported graph's maps from eager fp32 on a random
    input; raises ``RuntimeError`` above the tolerance ``atol`` (``None``: only measure)."""
    x = torch.from_numpy(
        np.random.default_rng(0).uniform(-1, 1, (1, channels, input_size, input_size))
    ).float()
    want = TorchRuntime(reference)(x)
    got = runtime(x)
    error = max(float((g - w).abs().max()) for g, w in zip(got, want, strict=True))
    if atol is not None and not error <= atol:
        raise RuntimeError(
            f"export check failed: the exported graph differs from eager PyTorch by {error:.3g} "
            f"(tolerance {_CHECK_ATOL})"
        )
    return error


def export_network(
    network: Network,
    out: str | Path,
    fmt: str = "onnx",
    precision: str = "fp32",
    force: bool = False,
    calibration_frames: int = CALIBRATION_FRAMES,
    quantisation: QuantisationSettings = DEFAULT_SETTINGS,
) -> Export:
    """Export ``network`` at its ``input_size`` into folder ``out`` (module docstring); an
    int8 export is calibrated on ``calibration_frames`` synthetic frames and quantised as
    ``quantisation`` says."""
    out = Path(out).expanduser()
    names = _file_names(fmt)
    check_free(out, names, force)
    precision = check_precision(precision)
    if fmt == "onnx" and precision == "bf16":
        raise InputError(
            "--precision bf16 with --format onnx: onnxruntime has no bf16 convolutions on CPU; "
            "export --format openvino --precision bf16 (or run the fp32 .onnx with OpenVINO "
            "in bf16)"
        )
    if fmt == "onnx" and precision == "int8":
        raise InputError(
            "--precision int8 with --format onnx: int8 exports are OpenVINO IR; "
            "export --format openvino --precision int8"
        )
    if precision == "int8" and not int(calibration_frames) >= 1:
        raise InputError(f"--calibration-frames {calibration_frames}: expected at least 1 frame")
    folded = deploy_copy(network.net)
    size, channels = network.input_size, channels_for(network.modality)
    with staged_folder(out, names, force) as staging:
        if fmt == "onnx":
            onnx = require("onnx", "ONNX export")
            model = onnx_model(folded, size)
            runtime = OnnxRuntime(model.SerializeToString())
            error = _check_export(network.net, runtime, size, channels)
            meta = make_metadata(network, fmt, precision, error)
            onnx.helper.set_model_props(model, {METADATA_KEY: json.dumps(meta)})
            onnx.save(model, str(staging / names[0]))
        else:
            ov = require("openvino", "OpenVINO export")
            model = openvino_model(folded, size)
            error = _check_export(network.net, OpenVINORuntime(model, "fp32"), size, channels)
            bf16 = int8 = calibration = None
            if precision == "bf16":  # what the export will run as: measured, not bounded
                in_bf16 = OpenVINORuntime(model, "bf16")
                bf16 = _check_export(network.net, in_bf16, size, channels, atol=None)
            if precision == "int8":
                float_convolutions(model, quantisation.float_layers)  # a wrong name: now
                frames = int(calibration_frames)
                holes = network.card.holes
                inputs = calibration_inputs(
                    network.modality, size, network.scale, frames, holes=holes
                )
                model = quantise_openvino(model, inputs, quantisation)
                in_int8 = OpenVINORuntime(model, "int8")
                int8 = _check_export(network.net, in_int8, size, channels, atol=None)
                calibration = {
                    "frames": frames,
                    "seed": CALIBRATION_SEED,
                    "source": "pegg.inference.export.quantise.calibration_inputs (synthetic "
                    "scenes at the network's training scale, normalised by make_input)",
                    "settings": quantisation.describe(),
                }
            meta = make_metadata(network, fmt, precision, error, bf16, int8, calibration)
            model.set_rt_info(json.dumps(meta), [METADATA_KEY])
            ov.save_model(model, str(staging / names[0]), compress_to_fp16=False)
        (staging / names[-1]).write_text(json.dumps(meta, indent=2) + "\n")
    return Export(out / names[0], [out / n for n in names], meta)


def export_model(
    source: str | Path | nn.Module,
    out: str | Path,
    fmt: str = "onnx",
    precision: str = "fp32",
    input_size: int | None = None,
    modality: str | None = None,
    force: bool = False,
    calibration_frames: int = CALIBRATION_FRAMES,
    quantisation: QuantisationSettings = DEFAULT_SETTINGS,
) -> Export:
    """Export a checkpoint, ``GraspModule`` or registered network (``load_network``'s sources)
    to folder ``out`` in ``fmt`` (``onnx`` or ``openvino``) traced at a square input of side
    ``input_size`` (default: the checkpoint's), meant to run in ``precision`` (``int8``:
    quantised on ``calibration_frames`` synthetic frames as ``quantisation`` says)."""
    out = Path(out).expanduser()
    check_free(out, _file_names(fmt), force)  # refuse before loading anything
    network = load_network(source, modality, input_size)
    return export_network(network, out, fmt, precision, force, calibration_frames, quantisation)


def find_exported(path: str | Path) -> Path:
    """The model file of an export: ``path`` itself, or the one ``model.*`` in folder ``path``."""
    path = Path(path).expanduser()
    if path.is_dir():
        found = [
            path / (STEM + s[0])
            for s in EXPORT_FORMATS.values()
            if (path / (STEM + s[0])).is_file()
        ]
        if len(found) != 1:
            what = "no exported model" if not found else "both an ONNX and an OpenVINO model"
            raise InputError(f"{path}: {what} (model.onnx or model.xml); name the file")
        return found[0]
    if not path.is_file():
        raise InputError(f"{path}: no such exported model file")
    return path


def is_exported(path: str | Path) -> bool:
    """Whether ``path`` looks like an export (an ``.onnx``/``.xml`` file or a folder of one)."""
    path = Path(path).expanduser()
    return path.is_dir() or path.suffix in (".onnx", ".xml")


def format_of(path: Path) -> str:
    """``onnx`` or ``openvino`` from a model file's suffix."""
    for fmt, suffixes in EXPORT_FORMATS.items():
        if path.suffix == suffixes[0]:
            return fmt
    raise InputError(f"{path}: not an exported model (expected .onnx or .xml)")


def _embedded(path: Path) -> str | None:
    fmt = format_of(path)
    try:
        if fmt == "onnx":
            onnx = require("onnx", "reading an ONNX export")
            props = {
                p.key: p.value
                for p in onnx.load(str(path), load_external_data=False).metadata_props
            }
            return props.get(METADATA_KEY)
        ov = require("openvino", "reading an OpenVINO export")
        with held_native_stderr():
            model = ov.Core().read_model(str(path))
        if not model.has_rt_info([METADATA_KEY]):
            return None
        return str(model.get_rt_info([METADATA_KEY]).value)
    except InputError:
        raise
    except Exception as error:
        raise InputError(f"{path}: not a readable {fmt} model ({type(error).__name__})") from error


def read_metadata(path: str | Path) -> dict[str, Any]:
    """The metadata of an exported model (the file's own, else the ``.json`` beside it);
    ``InputError`` when there is none or it lacks a field."""
    path = find_exported(path)
    text = _embedded(path)
    sidecar = path.with_suffix(".json")
    if text is None and sidecar.is_file():
        text = sidecar.read_text()
    if text is None:
        raise InputError(f"{path}: no pegg metadata in the file and no {sidecar.name} beside it")
    try:
        meta = json.loads(text)
    except json.JSONDecodeError as error:
        raise InputError(f"{path}: its pegg metadata is not JSON ({error})") from error
    missing = [k for k in _REQUIRED if k not in meta]
    if meta.get("format") != FORMAT_NAME or missing:
        raise InputError(
            f"{path}: not pegg export metadata (missing {', '.join(missing) or 'format'})"
        )
    check_modality(meta["modality"])
    check_network_input_size(meta["input_size"], meta["model"], what=f"{path}: input_size")
    return meta


_NOTED: set[str] = set()


def exported_card(meta: dict[str, Any], path: str | Path) -> NetworkCard:
    """The network card of an export's metadata ``meta`` (read from ``path``). An export
    written without one gets the card its own fields give (model, options, modality, input
    size, ``pegg_scale``) with perfect depth and filled holes, and one ``pegg: note:`` line
    per file and process saying so (export it again from its checkpoint for its own)."""
    if CARD_KEY in meta:
        try:
            return NetworkCard.from_json(meta[CARD_KEY], f"{path}: {CARD_KEY}")
        except ValueError as error:  # a CardError: one line naming the field
            raise InputError(str(error)) from None
    try:
        scale = meta.get(SCALE_KEY)
        card = NetworkCard(
            model=str(meta["model"]),
            modality=str(meta["modality"]),
            input_size=int(meta["input_size"]),
            options=dict(meta.get("options") or {}),
            scale=None if scale is None else TrainingScale.from_json(scale, f"{path}: {SCALE_KEY}"),
        )
    except (ScaleError, ValueError) as error:
        raise InputError(f"{path}: {error}") from None
    if str(path) not in _NOTED:
        _NOTED.add(str(path))
        note(
            f"{path} carries no network card; assuming depth {card.depth}, holes {card.holes} "
            "(export it again from its checkpoint to carry the card it was trained with)"
        )
    return card
