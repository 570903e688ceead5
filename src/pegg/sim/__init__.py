"""Closed-loop grasping in simulation: a floating parallel-jaw gripper with an eye-in-hand camera
in the tabletop world's scenes (:mod:`pegg.world`, as the synthetic data), and the paper's
static, dynamic and clutter protocols (``python -m pegg.sim``; see ``docs/closed_loop.md``).

- :mod:`pegg.sim.config`: :class:`SimConfig`, the settings;
- :mod:`pegg.sim.robot`: the gripper and its camera;
- :mod:`pegg.sim.world`: :class:`GraspWorld` (the tabletop world plus the gripper) and the
  dynamic scenario's :class:`Disturbance`;
- :mod:`pegg.sim.attempt`: one grasp attempt;
- :mod:`pegg.sim.trials`: one trial of a scenario, the success rate;
- :mod:`pegg.sim.pictures`: the picture of a recorded attempt;
- :mod:`pegg.sim.oracle`: :class:`OraclePredictor`, the labeller playing a perfect network.
"""

from pegg.sim.attempt import AttemptResult, run_attempt
from pegg.sim.config import SimConfig
from pegg.sim.oracle import OraclePredictor
from pegg.sim.pictures import episode_strip
from pegg.sim.robot import EyeInHandCamera, FloatingGripper
from pegg.sim.trials import SCENARIOS, TrialResult, run_trial, success_rate
from pegg.sim.world import Disturbance, GraspWorld

__all__ = [
    "SCENARIOS",
    "AttemptResult",
    "Disturbance",
    "EyeInHandCamera",
    "FloatingGripper",
    "GraspWorld",
    "OraclePredictor",
    "SimConfig",
    "TrialResult",
    "episode_strip",
    "run_attempt",
    "run_trial",
    "success_rate",
]
