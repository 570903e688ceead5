"""Per-cycle time of each stage of the closed-loop grasp controller, and the resulting rate.

Stages of one control cycle: render (the eye-in-hand RGB-D camera in pybullet's CPU
TinyRenderer), input (crop, resize, normalise), network (PEGG-Net, randomly initialised unless
``--ckpt`` gives a checkpoint or an exported model; run by ``--backend`` in ``--precision``),
post-processing + tracking, control (world transform + PBVS). The gripper holds still above a
one-object scene, so every cycle does the same work. ``--oracle`` adds a row for the simulated
labeller in place of the network.

    python bench/bench_closed_loop.py [--size 224] [--camera 224] [--cycles 30] [--ckpt PATH]
    python bench/bench_closed_loop.py --backend openvino --precision bf16
"""

from __future__ import annotations

import argparse
import statistics
import time

import cv2
import numpy as np
import torch

from pegg.control.grasper import STAGES, ClosedLoopGrasper
from pegg.inference import BACKENDS, PRECISIONS, GraspPredictor
from pegg.models import build_model
from pegg.sim import GraspWorld, OraclePredictor, SimConfig

RANDOM_SIZE = 224


def grasper_for(args: argparse.Namespace, world: GraspWorld, oracle: bool) -> ClosedLoopGrasper:
    intrinsics = world.intrinsics
    if oracle:
        predictor = OraclePredictor(intrinsics, np.random.default_rng(0))
        return ClosedLoopGrasper(predictor, "d", args.camera, intrinsics)
    options = dict(backend=args.backend, precision=args.precision, device=args.device)
    if args.ckpt:
        source = args.ckpt
        options["input_size"] = args.size
    else:
        torch.manual_seed(0)
        source = build_model("pegg", in_channels=4)
        options |= {"input_size": args.size or RANDOM_SIZE, "modality": "rgbd"}
    predictor = GraspPredictor(source, threads=args.threads, **options)
    return ClosedLoopGrasper(predictor, intrinsics=intrinsics)


def time_cycles(world: GraspWorld, grasper: ClosedLoopGrasper, cycles: int) -> dict[str, list]:
    """Seconds per stage over ``cycles`` cycles (after two warm-up cycles)."""
    rng = np.random.default_rng(0)
    times: dict[str, list] = {stage: [] for stage in ("render", *STAGES)}
    for i in range(cycles + 2):
        t0 = time.perf_counter()
        observation = world.observe(rng)
        render = time.perf_counter() - t0
        command = grasper.step(**observation)
        if i >= 2:
            times["render"].append(render)
            for stage in STAGES:
                times[stage].append(command.timings[stage])
    return times


def report(name: str, times: dict[str, list]) -> None:
    medians = {stage: 1000 * statistics.median(values) for stage, values in times.items()}
    total = sum(medians.values())
    print(f"\n{name}")
    print(f"  {'stage':<28}{'median ms':>10}")
    for stage, label in (
        ("render", "render (RGB-D, TinyRenderer)"),
        ("input", "input (crop, resize, norm)"),
        ("network", "network"),
        ("postprocess", "post-processing + tracking"),
        ("control", "control (world + PBVS)"),
    ):
        print(f"  {label:<28}{medians[stage]:>10.2f}")
    print(f"  {'total':<28}{total:>10.2f}  -> {1000 / total:.1f} Hz control rate")
    pipeline = total - medians["render"]
    print(f"  {'without rendering':<28}{pipeline:>10.2f}  -> {1000 / pipeline:.1f} Hz")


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
    parser.add_argument("--oracle", action="store_true", help="also time the simulated oracle")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(args.threads)
    config = SimConfig(camera_size=args.camera)
    with GraspWorld(config) as world:
        world.build(np.random.default_rng(0), 1)
        grasper = grasper_for(args, world, oracle=False)
        weights = args.ckpt or "random weights"
        network = f"{grasper.predictor} ({weights})"
        print(
            f"closed-loop cycle, camera {args.camera} px, {network}, {args.threads} CPU "
            f"thread(s), {args.cycles} cycles"
        )
        report(network, time_cycles(world, grasper, args.cycles))
        if args.oracle:
            oracle = grasper_for(args, world, oracle=True)
            report("oracle (antipodal labeller)", time_cycles(world, oracle, args.cycles))


if __name__ == "__main__":
    main()
