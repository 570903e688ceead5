"""INT8 quantisation variants side by side: best-grasp agreement with OpenVINO fp32 and speed.

    python bench/bench_int8.py                                  # every variant, 200 frames
    python bench/bench_int8.py --variants export nncf-defaults --agreement-frames 50

Each variant of :data:`VARIANTS` (a :class:`pegg.inference.export.quantise.QuantisationSettings`)
quantises the OpenVINO fp32 graph of ``--ckpt`` on the same ``--calibration-frames``
synthetic frames (generator seed ``CALIBRATION_SEED``); every run then predicts the
``--agreement-frames`` held-out frames (seed ``CALIBRATION_SEED + 1``, at the network's
input, the protocol's peak rule) and its best grasp is compared with OpenVINO fp32's (the
rule of ``bench_inference.same_grasp``: centres within 2 px, angles within 5 degrees). Per
variant it prints:

- the rule's agreement, and its failures split into "peak moved" (centres more than 2 px
  apart, or one run finds nothing) and "angle only"; of the latter, how many lie where fp32's
  raw angle map crosses the +-90 degree wrap within the angle smoothing's reach (the
  protocol smooths the angle as a plain map, so a few degrees there move the smoothed angle
  by tens of degrees);
- labelled as not the rule: the share with the same peak (centres within 2 px, any angle),
  and the rule's agreement on the frames whose fp32 best grasp survives ``--noise-mm`` of
  Gaussian depth noise in each of ``--noise-draws`` draws (the well-posed frames);
- the network's speed over fp32's on the metric path's canvas (``--canvas``, one pass of a
  1280x720 frame at 0.46 m for ``real_pegg_rgbd``), and the metric path's on that frame, all
  runs interleaved call by call.

First, fp32 against itself under the same depth noise (and one draw of each ``--floor-mm``):
the floor that small perturbations set on the rule's agreement.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import statistics
import time
import warnings
from pathlib import Path

import numpy as np
import torch
from bench_inference import same_grasp
from bench_metric_inference import rendered_frame

from pegg.inference import GraspPredictor
from pegg.inference.export.folding import deploy_copy
from pegg.inference.export.quantise import (
    CALIBRATION_SEED,
    DEFAULT_SETTINGS,
    QuantisationSettings,
    calibration_inputs,
    quantise_openvino,
    synthetic_frames,
)
from pegg.inference.network import load_network
from pegg.inference.predictor import ScaleWarning
from pegg.inference.runtimes import OpenVINORuntime, openvino_model

HELD_OUT_SEED = CALIBRATION_SEED + 1
WRAP_REACH_PX = 4  # the angle smoothing's sigma 2, two sigmas
STEM_HEADS = ("stem", "heads")
DEC2_4 = ("stem", "dec2", "dec3", "dec4", "heads")


def variant(float_layers=STEM_HEADS, ranges="nncf", **options) -> QuantisationSettings:
    """Settings from NNCF's own defaults (not the export's) but for ``options``."""
    return QuantisationSettings(float_layers, ranges=ranges, **{"overflow_fix": False, **options})


VARIANTS = {
    "nncf-defaults": variant((), preset="performance"),
    "performance": variant(preset="performance"),
    "mixed": variant(),
    "mixed-full-bias": variant(fast_bias_correction=False),
    "mixed-overflow-fix": variant(overflow_fix=True),
    "mixed+dec4": variant(("stem", "dec4", "heads")),
    "mixed+dec2-4": variant(DEC2_4),
    "minmax": variant(ranges="minmax"),
    "minmax-overflow-fix": variant(ranges="minmax", overflow_fix=True),
    "minmax+dec4": variant(("stem", "dec4", "heads"), ranges="minmax"),
    "minmax+dec4-overflow-fix": variant(("stem", "dec4", "heads"), "minmax", overflow_fix=True),
    "minmax+dec2-4": variant(DEC2_4, ranges="minmax"),
    "minmax+dec1-4-overflow-fix": variant(
        ("stem", "dec1", "dec2", "dec3", "dec4", "heads"), "minmax", overflow_fix=True
    ),
    "minmax+neck.1,dec1-4-overflow-fix": variant(
        ("stem", "neck.1", "dec1", "dec2", "dec3", "dec4", "heads"), "minmax", overflow_fix=True
    ),
    "export": DEFAULT_SETTINGS,
}
"""Variant names and their settings; ``export`` is the export's default."""


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", default="pretrained:real_pegg_rgbd")
    parser.add_argument("--variants", nargs="+", choices=tuple(VARIANTS), default=list(VARIANTS))
    parser.add_argument("--calibration-frames", type=int, default=128)
    parser.add_argument("--agreement-frames", type=int, default=200)
    parser.add_argument("--noise-mm", type=float, default=1.0, help="depth noise, mm (sd)")
    parser.add_argument("--noise-draws", type=int, default=3)
    parser.add_argument(
        "--floor-mm", type=float, nargs="*", default=[0.1, 0.3], help="more noise levels, mm"
    )
    parser.add_argument("--repeats", type=int, default=15, help="timed network calls per run")
    parser.add_argument("--canvas", type=int, nargs=2, default=(128, 184), help="rows cols")
    parser.add_argument("--out", type=Path, help="also write the results as JSON")
    return parser.parse_args(argv)


def best_grasps(predictor: GraspPredictor, frames: list) -> list:
    """The best five grasps (input pixels) of each ``(rgb, depth)`` frame."""
    return [predictor.predict(rgb, depth, k=5).input_grasps for rgb, depth in frames]


def noisy(frames: list, sd_m: float, seed: int) -> list:
    """``frames`` with Gaussian noise of ``sd_m`` metres on the valid depth pixels."""
    rng = np.random.default_rng(seed)
    out = []
    for rgb, depth in frames:
        noise = rng.normal(0.0, sd_m, depth.shape).astype(depth.dtype)
        out.append((rgb, np.where(depth > 0, depth + noise, depth)))
    return out


def peak_moved(a, b) -> bool:
    if len(a.centres) == 0 or len(b.centres) == 0:
        return True
    return float(torch.as_tensor(a.centres[0] - b.centres[0]).double().norm()) > 2


def at_angle_wrap(predictor: GraspPredictor, frame, grasps) -> bool:
    """Whether the raw angles (before smoothing) within :data:`WRAP_REACH_PX` of the best grasp
    span more than 150 degrees, i.e. straddle the +-90 degree wrap."""
    x, _ = predictor.prepare(*frame)
    _, cos, sin, _ = predictor.maps(x)
    raw = torch.atan2(sin, cos)[0, 0] / 2
    row, col = (int(v) for v in grasps.centres[0])
    r = WRAP_REACH_PX
    window = raw[max(row - r, 0) : row + r + 1, max(col - r, 0) : col + r + 1]
    return math.degrees(float(window.max() - window.min())) > 150


def share(flags: list[bool]) -> float:
    return 100.0 * sum(flags) / max(len(flags), 1)


def timed(runs: dict[str, GraspPredictor], shape: tuple[int, ...], repeats: int) -> dict:
    """Median seconds per run of one network call on a random input of ``shape`` and of the
    metric path on the rendered 1280x720 frame (``bench_metric_inference.rendered_frame``,
    the table 0.46 m away), interleaved run by run."""
    x = np.random.default_rng(0).uniform(-1, 1, shape).astype(np.float32)
    rgb, depth, camera = rendered_frame(camera_m=0.46)
    seconds: dict[tuple[str, str], list[float]] = {
        (name, part): [] for name in runs for part in ("network", "metric")
    }
    for repeat in range(repeats + 2):
        for name, predictor in runs.items():
            t0 = time.perf_counter()
            predictor.maps(x)
            t1 = time.perf_counter()
            predictor.predict(rgb, depth, intrinsics=camera)
            if repeat >= 2:
                seconds[(name, "network")].append(t1 - t0)
                seconds[(name, "metric")].append(time.perf_counter() - t1)
    return {key: statistics.median(values) for key, values in seconds.items()}


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    warnings.simplefilter("ignore", ScaleWarning)
    network = load_network(args.ckpt)
    fp32 = GraspPredictor(args.ckpt, backend="openvino", precision="fp32", colour_order="rgb")
    size, channels = network.input_size, fp32.runtime.input_shape[0]
    frames = synthetic_frames(size, network.scale, args.agreement_frames, HELD_OUT_SEED)
    reference = best_grasps(fp32, frames)
    print(
        f"{args.ckpt}: {len(frames)} held-out frames (seed {HELD_OUT_SEED}, {size} px); "
        f"OpenVINO fp32 finds a grasp on {sum(len(g) > 0 for g in reference)}"
    )
    draws = [
        list(map(same_grasp, best_grasps(fp32, noisy(frames, args.noise_mm / 1000, d)), reference))
        for d in range(args.noise_draws)
    ]
    stable = [all(column) for column in zip(*draws, strict=True)]
    print(
        f"fp32 under {args.noise_mm} mm depth noise: the rule's agreement "
        + ", ".join(f"{share(d):.1f} %" for d in draws)
        + f" ({args.noise_draws} draws); {sum(stable)} frames agree in every draw (well-posed)"
    )
    for level in args.floor_mm:
        found = best_grasps(fp32, noisy(frames, level / 1000, 100))
        agree = share(list(map(same_grasp, found, reference)))
        print(f"fp32 under {level} mm depth noise: the rule's agreement {agree:.1f} %")
    inputs = calibration_inputs(
        network.modality, size, network.scale, args.calibration_frames, holes=fp32.holes
    )
    graph = openvino_model(deploy_copy(network.net), size)
    runs: dict[str, GraspPredictor] = {"fp32": fp32}
    rows = []
    for name in args.variants:
        t0 = time.perf_counter()
        quantised = quantise_openvino(graph.clone(), inputs, VARIANTS[name])
        seconds = time.perf_counter() - t0
        runs[name] = copy.copy(fp32)
        runs[name].runtime = OpenVINORuntime(quantised, "int8", multiple=fp32.input_multiple)
        got = best_grasps(runs[name], frames)
        same = list(map(same_grasp, got, reference))
        moved = [not s and peak_moved(g, r) for s, g, r in zip(same, got, reference, strict=True)]
        angle = [i for i, (s, m) in enumerate(zip(same, moved, strict=True)) if not s and not m]
        wrap = sum(at_angle_wrap(fp32, frames[i], reference[i]) for i in angle)
        row = {
            "variant": name,
            "settings": VARIANTS[name].describe(),
            "agreement": share(same),
            "peak_moved": sum(moved),
            "angle_only": len(angle),
            "angle_only_at_wrap": wrap,
            "same_peak": share([not m for m in moved]),
            "well_posed_agreement": share([s for s, ok in zip(same, stable, strict=True) if ok]),
            "quantise_s": seconds,
        }
        rows.append(row)
        print(
            f"  {name:20s} rule {row['agreement']:5.1f} % ({len(frames) - sum(same)} differ: "
            f"{sum(moved)} peak moved, {len(angle)} angle only, {wrap} of them at the wrap) | "
            f"not the rule: same peak {row['same_peak']:5.1f} %, well-posed frames "
            f"{row['well_posed_agreement']:5.1f} % | quantised in {seconds:.0f} s",
            flush=True,
        )
    shape = (1, channels, *args.canvas)
    medians = timed(runs, shape, args.repeats)
    base, base_metric = medians[("fp32", "network")], medians[("fp32", "metric")]
    print(
        f"network on a {args.canvas[1]}x{args.canvas[0]} canvas and the metric path, "
        f"{args.repeats} calls each, interleaved; load average {os.getloadavg()[0]:.1f}: fp32 "
        f"{1000 * base:.1f} ms, metric path {1000 * base_metric:.1f} ms"
    )
    for row in rows:
        network, metric = medians[(row["variant"], "network")], medians[(row["variant"], "metric")]
        row |= {"ms": 1000 * network, "speed_up": base / network}
        row |= {"metric_ms": 1000 * metric, "metric_speed_up": base_metric / metric}
        print(
            f"  {row['variant']:20s} network {row['ms']:7.1f} ms  x{row['speed_up']:.2f}, "
            f"metric path {row['metric_ms']:7.1f} ms  x{row['metric_speed_up']:.2f} over fp32"
        )
    if args.out:
        results = {"ckpt": args.ckpt, "frames": len(frames), "well_posed": sum(stable)}
        args.out.write_text(json.dumps(results | {"variants": rows}, indent=2) + "\n")


if __name__ == "__main__":
    main()
