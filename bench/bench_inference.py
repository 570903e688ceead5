"""Per-stage and end-to-end time of ``GraspPredictor`` on every backend and precision, relative
to eager PyTorch fp32 measured in the same run, and how often the grasps agree with eager fp32.

    python bench/bench_inference.py --repeats 5                       # everything, random frames
    python bench/bench_inference.py --ckpt best.ckpt --images heldout/ --models pegg --sizes 224

Stages of one frame (``GraspPredictor.predict``): input (centred square, resize, normalise),
network, post-processing (angle, opening, Gaussian smoothing), detection (best peak). Runs are
interleaved (each repeat times every run once) so that a busy CPU slows them alike; the medians
over ``--repeats`` (after two warm-up frames) are reported, and ``x`` columns are the eager fp32
time of the same model and size divided by the run's. ``other/net`` is the time of the three
stages besides the network as a share of the network's. ``net cpu`` is the process CPU time of
the network alone (``GraspPredictor.maps`` on the frame's input, interleaved likewise) and its
``x`` the eager fp32 CPU time divided by it: the ratio that a busy CPU leaves alone.
``--empty-call`` also times each backend's call of a network that only slices its input (the
fixed cost of a call: copying the input in and the maps out), in CPU time.

Agreement (whenever ``--images`` is given; PEGG-Net's weights from ``--ckpt``): the best grasp
of each run on each held-out frame (a Jacquard-layout folder, e.g. ``pegg-synth --format
jacquard --seed 7``, read with the depth the network was trained on unless ``--depth`` says
otherwise) is the same as eager fp32's when both find none, or the centres are within 2
network-input pixels and the angles within 5 degrees. It is printed twice, side by side: with
the protocol's peak rule (``agree``) and with the stable tie rule ``tie_tolerance=TIE``
(``agree tie``: of peaks within ``TIE`` of the best, the top-left one; both the run and the
reference use it). Models without ``--ckpt`` run with random weights (timing only).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import time
from pathlib import Path

import cv2
import numpy as np
import torch

from pegg.data.dataset import read_depth, read_rgb
from pegg.detection import detect_grasps
from pegg.geometry import angle_difference
from pegg.inference import PREDICTION_STAGES, GraspPredictor, InputError, runtimes
from pegg.inference.cards import DEPTH_CHOICES, choose_depth, read_network_card
from pegg.models import available_models, build_model

RUNS = ("torch:fp32", "torch:bf16", "onnxruntime:fp32", "openvino:fp32", "openvino:bf16")
BASELINE = "torch:fp32"
CENTRE_PX, ANGLE_DEG = 2.0, 5.0
TIE = 0.005  # tie tolerance (quality) of the stable tie rule's agreement column


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--models", nargs="+", default=available_models(), choices=available_models()
    )
    parser.add_argument("--sizes", nargs="+", type=int, default=[160, 224, 320, 480])
    parser.add_argument("--runs", nargs="+", default=list(RUNS), help="backend:precision pairs")
    parser.add_argument("--repeats", type=int, default=5, help="timed frames per run")
    parser.add_argument("--threads", type=int, default=1, help="CPU threads of every backend")
    parser.add_argument("--device", default="cpu", help="cpu or cuda (torch, onnxruntime)")
    parser.add_argument("--ckpt", type=Path, help="a trained PEGG-Net GraspModule checkpoint")
    parser.add_argument("--images", type=Path, help="held-out Jacquard-layout scenes")
    parser.add_argument("--agreement-images", type=int, default=200, help="at most this many")
    parser.add_argument(
        "--depth",
        choices=DEPTH_CHOICES,
        default="auto",
        help="depth image of the held-out frames (auto: the one --ckpt was trained on)",
    )
    parser.add_argument("--out", type=Path, help="also write the results as JSON")
    parser.add_argument(
        "--empty-call", action="store_true", help="also time each runtime's fixed cost per call"
    )
    args = parser.parse_args(argv)
    if BASELINE not in args.runs:
        args.runs.insert(0, BASELINE)
    return args


def held_out_frames(
    folder: Path | None, limit: int, depth: str = "perfect"
) -> list[tuple[np.ndarray, np.ndarray]]:
    """``(rgb, depth)`` of the scenes under ``folder`` (sorted; ``depth``'s image, metres)."""
    if folder is None:
        return []
    frames = []
    for rgb_path in sorted(folder.rglob("*_RGB.png"))[:limit]:
        depth_path = rgb_path.with_name(rgb_path.name.replace("_RGB.png", f"_{depth}_depth.tiff"))
        frames.append((read_rgb(rgb_path), read_depth(depth_path)))
    if not frames:
        raise SystemExit(f"--images {folder}: no *_RGB.png scenes found")
    return frames


def random_frame(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 256, (480, 640, 3), dtype=np.uint8)
    depth = cv2.GaussianBlur(rng.uniform(0.4, 0.7, (480, 640)).astype(np.float32), (0, 0), 8)
    return rgb, depth


def network_for(name: str, ckpt: Path | None) -> torch.nn.Module | Path:
    if name == "pegg" and ckpt is not None:
        return ckpt
    torch.manual_seed(0)
    return build_model(name, in_channels=4).eval()


def make_predictors(source, size: int, runs: list[str], args) -> dict[str, GraspPredictor]:
    predictors = {}
    for run in runs:
        backend, precision = run.split(":")
        try:
            predictors[run] = GraspPredictor(
                source,
                backend=backend,
                precision=precision,
                device=args.device,
                threads=args.threads,
                modality="rgbd",
                input_size=size,
                colour_order="rgb",
            )
        except InputError as error:
            print(f"    {run}: skipped ({error})")
    return predictors


def time_runs(predictors: dict, frame, repeats: int) -> dict[str, dict[str, float]]:
    """Median seconds per stage and end to end of each run, and the network's CPU seconds
    (``net_cpu``), interleaved over repeats."""
    samples: dict[str, dict[str, list]] = {
        run: {s: [] for s in (*PREDICTION_STAGES, "total", "net_cpu")} for run in predictors
    }
    x = next(iter(predictors.values())).prepare(*frame)[0]
    for i in range(repeats + 2):
        for run, predictor in predictors.items():
            t0 = time.perf_counter()
            result = predictor.predict(*frame)
            total = time.perf_counter() - t0
            c0 = time.process_time()
            predictor.maps(x)
            cpu = time.process_time() - c0
            if i >= 2:
                for stage in PREDICTION_STAGES:
                    samples[run][stage].append(result.timings[stage])
                samples[run]["total"].append(total)
                samples[run]["net_cpu"].append(cpu)
    return {run: {s: statistics.median(v) for s, v in st.items()} for run, st in samples.items()}


class SlicingNetwork(torch.nn.Module):
    """A 'network' whose four maps are its first input channel plus 0, 1, 2, 3: the least work
    a runtime call can do (the fixed cost of ``--empty-call``)."""

    in_channels = 4

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, ...]:
        first = x[:, :1]
        return first, first + 1, first + 2, first + 3


def empty_calls(sizes: list[int], runs: list[str], args) -> None:
    """Median CPU ms of one call of each backend's runtime on :class:`SlicingNetwork`."""
    print("\nempty call (CPU ms per call of a network that only slices its input)")
    print(f"  {'size':<6}" + "".join(f"{run:>18}" for run in runs))
    net = SlicingNetwork()
    for size in sizes:
        calls = {}
        for run in runs:
            backend, precision = run.split(":")
            if backend == "torch":
                calls[run] = runtimes.TorchRuntime(net, precision, args.device)
            elif backend == "onnxruntime" and precision == "fp32":
                graph = runtimes.onnx_model(net, size).SerializeToString()
                calls[run] = runtimes.OnnxRuntime(graph, precision, args.device, args.threads)
            elif backend == "openvino":
                model = runtimes.openvino_model(net, size)
                calls[run] = runtimes.OpenVINORuntime(model, precision, "cpu", args.threads)
        x = torch.rand(1, 4, size, size)
        cpu: dict[str, list[float]] = {run: [] for run in calls}
        for i in range(2 + 5 * args.repeats):
            for run, call in calls.items():
                c0 = time.process_time()
                call(x)
                if i >= 2:
                    cpu[run].append(time.process_time() - c0)
        cells = (f"{1e3 * statistics.median(cpu[r]):.3f}" if r in cpu else "-" for r in runs)
        print(f"  {size:<6}" + "".join(f"{c:>18}" for c in cells))


def same_grasp(a, b) -> bool:
    """Both found nothing, or the best grasps are within 2 px and 5 degrees."""
    if len(a.centres) == 0 or len(b.centres) == 0:
        return len(a.centres) == len(b.centres)
    gap = float(torch.as_tensor(a.centres[0] - b.centres[0]).double().norm())
    turn = math.degrees(abs(float(angle_difference(a.angles[0], b.angles[0]))))
    return gap <= CENTRE_PX and turn <= ANGLE_DEG


def best_grasps(predictor: GraspPredictor, frames, ties: tuple[float, ...]) -> list[list]:
    """Per tie tolerance, the best grasp of each frame (one network run per frame)."""
    out: list[list] = [[] for _ in ties]
    for frame in frames:
        p = predictor.predict(*frame)
        maps = (p.quality[None], p.angle[None], p.opening_px[None])
        for found, tie in zip(out, ties, strict=True):
            found.append(detect_grasps(*maps, tie_tolerance=tie)[0])
    return out


def agreement(predictors: dict, frames) -> dict[str, tuple[float, float]]:
    """Share of ``frames`` on which each run's best grasp is eager fp32's: with the protocol's
    peak rule and with the tie rule (:data:`TIE`)."""
    ties = (0.0, TIE)
    reference = best_grasps(predictors[BASELINE], frames, ties)
    shares = {}
    for run, predictor in predictors.items():
        found = reference if run == BASELINE else best_grasps(predictor, frames, ties)
        shares[run] = tuple(  # type: ignore[assignment]
            sum(map(same_grasp, got, want)) / len(frames)
            for got, want in zip(found, reference, strict=True)
        )
    count = sum(len(r.centres) > 0 for r in reference[0])
    print(f"    eager fp32 finds a grasp on {count} of {len(frames)} held-out frames")
    return shares


def print_table(model: str, size: int, stats: dict, shares: dict) -> None:
    base = stats[BASELINE]
    print(
        f"  {'run':<17}{'input':>7}{'network':>9}{'x':>6}{'post':>7}{'detect':>7}"
        f"{'total':>9}{'x':>6}{'other/net':>10}{'net cpu':>9}{'x':>6}{'agree':>8}{'agree tie':>10}"
        "   (ms)"
    )
    for run, s in stats.items():
        other = s["input"] + s["postprocess"] + s["detect"]
        plain, tied = (f"{100 * a:.1f}%" for a in shares[run]) if run in shares else ("-", "-")
        print(
            f"  {run:<17}{1e3 * s['input']:>7.2f}{1e3 * s['network']:>9.2f}"
            f"{base['network'] / s['network']:>6.1f}{1e3 * s['postprocess']:>7.2f}"
            f"{1e3 * s['detect']:>7.2f}{1e3 * s['total']:>9.2f}{base['total'] / s['total']:>6.1f}"
            f"{100 * other / s['network']:>9.1f}%{1e3 * s['net_cpu']:>9.2f}"
            f"{base['net_cpu'] / s['net_cpu']:>6.1f}{plain:>8}{tied:>10}"
        )


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(args.threads)
    depth = choose_depth(args.depth, read_network_card(args.ckpt) if args.ckpt else None)
    frames = held_out_frames(args.images, args.agreement_images, depth)
    if frames:
        print(
            f"held-out frames: {len(frames)} from {args.images}, {depth} depth "
            f"(--depth {args.depth})"
        )
    timing_frame = frames[0] if frames else random_frame()
    print(
        f"GraspPredictor, RGB-D frame {timing_frame[1].shape[1]}x{timing_frame[1].shape[0]}, "
        f"{args.threads} thread(s), device {args.device}, median of {args.repeats} frames; "
        f"PEGG-Net weights: {args.ckpt or 'random'}; load average {os.getloadavg()[0]:.1f}"
    )
    results = []
    for model in args.models:
        source = network_for(model, args.ckpt)
        for size in args.sizes:
            print(f"\n{model} at {size} px")
            predictors = make_predictors(source, size, args.runs, args)
            stats = time_runs(predictors, timing_frame, args.repeats)
            shares = (
                agreement(predictors, frames)
                if frames and not isinstance(source, torch.nn.Module)
                else {}
            )
            print_table(model, size, stats, shares)
            for run, s in stats.items():
                results.append(
                    {
                        "model": model,
                        "size": size,
                        "run": run,
                        **{f"{k}_ms": 1e3 * v for k, v in s.items()},
                        "network_speedup": stats[BASELINE]["network"] / s["network"],
                        "total_speedup": stats[BASELINE]["total"] / s["total"],
                        "network_cpu_speedup": stats[BASELINE]["net_cpu"] / s["net_cpu"],
                        "agreement": shares.get(run, (None, None))[0],
                        "agreement_tie_rule": shares.get(run, (None, None))[1],
                    }
                )
    if args.empty_call:
        empty_calls(args.sizes, args.runs, args)
    print(f"\nload average {os.getloadavg()[0]:.1f} at the end")
    if args.out:
        args.out.write_text(
            json.dumps(
                {
                    "args": vars(args)
                    | {"ckpt": str(args.ckpt), "images": str(args.images), "out": str(args.out)},
                    "results": results,
                },
                indent=2,
            )
        )
        print(f"\nresults: {args.out}")


if __name__ == "__main__":
    main()
