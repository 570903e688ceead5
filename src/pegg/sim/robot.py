"""A floating parallel-jaw gripper with an eye-in-hand camera, in pybullet.

Frames (as :mod:`pegg.control.transforms`): the end-effector frame is the grasp frame, origin at
the centre of the fingertips (the tool centre point), ``x`` the closing axis, ``z`` the approach
direction (out of the fingers), ``y = z x x``; looking straight down with yaw 0 it is
``diag(1, -1, -1)`` in the world (table ``z = 0``, ``z`` up). The camera sits at the palm's centre,
``finger_length_m`` behind the fingertips, with the end effector's orientation: its image right
is the closing axis, its optical axis the approach direction. The gripper is drawn transparent
(alpha 0, which the TinyRenderer skips) except for pictures (:meth:`FloatingGripper.visible`):
the camera sits on the palm, and the TinyRenderer does not clip triangles that cross the camera
plane (rendering them can take forever); the open fingers would be outside its view anyway.

The gripper is one multibody: a palm box and two box fingers on prismatic joints along ``x``,
sized after the labeller's :class:`pegg.gripper.Gripper` (opening range, jaw size, finger
thickness). A fixed constraint holds the palm at a target pose with a force limit; moving the
target each physics step gives velocity control of the base.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import pybullet as p

from pegg.control.transforms import (
    invert_pose,
    make_pose,
    matrix_to_quaternion,
    quaternion_to_matrix,
)
from pegg.gripper import Gripper
from pegg.world import RENDERER_AXIS_SHIFT, Light, RenderCamera, RenderedFrame, render

__all__ = ["EYE_LIGHT", "GL_FROM_CV", "EyeInHandCamera", "FloatingGripper"]

GL_FROM_CV = np.diag([1.0, -1.0, -1.0, 1.0])
"""The OpenGL camera frame (``y`` up, looking along ``-z``) from the computer-vision one."""

EYE_LIGHT = Light(direction=(0.4, 0.3, 1.0), ambient=0.6, diffuse=0.5, specular=0.1)
"""The fixed light of the eye-in-hand camera's images."""

_FINGER_FRICTION = 1.0
_PALM_RGBA = (0.3, 0.3, 0.35)
_FINGER_RGBA = (0.85, 0.5, 0.1)


class EyeInHandCamera:
    """A pinhole camera rigidly attached to the end effector at ``T_ee_camera``.

    ``camera`` gives the image size, field of view and near/far planes (its top-down pose is not
    used). Renders with pybullet's CPU TinyRenderer under :data:`EYE_LIGHT`; ``intrinsics`` are
    those of the rendered images (principal point shifted by
    :data:`pegg.world.RENDERER_AXIS_SHIFT`).
    """

    def __init__(self, camera: RenderCamera, T_ee_camera: np.ndarray) -> None:
        self.camera = camera
        self.T_ee_camera = np.asarray(T_ee_camera, dtype=np.float64)
        self.intrinsics = camera.pinhole.shifted(*RENDERER_AXIS_SHIFT)

    def pose(self, T_world_ee: np.ndarray) -> np.ndarray:
        """``T_world_camera`` for the end-effector pose ``T_world_ee``."""
        return np.asarray(T_world_ee, dtype=np.float64) @ self.T_ee_camera

    def render(self, client: int, T_world_camera: np.ndarray) -> RenderedFrame:
        """Render the scene of pybullet client ``client`` seen from ``T_world_camera`` (camera
        frame x right, y down, z forward)."""
        view = invert_pose(np.asarray(T_world_camera, dtype=np.float64) @ GL_FROM_CV)
        column_major = view.T.reshape(-1).tolist()  # as OpenGL
        return render(client, self.camera, column_major, EYE_LIGHT)


class FloatingGripper:
    """The floating gripper of the module docstring in pybullet client ``client``.

    Args:
        client: pybullet physics client id.
        pose: initial ``T_world_ee`` ``4x4``.
        spec: gripper dimensions (opening range, jaw size ``jaw_m``, finger thickness
            ``finger_m``), metres.
        finger_length_m: finger length along the approach axis.
        grip_force: force of each finger motor (newtons).
        max_force: force limit of the base constraint (newtons).
    """

    palm_thickness_m = 0.02
    finger_speed = 0.1  # m/s, each finger

    def __init__(
        self,
        client: int,
        pose: np.ndarray,
        spec: Gripper | None = None,
        finger_length_m: float = 0.05,
        grip_force: float = 25.0,
        max_force: float = 300.0,
    ) -> None:
        self.client = client
        self.spec = spec or Gripper()
        self.finger_length_m = float(finger_length_m)
        self.grip_force = float(grip_force)
        self.max_force = float(max_force)
        self.body = self._build(pose)
        position, orientation = self._pose_args(pose)
        self.constraint = p.createConstraint(
            self.body,
            -1,
            -1,
            -1,
            p.JOINT_FIXED,
            [0, 0, 0],
            [0, 0, 0],
            position,
            childFrameOrientation=orientation,
            physicsClientId=client,
        )
        self.target = np.asarray(pose, dtype=np.float64).copy()
        self.set_target(self.target)
        self.teleport(pose, self.full_opening_m)

    @property
    def full_opening_m(self) -> float:
        """How far the fingers open (metres): :attr:`pegg.gripper.Gripper.full_opening_m`."""
        return self.spec.full_opening_m

    @staticmethod
    def _pose_args(pose: np.ndarray) -> tuple[list[float], list[float]]:
        pose = np.asarray(pose, dtype=np.float64)
        return pose[:3, 3].tolist(), matrix_to_quaternion(pose[:3, :3]).tolist()

    def _build(self, pose: np.ndarray) -> int:
        c, spec, length = self.client, self.spec, self.finger_length_m
        half_palm = [self.full_opening_m / 2 + spec.finger_m, spec.jaw_m, self.palm_thickness_m / 2]
        palm_at = [0.0, 0.0, -(length + self.palm_thickness_m / 2)]
        half_finger = [spec.finger_m / 2, spec.jaw_m / 2, length / 2]
        palm_col = p.createCollisionShape(
            p.GEOM_BOX, halfExtents=half_palm, collisionFramePosition=palm_at, physicsClientId=c
        )
        palm_vis = p.createVisualShape(
            p.GEOM_BOX,
            halfExtents=half_palm,
            visualFramePosition=palm_at,
            rgbaColor=[*_PALM_RGBA, 0],
            physicsClientId=c,
        )
        finger_col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half_finger, physicsClientId=c)
        finger_vis = p.createVisualShape(
            p.GEOM_BOX, halfExtents=half_finger, rgbaColor=[*_FINGER_RGBA, 0], physicsClientId=c
        )
        position, orientation = self._pose_args(pose)
        body = p.createMultiBody(
            baseMass=0.3,
            baseCollisionShapeIndex=palm_col,
            baseVisualShapeIndex=palm_vis,
            basePosition=position,
            baseOrientation=orientation,
            linkMasses=[0.05, 0.05],
            linkCollisionShapeIndices=[finger_col, finger_col],
            linkVisualShapeIndices=[finger_vis, finger_vis],
            linkPositions=[[0.0, 0.0, -length / 2]] * 2,
            linkOrientations=[[0, 0, 0, 1]] * 2,
            linkInertialFramePositions=[[0, 0, 0]] * 2,
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * 2,
            linkParentIndices=[0, 0],
            linkJointTypes=[p.JOINT_PRISMATIC] * 2,
            linkJointAxis=[[1, 0, 0], [-1, 0, 0]],  # joint value: finger centre off the middle
            physicsClientId=c,
        )
        for link in (-1, 0, 1):
            p.changeDynamics(
                body,
                link,
                lateralFriction=_FINGER_FRICTION,
                spinningFriction=0.01,
                physicsClientId=c,
            )
        return body

    @contextmanager
    def visible(self) -> Iterator[None]:
        """Draw the gripper (opaque) within this context, e.g. for a side view."""
        self._set_alpha(1.0)
        try:
            yield
        finally:
            self._set_alpha(0.0)

    def _set_alpha(self, alpha: float) -> None:
        for link, rgb in ((-1, _PALM_RGBA), (0, _FINGER_RGBA), (1, _FINGER_RGBA)):
            p.changeVisualShape(
                self.body, link, rgbaColor=[*rgb, alpha], physicsClientId=self.client
            )

    # --- the base --------------------------------------------------------------------------------

    def pose(self) -> np.ndarray:
        """Measured ``T_world_ee`` ``4x4``."""
        position, orientation = p.getBasePositionAndOrientation(
            self.body, physicsClientId=self.client
        )
        return make_pose(quaternion_to_matrix(orientation), position)

    def set_target(self, pose: np.ndarray) -> None:
        """Pose ``T_world_ee`` the base constraint pulls towards."""
        self.target = np.asarray(pose, dtype=np.float64).copy()
        position, orientation = self._pose_args(self.target)
        p.changeConstraint(
            self.constraint,
            jointChildPivot=position,
            jointChildFrameOrientation=orientation,
            maxForce=self.max_force,
            physicsClientId=self.client,
        )

    def teleport(self, pose: np.ndarray, opening_m: float) -> None:
        """Put the gripper at ``pose``, at rest, fingers at ``opening_m`` (metres)."""
        position, orientation = self._pose_args(pose)
        p.resetBasePositionAndOrientation(
            self.body, position, orientation, physicsClientId=self.client
        )
        p.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)
        for joint in (0, 1):
            p.resetJointState(
                self.body, joint, self._joint_value(opening_m), physicsClientId=self.client
            )
        self.set_target(pose)
        self.set_opening(opening_m)

    # --- the fingers -----------------------------------------------------------------------------

    def _joint_value(self, opening_m: float) -> float:
        opening = float(np.clip(opening_m, 0.0, self.full_opening_m))
        return opening / 2 + self.spec.finger_m / 2

    def set_opening(self, opening_m: float) -> None:
        """Drive the fingers to an opening (metres between the inner faces; 0 = closed)."""
        for joint in (0, 1):
            p.setJointMotorControl2(
                self.body,
                joint,
                p.POSITION_CONTROL,
                targetPosition=self._joint_value(opening_m),
                force=self.grip_force,
                maxVelocity=self.finger_speed,
                physicsClientId=self.client,
            )

    def opening(self) -> float:
        """Measured opening between the fingers' inner faces (metres)."""
        values = [p.getJointState(self.body, j, physicsClientId=self.client)[0] for j in (0, 1)]
        return float(sum(values) - self.spec.finger_m)

    def touching(self, body: int) -> bool:
        """Whether both fingers are in contact with ``body``."""
        return all(
            p.getContactPoints(self.body, body, linkIndexA=link, physicsClientId=self.client)
            for link in (0, 1)
        )
