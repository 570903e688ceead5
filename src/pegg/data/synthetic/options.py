"""The choices ``pegg-synth`` offers: dataset layouts, preset names and the object-count limit.
Plain data without imports, so that the command lists them in its ``--help`` and checks its
arguments before it loads pybullet, OpenCV or numpy (the presets' settings:
:data:`pegg.data.synthetic.generator.PRESETS`)."""

from __future__ import annotations

__all__ = ["FORMATS", "MAX_OBJECTS", "PRESET_NAMES", "check_objects"]

FORMATS = ("jacquard", "cornell")
"""The dataset layouts written (:mod:`pegg.data.synthetic.writers`)."""
PRESET_NAMES = (
    "cornell",
    "cornell_sl",
    "realistic",
    "transfer_sensor",
    "transfer_distance",
    "transfer_table",
    "transfer_objects",
)
"""The named settings of ``pegg-synth --preset``, in the order of
:data:`~pegg.data.synthetic.generator.PRESETS`."""
MAX_OBJECTS = 8
"""The most objects a scene may ask for."""


def check_objects(objects: tuple[int, int]) -> tuple[int, int]:
    """Validate an object-count range ``(min, max)`` with ``1 <= min <= max <= MAX_OBJECTS``."""
    lo, hi = (int(v) for v in objects)
    if not 1 <= lo <= hi <= MAX_OBJECTS:
        raise ValueError(
            f"objects must be a range MIN-MAX with 1 <= MIN <= MAX <= {MAX_OBJECTS}; got {objects}"
        )
    return lo, hi
