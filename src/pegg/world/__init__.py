"""The pybullet tabletop world shared by the synthetic data generator and the simulator.

- :mod:`pegg.world.scene`: :class:`TabletopWorld`, the physics client that lays out, settles and
  renders scenes (table, objects) and moves their objects;
- :mod:`pegg.world.objects`: the ``pybullet_data`` object sets;
- :mod:`pegg.world.textures`: procedural table textures and distractor patches;
- :mod:`pegg.world.camera`: the render camera (a :class:`pegg.camera.PinholeCamera` with field of
  view, clipping planes and top-down pose), lights, z-buffer to depth;
- :mod:`pegg.world.sensor`: the stereo-like depth sensor model.

Both users hold a :class:`TabletopWorld` (composition) and use only its public methods.
"""

from pegg.world.camera import (
    RENDERER_AXIS_SHIFT,
    Frame,
    Light,
    RenderCamera,
    look_at_view_matrix,
    random_light,
    render,
    tilted_view_matrix,
)
from pegg.world.objects import OBJECT_SETS, ObjectModel, choose_objects
from pegg.world.scene import BACKGROUNDS, RenderedScene, SceneObject, TabletopWorld
from pegg.world.sensor import stereo_depth

__all__ = [
    "BACKGROUNDS",
    "OBJECT_SETS",
    "RENDERER_AXIS_SHIFT",
    "Frame",
    "Light",
    "ObjectModel",
    "RenderCamera",
    "RenderedScene",
    "SceneObject",
    "TabletopWorld",
    "choose_objects",
    "look_at_view_matrix",
    "random_light",
    "render",
    "stereo_depth",
    "tilted_view_matrix",
]
