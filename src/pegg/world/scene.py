"""The tabletop world: a pybullet DIRECT connection that lays out, settles and renders scenes.

A scene is a textured table (the plane ``z = 0``, frames as in :mod:`pegg.world.camera`) with
``pybullet_data`` or procedural objects (:mod:`pegg.world.shapes`) dropped from random poses and
settled by the physics; a :class:`~pegg.world.style.SceneStyle` adds table styles, a bin, shiny
objects and colour jitter. The synthetic data
generator renders it from the top-down camera; the simulator adds its gripper to the same physics
client (:attr:`TabletopWorld.client`) and moves the objects through this class's methods.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pybullet as p
import pybullet_data

from pegg.world.camera import Light, RenderCamera, RenderedFrame, random_light, render
from pegg.world.objects import ObjectModel, choose_objects
from pegg.world.shapes import procedural_parts
from pegg.world.style import SceneStyle
from pegg.world.textures import (
    BACKGROUNDS,
    STYLED_TABLES,
    TABLE_STYLES,
    add_distractors,
    plain_texture,
    procedural_texture,
    random_colour,
    styled_texture,
)

__all__ = ["BACKGROUNDS", "RenderedScene", "SceneObject", "TabletopWorld"]


TEXTURE_SIZE = 512
_TIME_STEP = 1.0 / 240.0
_MAX_SETTLE_STEPS = 720
_CHECK_EVERY = 30
_BIN_LABEL = -1  # label of bin walls: neither table nor object
_SHAPE_TYPES = {"box": p.GEOM_BOX, "cylinder": p.GEOM_CYLINDER, "sphere": p.GEOM_SPHERE}


@dataclass
class SceneObject:
    """An object of the scene: pybullet body id and model name."""

    body: int
    name: str


@dataclass
class RenderedScene:
    """One rendered scene: ``rgb`` (H, W, 3) uint8, ``depth`` (H, W) float32 z-depth in metres,
    ``labels`` (H, W) int32 (0 = table, ``k`` = the k-th object, -1 = a bin wall), the objects'
    model names and, for styled scenes, the pixels of shiny objects ``shiny`` (H, W) bool."""

    rgb: np.ndarray
    depth: np.ndarray
    labels: np.ndarray
    objects: list[str]
    shiny: np.ndarray | None = None


def _random_quaternion(rng: np.random.Generator) -> list[float]:
    q = rng.normal(size=4)
    return list(q / np.linalg.norm(q))


class TabletopWorld:
    """A pybullet DIRECT connection holding one tabletop scene at a time.

    Each :meth:`render_scene` resets the simulation, so a scene depends only on the generator it
    is given; :attr:`objects` are the scene's objects still in the world. Use as a context
    manager (or call :meth:`close`).
    """

    def __init__(self) -> None:
        self._client = p.connect(p.DIRECT)
        self._probe = p.connect(p.DIRECT)  # measures unscaled models without touching the scene
        for client in (self._client, self._probe):
            p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=client)
        self._tmp = tempfile.TemporaryDirectory(prefix="pegg-world-")
        self._extents: dict[str, float] = {}
        self._textures = 0
        self.objects: list[SceneObject] = []

    @property
    def client(self) -> int:
        """The pybullet physics client of the scene (to add bodies such as a gripper)."""
        return self._client

    @property
    def time_step_s(self) -> float:
        """Simulated seconds of one :meth:`step`."""
        return float(p.getPhysicsEngineParameters(physicsClientId=self._client)["fixedTimeStep"])

    def close(self) -> None:
        for client in (self._client, self._probe):
            if p.isConnected(client):
                p.disconnect(client)
        self._tmp.cleanup()

    def __enter__(self) -> TabletopWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- laying out a scene ----------------------------------------------------------------------

    def _unit_extent(self, model: ObjectModel) -> float:
        """Largest side (metres) of the model's bounding box at scale 1."""
        if model.urdf not in self._extents:
            body = p.loadURDF(model.urdf, physicsClientId=self._probe)
            lo, hi = p.getAABB(body, physicsClientId=self._probe)
            p.removeBody(body, physicsClientId=self._probe)
            self._extents[model.urdf] = float(np.max(np.subtract(hi, lo)))
        return self._extents[model.urdf]

    def _table(
        self, rng: np.random.Generator, camera: RenderCamera, background: str, margin: float
    ) -> int:
        """A textured quad covering the camera's view ``margin`` times the top-down view's half
        extent, with a plane for collisions."""
        c = self._client
        hx, hy = camera.table_half_extent_m()
        hx, hy = hx * margin, hy * margin
        visual = p.createVisualShape(
            p.GEOM_MESH,
            vertices=[[-hx, -hy, 0], [hx, -hy, 0], [hx, hy, 0], [-hx, hy, 0]],
            indices=[0, 1, 2, 0, 2, 3],
            uvs=[[0, 0], [1, 0], [1, 1], [0, 1]],
            normals=[[0, 0, 1]] * 4,
            physicsClientId=c,
        )
        collision = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=c)
        table = p.createMultiBody(0, collision, visual, physicsClientId=c)
        p.changeDynamics(table, -1, lateralFriction=0.8, physicsClientId=c)
        if background in STYLED_TABLES:
            texture = styled_texture(rng, TEXTURE_SIZE, background)
        elif background in ("plain", "light"):
            texture = plain_texture(rng, TEXTURE_SIZE, light=background == "light")
        else:
            texture = procedural_texture(rng, TEXTURE_SIZE)
            if background == "cluttered":
                px_per_m = TEXTURE_SIZE / (2 * max(hx, hy))
                texture = add_distractors(rng, texture, px_per_m, int(rng.integers(3, 10)))
        self._textures += 1
        path = Path(self._tmp.name) / f"table_{self._textures}.png"
        cv2.imwrite(str(path), texture[..., ::-1])
        texture_id = p.loadTexture(str(path), physicsClientId=c)
        path.unlink()
        p.changeVisualShape(
            table, -1, textureUniqueId=texture_id, rgbaColor=[1, 1, 1, 1], physicsClientId=c
        )
        return table

    def _bin(self, rng: np.random.Generator, camera: RenderCamera) -> list[int]:
        """Four walls (static boxes 3-8 cm high, 0.8-2 cm thick, one random colour) around the
        drop area, their inner faces at 55-75 % of the top-down view's half extent."""
        c = self._client
        hx, hy = camera.table_half_extent_m()
        inner = rng.uniform(0.55, 0.75)
        height, thick = rng.uniform(0.03, 0.08), rng.uniform(0.004, 0.01)
        colour = list(random_colour(rng) / 255.0) + [1.0]
        ax, ay = inner * hx + thick, inner * hy + thick
        walls = []
        for half, centre in (
            ((thick, ay + thick, height / 2), (ax, 0.0, height / 2)),
            ((thick, ay + thick, height / 2), (-ax, 0.0, height / 2)),
            ((ax + thick, thick, height / 2), (0.0, ay, height / 2)),
            ((ax + thick, thick, height / 2), (0.0, -ay, height / 2)),
        ):
            collision = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=c)
            visual = p.createVisualShape(
                p.GEOM_BOX, halfExtents=half, rgbaColor=colour, physicsClientId=c
            )
            walls.append(p.createMultiBody(0, collision, visual, centre, physicsClientId=c))
        return walls

    def _procedural_body(
        self, rng: np.random.Generator, family: str, position: list[float], orientation: list
    ) -> int:
        """One rigid body of a procedural family's parts (:mod:`pegg.world.shapes`), 0.05-0.3
        kg."""
        c = self._client
        parts = procedural_parts(family, rng)
        shapes = dict(
            shapeTypes=[_SHAPE_TYPES[part.kind] for part in parts],
            radii=[part.size[0] if part.kind != "box" else 0.0 for part in parts],
            lengths=[part.size[1] if part.kind == "cylinder" else 0.0 for part in parts],
            halfExtents=[list(part.size) if part.kind == "box" else [0.0] * 3 for part in parts],
            physicsClientId=c,
        )
        positions = [list(part.position) for part in parts]
        orientations = [list(part.orientation) for part in parts]
        collision = p.createCollisionShapeArray(
            **shapes, collisionFramePositions=positions, collisionFrameOrientations=orientations
        )
        visual = p.createVisualShapeArray(
            **shapes, visualFramePositions=positions, visualFrameOrientations=orientations
        )
        mass = float(rng.uniform(0.05, 0.3))
        return p.createMultiBody(mass, collision, visual, position, orientation, physicsClientId=c)

    def _drop_objects(
        self, rng: np.random.Generator, camera: RenderCamera, models: list[ObjectModel]
    ) -> list[int]:
        c = self._client
        hx, hy = camera.table_half_extent_m()
        bodies = []
        for i, model in enumerate(models):
            if model.family is not None:
                position = [rng.uniform(-0.35, 0.35) * hx, rng.uniform(-0.35, 0.35) * hy]
                position.append(0.05 + 0.05 * i)
                body = self._procedural_body(rng, model.family, position, _random_quaternion(rng))
                bodies.append(body)
                self._set_dynamics(body)
                colour = list(rng.uniform(0.05, 1.0, 3)) + [1.0]
                p.changeVisualShape(body, -1, rgbaColor=colour, physicsClientId=c)
                continue
            scale = rng.uniform(*model.extent_m) / self._unit_extent(model)
            position = [
                rng.uniform(-0.35, 0.35) * hx,
                rng.uniform(-0.35, 0.35) * hy,
                0.05 + 0.05 * i,
            ]
            body = p.loadURDF(
                model.urdf,
                position,
                _random_quaternion(rng),
                globalScaling=scale,
                physicsClientId=c,
            )
            self._set_dynamics(body)
            if model.urdf.startswith("random_urdfs") or rng.random() < 0.7:
                colour = list(rng.uniform(0.05, 1.0, 3)) + [1.0]
                p.changeVisualShape(body, -1, rgbaColor=colour, physicsClientId=c)
            bodies.append(body)
        return bodies

    def _set_dynamics(self, body: int) -> None:
        p.changeDynamics(
            body,
            -1,
            lateralFriction=0.8,
            rollingFriction=0.002,
            spinningFriction=0.002,
            linearDamping=0.2,
            angularDamping=0.2,
            physicsClientId=self._client,
        )

    def _settle(self, bodies: list[int]) -> None:
        c = self._client
        for step in range(1, _MAX_SETTLE_STEPS + 1):
            p.stepSimulation(physicsClientId=c)
            if step % _CHECK_EVERY == 0:
                speeds = [p.getBaseVelocity(b, physicsClientId=c) for b in bodies]
                if all(np.linalg.norm(v) < 5e-3 and np.linalg.norm(w) < 5e-2 for v, w in speeds):
                    return

    def _inside_view(self, body: int, camera: RenderCamera) -> bool:
        """Whether the body's (conservative) bounding box lies within the view in ``x, y`` and
        the body still rests on the table."""
        lo, hi = self.aabb(body)
        z = self.body_pose(body)[0][2]
        hx, hy = camera.table_half_extent_m()
        return -hx < lo[0] and hi[0] < hx and -hy < lo[1] and hi[1] < hy and z > -0.01

    def render_scene(
        self,
        rng: np.random.Generator,
        camera: RenderCamera,
        n_objects: int,
        object_set: str = "mixed",
        background: str = "cluttered",
        tilt: tuple[float, float] | None = None,
        style: SceneStyle | None = None,
    ) -> RenderedScene:
        """A new scene: drop ``n_objects`` random objects on a table seen by the top-down
        ``camera``, settle them and render the scene under a random light.

        ``tilt = (tilt_rad, azimuth_rad)`` renders it instead from a camera at the same height
        looking at the table's centre with its axis tilted (:func:`tilted_view_matrix`); the
        table then extends further, so that the tilted view sees table everywhere. Objects that
        end up partly outside the top-down view are removed before rendering, so ``objects``
        may be shorter than ``n_objects`` (even empty).

        A ``style`` draws, after the table's own draws, the table style (one of its ``tables``;
        ``background`` if none), then a bin, the objects, each object's shininess and, after
        rendering, the colour jitter; without one nothing of these is drawn.
        """
        choices = BACKGROUNDS if style is None else TABLE_STYLES
        if background not in choices:
            raise ValueError(f"background must be one of {choices}; got {background!r}")
        c = self._client
        p.resetSimulation(physicsClientId=c)
        p.setGravity(0, 0, -9.81, physicsClientId=c)
        p.setTimeStep(_TIME_STEP, physicsClientId=c)
        margin = 1.05 if tilt is None else 1.05 * (1.0 + 3.0 * math.tan(tilt[0]))
        table = background if style is None else style.draw_table(rng, background)
        self._table(rng, camera, table, margin)
        walls = []
        if style is not None and rng.random() < style.bin_probability:
            walls = self._bin(rng, camera)
        models = choose_objects(rng, object_set, n_objects)
        bodies = self._drop_objects(rng, camera, models)
        self._settle(bodies)
        self.objects = []
        for body, model in zip(bodies, models, strict=True):
            if self._inside_view(body, camera):
                self.objects.append(SceneObject(body, model.name))
            else:
                p.removeBody(body, physicsClientId=c)
        shiny_bodies = []
        if style is not None:
            for obj in self.objects:
                shiny = bool(rng.random() < style.shiny_probability)
                specular = [1.0] * 3 if shiny else [0.1] * 3
                p.changeVisualShape(obj.body, -1, specularColor=specular, physicsClientId=c)
                shiny_bodies += [obj.body] if shiny else []
        if tilt is None:
            view = camera.view_matrix()
        else:
            view = camera.tilted_view_matrix(*tilt)
        frame = self.render(camera, view, random_light(rng))
        labels = np.zeros(frame.body_ids.shape, np.int32)
        for k, obj in enumerate(self.objects, start=1):
            labels[frame.body_ids == obj.body] = k
        labels[np.isin(frame.body_ids, walls)] = _BIN_LABEL
        names = [o.name for o in self.objects]
        if style is None:
            return RenderedScene(frame.rgb, frame.depth, labels, names)
        shiny_mask = np.isin(frame.body_ids, shiny_bodies)
        rgb = style.jitter_colours(rng, frame.rgb)
        return RenderedScene(rgb, frame.depth, labels, names, shiny_mask)

    # --- the running scene -----------------------------------------------------------------------

    def render(self, camera: RenderCamera, view_matrix, light: Light) -> RenderedFrame:
        """The scene seen by ``camera`` with OpenGL view matrix ``view_matrix``
        (:func:`pegg.world.camera.render`)."""
        return render(self._client, camera, view_matrix, light)

    def step(self) -> None:
        """One physics step of :attr:`time_step_s`."""
        p.stepSimulation(physicsClientId=self._client)

    def body_pose(self, body: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Position (metres) and orientation (quaternion ``x, y, z, w``) of a body's base."""
        return p.getBasePositionAndOrientation(body, physicsClientId=self._client)

    def set_body_pose(self, body: int, position: list[float], orientation: list[float]) -> None:
        """Put a body's base at ``position`` (metres) with ``orientation`` (quaternion
        ``x, y, z, w``), at rest."""
        c = self._client
        p.resetBasePositionAndOrientation(body, position, orientation, physicsClientId=c)
        p.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0], physicsClientId=c)

    def aabb(self, body: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The body's axis-aligned bounding box, lowest and highest corner (metres)."""
        return p.getAABB(body, physicsClientId=self._client)

    def remove(self, obj: SceneObject) -> None:
        """Take an object out of the scene."""
        p.removeBody(obj.body, physicsClientId=self._client)
        self.objects.remove(obj)
