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

from __future__ import annotations

from typing import TYPE_CHECKING

from pegg.lazy import lazy_exports

if TYPE_CHECKING:
    from pegg.sim.attempt import AttemptResult, run_attempt
    from pegg.sim.config import SimConfig
    from pegg.sim.options import SCENARIOS
    from pegg.sim.oracle import OraclePredictor
    from pegg.sim.pictures import episode_strip
    from pegg.sim.robot import EyeInHandCamera, FloatingGripper
    from pegg.sim.trials import TrialResult, run_trial, success_rate
    from pegg.sim.world import Disturbance, GraspWorld

#: Each public name and the module it is imported from on first use (:mod:`pegg.lazy`).
_EXPORTS = {
    "SCENARIOS": "pegg.sim.options",
    "AttemptResult": "pegg.sim.attempt",
    "Disturbance": "pegg.sim.world",
    "EyeInHandCamera": "pegg.sim.robot",
    "FloatingGripper": "pegg.sim.robot",
    "GraspWorld": "pegg.sim.world",
    "OraclePredictor": "pegg.sim.oracle",
    "SimConfig": "pegg.sim.config",
    "TrialResult": "pegg.sim.trials",
    "episode_strip": "pegg.sim.pictures",
    "run_attempt": "pegg.sim.attempt",
    "run_trial": "pegg.sim.trials",
    "success_rate": "pegg.sim.trials",
}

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


__getattr__ = lazy_exports(__name__, _EXPORTS)
