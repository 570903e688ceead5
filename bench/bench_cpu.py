"""This machine's CPU, then the metric path and the closed loop per backend and precision, as
ratios to eager PyTorch fp32 measured in the same run (``make bench``'s first table).

    python bench/bench_cpu.py                                   # real_pegg_rgbd, the defaults
    python bench/bench_cpu.py --ckpt pretrained:sim_pegg_rgbd --agreement-frames 200

1. The CPU line (:func:`pegg.cpu.cpu_line`): model, instruction sets, native bf16 or not, and
   the precision ``auto`` takes here.
2. The metric path (``GraspPredictor.predict(..., intrinsics=...)``, jaw check included) on
   one rendered 1280x720 tabletop frame (a RealSense D435-like colour camera, 42.5 degrees
   vertical field of view, ``--camera-m`` metres above the table, active-stereo depth with its
   holes): one pass of the network over the resampled frame; ``--tiled`` adds the same runs
   in tiles of the network's input (``pass_pixels=0``).
3. The closed loop without rendering on the crop pipeline (``bench_closed_loop.time_cycles``:
   input, network, post-processing, tracking in the tracker's 32 px window, control), one
   inference thread.

Runs: eager ``torch`` fp32, ``onnxruntime`` fp32, ``openvino`` fp32 and int8 (the network
quantised by NNCF on ``--calibration-frames`` synthetic frames,
:mod:`pegg.inference.export.quantise`,
exported to a temporary folder), and bf16 (torch and OpenVINO) where the CPU has native bf16
(``--bf16`` runs it anyway, emulated). Runs are interleaved frame by frame so that a loaded CPU
slows them alike; medians are printed with each run's rate over eager fp32's. Each run's best
metric-path grasp is compared with eager fp32's on the frame (``same``: within 2 px and 5
degrees). ``--agreement-frames N`` adds the INT8 agreement: the best grasp of the int8 and fp32
OpenVINO runs against eager fp32's on N held-out synthetic frames at the network's input
(the protocol's peak rule; scenes of another seed than the calibration's), and, labelled as not
the rule, the share of frames where int8's best peak is fp32's whatever its angle
(``bench_int8.py`` measures the quantisation variants and why they differ).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
import warnings
from pathlib import Path

import cv2
import numpy as np
import torch
from bench_closed_loop import time_cycles
from bench_inference import same_grasp
from bench_int8 import HELD_OUT_SEED, peak_moved
from bench_metric_inference import rendered_frame

from pegg.control import GraspTracker
from pegg.control.grasper import STAGES, ClosedLoopGrasper
from pegg.cpu import auto_precision, cpu_line, detect_cpu
from pegg.inference import GraspPredictor
from pegg.inference.export.quantise import synthetic_frames
from pegg.inference.export.writer import export_network
from pegg.inference.network import load_network
from pegg.inference.predictor import ScaleWarning
from pegg.sim import GraspWorld, SimConfig

BASELINE = "torch:fp32"


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", default="pretrained:real_pegg_rgbd")
    parser.add_argument("--camera-m", type=float, default=0.46, help="camera to table, metres")
    parser.add_argument("--repeats", type=int, default=10, help="timed metric-path frames")
    parser.add_argument("--cycles", type=int, default=20, help="timed closed-loop cycles")
    parser.add_argument("--threads", type=int, default=None, help="metric-path runtime threads")
    parser.add_argument("--calibration-frames", type=int, default=64)
    parser.add_argument("--agreement-frames", type=int, default=0)
    parser.add_argument("--bf16", action="store_true", help="bf16 runs without native bf16")
    parser.add_argument("--tiled", action="store_true", help="also the metric path in tiles")
    parser.add_argument("--no-closed-loop", action="store_true")
    parser.add_argument("--out", type=Path, help="also write the results as JSON")
    return parser.parse_args(argv)


def run_names(bf16: bool) -> list[str]:
    runs = [BASELINE, "onnxruntime:fp32", "openvino:fp32", "openvino:int8"]
    if bf16:
        runs[1:1] = ["torch:bf16"]
        runs.append("openvino:bf16")
    return runs


def make_predictors(args, runs: list[str], int8: Path, threads: int | None) -> dict:
    predictors = {}
    for run in runs:
        backend, precision = run.split(":")
        source = int8 if precision == "int8" else args.ckpt
        predictors[run] = GraspPredictor(
            source,
            backend=backend,
            precision=precision,
            threads=threads,
            k=5,
            colour_order="rgb",
        )
    return predictors


def ratio_rows(title: str, seconds: dict[str, list[float]]) -> list[dict]:
    """Median rate per run and its ratio over eager fp32's, printed and returned."""
    base = statistics.median(seconds[BASELINE])
    print(f"\n{title}")
    rows = []
    for run, values in seconds.items():
        median = statistics.median(values)
        rows.append({"run": run, "hz": 1 / median, "ms": 1000 * median, "x": base / median})
        print(f"  {run:18s} {1 / median:7.1f} Hz {1000 * median:8.1f} ms  x{base / median:5.2f}")
    return rows


def metric_path(args, predictors: dict) -> list[dict]:
    rgb, depth, camera = rendered_frame(camera_m=args.camera_m)
    modes = {"one pass": None, **({"tiles": 0} if args.tiled else {})}
    seconds: dict[tuple[str, str], list[float]] = {(m, r): [] for m in modes for r in predictors}
    best = {}
    one_pass = {run: p.pass_pixels for run, p in predictors.items()}
    for repeat in range(args.repeats + 2):
        for mode, run in seconds:
            predictor = predictors[run]
            predictor.pass_pixels = one_pass[run] if modes[mode] is None else 0
            t0 = time.perf_counter()
            result = predictor.predict(rgb, depth, intrinsics=camera)
            if repeat >= 2:
                seconds[(mode, run)].append(time.perf_counter() - t0)
            best[(mode, run)] = result
    rows = []
    for mode in modes:
        tiling = best[(mode, BASELINE)].tiling
        title = (
            f"metric path, {mode}: 1280x720 frame, table {args.camera_m} m away, canvas "
            f"{tiling.canvas[1]}x{tiling.canvas[0]} px in {len(tiling.starts)} pass(es) of "
            f"{tiling.shape[1]}x{tiling.shape[0]}; load average {os.getloadavg()[0]:.1f}"
        )
        found = ratio_rows(title, {r: seconds[(mode, r)] for r in predictors})
        reference = best[(mode, BASELINE)].grasps
        for row in found:
            row |= {
                "path": mode,
                "same_best_grasp": same_grasp(best[(mode, row["run"])].grasps, reference),
            }
        print(
            "  same best grasp as eager fp32: "
            + ", ".join(f"{r['run']} {r['same_best_grasp']}" for r in found)
        )
        rows += found
    return rows


def closed_loop(args, runs: list[str], int8: Path) -> list[dict]:
    torch.set_num_threads(1)
    cv2.setNumThreads(1)
    with GraspWorld(SimConfig(camera_size=224)) as world:
        world.build(np.random.default_rng(0), 1)
        predictors = make_predictors(args, runs, int8, 1)
        graspers = {
            run: ClosedLoopGrasper(
                p, intrinsics=world.intrinsics, tracker=GraspTracker(window=32), pipeline="crop"
            )
            for run, p in predictors.items()
        }
        times = time_cycles(world, graspers, args.cycles)
    seconds = {
        run: [sum(t[s][i] for s in STAGES) for i in range(len(t["cpu"]))]
        for run, t in times.items()
    }
    title = (
        f"closed loop without rendering: camera 224 px, one inference thread, "
        f"{args.cycles} cycles; load average {os.getloadavg()[0]:.1f}"
    )
    return [row | {"path": "closed loop"} for row in ratio_rows(title, seconds)]


def agreement(args, predictors: dict) -> dict[str, float]:
    network = load_network(args.ckpt)
    frames = synthetic_frames(
        network.input_size, network.scale, args.agreement_frames, HELD_OUT_SEED
    )
    best = {
        run: [predictors[run].predict(rgb, depth).input_grasps for rgb, depth in frames]
        for run in (BASELINE, "openvino:fp32", "openvino:int8")
    }
    found = sum(len(g.centres) > 0 for g in best[BASELINE])
    shares = {
        run: sum(map(same_grasp, got, best[BASELINE])) / len(frames) for run, got in best.items()
    }
    int8_fp32 = sum(map(same_grasp, best["openvino:int8"], best["openvino:fp32"])) / len(frames)
    int8, fp32 = best["openvino:int8"], best["openvino:fp32"]
    same_peak = sum(not peak_moved(a, b) for a, b in zip(int8, fp32, strict=True)) / len(frames)
    print(
        f"\nINT8 agreement on {len(frames)} held-out synthetic frames (seed {HELD_OUT_SEED}, "
        f"{network.input_size} px; eager fp32 finds a grasp on {found}): best grasp as eager "
        f"fp32's: openvino fp32 {100 * shares['openvino:fp32']:.1f} %, openvino int8 "
        f"{100 * shares['openvino:int8']:.1f} %; int8 as openvino fp32's {100 * int8_fp32:.1f} % "
        f"(not the rule: the same peak, any angle, {100 * same_peak:.1f} %)"
    )
    return shares | {"int8_vs_openvino_fp32": int8_fp32, "int8_same_peak": same_peak}


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    warnings.simplefilter("ignore", ScaleWarning)
    cpu = detect_cpu()
    print(cpu_line(cpu, precision=f"auto = {auto_precision(cpu)}"))
    threads = torch.get_num_threads()
    print(f"{os.cpu_count()} logical CPUs; torch {torch.__version__}, {threads} threads")
    runs = run_names(args.bf16 or cpu.native_bf16)
    results: dict = {"cpu": cpu_line(cpu), "ckpt": args.ckpt}
    with tempfile.TemporaryDirectory() as tmp:
        int8 = Path(tmp) / "int8"
        t0 = time.perf_counter()
        export = export_network(
            load_network(args.ckpt),
            int8,
            "openvino",
            "int8",
            calibration_frames=args.calibration_frames,
        )
        print(
            f"int8 export of {args.ckpt}: {args.calibration_frames} calibration frames, "
            f"{time.perf_counter() - t0:.0f} s; max. difference from eager fp32 on a random "
            f"input {export.metadata['max_abs_error_int8']:.3f}"
        )
        predictors = make_predictors(args, runs, int8, args.threads)
        results["metric"] = metric_path(args, predictors)
        if args.agreement_frames:
            results["agreement"] = agreement(args, predictors)
        if not args.no_closed_loop:
            results["closed_loop"] = closed_loop(args, runs, int8)
    if args.out:
        args.out.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
