"""Closed-loop grasping episodes in pybullet: the paper's static, dynamic and clutter protocols.

A world is a synthetic-data scene (:class:`pegg.data.synthetic.scene.SceneSimulator`: textured
table, ``pybullet_data`` objects dropped and settled) plus a :class:`FloatingGripper` with an
:class:`EyeInHandCamera`. One *attempt*:

1. the gripper starts looking straight down with its camera ``start_height_m`` above the table;
2. closed loop, ``control_hz`` times per simulated second: render the camera, run
   :meth:`ClosedLoopGrasper.step`, apply its world-frame velocity to the gripper's base for one
   control period, until the controller reports the pre-grasp pose reached (the attempt fails
   after ``max_cycles``, or after ``give_up_cycles`` without any grasp);
3. open loop: open the fingers to the grasp's opening plus a margin, descend along the approach
   axis to ``grasp_depth_m`` below the seen surface (never lower than ``min_tcp_height_m``),
   close, lift by ``lift_m`` and hold;
4. success: an object held by both fingers is more than ``success_height_m`` above the table.

Scenarios: ``static`` (one object per trial), ``dynamic`` (one object, moved by at least
``shift_m[0]`` and turned by at least ``turn_deg[0]`` while the gripper approaches) and
``clutter`` (``clutter_objects`` at once; attempts until the table is clear or the budget of
``attempts_per_object`` per object is spent, or two attempts in a row find no grasp; success
rate = objects cleared / attempts).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import cv2
import numpy as np
import pybullet as p

from pegg.control.grasper import ClosedLoopGrasper, Command
from pegg.control.pbvs import integrate_pose
from pegg.control.transforms import (
    TOP_DOWN,
    CameraIntrinsics,
    make_pose,
    matrix_to_axis_angle,
    matrix_to_quaternion,
    quaternion_to_matrix,
    rotation_z,
)
from pegg.data.synthetic.scene import OBJECT_SETS, Camera, SceneSimulator
from pegg.data.synthetic.sensor import stereo_depth
from pegg.geometry import Grasps
from pegg.sim.robot import EyeInHandCamera, FloatingGripper
from pegg.viz import draw_grasps

__all__ = [
    "SCENARIOS",
    "AttemptResult",
    "Disturbance",
    "GraspWorld",
    "SimConfig",
    "TrialResult",
    "episode_strip",
    "run_attempt",
    "run_trial",
    "success_rate",
]

SCENARIOS = ("static", "dynamic", "clutter")


@dataclass(frozen=True)
class SimConfig:
    """Settings of the grasping simulation (metres, seconds, degrees, pixels)."""

    camera_size: int = 160
    fov_y_deg: float = 40.0
    start_height_m: float = 0.5
    scene_height_m: float = 0.6
    control_hz: float = 20.0
    max_cycles: int = 150
    give_up_cycles: int = 10
    approach_m: float = 0.2
    grasp_depth_m: float = 0.03
    min_tcp_height_m: float = 0.004
    opening_margin_m: float = 0.01
    descend_speed: float = 0.15
    lift_m: float = 0.25
    success_height_m: float = 0.10
    object_set: str = "everyday"
    background: str = "textured"
    clutter_objects: int = 5
    attempts_per_object: float = 2.0
    shift_m: tuple[float, float] = (0.10, 0.13)
    turn_deg: tuple[float, float] = (25.0, 45.0)
    disturbance_start_s: float = 0.3
    disturbance_duration_s: float = 1.2
    stereo: bool = False

    def __post_init__(self) -> None:
        if self.object_set not in OBJECT_SETS:
            raise ValueError(f"SimConfig.object_set must be one of {OBJECT_SETS}")
        if self.camera_size < 32 or self.control_hz <= 0 or self.clutter_objects < 1:
            raise ValueError(
                "SimConfig: need camera_size >= 32, control_hz > 0 and clutter_objects >= 1; got "
                f"{self.camera_size}, {self.control_hz}, {self.clutter_objects}"
            )


@dataclass
class SceneObject:
    """An object of the world: pybullet body id and model name."""

    body: int
    name: str


class GraspWorld(SceneSimulator):
    """A synthetic-data scene with the floating gripper and its eye-in-hand camera.

    :meth:`build` lays out a new scene (``SceneSimulator.render``: table, objects dropped and
    settled; tries again until all ``n_objects`` stay in view) and adds the gripper.
    """

    def __init__(self, config: SimConfig) -> None:
        super().__init__()
        self.config = config
        size = config.camera_size
        self.scene_camera = Camera.from_fov(size, size, config.fov_y_deg, config.scene_height_m)
        eye = Camera.from_fov(size, size, config.fov_y_deg, config.start_height_m)
        self.finger_length_m = 0.05
        self.camera = EyeInHandCamera(eye, make_pose(np.eye(3), [0, 0, -self.finger_length_m]))
        self.objects: list[SceneObject] = []
        self.gripper: FloatingGripper | None = None
        self.time_s = 0.0
        self.dt = 1.0 / 240.0

    @property
    def client(self) -> int:
        return self._client

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return self.camera.intrinsics

    def start_pose(self) -> np.ndarray:
        """``T_world_ee`` at the start of an attempt: looking down, yaw 0, over the origin."""
        tcp_height = self.config.start_height_m - self.finger_length_m
        return make_pose(TOP_DOWN, [0.0, 0.0, tcp_height])

    def build(self, rng: np.random.Generator, n_objects: int, tries: int = 10) -> None:
        """A new scene with ``n_objects`` objects (fewer if ``tries`` layouts all lost some)."""
        cfg = self.config
        for _ in range(tries):
            scene = self.render(rng, self.scene_camera, n_objects, cfg.object_set, cfg.background)
            if len(scene.objects) == n_objects:
                break
        c = self._client
        bodies = sorted(p.getBodyUniqueId(i, physicsClientId=c) for i in range(p.getNumBodies(c)))
        self.objects = [SceneObject(b, n) for b, n in zip(bodies[1:], scene.objects, strict=True)]
        self.dt = float(p.getPhysicsEngineParameters(physicsClientId=c)["fixedTimeStep"])
        self.gripper = FloatingGripper(c, self.start_pose(), finger_length_m=self.finger_length_m)
        self.time_s = 0.0

    def step(self, callback: Callable[[float], None] | None = None) -> None:
        """One physics step (``callback(time_s)`` first, e.g. to move an object)."""
        if callback is not None:
            callback(self.time_s)
        p.stepSimulation(physicsClientId=self._client)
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
        frame = self.camera.render(self._client, T_world_camera)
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
        position, orientation = p.getBasePositionAndOrientation(
            obj.body, physicsClientId=self._client
        )
        return make_pose(quaternion_to_matrix(orientation), position)

    def lowest_point(self, obj: SceneObject) -> float:
        """Height (metres) of the object's bounding box bottom."""
        return float(p.getAABB(obj.body, physicsClientId=self._client)[0][2])

    def remove(self, obj: SceneObject) -> None:
        p.removeBody(obj.body, physicsClientId=self._client)
        self.objects.remove(obj)

    def remove_strays(self, reach_m: float = 0.2) -> None:
        """Remove objects pushed beyond ``reach_m`` of the table centre (not cleared)."""
        for obj in list(self.objects):
            x, y, z = self.object_pose(obj)[:3, 3]
            if math.hypot(x, y) > reach_m or z < -0.05:
                self.remove(obj)

    def side_view(self, look_at: np.ndarray, size: int = 200) -> np.ndarray:
        """An RGB ``(size, size, 3)`` picture of the scene from the side (gripper visible)."""
        look_at = np.asarray(look_at, dtype=np.float64)
        view = p.computeViewMatrix(
            (look_at + [0.45, -0.45, 0.3]).tolist(), look_at.tolist(), [0, 0, 1]
        )
        projection = p.computeProjectionMatrixFOV(45.0, 1.0, 0.05, 3.0)
        with self.gripper.visible():
            _, _, rgba, _, _ = p.getCameraImage(
                size,
                size,
                view,
                projection,
                lightDirection=[0.4, -0.3, 1.0],
                shadow=0,
                renderer=p.ER_TINY_RENDERER,
                physicsClientId=self._client,
            )
        return np.asarray(rgba, np.uint8).reshape(size, size, 4)[..., :3].copy()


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
        c = self.world.client
        orientation = matrix_to_quaternion(rotation).tolist()
        p.resetBasePositionAndOrientation(
            self.obj.body, position.tolist(), orientation, physicsClientId=c
        )
        p.resetBaseVelocity(self.obj.body, [0, 0, 0], [0, 0, 0], physicsClientId=c)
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


@dataclass
class Snapshot:
    """A recorded control cycle: simulated time, camera image and the tracked grasp (camera
    pixels; ``None`` when lost)."""

    time_s: float
    rgb: np.ndarray
    grasp: Grasps | None


@dataclass
class AttemptResult:
    """One grasp attempt: ``success``, ``outcome`` (``lifted``, ``missed``, ``no grasp``,
    ``timeout``), the lifted objects' names, control cycles, simulated seconds, mean wall-clock
    milliseconds per control cycle (render + grasper) and, for a dynamic attempt, how far the
    object was moved (metres) and turned (degrees)."""

    success: bool
    outcome: str
    lifted: list[str]
    cycles: int
    sim_s: float
    ms_per_cycle: float
    moved_m: float = math.nan
    turned_deg: float = math.nan
    snapshots: list[Snapshot] = field(default_factory=list, repr=False)
    side_view: np.ndarray | None = field(default=None, repr=False)


def _grasp_pose(command: Command, config: SimConfig) -> np.ndarray:
    """``T_world_ee`` of the final grasp: along the approach axis, ``grasp_depth_m`` below the
    seen surface, the fingertips no lower than ``min_tcp_height_m``."""
    target = command.target
    rotation = command.pregrasp[:3, :3]
    approach = rotation[:, 2]
    goal_z = max(target.position[2] - config.grasp_depth_m, config.min_tcp_height_m)
    along = (target.position[2] - goal_z) / max(-approach[2], 1e-3)
    return make_pose(rotation, target.position + along * approach)


def run_attempt(
    world: GraspWorld,
    grasper: ClosedLoopGrasper,
    rng: np.random.Generator,
    disturbance: Disturbance | None = None,
    record: bool = False,
) -> AttemptResult:
    """One attempt (module docstring) from the start pose; ``record`` keeps the camera frames
    and a side view for pictures."""
    cfg, gripper = world.config, world.gripper
    gripper.teleport(world.start_pose(), gripper.max_opening_m)
    grasper.reset()
    t_start = world.time_s
    steps_per_cycle = max(1, int(round(1.0 / (cfg.control_hz * world.dt))))
    snapshots, wall, command, cycles, seen_any = [], 0.0, None, 0, False
    for cycles in range(1, cfg.max_cycles + 1):
        t0 = time.perf_counter()
        observation = world.observe(rng)
        command = grasper.step(**observation)
        wall += time.perf_counter() - t0
        seen_any |= command.target is not None
        if record:
            snapshots.append(Snapshot(world.time_s - t_start, observation["rgb"], command.grasp))
        settled = disturbance is None or disturbance.completed
        if command.done and settled:
            break
        if not seen_any and cycles >= cfg.give_up_cycles:
            break
        dt = world.dt
        for _ in range(steps_per_cycle):
            gripper.set_target(integrate_pose(gripper.target, command.velocity, dt))
            world.step(disturbance)
    moved, turned = disturbance.measured() if disturbance is not None else (math.nan, math.nan)

    def result(success: bool, outcome: str, lifted: list[str], side: np.ndarray | None = None):
        return AttemptResult(
            success,
            outcome,
            lifted,
            cycles,
            world.time_s - t_start,
            1000 * wall / max(cycles, 1),
            moved,
            turned,
            snapshots,
            side,
        )

    if command is None or command.target is None:
        return result(False, "no grasp", [])
    if not command.done:
        return result(False, "timeout", [])
    grasp_pose = _grasp_pose(command, cfg)
    opening = command.target.opening_m + cfg.opening_margin_m
    gripper.set_opening(min(opening, gripper.max_opening_m))
    world.wait(0.2)
    world.move_to(grasp_pose, cfg.descend_speed)
    world.wait(0.1)
    gripper.set_opening(0.0)
    world.wait(0.6)
    lift = grasp_pose.copy()
    lift[2, 3] += cfg.lift_m
    world.move_to(lift, cfg.descend_speed)
    world.wait(0.5)
    lifted = [
        obj
        for obj in world.objects
        if world.lowest_point(obj) > cfg.success_height_m and gripper.touching(obj.body)
    ]
    side = world.side_view(lift[:3, 3] - [0, 0, 0.1]) if record else None
    return result(bool(lifted), "lifted" if lifted else "missed", [o.name for o in lifted], side)


@dataclass
class TrialResult:
    """One trial of a scenario: objects (names), attempts, objects cleared (lifted), whether
    the trial succeeded (static / dynamic: the one attempt lifted the object; clutter: the
    table was cleared), the attempts' outcomes, control cycles, simulated and wall-clock
    seconds, milliseconds per control cycle and the dynamic move (metres, degrees)."""

    trial: int
    scenario: str
    objects: str
    attempts: int
    cleared: int
    success: bool
    outcomes: str
    cycles: int
    sim_s: float
    wall_s: float
    ms_per_cycle: float
    moved_m: float
    turned_deg: float

    def row(self) -> dict:
        return asdict(self)


def run_trial(
    scenario: str,
    trial: int,
    seed: int,
    config: SimConfig,
    make_grasper: Callable[[CameraIntrinsics, np.random.Generator], ClosedLoopGrasper],
    record: bool = False,
) -> tuple[TrialResult, list[AttemptResult]]:
    """Trial ``trial`` of ``scenario`` (everything drawn from ``(seed, trial)``): a new world,
    a grasper from ``make_grasper(intrinsics, rng)``, then the scenario's attempts."""
    if scenario not in SCENARIOS:
        raise ValueError(f"scenario must be one of {SCENARIOS}; got {scenario!r}")
    rng = np.random.default_rng(np.random.SeedSequence([seed, trial]))
    t0 = time.perf_counter()
    attempts: list[AttemptResult] = []
    with GraspWorld(config) as world:
        n_objects = config.clutter_objects if scenario == "clutter" else 1
        world.build(rng, n_objects)
        names = "+".join(o.name for o in world.objects)
        present = len(world.objects)
        grasper = make_grasper(world.intrinsics, rng)
        budget = 1 if scenario != "clutter" else math.ceil(config.attempts_per_object * present)
        cleared = 0
        while world.objects and len(attempts) < budget:
            disturbance = None
            if scenario == "dynamic":
                disturbance = Disturbance.random(
                    world, world.objects[0], rng, world.time_s + config.disturbance_start_s
                )
            attempt = run_attempt(world, grasper, rng, disturbance, record and not attempts)
            attempts.append(attempt)
            if attempt.success:
                for obj in list(world.objects):
                    if world.lowest_point(obj) > config.success_height_m:
                        world.remove(obj)
                        cleared += 1
            world.gripper.teleport(world.start_pose(), world.gripper.max_opening_m)
            world.wait(0.3)
            world.remove_strays()
            if len(attempts) >= 2 and all(a.outcome == "no grasp" for a in attempts[-2:]):
                break
    first = attempts[0] if attempts else None
    result = TrialResult(
        trial=trial,
        scenario=scenario,
        objects=names,
        attempts=len(attempts),
        cleared=cleared,
        success=present > 0 and cleared == present,
        outcomes=";".join(a.outcome for a in attempts),
        cycles=sum(a.cycles for a in attempts),
        sim_s=sum(a.sim_s for a in attempts),
        wall_s=time.perf_counter() - t0,
        ms_per_cycle=float(np.mean([a.ms_per_cycle for a in attempts])) if attempts else math.nan,
        moved_m=first.moved_m if first else math.nan,
        turned_deg=first.turned_deg if first else math.nan,
    )
    return result, attempts


def success_rate(results: list[TrialResult]) -> float:
    """Objects cleared / attempts over all trials (for static and dynamic: successful trials /
    trials, as each has one attempt)."""
    attempts = sum(r.attempts for r in results)
    return sum(r.cleared for r in results) / attempts if attempts else math.nan


def episode_strip(attempt: AttemptResult, frames: int = 5, height: int = 200) -> np.ndarray:
    """A picture of one recorded attempt: ``frames`` camera images spread over the closed loop
    with the tracked grasp (``pegg.viz.draw_grasps``) and the time, then the side view after
    the lift, side by side (RGB uint8)."""
    if not attempt.snapshots:
        raise ValueError("episode_strip: the attempt was not recorded (run_attempt(record=True))")
    picks = np.unique(np.linspace(0, len(attempt.snapshots) - 1, frames).round().astype(int))
    panels = []
    for i in picks:
        shot = attempt.snapshots[i]
        image = shot.rgb if shot.grasp is None else draw_grasps(shot.rgb, shot.grasp)
        image = cv2.resize(image, (height, height), interpolation=cv2.INTER_NEAREST)
        label = f"t={shot.time_s:.2f}s" + (" lost" if shot.grasp is None else "")
        panels.append(_label(image, label))
    if attempt.side_view is not None:
        side = cv2.resize(attempt.side_view, (height, height), interpolation=cv2.INTER_AREA)
        panels.append(_label(side, f"{attempt.outcome} (side view)"))
    gap = np.full((height, 4, 3), 255, np.uint8)
    strip = [panels[0]]
    for panel in panels[1:]:
        strip += [gap, panel]
    return np.concatenate(strip, axis=1)


def _label(image: np.ndarray, text: str) -> np.ndarray:
    out = image.copy()
    cv2.rectangle(out, (0, 0), (out.shape[1], 18), (0, 0, 0), -1)
    cv2.putText(out, text, (4, 13), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    return out
