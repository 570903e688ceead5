"""Per-cycle time of each stage of the closed-loop grasp controller, and the resulting rate.

Stages of one control cycle: render (the eye-in-hand RGB-D camera in pybullet's CPU
TinyRenderer), input (crop, resize, normalise), network (PEGG-Net, randomly initialised unless
``--ckpt`` gives a checkpoint or an exported model; run by ``--backend`` in ``--precision``),
post-processing (angle, opening, smoothing: in the tracker's ``--window`` once a grasp is
tracked), tracking (peak detection and the choice of grasp), control (world transform + PBVS).
The gripper holds still above a one-object scene, so every cycle does the same work. Each
configuration is timed twice, with the tracker's window and over the whole frame, interleaved
cycle by cycle so that a busy CPU slows both alike. ``cpu ms`` is the process CPU time of a
cycle without rendering (what the cycle costs when it has a core to itself). ``--oracle`` adds
a row for the simulated labeller in place of the network.

    python bench/bench_closed_loop.py [--size 224] [--camera 224] [--cycles 30] [--ckpt PATH]
    python bench/bench_closed_loop.py --ckpt pretrained:sim_pegg_rgbd --size 224 \
        --backend openvino --precision bf16
"""

from __future__ import annotations

import argparse
import statistics
import time

import cv2
import numpy as np
import torch

from pegg.control import GraspTracker
from pegg.control.grasper import STAGES, ClosedLoopGrasper
from pegg.inference import BACKENDS, PRECISIONS, GraspPredictor
from pegg.models import build_model
from pegg.sim import GraspWorld, OraclePredictor, SimConfig

RANDOM_SIZE = 224


def grasper_for(
    args: argparse.Namespace, world: GraspWorld, oracle: bool, window: int | None = None
) -> ClosedLoopGrasper:
    intrinsics = world.intrinsics
    tracker = GraspTracker(window=window)
    if oracle:
        predictor = OraclePredictor(intrinsics, np.random.default_rng(0))
        return ClosedLoopGrasper(predictor, "d", args.camera, intrinsics, tracker=tracker)
    options = dict(backend=args.backend, precision=args.precision, device=args.device)
    if args.ckpt:
        source = args.ckpt
        options["input_size"] = args.size
    else:
        torch.manual_seed(0)
        source = build_model("pegg", in_channels=4)
        options |= {"input_size": args.size or RANDOM_SIZE, "modality": "rgbd"}
    predictor = GraspPredictor(source, threads=args.threads, **options)
    return ClosedLoopGrasper(predictor, intrinsics=intrinsics, tracker=tracker)


def time_cycles(
    world: GraspWorld, graspers: dict[str, ClosedLoopGrasper], cycles: int
) -> dict[str, dict[str, list]]:
    """Seconds per stage of each grasper over ``cycles`` cycles (after two warm-up cycles), the
    graspers taking turns on each rendered frame; ``cpu`` is the process CPU time of a step."""
    rng = np.random.default_rng(0)
    times = {name: {s: [] for s in ("render", *STAGES, "cpu")} for name in graspers}
    for i in range(cycles + 2):
        t0 = time.perf_counter()
        observation = world.observe(rng)
        render = time.perf_counter() - t0
        for name, grasper in graspers.items():
            c0 = time.process_time()
            command = grasper.step(**observation)
            cpu = time.process_time() - c0
            if i >= 2:
                times[name]["render"].append(render)
                times[name]["cpu"].append(cpu)
                for stage in STAGES:
                    times[name][stage].append(command.timings[stage])
    return times


LABELS = {
    "render": "render (RGB-D, TinyRenderer)",
    "input": "input (crop, resize, norm)",
    "network": "network",
    "postprocess": "post-processing",
    "track": "tracking (peaks, choice)",
    "control": "control (world + PBVS)",
}


def report(title: str, runs: dict[str, dict[str, list]]) -> None:
    """One column per run: median ms per stage, totals and rates, side by side."""
    medians = {
        run: {stage: 1000 * statistics.median(v) for stage, v in times.items()}
        for run, times in runs.items()
    }
    print(f"\n{title}")
    print(f"  {'median ms':<30}" + "".join(f"{run:>16}" for run in runs))
    for stage, label in LABELS.items():
        print(f"  {label:<30}" + "".join(f"{m[stage]:>16.2f}" for m in medians.values()))
    for name, with_render in (("total", True), ("without rendering", False)):
        cells = []
        for m in medians.values():
            total = sum(m[s] for s in LABELS if with_render or s != "render")
            cells.append(f"{total:.2f} {1000 / total:.1f}Hz")
        print(f"  {name:<30}" + "".join(f"{c:>16}" for c in cells))
    cpu = (f"{m['cpu']:.2f} {1000 / m['cpu']:.1f}Hz" for m in medians.values())
    print(f"  {'cpu ms (without rendering)':<30}" + "".join(f"{c:>16}" for c in cpu))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--size",
        type=int,
        default=None,
        help=f"network input side (pixels; default: the checkpoint's, {RANDOM_SIZE} for random "
        "weights)",
    )
    parser.add_argument("--camera", type=int, default=224, help="camera image side (pixels)")
    parser.add_argument("--cycles", type=int, default=30)
    parser.add_argument("--ckpt", default=None, help="a GraspModule checkpoint or an export")
    parser.add_argument("--backend", choices=BACKENDS, default=None, help="default: torch")
    parser.add_argument("--precision", choices=PRECISIONS, default=None, help="default: fp32")
    parser.add_argument("--device", default="cpu")
    parser.add_argument(
        "--threads", type=int, default=1, help="CPU threads (1: steadiest on a busy CPU)"
    )
    parser.add_argument(
        "--window",
        type=int,
        default=32,
        help="the tracker's window (pixels around the tracked grasp) of the windowed run",
    )
    parser.add_argument("--oracle", action="store_true", help="also time the simulated oracle")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(args.threads)
    config = SimConfig(camera_size=args.camera)
    with GraspWorld(config) as world:
        world.build(np.random.default_rng(0), 1)
        windowed = grasper_for(args, world, oracle=False, window=args.window)
        weights = args.ckpt or "random weights"
        network = f"{windowed.predictor} ({weights})"
        print(
            f"closed-loop cycle, camera {args.camera} px, {network}, {args.threads} CPU "
            f"thread(s), {args.cycles} cycles"
        )
        graspers = {
            f"window {args.window}px": windowed,
            "full frame": grasper_for(args, world, oracle=False),
        }
        report(network, time_cycles(world, graspers, args.cycles))
        if args.oracle:
            oracle = {"full frame": grasper_for(args, world, oracle=True)}
            report("oracle (antipodal labeller)", time_cycles(world, oracle, args.cycles))


if __name__ == "__main__":
    main()
