"""INT8 post-training quantisation of an exported network with NNCF, from synthetic frames.

:func:`calibration_inputs` renders held-out scenes of the synthetic generator
(:func:`pegg.data.synthetic.generator.make_scene`: the tabletop world, its stereo-like depth)
with a top-down camera whose pixels at the table cover the network's training metres per pixel
(:class:`pegg.scale.TrainingScale`; 0.5 m high without a recorded scale), each normalised as a
training input by :func:`pegg.data.normalise.make_input`. :func:`quantise_openvino` hands them
to ``nncf.quantize`` as :class:`QuantisationSettings` say. The default
(:data:`DEFAULT_SETTINGS`) is the variant of best agreement with fp32 among those measured in
docs/benchmarks.md: the ``MIXED`` preset (symmetric int8 weights, asymmetric activations:
Mish's and the normalised inputs' ranges are lopsided), activation ranges from the extremes
over all calibration frames (``minmax``; NNCF's default averages each frame's extremes, so it
clips the frames beyond the average), 7-bit weights against the 16-bit saturation of CPUs
without VNNI, and the convolutions of :data:`FLOAT_LAYERS` left in fp32: the stem, which reads
the normalised image, the decoder's last three blocks (1x1 convolutions, a small share of the
time), and the heads, which write the maps the peaks are read from. The result is an OpenVINO
model whose other convolutions run in int8 on any x86 CPU (VNNI / AMX where present, AVX2
otherwise); the float parts run in fp32.

NNCF is optional (``pip install 'pegg[deploy]'``).
"""

from __future__ import annotations

import io
import logging
import warnings
from contextlib import redirect_stdout
from dataclasses import dataclass
from typing import Any

import numpy as np

from pegg.data.holes import apply_hole_rule
from pegg.data.normalise import make_input
from pegg.inference.errors import InputError
from pegg.inference.options import CALIBRATION_FRAMES, FLOAT_LAYERS
from pegg.inference.runtimes import require
from pegg.native_stderr import held_native_stderr
from pegg.scale import TrainingScale

__all__ = [
    "CALIBRATION_FRAMES",
    "CALIBRATION_SEED",
    "DEFAULT_SETTINGS",
    "FLOAT_LAYERS",
    "PRESETS",
    "RANGES",
    "QuantisationSettings",
    "calibration_inputs",
    "float_convolutions",
    "quantise_openvino",
    "synthetic_frames",
]

CALIBRATION_SEED = 31_000
"""The generator seed of the calibration scenes (the training sets use small seeds)."""
_DEFAULT_HEIGHT_M = 0.5
PRESETS = ("mixed", "performance")
"""NNCF presets: ``mixed`` (asymmetric activations) or ``performance`` (all symmetric)."""
RANGES = ("minmax", "nncf")
"""Activation ranges: the extremes over all calibration frames (``minmax``), or NNCF's default
(``nncf``: the mean over the frames of each frame's extremes)."""


@dataclass(frozen=True)
class QuantisationSettings:
    """How :func:`quantise_openvino` calls NNCF.

    ``float_layers``: module names (``stem``, ``dec4``, ``heads``, ...) whose convolutions stay
    fp32; ``preset``: one of :data:`PRESETS`; ``ranges``: one of :data:`RANGES`;
    ``fast_bias_correction``: NNCF's fast bias correction (``False``: its full one);
    ``overflow_fix``: NNCF's 7-bit weights for every layer (``True``), against saturation of
    16-bit sums on CPUs without VNNI, or only for the first one (``False``, NNCF's default).
    The defaults are the export's (module docstring).
    """

    float_layers: tuple[str, ...] = FLOAT_LAYERS
    preset: str = "mixed"
    ranges: str = "minmax"
    fast_bias_correction: bool = True
    overflow_fix: bool = True

    def __post_init__(self) -> None:
        if self.preset not in PRESETS:
            raise ValueError(f"preset {self.preset!r}: expected one of {', '.join(PRESETS)}")
        if self.ranges not in RANGES:
            raise ValueError(f"ranges {self.ranges!r}: expected one of {', '.join(RANGES)}")

    def describe(self) -> dict[str, Any]:
        """The settings as plain values (an export's ``model.json`` records them)."""
        return {
            "float_layers": list(self.float_layers),
            "preset": self.preset,
            "ranges": self.ranges,
            "fast_bias_correction": self.fast_bias_correction,
            "overflow_fix": self.overflow_fix,
        }


DEFAULT_SETTINGS = QuantisationSettings()
"""The export's quantisation (module docstring)."""


def synthetic_frames(
    input_size: int,
    scale: TrainingScale | None,
    frames: int,
    seed: int = CALIBRATION_SEED,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """``frames`` synthetic scenes ``(rgb (S, S, 3) uint8, depth (S, S) metres, holes 0)`` of
    side ``input_size``, seen top-down at the network's training ``scale`` (module
    docstring); scenes ``0 .. frames - 1`` of generator seed ``seed``."""
    from pegg.data.synthetic.generator import format_camera, make_scene
    from pegg.world import TabletopWorld

    camera = format_camera("jacquard", input_size)
    height = _DEFAULT_HEIGHT_M if scale is None else scale.m_per_px * camera.pinhole.fx
    camera = camera.at_height(height)
    found = []
    with TabletopWorld() as world:
        for index in range(int(frames)):
            sample = make_scene(world, camera, seed, index, objects=(1, 4))
            found.append((sample.scene.rgb, sample.stereo))
    return found


def calibration_inputs(
    modality: str,
    input_size: int,
    scale: TrainingScale | None,
    frames: int = CALIBRATION_FRAMES,
    seed: int = CALIBRATION_SEED,
    holes: str = "fill",
) -> list[np.ndarray]:
    """``frames`` network inputs ``(1, C, S, S)`` float32 of :func:`synthetic_frames` for a
    network of ``modality``, input side ``input_size`` and depth hole rule ``holes``
    (:func:`pegg.data.holes.apply_hole_rule`), normalised as in training."""
    return [
        make_input(apply_hole_rule(depth, holes), rgb, modality)[None].astype(np.float32)
        for rgb, depth in synthetic_frames(input_size, scale, frames, seed)
    ]


def float_convolutions(model: Any, layers: tuple[str, ...]) -> list[str]:
    """The OpenVINO names of ``model``'s convolutions inside the modules ``layers``; a name of
    ``layers`` that holds no convolution is an ``InputError`` listing those that do."""
    names = [
        op.get_friendly_name() for op in model.get_ops() if op.get_type_name() == "Convolution"
    ]
    missing = [layer for layer in layers if not any(f"__module.{layer}." in n for n in names)]
    if missing:
        found = sorted({n.split("__module.", 1)[1].split(".", 1)[0] for n in names})
        raise InputError(
            f"int8 float layers {', '.join(missing)}: no convolution of the network there; "
            f"expected modules of {', '.join(found)}"
        )
    return [n for n in names if any(f"__module.{layer}." in n for layer in layers)]


def quantise_openvino(
    model: Any, inputs: list[np.ndarray], settings: QuantisationSettings = DEFAULT_SETTINGS
) -> Any:
    """``model`` (an ``openvino.Model`` of :func:`~pegg.inference.runtimes.openvino_model`)
    quantised to int8 by NNCF on the calibration ``inputs`` (each ``(1, C, H, W)``) as
    ``settings`` say (module docstring)."""
    nncf = require("nncf", "INT8 quantisation")
    from nncf.quantization.range_estimator import RangeEstimatorParametersSet

    advanced: dict[str, Any] = {}
    if settings.ranges == "minmax":
        advanced["activations_range_estimator_params"] = RangeEstimatorParametersSet.MINMAX
    if settings.overflow_fix:
        advanced["overflow_fix"] = nncf.OverflowFix.ENABLE
    kept = float_convolutions(model, settings.float_layers)
    nncf_log = logging.getLogger("nncf")
    level = nncf_log.level
    nncf_log.setLevel(logging.ERROR)
    try:  # its progress bars go to stdout
        with warnings.catch_warnings(), held_native_stderr(), redirect_stdout(io.StringIO()):
            warnings.simplefilter("ignore")
            return nncf.quantize(
                model,
                nncf.Dataset(inputs),
                preset=getattr(nncf.QuantizationPreset, settings.preset.upper()),
                subset_size=len(inputs),
                fast_bias_correction=settings.fast_bias_correction,
                ignored_scope=nncf.IgnoredScope(names=kept, validate=False) if kept else None,
                advanced_parameters=nncf.AdvancedQuantizationParameters(**advanced),
            )
    finally:
        nncf_log.setLevel(level)
