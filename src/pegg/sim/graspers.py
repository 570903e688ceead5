"""The graspers a trial runs (:func:`pegg.sim.trials.run_trial`'s ``make_grasper``): the oracle
(the simulated labeller playing a perfect depth network) or a network's predictor."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pegg.camera import PinholeCamera
from pegg.control.grasper import ClosedLoopGrasper
from pegg.inference import GraspPredictor
from pegg.sim.config import SimConfig
from pegg.sim.oracle import OraclePredictor

__all__ = ["ORACLE_SOURCE", "GrasperFactory", "grasper_factory"]

#: ``make_grasper(intrinsics, rng)``: the grasper of one trial.
GrasperFactory = Callable[[PinholeCamera, np.random.Generator], ClosedLoopGrasper]

#: What the oracle is, in reports.
ORACLE_SOURCE = "oracle (antipodal labeller)"


def grasper_factory(config: SimConfig, predictor: GraspPredictor | None = None) -> GrasperFactory:
    """``make_grasper(intrinsics, rng)`` for ``run_trial``: a fresh :class:`ClosedLoopGrasper`
    per trial around ``predictor`` (loaded once by the caller), or around a new
    :class:`OraclePredictor` (drawing from the trial's ``rng``) when it is ``None``."""
    if predictor is None:

        def oracle(intrinsics: PinholeCamera, rng: np.random.Generator) -> ClosedLoopGrasper:
            return ClosedLoopGrasper(
                OraclePredictor(intrinsics, rng),
                "d",
                config.camera_size,
                intrinsics,
                approach_m=config.approach_m,
            )

        return oracle

    def network(intrinsics: PinholeCamera, rng: np.random.Generator) -> ClosedLoopGrasper:
        return ClosedLoopGrasper(predictor, intrinsics=intrinsics, approach_m=config.approach_m)

    return network
