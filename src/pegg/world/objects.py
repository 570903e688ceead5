"""The objects of the tabletop world: ``pybullet_data`` models, procedural families
(:mod:`pegg.world.shapes`) and how a scene picks them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pegg.world.options import OBJECT_SETS

__all__ = [
    "EVERYDAY_OBJECTS",
    "HOUSEHOLD_OBJECTS",
    "OBJECT_SETS",
    "RANDOM_OBJECTS",
    "TOOL_OBJECTS",
    "ObjectModel",
    "choose_objects",
]


@dataclass(frozen=True)
class ObjectModel:
    """A pybullet_data URDF (path relative to the data root) and the range of its largest side
    after scaling, metres; or (``family`` set, ``urdf`` empty) a procedural family of
    :mod:`pegg.world.shapes` whose sizes the family draws."""

    name: str
    urdf: str
    extent_m: tuple[float, float]
    family: str | None = None


EVERYDAY_OBJECTS = (
    ObjectModel("duck", "duck_vhacd.urdf", (0.06, 0.11)),
    ObjectModel("teddy", "teddy_vhacd.urdf", (0.07, 0.12)),
    ObjectModel("lego", "lego/lego.urdf", (0.035, 0.07)),
    ObjectModel("jenga", "jenga/jenga.urdf", (0.08, 0.15)),
    ObjectModel("cube", "cube_small.urdf", (0.03, 0.065)),
    ObjectModel("sphere", "sphere_small.urdf", (0.03, 0.065)),
    ObjectModel("mug", "objects/mug.urdf", (0.07, 0.10)),
    ObjectModel("domino", "domino/domino.urdf", (0.05, 0.09)),
    ObjectModel("block", "block.urdf", (0.06, 0.12)),
)
RANDOM_OBJECTS = tuple(
    ObjectModel(f"random_{i:03d}", f"random_urdfs/{i:03d}/{i:03d}.urdf", (0.05, 0.12))
    for i in range(1000)
)

TOOL_OBJECTS = tuple(ObjectModel(f, "", (0.0, 0.0), family=f) for f in ("tool", "clamp"))
HOUSEHOLD_OBJECTS = tuple(
    ObjectModel(f, "", (0.0, 0.0), family=f) for f in ("flat", "bottle", "can", "toy")
)
_CATALOGUES = {
    "random": RANDOM_OBJECTS,
    "everyday": EVERYDAY_OBJECTS,
    "tools": TOOL_OBJECTS,
    "household": HOUSEHOLD_OBJECTS,
}
_POOLS = {"realistic": ("everyday", "tools", "household")}  # drawn with equal odds


def choose_objects(rng: np.random.Generator, object_set: str, count: int) -> list[ObjectModel]:
    """``count`` models from ``object_set`` (``random``: pybullet's 1000 random shapes,
    ``everyday``: its household items, ``mixed``: either with equal odds; ``tools``: procedural
    tools and clamps, ``household``: procedural flat objects, bottles, cans and toys,
    ``realistic``: everyday, tools or household with equal odds)."""
    if object_set not in OBJECT_SETS:
        raise ValueError(f"object set must be one of {OBJECT_SETS}; got {object_set!r}")
    models = []
    for _ in range(count):
        pool = object_set
        if pool == "mixed":
            pool = "random" if rng.random() < 0.5 else "everyday"
        elif pool in _POOLS:
            pool = _POOLS[pool][int(rng.integers(len(_POOLS[pool])))]
        catalogue = _CATALOGUES[pool]
        models.append(catalogue[int(rng.integers(len(catalogue)))])
    return models
