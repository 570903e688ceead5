"""Trials of the paper's closed-loop scenarios, and their success rate.

Scenarios: ``static`` (one object per trial), ``dynamic`` (one object, moved by at least
``shift_m[0]`` and turned by at least ``turn_deg[0]`` while the gripper approaches) and
``clutter`` (``clutter_objects`` at once; attempts until the table is clear or the budget of
``attempts_per_object`` per object is spent, or two attempts in a row find no grasp; success
rate = objects cleared / attempts). Each attempt is :func:`pegg.sim.attempt.run_attempt`.
"""

from __future__ import annotations

import csv
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from pegg import atomic
from pegg.camera import PinholeCamera
from pegg.control.grasper import ClosedLoopGrasper
from pegg.sim.attempt import AttemptResult, run_attempt
from pegg.sim.config import SimConfig
from pegg.sim.options import SCENARIOS
from pegg.sim.world import Disturbance, GraspWorld

__all__ = ["SCENARIOS", "TrialResult", "run_trial", "success_rate", "write_trials"]

#: The paper's closed-loop scenarios, in its table's order.


@dataclass
class TrialResult:
    """One trial of a scenario: objects (names), attempts, objects cleared (lifted), whether
    the trial succeeded (static / dynamic: the one attempt lifted the object; clutter: the
    table was cleared), the attempts' outcomes, control cycles, simulated and wall-clock
    seconds, milliseconds per control cycle and the dynamic move (metres, degrees)."""

    trial: int
    scenario: str
    objects: str
    attempts: int
    cleared: int
    success: bool
    outcomes: str
    cycles: int
    sim_s: float
    wall_s: float
    ms_per_cycle: float
    moved_m: float
    turned_deg: float

    def row(self) -> dict:
        return asdict(self)


def run_trial(
    scenario: str,
    trial: int,
    seed: int,
    config: SimConfig,
    make_grasper: Callable[[PinholeCamera, np.random.Generator], ClosedLoopGrasper],
    record: bool = False,
) -> tuple[TrialResult, list[AttemptResult]]:
    """Trial ``trial`` of ``scenario`` (everything drawn from ``(seed, trial)``): a new world,
    a grasper from ``make_grasper(intrinsics, rng)``, then the scenario's attempts."""
    if scenario not in SCENARIOS:
        raise ValueError(f"scenario must be one of {SCENARIOS}; got {scenario!r}")
    rng = np.random.default_rng(np.random.SeedSequence([seed, trial]))
    t0 = time.perf_counter()
    attempts: list[AttemptResult] = []
    with GraspWorld(config) as world:
        n_objects = config.clutter_objects if scenario == "clutter" else 1
        world.build(rng, n_objects)
        names = "+".join(o.name for o in world.objects)
        present = len(world.objects)
        grasper = make_grasper(world.intrinsics, rng)
        budget = 1 if scenario != "clutter" else math.ceil(config.attempts_per_object * present)
        cleared = 0
        while world.objects and len(attempts) < budget:
            disturbance = None
            if scenario == "dynamic":
                disturbance = Disturbance.random(
                    world, world.objects[0], rng, world.time_s + config.disturbance_start_s
                )
            attempt = run_attempt(world, grasper, rng, disturbance, record and not attempts)
            attempts.append(attempt)
            if attempt.outcome in ("lifted", "missed"):  # a grasp was executed
                grasper.note_outcome(attempt.success)
            if attempt.success:
                for obj in list(world.objects):
                    if world.lowest_point(obj) > config.success_height_m:
                        world.remove(obj)
                        cleared += 1
            world.gripper.teleport(world.start_pose(), world.gripper.full_opening_m)
            world.wait(0.3)
            world.remove_strays()
            if len(attempts) >= 2 and all(a.outcome == "no grasp" for a in attempts[-2:]):
                break
    first = attempts[0] if attempts else None
    result = TrialResult(
        trial=trial,
        scenario=scenario,
        objects=names,
        attempts=len(attempts),
        cleared=cleared,
        success=present > 0 and cleared == present,
        outcomes=";".join(a.outcome for a in attempts),
        cycles=sum(a.cycles for a in attempts),
        sim_s=sum(a.sim_s for a in attempts),
        wall_s=time.perf_counter() - t0,
        ms_per_cycle=float(np.mean([a.ms_per_cycle for a in attempts])) if attempts else math.nan,
        moved_m=first.moved_m if first else math.nan,
        turned_deg=first.turned_deg if first else math.nan,
    )
    return result, attempts


def success_rate(results: list[TrialResult]) -> float:
    """Objects cleared / attempts over all trials (for static and dynamic: successful trials /
    trials, as each has one attempt)."""
    attempts = sum(r.attempts for r in results)
    return sum(r.cleared for r in results) / attempts if attempts else math.nan


def write_trials(results: list[TrialResult], path: Path) -> Path:
    """``results`` as a CSV at ``path``, one :meth:`TrialResult.row` per trial (folders made)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = [r.row() for r in results]
    with atomic.replacing(path, newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return path
