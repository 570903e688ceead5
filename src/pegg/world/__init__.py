"""The pybullet tabletop world shared by the synthetic data generator and the simulator.

- :mod:`pegg.world.scene`: :class:`TabletopWorld`, the physics client that lays out, settles and
  renders scenes (table, objects) and moves their objects;
- :mod:`pegg.world.objects`: the object sets (``pybullet_data`` models, procedural families);
- :mod:`pegg.world.shapes`: the procedural families (tools, clamps, flat objects, bottles, ...);
- :mod:`pegg.world.textures`: procedural table textures and distractor patches;
- :mod:`pegg.world.style`: :class:`SceneStyle`, the draws of realistic scenes (sensor, field of
  view, table style, bin, shiny objects, colour jitter);
- :mod:`pegg.world.camera`: the render camera (a :class:`pegg.camera.PinholeCamera` with field of
  view, clipping planes and top-down pose), lights, z-buffer to depth;
- :mod:`pegg.world.sensor`: the depth sensor models (perfect, stereo, structured light, active
  stereo, industrial) by name.

Both users hold a :class:`TabletopWorld` (composition) and use only its public methods.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pegg.lazy import lazy_exports

if TYPE_CHECKING:
    from pegg.world.camera import (
        RENDERER_AXIS_SHIFT,
        Light,
        RenderCamera,
        RenderedFrame,
        look_at_view_matrix,
        random_light,
        render,
        tilted_view_matrix,
    )
    from pegg.world.objects import ObjectModel, choose_objects
    from pegg.world.options import BACKGROUNDS, OBJECT_SETS
    from pegg.world.scene import RenderedScene, SceneObject, TabletopWorld
    from pegg.world.sensor import SENSORS, sense, stereo_depth
    from pegg.world.style import SceneStyle
    from pegg.world.textures import TABLE_STYLES

#: Each public name and the module it is imported from on first use (:mod:`pegg.lazy`).
_EXPORTS = {
    "BACKGROUNDS": "pegg.world.options",
    "OBJECT_SETS": "pegg.world.options",
    "RENDERER_AXIS_SHIFT": "pegg.world.camera",
    "SENSORS": "pegg.world.sensor",
    "TABLE_STYLES": "pegg.world.options",
    "Light": "pegg.world.camera",
    "ObjectModel": "pegg.world.objects",
    "RenderCamera": "pegg.world.camera",
    "RenderedFrame": "pegg.world.camera",
    "RenderedScene": "pegg.world.scene",
    "SceneObject": "pegg.world.scene",
    "SceneStyle": "pegg.world.style",
    "TabletopWorld": "pegg.world.scene",
    "choose_objects": "pegg.world.objects",
    "look_at_view_matrix": "pegg.world.camera",
    "random_light": "pegg.world.camera",
    "render": "pegg.world.camera",
    "sense": "pegg.world.sensor",
    "stereo_depth": "pegg.world.sensor",
    "tilted_view_matrix": "pegg.world.camera",
}

__all__ = [
    "BACKGROUNDS",
    "OBJECT_SETS",
    "RENDERER_AXIS_SHIFT",
    "RenderedFrame",
    "Light",
    "ObjectModel",
    "RenderCamera",
    "RenderedScene",
    "SENSORS",
    "SceneObject",
    "SceneStyle",
    "TABLE_STYLES",
    "TabletopWorld",
    "choose_objects",
    "look_at_view_matrix",
    "random_light",
    "render",
    "sense",
    "stereo_depth",
    "tilted_view_matrix",
]


__getattr__ = lazy_exports(__name__, _EXPORTS)
