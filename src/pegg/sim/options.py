"""The choices of the simulated trials, as plain data without imports, so that
``python -m pegg.sim`` and ``python -m pegg.sim.table`` list them in their ``--help`` before they
load pybullet or torch (:mod:`pegg.sim.trials`, :mod:`pegg.sim.table.cells`)."""

from __future__ import annotations

__all__ = ["ORACLE", "SCENARIOS"]

SCENARIOS = ("static", "dynamic", "clutter")
"""The paper's protocols: one object, one object moved during the approach, a cluttered pile."""
ORACLE = "oracle"
"""The network name of the oracle (the simulated labeller), beside the shipped networks."""
