"""Closed-loop grasping in simulation: a floating parallel-jaw gripper with an eye-in-hand camera
in the synthetic data's pybullet scenes, and the paper's static, dynamic and clutter protocols
(``python -m pegg.sim``; see ``docs/closed_loop.md``)."""

from pegg.sim.episodes import (
    SCENARIOS,
    AttemptResult,
    GraspWorld,
    SimConfig,
    TrialResult,
    episode_strip,
    run_attempt,
    run_trial,
    success_rate,
)
from pegg.sim.robot import EyeInHandCamera, FloatingGripper

__all__ = [
    "SCENARIOS",
    "AttemptResult",
    "EyeInHandCamera",
    "FloatingGripper",
    "GraspWorld",
    "SimConfig",
    "TrialResult",
    "episode_strip",
    "run_attempt",
    "run_trial",
    "success_rate",
]
