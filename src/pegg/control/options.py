"""The choices the closed-loop grasper offers, as plain data without imports, so that a command
can list them in its ``--help`` before it loads torch (:mod:`pegg.control.grasper`)."""

from __future__ import annotations

__all__ = ["PIPELINES"]

PIPELINES = ("metric", "crop")
"""How a frame becomes grasps (:mod:`pegg.control.grasper`): at the network's metric scale with
the candidate checks (``pegg-predict``'s path), or the paper's centred crop."""
