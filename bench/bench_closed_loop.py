"""Per-cycle time of each stage of the closed-loop grasp controller on the centred-crop pipeline
(``pipeline="crop"``), and the resulting rate (the metric pipeline: ``bench_metric_loop.py``).

Stages of one control cycle: render (the eye-in-hand RGB-D camera in pybullet's CPU
TinyRenderer), input (crop, resize, normalise), network (PEGG-Net, randomly initialised unless
``--ckpt`` gives a checkpoint or an exported model; run by ``--backend`` in ``--precision``),
post-processing (angle, opening, smoothing: in the tracker's ``--window`` once a grasp is
tracked), tracking (peak detection and the choice of grasp), control (world transform + PBVS).
The gripper holds still above a one-object scene, so every cycle does the same work. The
network runs with each of ``--threads`` inference threads and the tracker's window, and with
the first thread count over the whole frame: all interleaved cycle by cycle so that a busy CPU
slows them alike (runs with more threads last in each round: OpenVINO's idle workers spin for
a while after a call and slow the run that follows). ``cpu ms`` is the process CPU time of a
cycle without rendering (what the cycle costs when it has the cores to itself; all threads
summed), ``cpu / threads`` that divided by the inference threads (a lower bound of the wall
time on idle cores), ``busiest thread`` the CPU time of the thread that worked most in the
cycle (Linux ``schedstat``; OpenVINO's threads spin while they wait for each other, so on idle
cores this is about the cycle's wall time). ``render cpu`` is the CPU time of rendering a
frame. Then the windowed runs go round again with rendering overlapped
(:class:`pegg.sim.prefetch.PrefetchedFrames`: the next frame rendered on a second thread while
the network runs; one cycle of sensing delay): ``overlapped wall`` is their wall time per
cycle, rendering included. ``--oracle`` adds a row for the simulated labeller in place of
the network.

    python bench/bench_closed_loop.py [--size 224] [--camera 224] [--cycles 30] [--ckpt PATH]
    python bench/bench_closed_loop.py --ckpt pretrained:sim_pegg_rgbd --size 224 \
        --backend openvino --precision bf16 --threads 1 2
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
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
from pegg.sim.prefetch import PrefetchedFrames

RANDOM_SIZE = 224


def grasper_for(
    args: argparse.Namespace,
    world: GraspWorld,
    oracle: bool,
    window: int | None = None,
    threads: int = 1,
) -> ClosedLoopGrasper:
    intrinsics = world.intrinsics
    tracker = GraspTracker(window=window)
    if oracle:
        predictor = OraclePredictor(intrinsics, np.random.default_rng(0))
        return ClosedLoopGrasper(
            predictor, "d", args.camera, intrinsics, tracker=tracker, pipeline="crop"
        )
    options = dict(backend=args.backend, precision=args.precision, device=args.device)
    if args.ckpt:
        source = args.ckpt
        options["input_size"] = args.size
    else:
        torch.manual_seed(0)
        source = build_model("pegg", in_channels=4)
        options |= {"input_size": args.size or RANDOM_SIZE, "modality": "rgbd"}
    predictor = GraspPredictor(source, threads=threads, **options)
    return ClosedLoopGrasper(predictor, intrinsics=intrinsics, tracker=tracker, pipeline="crop")


def thread_cpu_s() -> dict[str, float]:
    """CPU seconds of each thread of this process so far (Linux; empty elsewhere)."""
    times = {}
    with contextlib.suppress(OSError):
        for tid in os.listdir("/proc/self/task"):
            with contextlib.suppress(OSError, ValueError):
                with open(f"/proc/self/task/{tid}/schedstat") as stat:
                    times[tid] = int(stat.read().split()[0]) / 1e9
    return times


def busiest_thread_s(before: dict[str, float], after: dict[str, float]) -> float:
    """The most CPU seconds one thread spent between two :func:`thread_cpu_s` readings."""
    return max((t - before.get(tid, 0.0) for tid, t in after.items()), default=math.nan)


def time_cycles(
    world: GraspWorld, graspers: dict[str, ClosedLoopGrasper], cycles: int
) -> dict[str, dict[str, list]]:
    """Seconds per stage of each grasper over ``cycles`` cycles (after two warm-up cycles), the
    graspers taking turns on each rendered frame; ``cpu`` is the process CPU time of a step."""
    rng = np.random.default_rng(0)
    names = ("render", "render_cpu", *STAGES, "cpu", "busiest")
    times = {name: {s: [] for s in names} for name in graspers}
    for i in range(cycles + 2):
        t0, c0 = time.perf_counter(), time.process_time()
        observation = world.observe(rng)
        render, render_cpu = time.perf_counter() - t0, time.process_time() - c0
        for name, grasper in graspers.items():
            before, c0 = thread_cpu_s(), time.process_time()
            command = grasper.step(**observation)
            cpu, after = time.process_time() - c0, thread_cpu_s()
            if i >= 2:
                times[name]["busiest"].append(busiest_thread_s(before, after))
                times[name]["render"].append(render)
                times[name]["render_cpu"].append(render_cpu)
                times[name]["cpu"].append(cpu)
                for stage in STAGES:
                    times[name][stage].append(command.timings[stage])
    return times


def time_overlapped(
    world: GraspWorld, graspers: dict[str, ClosedLoopGrasper], cycles: int
) -> dict[str, list[float]]:
    """Wall seconds per cycle, rendering included, of each grasper with the next frame rendered
    while it works (the graspers take turns cycle by cycle, after two warm-up rounds)."""
    rng = np.random.default_rng(0)
    walls: dict[str, list[float]] = {name: [] for name in graspers}
    with PrefetchedFrames(lambda: world.observe(rng)) as frames:
        for i in range(cycles + 2):
            for name, grasper in graspers.items():
                t0 = time.perf_counter()
                grasper.step(**frames.next())
                if i >= 2:
                    walls[name].append(time.perf_counter() - t0)
    return walls


LABELS = {
    "render": "render (RGB-D, TinyRenderer)",
    "input": "input (crop, resize, norm)",
    "network": "network",
    "postprocess": "post-processing",
    "track": "tracking (peaks, choice)",
    "control": "control (world + PBVS)",
}


def _cells(values: dict[str, float | None]) -> str:
    return "".join(
        f"{'-' if v is None else f'{v:.2f} {1000 / v:.1f}Hz':>16}" for v in values.values()
    )


def report(
    title: str,
    runs: dict[str, dict[str, list]],
    threads: dict[str, int],
    overlapped: dict[str, list[float]] | None = None,
) -> None:
    """One column per run: median ms per stage, totals and rates, side by side; the CPU time's
    quartiles in brackets (the spread)."""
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
    cpu = {run: m["cpu"] for run, m in medians.items()}
    print(f"  {'cpu ms (without rendering)':<30}" + _cells(cpu))
    spread = (np.percentile(1000 * np.asarray(t["cpu"]), (25, 75)) for t in runs.values())
    print(f"  {'  cpu quartiles':<30}" + "".join(f"{f'{a:.1f}-{b:.1f}':>16}" for a, b in spread))
    per_thread = {run: m["cpu"] / threads[run] for run, m in medians.items()}
    print(f"  {'cpu / threads':<30}" + _cells(per_thread))
    print(
        f"  {'busiest thread cpu ms':<30}" + _cells({r: m["busiest"] for r, m in medians.items()})
    )
    print(f"  {'render cpu ms':<30}" + _cells({r: m["render_cpu"] for r, m in medians.items()}))
    if overlapped is not None:
        walls = {
            r: 1000 * statistics.median(overlapped[r]) if r in overlapped else None for r in runs
        }
        print(f"  {'overlapped wall (rendering)':<30}" + _cells(walls))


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
    parser.add_argument(
        "--precision", choices=PRECISIONS, default=None, help="default: auto (pegg.cpu)"
    )
    parser.add_argument("--device", default="cpu")
    parser.add_argument(
        "--threads",
        type=int,
        nargs="+",
        default=[1],
        help="inference threads of the windowed runs, side by side (the full-frame run: the first)",
    )
    parser.add_argument(
        "--window",
        type=int,
        default=32,
        help="the tracker's window (pixels around the tracked grasp) of the windowed run",
    )
    parser.add_argument("--oracle", action="store_true", help="also time the simulated oracle")
    args = parser.parse_args()
    first = args.threads[0]
    torch.set_num_threads(first)
    cv2.setNumThreads(1)  # OpenCV's pool beside OpenVINO's threads: 25 ms post-processing at 2
    config = SimConfig(camera_size=args.camera)
    with GraspWorld(config) as world:
        world.build(np.random.default_rng(0), 1)
        windowed = {
            f"window, {t} thr": grasper_for(args, world, False, args.window, t)
            for t in args.threads
        }
        one = next(iter(windowed.values()))
        weights = args.ckpt or "random weights"
        network = f"{one.predictor} ({weights})"
        print(
            f"closed-loop cycle, camera {args.camera} px, {network}, window {args.window} px, "
            f"{args.cycles} cycles; load average {os.getloadavg()[0]:.1f}"
        )
        # the full-frame run right after the first windowed one: an OpenVINO run with more
        # threads leaves its workers spinning for a while after each call, slowing what follows
        full = {f"full, {first} thr": grasper_for(args, world, False, None, first)}
        names = list(windowed)
        graspers = {names[0]: windowed[names[0]]} | full | {n: windowed[n] for n in names[1:]}
        threads = dict(zip(graspers, [first, first, *args.threads[1:]], strict=True))
        times = time_cycles(world, graspers, args.cycles)
        report(network, times, threads, time_overlapped(world, windowed, args.cycles))
        print(f"  load average {os.getloadavg()[0]:.1f} at the end")
        if args.oracle:
            oracle = {"full frame": grasper_for(args, world, oracle=True)}
            report(
                "oracle (antipodal labeller)",
                time_cycles(world, oracle, args.cycles),
                {"full frame": 1},
            )


if __name__ == "__main__":
    main()
