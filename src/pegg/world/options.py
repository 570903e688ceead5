"""The choices a tabletop scene offers: its object sets and table backgrounds. Plain data
without imports, so that a command can list them in its ``--help`` before it loads pybullet,
OpenCV or numpy (the objects: :mod:`pegg.world.objects`; the tables: :mod:`pegg.world.textures`;
the sensors: :mod:`pegg.world.sensor`)."""

from __future__ import annotations

__all__ = ["BACKGROUNDS", "OBJECT_SETS", "SENSOR_NAMES", "STYLED_TABLE_NAMES", "TABLE_STYLES"]

OBJECT_SETS = ("random", "everyday", "mixed", "tools", "household", "realistic")
"""The object sets a scene draws from (:func:`pegg.world.objects.choose_objects`)."""
BACKGROUNDS = ("plain", "textured", "cluttered", "light")
"""Table backgrounds: a uniform colour, a procedural texture, a texture with flat distractor
patches, or a uniform pale table (Cornell's)."""
STYLED_TABLE_NAMES = ("saturated", "dark", "wood", "foam", "metal")
"""Table textures of realistic scenes (:data:`pegg.world.textures.STYLED_TABLES`)."""
TABLE_STYLES = BACKGROUNDS + STYLED_TABLE_NAMES
"""Every table a scene may have: the :data:`BACKGROUNDS` and the styled tables."""
SENSOR_NAMES = ("perfect", "stereo", "structured_light", "active_stereo", "industrial")
"""The depth sensor models (:data:`pegg.world.sensor.SENSORS`)."""
