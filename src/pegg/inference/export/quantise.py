"""INT8 post-training quantisation of an exported network with NNCF, from synthetic frames.

:func:`calibration_inputs` renders held-out scenes of the synthetic generator
(:func:`pegg.data.synthetic.generator.make_scene`: the tabletop world, its stereo-like depth)
with a top-down camera whose pixels at the table cover the network's training metres per pixel
(:class:`pegg.scale.TrainingScale`; 0.5 m high without a recorded scale), each normalised as a
training input by :func:`pegg.data.normalise.make_input`. :func:`quantise_openvino` hands them
to ``nncf.quantize`` with the ``MIXED`` preset (symmetric int8 weights, asymmetric
activations: Mish's and the normalised inputs' ranges are lopsided), leaving in fp32 the
convolutions of :data:`FLOAT_LAYERS`: the stem, which reads the normalised image, and the
heads, which write the maps the peaks are read from. On held-out frames of
``real_pegg_rgbd`` the best grasp moved on 7 of 60 with only the heads kept and 4 of 60 with
both, and on 41 % of 200 with NNCF's defaults (everything quantised, symmetric) against
17.5 % so (docs/benchmarks.md). The result is an OpenVINO model whose other convolutions
run in int8 on any x86 CPU (VNNI / AMX where present, AVX2 otherwise); the float parts run in
fp32.

NNCF is optional (``pip install 'pegg[deploy]'``).
"""

from __future__ import annotations

import io
import logging
import warnings
from contextlib import redirect_stdout
from typing import Any

import numpy as np

from pegg.data.holes import apply_hole_rule
from pegg.data.normalise import make_input
from pegg.inference.options import CALIBRATION_FRAMES
from pegg.inference.runtimes import require
from pegg.native_stderr import held_native_stderr
from pegg.scale import TrainingScale

__all__ = [
    "CALIBRATION_FRAMES",
    "FLOAT_LAYERS",
    "CALIBRATION_SEED",
    "calibration_inputs",
    "quantise_openvino",
    "synthetic_frames",
]

CALIBRATION_SEED = 31_000
"""The generator seed of the calibration scenes (the training sets use small seeds)."""
_DEFAULT_HEIGHT_M = 0.5
FLOAT_LAYERS = ("stem", "heads")
"""Convolutions whose OpenVINO name holds one of these module names stay fp32."""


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


def quantise_openvino(model: Any, inputs: list[np.ndarray]) -> Any:
    """``model`` (an ``openvino.Model`` of :func:`~pegg.inference.runtimes.openvino_model`)
    quantised to int8 by NNCF on the calibration ``inputs`` (each ``(1, C, H, W)``; module
    docstring)."""
    nncf = require("nncf", "INT8 quantisation")
    dataset = nncf.Dataset(inputs)
    kept = [
        op.get_friendly_name()
        for op in model.get_ops()
        if op.get_type_name() == "Convolution"
        and any(f"__module.{name}." in op.get_friendly_name() for name in FLOAT_LAYERS)
    ]
    nncf_log = logging.getLogger("nncf")
    level = nncf_log.level
    nncf_log.setLevel(logging.ERROR)
    try:  # its progress bars go to stdout
        with warnings.catch_warnings(), held_native_stderr(), redirect_stdout(io.StringIO()):
            warnings.simplefilter("ignore")
            return nncf.quantize(
                model,
                dataset,
                preset=nncf.QuantizationPreset.MIXED,
                subset_size=len(inputs),
                ignored_scope=nncf.IgnoredScope(names=kept, validate=False),
            )
    finally:
        nncf_log.setLevel(level)
