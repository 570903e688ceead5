"""Grasp poses, graspnetAPI arrays and PoseStamped-shaped dicts (pegg.outputs)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pegg.camera import PinholeCamera
from pegg.control.transforms import grasp_rotation, make_pose, quaternion_to_matrix, rotation_x
from pegg.outputs import (
    grasp_poses,
    graspnet_array,
    pose_messages,
    save_graspnet,
    to_frame,
)

CAMERA = PinholeCamera(640, 480, 600.0, 600.0, 319.5, 239.5)


def record(theta: float, x=0.01, y=-0.02, z=0.5, rank=1) -> dict:
    return {
        "rank": rank,
        "angle_rad": theta,
        "x_m": x,
        "y_m": y,
        "z_m": z,
        "quality": 0.8,
        "opening_m": 0.05,
        "jaw_m": 0.025,
    }


@pytest.mark.parametrize("theta", [0.0, 0.4, -1.2, math.pi / 2 - 1e-3])
def test_an_optical_axis_approach_is_the_controllers_grasp_frame(theta):
    (pose,) = grasp_poses([record(theta)], CAMERA)
    assert pose[:3, :3] == pytest.approx(grasp_rotation(theta, np.eye(3)), abs=1e-12)
    assert pose[:3, 3] == pytest.approx([0.01, -0.02, 0.5])


def test_a_grasp_at_30_degrees_closes_up_and_right_on_screen():
    (pose,) = grasp_poses([record(math.radians(30))], CAMERA)
    closing = pose[:3, 0]
    # on screen: right (+x) and up (-y, rows grow downward)
    assert closing == pytest.approx([math.cos(math.radians(30)), -0.5, 0.0])
    assert pose[:3, 2] == pytest.approx([0.0, 0.0, 1.0])


def test_unequal_focal_lengths_tilt_the_closing_axis_as_the_pixels_do():
    camera = PinholeCamera(640, 480, 600.0, 300.0, 319.5, 239.5)
    (pose,) = grasp_poses([record(math.pi / 4)], camera)
    # one pixel right and one up covers twice as much in y as in x
    assert pose[:3, 0] == pytest.approx(np.array([1.0, -2.0, 0.0]) / math.sqrt(5))


def test_a_table_normal_approach_keeps_a_right_handed_frame_with_the_closing_axis_on_the_table():
    normal = rotation_x(0.3) @ np.array([0.0, 0.0, 1.0])
    (pose,) = grasp_poses([record(0.7)], CAMERA, normal)
    rotation = pose[:3, :3]
    assert rotation[:, 2] == pytest.approx(normal)
    assert rotation.T @ rotation == pytest.approx(np.eye(3), abs=1e-12)
    assert np.linalg.det(rotation) == pytest.approx(1.0)
    assert float(rotation[:, 0] @ normal) == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ValueError, match="grasp_poses: approach .* away from the camera"):
        grasp_poses([record(0.7)], CAMERA, -normal)


def test_graspnet_rows_hold_score_width_height_depth_rotation_translation_and_id(tmp_path):
    records = [record(0.2), record(-0.5, 0.1, 0.05, 0.6, rank=2)]
    poses = grasp_poses(records, CAMERA)
    array = graspnet_array(records, poses)
    assert array.shape == (2, 17) and array.dtype == np.float32
    assert array[0, :4] == pytest.approx([0.8, 0.05, 0.025, 0.02])
    rotation = array[1, 4:13].reshape(3, 3)
    # graspnetAPI's rotation columns: approach (our z), closing (our x), then our y
    assert rotation[:, 0] == pytest.approx(poses[1][:3, 2], abs=1e-6)
    assert rotation[:, 1] == pytest.approx(poses[1][:3, 0], abs=1e-6)
    assert np.linalg.det(rotation) == pytest.approx(1.0, abs=1e-5)
    assert array[1, 13:16] == pytest.approx([0.1, 0.05, 0.6])
    assert array[:, 16].tolist() == [-1.0, -1.0]
    save_graspnet(tmp_path / "g.npy", array)
    assert np.array_equal(np.load(tmp_path / "g.npy"), array)


def test_pose_messages_carry_the_stamp_frame_and_a_quaternion_of_the_rotation():
    records = [record(0.9)]
    poses = grasp_poses(records, CAMERA)
    (message,) = pose_messages(records, poses, "camera_color_optical_frame", 12 * 10**9 + 345)
    assert message["header"] == {
        "frame_id": "camera_color_optical_frame",
        "stamp": {"sec": 12, "nanosec": 345},
    }
    q = [message["pose"]["orientation"][a] for a in "xyzw"]
    assert quaternion_to_matrix(q) == pytest.approx(poses[0][:3, :3], abs=1e-12)
    assert [message["pose"]["position"][a] for a in "xyz"] == pytest.approx([0.01, -0.02, 0.5])
    assert (message["rank"], message["opening_m"]) == (1, 0.05)


def test_a_known_base_transform_maps_a_known_grasp_exactly():
    (pose,) = grasp_poses([record(0.0, 0.0, 0.0, 0.5)], CAMERA)
    # a camera 0.8 m above the base origin looking straight down, image right = base +x
    base_camera = make_pose(np.diag([1.0, -1.0, -1.0]), [0.3, 0.0, 0.8])
    (in_base,) = to_frame(pose[None], base_camera)
    assert in_base[:3, 3] == pytest.approx([0.3, 0.0, 0.3])
    assert in_base[:3, 2] == pytest.approx([0.0, 0.0, -1.0])  # approach: straight down
    assert in_base[:3, 0] == pytest.approx([1.0, 0.0, 0.0])  # closing along base x
    with pytest.raises(ValueError, match="4x4 rigid transform"):
        to_frame(pose[None], np.eye(3))
