"""Tabletop scenes in pybullet (DIRECT mode, CPU TinyRenderer) seen by a top-down camera.

World frame: the table is the plane ``z = 0``, the camera looks straight down from
``(0, 0, camera.height_m)``; world ``+x`` is image ``+col`` and world ``+y`` is image ``-row``.
Camera frame (used for point clouds): ``x`` right (``+col``), ``y`` down (``+row``), ``z`` along the
optical axis into the table. Depth is the z-depth in metres; the table lies at
``camera.height_m``.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np
import pybullet as p
import pybullet_data

from pegg.data.synthetic.textures import add_distractors, plain_texture, procedural_texture

BACKGROUNDS = ("plain", "textured", "cluttered")
OBJECT_SETS = ("random", "everyday", "mixed")
MAX_OBJECTS = 8

TEXTURE_SIZE = 512
_TIME_STEP = 1.0 / 240.0
_MAX_SETTLE_STEPS = 720
_CHECK_EVERY = 30


@dataclass(frozen=True)
class Camera:
    """Pinhole intrinsics of the top-down camera.

    ``fx``, ``fy``, ``cx``, ``cy`` are in pixels with pixel centres at integer ``(col, row)``
    coordinates, so pixel ``(row, col)`` at z-depth ``z`` is the camera-frame point
    ``((col - cx) z / fx, (row - cy) z / fy, z)``.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    fov_y_deg: float
    height_m: float
    near_m: float
    far_m: float

    @classmethod
    def from_fov(cls, width: int, height: int, fov_y_deg: float, height_m: float) -> Camera:
        """Square-pixel camera with vertical field of view ``fov_y_deg`` at ``height_m`` metres."""
        f = (height / 2) / math.tan(math.radians(fov_y_deg) / 2)
        return cls(
            width=width,
            height=height,
            fx=f,
            fy=f,
            cx=(width - 1) / 2,
            cy=(height - 1) / 2,
            fov_y_deg=fov_y_deg,
            height_m=height_m,
            near_m=0.05,
            far_m=height_m + 0.5,
        )

    def depth_from_zbuffer(self, zbuffer: np.ndarray) -> np.ndarray:
        """Metric z-depth (float32, metres) from an OpenGL z-buffer in [0, 1] of this camera."""
        near, far = self.near_m, self.far_m
        zbuffer = np.asarray(zbuffer, np.float64)
        return (far * near / (far - (far - near) * zbuffer)).astype(np.float32)

    def view_half_extent_m(self) -> tuple[float, float]:
        """Half the table area seen by the camera, ``(x, y)`` metres."""
        return (self.width / 2) * self.height_m / self.fx, (
            self.height / 2
        ) * self.height_m / self.fy

    def view_matrix(self) -> tuple[float, ...]:
        """pybullet (OpenGL, column-major) view matrix of the top-down camera."""
        return p.computeViewMatrix([0, 0, self.height_m], [0, 0, 0], [0, 1, 0])

    def projection_matrix(self) -> tuple[float, ...]:
        """pybullet (OpenGL, column-major) projection matrix matching the intrinsics."""
        return p.computeProjectionMatrixFOV(
            self.fov_y_deg, self.width / self.height, self.near_m, self.far_m
        )

    def project(self, points: np.ndarray) -> np.ndarray:
        """Pixel ``(row, col)`` ``(N, 2)`` of world points ``(N, 3)`` metres."""
        points = np.asarray(points, dtype=np.float64)
        z = self.height_m - points[:, 2]
        return np.stack(
            [self.cy - self.fy * points[:, 1] / z, self.cx + self.fx * points[:, 0] / z], axis=1
        )

    def to_json(self) -> dict:
        """The intrinsics plus the conventions needed to read depth and point clouds."""
        return {
            **asdict(self),
            "camera_height_m": self.height_m,
            "depth_units": "metres",
            "depth_kind": "z-depth along the optical axis; the table plane lies at camera_height_m",
            "pixel_convention": "pixel centres at integer (col, row), as for cx and cy",
            "camera_frame": "x right (+col), y down (+row), z forward into the table",
        }


def camera_for(fmt: str, size: int) -> Camera:
    """The camera of a dataset format: Jacquard ``size x size`` (40 deg, 0.5 m high),
    Cornell always 640x480 (45 deg vertical field of view, about a Kinect, 0.5 m high)."""
    if fmt == "jacquard":
        return Camera.from_fov(size, size, fov_y_deg=40.0, height_m=0.5)
    if fmt == "cornell":
        return Camera.from_fov(640, 480, fov_y_deg=45.0, height_m=0.5)
    raise ValueError(f"format must be one of ('jacquard', 'cornell'); got {fmt!r}")


@dataclass(frozen=True)
class ObjectModel:
    """A pybullet_data URDF (path relative to the data root) and the range of its largest side
    after scaling, metres."""

    name: str
    urdf: str
    extent_m: tuple[float, float]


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


def choose_objects(rng: np.random.Generator, object_set: str, count: int) -> list[ObjectModel]:
    """``count`` models from ``object_set`` (``random``: pybullet's 1000 random shapes,
    ``everyday``: its household items, ``mixed``: either with equal odds)."""
    if object_set not in OBJECT_SETS:
        raise ValueError(f"object set must be one of {OBJECT_SETS}; got {object_set!r}")
    models = []
    for _ in range(count):
        pool = object_set
        if pool == "mixed":
            pool = "random" if rng.random() < 0.5 else "everyday"
        catalogue = RANDOM_OBJECTS if pool == "random" else EVERYDAY_OBJECTS
        models.append(catalogue[int(rng.integers(len(catalogue)))])
    return models


@dataclass
class RenderedScene:
    """One rendered scene: ``rgb`` (H, W, 3) uint8, ``depth`` (H, W) float32 z-depth in metres,
    ``labels`` (H, W) int32 (0 = table, ``k`` = the k-th object) and the objects' model names."""

    rgb: np.ndarray
    depth: np.ndarray
    labels: np.ndarray
    objects: list[str]


def _random_quaternion(rng: np.random.Generator) -> list[float]:
    q = rng.normal(size=4)
    return list(q / np.linalg.norm(q))


class SceneSimulator:
    """A pybullet DIRECT connection that builds, settles and renders random scenes.

    Each :meth:`render` resets the simulation, so a scene depends only on the generator it is
    given. Use as a context manager (or call :meth:`close`).
    """

    def __init__(self) -> None:
        self._client = p.connect(p.DIRECT)
        self._probe = p.connect(p.DIRECT)  # measures unscaled models without touching the scene
        for client in (self._client, self._probe):
            p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=client)
        self._tmp = tempfile.TemporaryDirectory(prefix="pegg-synth-")
        self._extents: dict[str, float] = {}
        self._textures = 0

    def close(self) -> None:
        for client in (self._client, self._probe):
            if p.isConnected(client):
                p.disconnect(client)
        self._tmp.cleanup()

    def __enter__(self) -> SceneSimulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _unit_extent(self, model: ObjectModel) -> float:
        """Largest side (metres) of the model's bounding box at scale 1."""
        if model.urdf not in self._extents:
            body = p.loadURDF(model.urdf, physicsClientId=self._probe)
            lo, hi = p.getAABB(body, physicsClientId=self._probe)
            p.removeBody(body, physicsClientId=self._probe)
            self._extents[model.urdf] = float(np.max(np.subtract(hi, lo)))
        return self._extents[model.urdf]

    def _table(self, rng: np.random.Generator, camera: Camera, background: str) -> int:
        """A textured quad covering the camera's view, with a plane for collisions."""
        c = self._client
        hx, hy = camera.view_half_extent_m()
        hx, hy = hx * 1.05, hy * 1.05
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
        if background == "plain":
            texture = plain_texture(rng, TEXTURE_SIZE)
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

    def _drop_objects(
        self, rng: np.random.Generator, camera: Camera, models: list[ObjectModel]
    ) -> list[int]:
        c = self._client
        hx, hy = camera.view_half_extent_m()
        bodies = []
        for i, model in enumerate(models):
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
            p.changeDynamics(
                body,
                -1,
                lateralFriction=0.8,
                rollingFriction=0.002,
                spinningFriction=0.002,
                linearDamping=0.2,
                angularDamping=0.2,
                physicsClientId=c,
            )
            if model.urdf.startswith("random_urdfs") or rng.random() < 0.7:
                colour = list(rng.uniform(0.05, 1.0, 3)) + [1.0]
                p.changeVisualShape(body, -1, rgbaColor=colour, physicsClientId=c)
            bodies.append(body)
        return bodies

    def _settle(self, bodies: list[int]) -> None:
        c = self._client
        for step in range(1, _MAX_SETTLE_STEPS + 1):
            p.stepSimulation(physicsClientId=c)
            if step % _CHECK_EVERY == 0:
                speeds = [p.getBaseVelocity(b, physicsClientId=c) for b in bodies]
                if all(np.linalg.norm(v) < 5e-3 and np.linalg.norm(w) < 5e-2 for v, w in speeds):
                    return

    def _inside_view(self, body: int, camera: Camera) -> bool:
        """Whether the body's (conservative) bounding box lies within the view in ``x, y`` and
        the body still rests on the table."""
        lo, hi = p.getAABB(body, physicsClientId=self._client)
        z = p.getBasePositionAndOrientation(body, physicsClientId=self._client)[0][2]
        hx, hy = camera.view_half_extent_m()
        return -hx < lo[0] and hi[0] < hx and -hy < lo[1] and hi[1] < hy and z > -0.01

    def render(
        self,
        rng: np.random.Generator,
        camera: Camera,
        n_objects: int,
        object_set: str = "mixed",
        background: str = "cluttered",
    ) -> RenderedScene:
        """Drop ``n_objects`` random objects on a table, settle them and render the scene.

        Objects that end up partly outside the view are removed before rendering, so
        ``objects`` may be shorter than ``n_objects`` (even empty).
        """
        if background not in BACKGROUNDS:
            raise ValueError(f"background must be one of {BACKGROUNDS}; got {background!r}")
        c = self._client
        p.resetSimulation(physicsClientId=c)
        p.setGravity(0, 0, -9.81, physicsClientId=c)
        p.setTimeStep(_TIME_STEP, physicsClientId=c)
        self._table(rng, camera, background)
        models = choose_objects(rng, object_set, n_objects)
        bodies = self._drop_objects(rng, camera, models)
        self._settle(bodies)
        kept = []
        for body, model in zip(bodies, models, strict=True):
            if self._inside_view(body, camera):
                kept.append((body, model))
            else:
                p.removeBody(body, physicsClientId=c)
        rgb, depth, seg = self._capture(rng, camera)
        labels = np.zeros(seg.shape, np.int32)
        for k, (body, _) in enumerate(kept, start=1):
            labels[seg == body] = k
        return RenderedScene(rgb, depth, labels, [m.name for _, m in kept])

    def _capture(
        self, rng: np.random.Generator, camera: Camera
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """RGB (H, W, 3) uint8, z-depth (H, W) float32 metres and the segmentation buffer, under
        a random light (direction, colour, ambient / diffuse / specular mix, shadows)."""
        w, h = camera.width, camera.height
        azimuth, elevation = rng.uniform(0, 2 * math.pi), rng.uniform(math.radians(35), math.pi / 2)
        direction = [
            math.cos(elevation) * math.cos(azimuth),
            math.cos(elevation) * math.sin(azimuth),
            math.sin(elevation),
        ]
        tint = 1.0 - rng.uniform(0.0, 0.25, 3)
        _, _, rgba, zbuffer, seg = p.getCameraImage(
            w,
            h,
            camera.view_matrix(),
            camera.projection_matrix(),
            lightDirection=direction,
            lightColor=list(tint),
            lightDistance=2.0,
            lightAmbientCoeff=rng.uniform(0.3, 0.7),
            lightDiffuseCoeff=rng.uniform(0.3, 0.7),
            lightSpecularCoeff=rng.uniform(0.0, 0.3),
            shadow=int(rng.random() < 0.6),
            renderer=p.ER_TINY_RENDERER,
            physicsClientId=self._client,
        )
        rgb = np.asarray(rgba, np.uint8).reshape(h, w, 4)[..., :3].copy()
        depth = camera.depth_from_zbuffer(np.asarray(zbuffer).reshape(h, w))
        return rgb, depth, np.asarray(seg, np.int64).reshape(h, w)
