"""The names of the built-in grasp networks, as plain data without imports, so that a command can
list them in its ``--help`` before it loads torch.

:data:`NETWORK_MODULES` is what the registry imports to register them
(:mod:`pegg.models.registry`); :data:`RELEASED_NETWORKS` those whose published weights
``pegg-import`` reads (:mod:`pegg.models.released`).
"""

from __future__ import annotations

__all__ = ["NETWORK_MODULES", "RELEASED_NETWORKS"]

NETWORK_MODULES = {
    "pegg": "pegg_net",
    "grconvnet": "grconvnet",
    "ggcnn": "ggcnn",
    "ggcnn2": "ggcnn2",
}
"""Registered model name -> the module of :mod:`pegg.models` that defines it."""
RELEASED_NETWORKS = ("pegg", "grconvnet", "ggcnn", "ggcnn2")
"""The networks with released weights, by pegg model name."""
