"""One grasp attempt in the simulated world.

1. the gripper starts looking straight down with its camera ``start_height_m`` above the table;
2. closed loop, ``control_hz`` times per simulated second: render the camera, run
   :meth:`ClosedLoopGrasper.step`, apply its world-frame velocity to the gripper's base for one
   control period, until the controller reports the pre-grasp pose reached (the attempt fails
   after ``max_cycles``, or after ``give_up_cycles`` without any grasp);
3. open loop: open the fingers to the grasp's opening plus a margin, descend along the approach
   axis to ``grasp_depth_m`` below the seen surface (never lower than ``min_tcp_height_m``),
   close, lift by ``lift_m`` and hold;
4. success: an object held by both fingers is more than ``success_height_m`` above the table.

(settings: :class:`pegg.sim.config.SimConfig`)
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from pegg.control.grasper import ClosedLoopGrasper
from pegg.control.pbvs import integrate_pose
from pegg.control.transforms import WorldGrasp, make_pose
from pegg.geometry import Grasps
from pegg.sim.config import SimConfig
from pegg.sim.world import Disturbance, GraspWorld
from pegg.world import SceneObject

__all__ = ["AttemptResult", "Snapshot", "execute_grasp", "run_attempt"]


@dataclass
class Snapshot:
    """A recorded control cycle: simulated time, camera image and the tracked grasp (camera
    pixels; ``None`` when lost)."""

    time_s: float
    rgb: np.ndarray
    grasp: Grasps | None


@dataclass
class AttemptResult:
    """One grasp attempt: ``success``, ``outcome`` (``lifted``, ``missed``, ``no grasp``,
    ``timeout``), the lifted objects' names, control cycles, simulated seconds, mean wall-clock
    milliseconds per control cycle (render + grasper) and, for a dynamic attempt, how far the
    object was moved (metres) and turned (degrees)."""

    success: bool
    outcome: str
    lifted: list[str]
    cycles: int
    sim_s: float
    ms_per_cycle: float
    moved_m: float = math.nan
    turned_deg: float = math.nan
    snapshots: list[Snapshot] = field(default_factory=list, repr=False)
    side_view: np.ndarray | None = field(default=None, repr=False)


def _grasp_pose(target: WorldGrasp, rotation: np.ndarray, config: SimConfig) -> np.ndarray:
    """``T_world_ee`` of the final grasp: along the approach axis (``rotation``'s ``z``),
    ``grasp_depth_m`` below the seen surface, the fingertips no lower than ``min_tcp_height_m``."""
    approach = rotation[:, 2]
    goal_z = max(target.position[2] - config.grasp_depth_m, config.min_tcp_height_m)
    along = (target.position[2] - goal_z) / max(-approach[2], 1e-3)
    return make_pose(rotation, target.position + along * approach)


def run_attempt(
    world: GraspWorld,
    grasper: ClosedLoopGrasper,
    rng: np.random.Generator,
    disturbance: Disturbance | None = None,
    record: bool = False,
) -> AttemptResult:
    """One attempt (module docstring) from the start pose; ``record`` keeps the camera frames
    and a side view for pictures."""
    cfg, gripper = world.config, world.gripper
    gripper.teleport(world.start_pose(), gripper.full_opening_m)
    grasper.reset()
    t_start = world.time_s
    steps_per_cycle = max(1, int(round(1.0 / (cfg.control_hz * world.dt))))
    snapshots, wall, command, cycles, seen_any = [], 0.0, None, 0, False
    for cycles in range(1, cfg.max_cycles + 1):
        t0 = time.perf_counter()
        observation = world.observe(rng)
        command = grasper.step(**observation)
        wall += time.perf_counter() - t0
        seen_any |= command.target is not None
        if record:
            snapshots.append(Snapshot(world.time_s - t_start, observation["rgb"], command.grasp))
        settled = disturbance is None or disturbance.completed
        if command.done and settled:
            break
        if not seen_any and cycles >= cfg.give_up_cycles:
            break
        dt = world.dt
        for _ in range(steps_per_cycle):
            gripper.set_target(integrate_pose(gripper.target, command.velocity, dt))
            world.step(disturbance)
    moved, turned = disturbance.measured() if disturbance is not None else (math.nan, math.nan)

    def result(success: bool, outcome: str, lifted: list[str], side: np.ndarray | None = None):
        return AttemptResult(
            success,
            outcome,
            lifted,
            cycles,
            world.time_s - t_start,
            1000 * wall / max(cycles, 1),
            moved,
            turned,
            snapshots,
            side,
        )

    if command is None or command.target is None:
        return result(False, "no grasp", [])
    if not command.done:
        return result(False, "timeout", [])
    assert command.pregrasp is not None, "the grasper sets a pregrasp pose with its target"
    lifted, side = execute_grasp(world, command.target, command.pregrasp[:3, :3], record)
    return result(bool(lifted), "lifted" if lifted else "missed", [o.name for o in lifted], side)


def execute_grasp(
    world: GraspWorld, target: WorldGrasp, rotation: np.ndarray, record: bool = False
) -> tuple[list[SceneObject], np.ndarray | None]:
    """The open-loop end of an attempt from where the gripper is: open to the grasp's opening
    plus ``opening_margin_m``, descend along ``rotation``'s approach axis to the grasp pose,
    close, lift by ``lift_m`` and hold. Returns the objects lifted (higher than
    ``success_height_m`` and touched by both fingers) and, with ``record``, a side view."""
    cfg, gripper = world.config, world.gripper
    grasp_pose = _grasp_pose(target, rotation, cfg)
    opening = target.opening_m + cfg.opening_margin_m
    gripper.set_opening(min(opening, gripper.full_opening_m))
    world.wait(0.2)
    world.move_to(grasp_pose, cfg.descend_speed)
    world.wait(0.1)
    gripper.set_opening(0.0)
    world.wait(0.6)
    lift = grasp_pose.copy()
    lift[2, 3] += cfg.lift_m
    world.move_to(lift, cfg.descend_speed)
    world.wait(0.5)
    lifted = [
        obj
        for obj in world.objects
        if world.lowest_point(obj) > cfg.success_height_m and gripper.touching(obj.body)
    ]
    side = world.side_view(lift[:3, 3] - [0, 0, 0.1]) if record else None
    return lifted, side
