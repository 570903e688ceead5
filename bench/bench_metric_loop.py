"""The closed loop's rate on the metric pipeline without rendering (``ClosedLoopGrasper.step``).

The camera frames of one simulated approach (a static scene, the oracle driving the gripper down
to the pre-grasp pose, the depth of ``--depth``) are rendered once; then each network's grasper
runs ``step`` on those frames in order, as it would in the loop (the first frame searched
whole, the later ones in the window around the target), timed per stage. Reported: the median
and mean milliseconds of a cycle and the rate (1 / mean), for ``--threads`` torch threads.

    python bench/bench_metric_loop.py --networks sim_pegg_rgbd,real_pegg_rgbd,sim_ggcnn2_rgbd
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch

from pegg.control.grasper import STAGES
from pegg.control.pbvs import integrate_pose
from pegg.inference import GraspPredictor
from pegg.sim import GraspWorld, SimConfig
from pegg.sim.graspers import grasper_factory


def approach_frames(config: SimConfig, seed: int, cycles: int) -> tuple[list[dict], GraspWorld]:
    """The observations of one oracle-driven approach (at most ``cycles``)."""
    rng = np.random.default_rng(seed)
    world = GraspWorld(config)
    world.build(rng, 1)
    grasper = grasper_factory(config)(world.intrinsics, rng)
    gripper = world.gripper
    gripper.teleport(world.start_pose(), gripper.full_opening_m)
    steps = max(1, int(round(1.0 / (config.control_hz * world.dt))))
    frames = []
    for _ in range(cycles):
        observation = world.observe(rng)
        frames.append(observation)
        command = grasper.step(**observation)
        if command.done:
            break
        for _ in range(steps):
            gripper.set_target(integrate_pose(gripper.target, command.velocity, world.dt))
            world.step()
    return frames, world


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--networks", default="sim_pegg_rgbd,real_pegg_rgbd,sim_ggcnn2_rgbd")
    parser.add_argument("--camera", type=int, default=160)
    parser.add_argument("--depth", choices=("perfect", "stereo"), default="stereo")
    parser.add_argument("--cycles", type=int, default=60)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    config = SimConfig(camera_size=args.camera, stereo=args.depth == "stereo")
    frames, world = approach_frames(config, args.seed, args.cycles)
    print(
        f"{len(frames)} frames of one approach, camera {args.camera} px, {args.depth} depth, "
        f"{args.threads} torch thread(s); rendering not timed"
    )
    for name in args.networks.split(","):
        predictor = None if name == "oracle" else GraspPredictor(f"pretrained:{name}")
        grasper = grasper_factory(config, predictor)(world.intrinsics, np.random.default_rng(0))
        grasper.step(**frames[0])  # warm-up
        grasper.reset()
        cycle_ms, stages = [], {s: 0.0 for s in STAGES}
        for frame in frames:
            t0 = time.perf_counter()
            command = grasper.step(**frame)
            cycle_ms.append(1000 * (time.perf_counter() - t0))
            for stage, seconds in command.timings.items():
                stages[stage] += 1000 * seconds / len(frames)
        mean = statistics.fmean(cycle_ms)
        parts = ", ".join(f"{s} {v:.1f}" for s, v in stages.items())
        print(
            f"{name}: median {statistics.median(cycle_ms):.1f} ms, mean {mean:.1f} ms "
            f"= {1000 / mean:.1f} Hz ({parts} ms)"
        )
    world.close()


if __name__ == "__main__":
    main()
