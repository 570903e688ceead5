"""The choices a tabletop scene offers: its object sets and table backgrounds. Plain data
without imports, so that a command can list them in its ``--help`` before it loads pybullet,
OpenCV or numpy (the objects: :mod:`pegg.world.objects`; the tables: :mod:`pegg.world.textures`)."""

from __future__ import annotations

__all__ = ["BACKGROUNDS", "OBJECT_SETS"]

OBJECT_SETS = ("random", "everyday", "mixed", "tools", "household", "realistic")
"""The object sets a scene draws from (:func:`pegg.world.objects.choose_objects`)."""
BACKGROUNDS = ("plain", "textured", "cluttered", "light")
"""Table backgrounds: a uniform colour, a procedural texture, a texture with flat distractor
patches, or a uniform pale table (Cornell's)."""
