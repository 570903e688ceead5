"""The grasping world and its disturbances.

:class:`GraspWorld` holds a :class:`pegg.world.TabletopWorld` (the synthetic data's scenes:
textured table, ``pybullet_data`` objects dropped and settled) and adds a
:class:`~pegg.sim.robot.FloatingGripper` with an :class:`~pegg.sim.robot.EyeInHandCamera` to its
physics client. :class:`Disturbance` moves an object during an attempt (the dynamic scenario).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pegg.camera import PinholeCamera
from pegg.control.transforms import (
    TOP_DOWN,
    make_pose,
    matrix_to_axis_angle,
    matrix_to_quaternion,
    quaternion_to_matrix,
    rotation_z,
)
from pegg.sim.config import SimConfig
from pegg.sim.robot import EyeInHandCamera, FloatingGripper
from pegg.world import (
    Light,
    RenderCamera,
    SceneObject,
    TabletopWorld,
    look_at_view_matrix,
    stereo_depth,
)

__all__ = ["Disturbance", "GraspWorld"]

SIDE_LIGHT = Light(direction=(0.4, -0.3, 1.0))
"""The light of :meth:`GraspWorld.side_view`."""


class GraspWorld:
    """A synthetic-data scene with the floating gripper and its eye-in-hand camera.

    :meth:`build` lays out a new scene (:meth:`pegg.world.TabletopWorld.render_scene`: table,
    objects dropped and settled; tries again until all ``n_objects`` stay in view) and adds the
    gripper. Use as a context manager (or call :meth:`close`).
    """

    def __init__(self, config: SimConfig) -> None:
        self.config = config
        self.world = TabletopWorld()
        size = config.camera_size
        self.scene_camera = RenderCamera.from_fov(
            size, size, config.fov_y_deg, config.scene_height_m
        )
        eye = RenderCamera.from_fov(size, size, config.fov_y_deg, config.start_height_m)
        self.finger_length_m = 0.05
        self.camera = EyeInHandCamera(eye, make_pose(np.eye(3), [0, 0, -self.finger_length_m]))
        self._gripper: FloatingGripper | None = None
        self.time_s = 0.0
        self.dt = 1.0 / 240.0

    def close(self) -> None:
        self.world.close()

    def __enter__(self) -> GraspWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def objects(self) -> list[SceneObject]:
        """The objects still in the scene."""
        return self.world.objects

    @property
    def intrinsics(self) -> PinholeCamera:
        return self.camera.intrinsics

    def start_pose(self) -> np.ndarray:
        """``T_world_ee`` at the start of an attempt: looking down, yaw 0, over the origin."""
        tcp_height = self.config.start_height_m - self.finger_length_m
        return make_pose(TOP_DOWN, [0.0, 0.0, tcp_height])

    def build(self, rng: np.random.Generator, n_objects: int, tries: int = 10) -> None:
        """A new scene with ``n_objects`` objects (fewer if ``tries`` layouts all lost some)."""
        cfg = self.config
        for _ in range(tries):
            scene = self.world.render_scene(
                rng, self.scene_camera, n_objects, cfg.object_set, cfg.background
            )
            if len(scene.objects) == n_objects:
                break
        self.add_gripper()

    def add_gripper(self) -> None:
        """Add the gripper at the start pose to the scene laid out in :attr:`world` (by
        :meth:`build`, or by the caller, e.g. a synthetic dataset's scene) and restart the
        clock."""
        self.dt = self.world.time_step_s
        self._gripper = FloatingGripper(
            self.world.client, self.start_pose(), finger_length_m=self.finger_length_m
        )
        self.time_s = 0.0

    @property
    def gripper(self) -> FloatingGripper:
        """The floating gripper (after :meth:`build` or :meth:`add_gripper`)."""
        if self._gripper is None:
            raise RuntimeError("SimWorld: no gripper yet; call build() or add_gripper() first")
        return self._gripper

    def step(self, callback: Callable[[float], None] | None = None) -> None:
        """One physics step (``callback(time_s)`` first, e.g. to move an object)."""
        if callback is not None:
            callback(self.time_s)
        self.world.step()
        self.time_s += self.dt

    def wait(self, seconds: float, callback: Callable[[float], None] | None = None) -> None:
        """Step the physics for ``seconds`` of simulated time (see :meth:`step`)."""
        for _ in range(int(round(seconds / self.dt))):
            self.step(callback)

    def move_to(self, pose: np.ndarray, speed: float) -> None:
        """Drive the gripper's target in a straight line to ``pose`` at ``speed`` m/s (the
        orientation is set at once)."""
        start = self.gripper.target[:3, 3]
        distance = float(np.linalg.norm(pose[:3, 3] - start))
        steps = max(1, int(math.ceil(distance / (speed * self.dt))))
        for i in range(1, steps + 1):
            self.gripper.set_target(
                make_pose(pose[:3, :3], start + (pose[:3, 3] - start) * i / steps)
            )
            self.step()

    def observe(self, rng: np.random.Generator) -> dict:
        """Render the eye-in-hand camera: the keyword arguments of
        :meth:`ClosedLoopGrasper.step` (segmentation: 0 table/none, ``k`` the k-th object;
        ``depth`` is the stereo-like sensor's with ``SimConfig.stereo``, ``true_depth`` the
        renderer's)."""
        T_world_ee = self.gripper.pose()
        T_world_camera = self.camera.pose(T_world_ee)
        frame = self.camera.render(self.world.client, T_world_camera)
        labels = np.zeros(frame.body_ids.shape, np.int32)
        for k, obj in enumerate(self.objects, start=1):
            labels[frame.body_ids == obj.body] = k
        depth = frame.depth
        if self.config.stereo:
            depth = stereo_depth(depth, self.intrinsics.fx, rng)
        return {
            "rgb": frame.rgb,
            "depth": depth,
            "T_world_camera": T_world_camera,
            "T_world_ee": T_world_ee,
            "segmentation": labels,
            "true_depth": frame.depth,
        }

    def object_pose(self, obj: SceneObject) -> np.ndarray:
        """``T_world_object`` of the object's base."""
        position, orientation = self.world.body_pose(obj.body)
        return make_pose(quaternion_to_matrix(orientation), position)

    def set_object_pose(self, obj: SceneObject, pose: np.ndarray) -> None:
        """Put the object's base at ``T_world_object`` ``pose``, at rest."""
        orientation = matrix_to_quaternion(pose[:3, :3]).tolist()
        self.world.set_body_pose(obj.body, pose[:3, 3].tolist(), orientation)

    def lowest_point(self, obj: SceneObject) -> float:
        """Height (metres) of the object's bounding box bottom."""
        return float(self.world.aabb(obj.body)[0][2])

    def remove(self, obj: SceneObject) -> None:
        self.world.remove(obj)

    def remove_strays(self, reach_m: float = 0.2) -> None:
        """Remove objects pushed beyond ``reach_m`` of the table centre (not cleared)."""
        for obj in list(self.objects):
            x, y, z = self.object_pose(obj)[:3, 3]
            if math.hypot(x, y) > reach_m or z < -0.05:
                self.remove(obj)

    def side_view(self, look_at: np.ndarray, size: int = 200) -> np.ndarray:
        """An RGB ``(size, size, 3)`` picture of the scene from the side (gripper visible)."""
        look_at = np.asarray(look_at, dtype=np.float64)
        view = look_at_view_matrix(
            (look_at + [0.45, -0.45, 0.3]).tolist(), look_at.tolist(), [0, 0, 1]
        )
        camera = RenderCamera(PinholeCamera.from_fov(size, size, 45.0), 45.0, 0.05, 3.0)
        with self.gripper.visible():
            return self.world.render(camera, view, SIDE_LIGHT).rgb


@dataclass
class Disturbance:
    """A kinematic move of ``obj`` during an attempt: from its pose at ``start_s`` (simulated
    seconds) it slides by ``shift`` ``(dx, dy)`` metres and turns by ``turn`` rad about world
    ``z``, smoothly over ``duration_s``."""

    world: GraspWorld
    obj: SceneObject
    shift: np.ndarray
    turn: float
    start_s: float
    duration_s: float
    origin: np.ndarray | None = None
    completed: bool = False

    @classmethod
    def random(
        cls, world: GraspWorld, obj: SceneObject, rng: np.random.Generator, start_s: float
    ) -> Disturbance:
        """A shift of ``SimConfig.shift_m`` and turn of ``SimConfig.turn_deg`` (random sign),
        heading roughly towards the table centre so the object stays in view."""
        cfg = world.config
        position = world.object_pose(obj)[:3, 3]
        home = math.atan2(-position[1], -position[0]) if np.hypot(*position[:2]) > 0.02 else 0.0
        heading = home + rng.uniform(-math.pi / 3, math.pi / 3)
        distance = rng.uniform(*cfg.shift_m)
        turn = math.radians(rng.uniform(*cfg.turn_deg)) * rng.choice([-1.0, 1.0])
        shift = distance * np.array([math.cos(heading), math.sin(heading)])
        return cls(world, obj, shift, turn, start_s, cfg.disturbance_duration_s)

    def __call__(self, time_s: float) -> None:
        """Set the object's pose for simulated time ``time_s`` (a physics-step callback); after
        the move the object is left to the physics."""
        if time_s < self.start_s or self.completed:
            return
        if self.origin is None:
            self.origin = self.world.object_pose(self.obj)
        u = min(1.0, (time_s - self.start_s) / self.duration_s)
        s = u * u * (3 - 2 * u)  # smooth start and stop
        rotation = rotation_z(self.turn * s) @ self.origin[:3, :3]
        position = self.origin[:3, 3] + np.array([*(self.shift * s), 0.0])
        self.world.set_object_pose(self.obj, make_pose(rotation, position))
        self.completed = u >= 1.0

    def measured(self) -> tuple[float, float]:
        """How far the object is now from where the move started: ``(metres in the table
        plane, degrees of rotation)`` (``nan`` before the move)."""
        if self.origin is None:
            return math.nan, math.nan
        now = self.world.object_pose(self.obj)
        moved = float(np.linalg.norm(now[:2, 3] - self.origin[:2, 3]))
        turn = matrix_to_axis_angle(now[:3, :3] @ self.origin[:3, :3].T)
        return moved, math.degrees(float(np.linalg.norm(turn)))
