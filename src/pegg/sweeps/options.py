"""The settings a sweep's table and chart take, as plain data: the command lists them in its
``--help`` without loading Hydra or matplotlib."""

from __future__ import annotations

__all__ = ["OVERRIDABLE"]

#: The settings a rebuild may override (:func:`pegg.sweeps.rebuild.rebuild_results`).
OVERRIDABLE = ("rows", "columns", "metric", "title")
