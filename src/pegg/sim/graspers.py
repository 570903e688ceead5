"""The graspers a trial runs (:func:`pegg.sim.trials.run_trial`'s ``make_grasper``): the oracle
(the simulated labeller playing a perfect depth network) or a network's predictor, on either
pipeline of :class:`~pegg.control.ClosedLoopGrasper`, and the depth sensor the simulator
renders for each (:func:`network_depth`)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from pegg.camera import PinholeCamera
from pegg.control.grasper import PIPELINES, ClosedLoopGrasper
from pegg.inference import GraspPredictor
from pegg.inference.cards import choose_depth, read_network_card
from pegg.sim.config import SimConfig
from pegg.sim.oracle import OraclePredictor

__all__ = ["ORACLE_SOURCE", "PIPELINES", "GrasperFactory", "grasper_factory", "network_depth"]

#: ``make_grasper(intrinsics, rng)``: the grasper of one trial.
GrasperFactory = Callable[[PinholeCamera, np.random.Generator], ClosedLoopGrasper]

#: What the oracle is, in reports.
ORACLE_SOURCE = "oracle (antipodal labeller)"


def network_depth(choice: str, source: str | Path | None) -> str:
    """The depth the simulator renders for the network of ``source`` (``None``: the oracle):
    ``choice`` (``perfect`` / ``stereo``), or for ``auto`` the sensor the network was trained
    on, from its network card (:func:`pegg.inference.cards.choose_depth`). Give a shipped
    network as ``pretrained:<name>``, whose card records its training data."""
    card = read_network_card(source) if source is not None and choice == "auto" else None
    return choose_depth(choice, card)


def grasper_factory(
    config: SimConfig,
    predictor: GraspPredictor | None = None,
    pipeline: str = "metric",
    checks: bool = False,
    rescue: bool = True,
) -> GrasperFactory:
    """``make_grasper(intrinsics, rng)`` for ``run_trial``: a fresh :class:`ClosedLoopGrasper`
    per trial on ``pipeline`` (:data:`~pegg.control.grasper.PIPELINES`) around ``predictor``
    (loaded once by the caller), or around a new :class:`OraclePredictor` (drawing from the
    trial's ``rng``; on the metric path at the camera's metres per pixel at the start
    height) when it is ``None``; ``checks``: the network's grasper also runs the
    executability checks (:class:`~pegg.control.ClosedLoopGrasper`'s ``checks``); ``rescue``:
    without them, a frame with no executable candidate is searched again with them (its
    ``rescue``)."""
    if pipeline not in PIPELINES:
        raise ValueError(f"pipeline must be one of {', '.join(PIPELINES)}; got {pipeline!r}")
    if predictor is None:

        def oracle(intrinsics: PinholeCamera, rng: np.random.Generator) -> ClosedLoopGrasper:
            m_per_px = config.start_height_m / intrinsics.fx
            return ClosedLoopGrasper(
                OraclePredictor(intrinsics, rng, m_per_px=m_per_px),
                "d",
                config.camera_size,
                intrinsics,
                approach_m=config.approach_m,
                pipeline=pipeline,
                avoid_m=config.avoid_m,
            )

        return oracle

    def network(intrinsics: PinholeCamera, rng: np.random.Generator) -> ClosedLoopGrasper:
        return ClosedLoopGrasper(
            predictor,
            intrinsics=intrinsics,
            approach_m=config.approach_m,
            pipeline=pipeline,
            checks=checks,
            rescue=rescue,
            avoid_m=config.avoid_m,
        )

    return network
