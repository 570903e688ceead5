"""Specification of ``pegg.control``: camera transforms, grasp tracking, PBVS and the grasper."""

import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import torch

from pegg.camera import PinholeCamera
from pegg.control import (
    ClosedLoopGrasper,
    GraspTracker,
    InputCrop,
    PBVSController,
    camera_to_world,
    image_grasp_to_world,
    integrate_pose,
    pose_error,
)
from pegg.control.grasper import STAGES
from pegg.control.pbvs import to_end_effector_frame
from pegg.control.transforms import (
    TOP_DOWN,
    axis_angle_to_matrix,
    make_pose,
    matrix_to_axis_angle,
    matrix_to_quaternion,
    nearest_grasp_rotation,
    quaternion_to_matrix,
    robust_depth,
    rotation_x,
    rotation_z,
    world_to_pixel,
)
from pegg.geometry import Grasps

K = PinholeCamera(100, 80, fx=500.0, fy=500.0, cx=49.5, cy=39.5)


def one_grasp(row, col, theta, opening=40.0, jaw=20.0, quality=0.9) -> Grasps:
    return Grasps(
        np.array([[row, col]], float),
        np.array([theta]),
        np.array([opening]),
        np.array([jaw]),
        np.array([quality]),
    )


def top_down(x=0.0, y=0.0, height=0.5, yaw=0.0) -> np.ndarray:
    return make_pose(rotation_z(yaw) @ TOP_DOWN, [x, y, height])


# --- camera and world ----------------------------------------------------------------------------


def test_top_down_camera_maps_image_right_to_world_x_and_image_up_to_world_y():
    pose = top_down(x=0.1, y=0.2, height=0.5)
    assert np.allclose(camera_to_world([0.0, 0.0, 0.5], pose), [0.1, 0.2, 0.0])
    assert np.allclose(camera_to_world([0.05, 0.0, 0.5], pose), [0.15, 0.2, 0.0])
    assert np.allclose(camera_to_world([0.0, 0.05, 0.5], pose), [0.1, 0.15, 0.0])  # rows down


def test_world_to_pixel_inverts_back_projection():
    pose = make_pose(rotation_x(0.2) @ top_down(yaw=0.7)[:3, :3], [0.1, -0.05, 0.6])
    world = camera_to_world(K.back_project(12.0, 70.0, 0.55), pose)
    pixel, z = world_to_pixel(world, K, pose)
    assert np.allclose(pixel, [12.0, 70.0]) and z == pytest.approx(0.55)


def test_robust_depth_is_the_window_median_ignoring_holes():
    depth = np.full((9, 9), 0.5, np.float32)
    depth[4, 4] = 0.0  # hole at the centre
    depth[3, 3:6] = [0.2, np.nan, 0.2]
    assert robust_depth(depth, 4, 4, radius=1) == pytest.approx(0.5)
    assert math.isnan(robust_depth(np.zeros((5, 5)), 2, 2))


# --- image grasps in the world ------------------------------------------------------------------


def test_grasp_lengths_become_metres_through_the_centre_depth():
    depth = np.full((80, 100), 0.5, np.float32)
    grasp = image_grasp_to_world(one_grasp(39.5, 49.5, 0.0, 100.0, 50.0), depth, K, top_down())
    assert grasp.opening_m == pytest.approx(100 * 0.5 / 500)  # 0.1 m
    assert grasp.jaw_m == pytest.approx(0.05)
    assert np.allclose(grasp.position, [0.0, 0.0, 0.0]) and grasp.quality == pytest.approx(0.9)


@pytest.mark.parametrize(
    ("theta_deg", "camera_yaw_deg", "yaw_deg"),
    [(0, 0, 0), (45, 0, 45), (89, 0, 89), (-89, 0, -89), (20, 30, 50), (80, 30, -70)],
)
def test_image_angle_is_world_yaw_for_a_top_down_camera(theta_deg, camera_yaw_deg, yaw_deg):
    depth = np.full((80, 100), 0.5, np.float32)
    pose = top_down(yaw=math.radians(camera_yaw_deg))
    grasp = image_grasp_to_world(one_grasp(40, 50, math.radians(theta_deg)), depth, K, pose)
    assert math.degrees(grasp.yaw) == pytest.approx(yaw_deg)


def test_a_grasp_at_45_degrees_closes_along_world_plus_x_plus_y_and_approaches_down():
    depth = np.full((80, 100), 0.5, np.float32)
    grasp = image_grasp_to_world(one_grasp(40, 50, math.pi / 4), depth, K, top_down())
    s = math.sqrt(0.5)
    assert np.allclose(grasp.rotation[:, 0], [s, s, 0.0])
    assert np.allclose(grasp.rotation[:, 2], [0.0, 0.0, -1.0])
    assert np.linalg.det(grasp.rotation) == pytest.approx(1.0)


def test_angles_pi_apart_give_the_same_world_yaw():
    depth = np.full((80, 100), 0.5, np.float32)
    a = image_grasp_to_world(one_grasp(40, 50, math.radians(60)), depth, K, top_down())
    b = image_grasp_to_world(one_grasp(40, 50, math.radians(-120)), depth, K, top_down())
    assert a.yaw == pytest.approx(b.yaw)


def test_the_world_closing_axis_joins_the_rectangle_jaws():
    """Corner 0 -> 1 of the image rectangle (pegg.geometry) is the world closing axis."""
    depth = np.full((80, 100), 0.5, np.float32)
    pose = top_down(x=0.02, yaw=0.4)
    image = one_grasp(40, 50, math.radians(30), opening=60.0)
    grasp = image_grasp_to_world(image, depth, K, pose)
    corners = image.rectangles()[0]
    axis_mid = [(corners[0] + corners[3]) / 2, (corners[1] + corners[2]) / 2]  # jaw midpoints
    ends = [camera_to_world(K.back_project(r, c, 0.5), pose) for r, c in axis_mid]
    assert np.allclose(ends[1] - ends[0], grasp.opening_m * grasp.rotation[:, 0])


def test_a_grasp_on_holes_only_has_no_world_pose():
    depth = np.zeros((80, 100), np.float32)
    assert image_grasp_to_world(one_grasp(40, 50, 0.0), depth, K, top_down()) is None


# --- poses ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("angle", [0.0, 1e-8, 0.3, math.pi / 2, math.pi - 1e-4])
def test_axis_angle_round_trips(angle):
    rotvec = angle * np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
    assert np.allclose(matrix_to_axis_angle(axis_angle_to_matrix(rotvec)), rotvec, atol=1e-7)


def test_axis_angle_of_a_half_turn_has_angle_pi_about_the_axis():
    axis = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
    rotvec = matrix_to_axis_angle(axis_angle_to_matrix(math.pi * axis))
    assert np.linalg.norm(rotvec) == pytest.approx(math.pi)
    assert abs(np.dot(rotvec, axis)) == pytest.approx(math.pi)  # +axis or -axis: the same turn


def test_quaternions_round_trip_in_pybullet_order():
    rotation = axis_angle_to_matrix([0.3, -1.2, 2.0])
    assert np.allclose(quaternion_to_matrix(matrix_to_quaternion(rotation)), rotation)
    half = math.sqrt(0.5)
    assert np.allclose(matrix_to_quaternion(rotation_z(math.pi / 2)), [0, 0, half, half])


def test_pose_error_is_the_world_translation_and_rotation_to_the_target():
    current = top_down()
    target = make_pose(rotation_z(math.pi / 2) @ current[:3, :3], [0.1, 0.0, 0.5])
    translation, rotation = pose_error(current, target)
    assert np.allclose(translation, [0.1, 0.0, 0.0])
    assert np.allclose(rotation, [0.0, 0.0, math.pi / 2])


def test_nearest_grasp_rotation_picks_the_symmetric_twin_closer_to_the_reference():
    grasp = rotation_z(math.radians(170)) @ TOP_DOWN
    chosen = nearest_grasp_rotation(grasp, TOP_DOWN)
    assert np.allclose(chosen, rotation_z(math.radians(-10)) @ TOP_DOWN)


# --- tracking ------------------------------------------------------------------------------------


def bumps(shape, peaks) -> torch.Tensor:
    """Quality map (H, W) with Gaussian bumps ``(row, col, height)`` of sigma 3 px."""
    rows, cols = torch.meshgrid(torch.arange(shape[0]), torch.arange(shape[1]), indexing="ij")
    q = torch.zeros(shape)
    for r, c, h in peaks:
        q = torch.maximum(q, h * torch.exp(-((rows - r) ** 2 + (cols - c) ** 2) / 18.0))
    return q


def track(tracker, peaks, shape=(100, 100)):
    q = bumps(shape, peaks)
    return tracker.update(q, torch.zeros(shape), torch.full(shape, 30.0))


def centre(result) -> list[float]:
    return result.grasp.centres[0].tolist()


def test_tracker_starts_on_the_global_maximum():
    result = track(GraspTracker(), [(30, 30, 0.6), (60, 70, 0.9)])
    assert centre(result) == [60.0, 70.0] and not result.lost


def test_tracker_keeps_the_nearest_of_two_equal_peaks():
    tracker = GraspTracker()
    assert centre(track(tracker, [(30, 30, 0.8), (30, 70, 0.8)])) == [30.0, 30.0]  # row-major tie
    assert centre(track(tracker, [(31, 32, 0.8), (30, 70, 0.95)])) == [31.0, 32.0]


def test_tracker_switches_when_the_tracked_peak_vanishes():
    tracker = GraspTracker()
    track(tracker, [(30, 30, 0.8), (30, 70, 0.8)])
    assert centre(track(tracker, [(30, 70, 0.8)])) == [30.0, 70.0]


def test_tracker_keeps_the_last_grasp_on_a_frame_without_peaks():
    tracker = GraspTracker()
    track(tracker, [(50, 50, 0.8)])
    result = track(tracker, [])
    assert result.lost and result.index == -1 and centre(result) == [50.0, 50.0]
    assert len(result.candidates) == 0


def test_tracker_before_any_grasp_reports_lost_without_a_grasp():
    result = track(GraspTracker(), [(50, 50, 0.1)])  # below the 0.2 threshold
    assert result.lost and result.grasp is None


def test_tracker_reset_returns_to_the_global_maximum():
    tracker = GraspTracker()
    track(tracker, [(30, 30, 0.8), (30, 70, 0.7)])
    tracker.reset()
    assert centre(track(tracker, [(30, 30, 0.7), (30, 70, 0.8)])) == [30.0, 70.0]


def test_tracker_keeps_a_grasp_whose_neighbour_14_px_away_grows_higher():
    tracker = GraspTracker()
    first = track(tracker, [(50, 43, 0.9), (50, 57, 0.8)])
    assert np.allclose(first.grasp.centres, [[50, 43]])
    later = track(tracker, [(50, 43, 0.8), (50, 57, 0.9)])  # the heights trade places
    assert np.allclose(later.grasp.centres, [[50, 43]]) and not later.lost
    # with the metric's 20 px spacing the lower peak is suppressed and the tracker jumps
    wide = GraspTracker(min_distance=20)
    track(wide, [(50, 43, 0.9), (50, 57, 0.8)])
    assert np.allclose(track(wide, [(50, 43, 0.8), (50, 57, 0.9)]).grasp.centres, [[50, 57]])


def test_tracker_stays_near_a_given_reference_point():
    tracker = GraspTracker()
    track(tracker, [(30, 30, 0.8)])
    q = bumps((100, 100), [(30, 30, 0.8), (70, 70, 0.8)])
    result = tracker.update(q, torch.zeros(100, 100), torch.zeros(100, 100), reference=(65, 60))
    assert centre(result) == [70.0, 70.0]


# --- PBVS ---------------------------------------------------------------------------------------


def test_pbvs_converges_on_an_integrator():
    controller = PBVSController(gain_translation=2.0, gain_rotation=2.0)
    target = make_pose(rotation_z(math.radians(60)) @ TOP_DOWN, [0.1, -0.05, 0.2])
    pose = top_down(height=0.45)
    steps = 0
    while not controller.reached(pose, target):
        pose = integrate_pose(pose, controller.command(pose, target), dt=0.05)
        steps += 1
        assert steps < 80, "PBVS did not converge within 80 cycles of 50 ms"
    assert steps > 10  # it took real motion, not one jump
    translation, rotation = pose_error(pose, target)
    assert np.linalg.norm(translation) <= 0.005 and np.linalg.norm(rotation) <= math.radians(3)


def test_pbvs_saturates_speeds_and_keeps_the_direction():
    controller = PBVSController(max_linear=0.25, max_angular=1.0)
    target = make_pose(rotation_z(2.0) @ TOP_DOWN, [0.3, 0.4, 0.5])
    command = controller.command(top_down(height=0.5), target)
    assert np.allclose(command[:3], [0.15, 0.2, 0.0])  # 0.25 m/s towards (0.3, 0.4, 0)
    assert np.allclose(command[3:], [0.0, 0.0, 1.0])


def test_pbvs_is_proportional_below_saturation():
    controller = PBVSController(gain_translation=2.0, gain_rotation=3.0)
    target = make_pose(rotation_z(0.1) @ TOP_DOWN, [0.01, 0.0, 0.5])
    assert np.allclose(controller.command(top_down(), target), [0.02, 0, 0, 0, 0, 0.3])


def test_end_effector_frame_command_of_a_top_down_gripper():
    # world +x is end-effector +x, world +z (up) is end-effector -z (the approach is down)
    command = to_end_effector_frame(np.array([0.1, 0.0, 0.2, 0.0, 0.0, 0.5]), top_down())
    assert np.allclose(command, [0.1, 0.0, -0.2, 0.0, 0.0, -0.5])


def test_pbvs_rejects_non_positive_settings():
    with pytest.raises(ValueError, match="max_linear=0"):
        PBVSController(max_linear=0)


# --- the grasper ---------------------------------------------------------------------------------


class StubNetwork:
    """Raw maps with one quality bump at input pixel ``peak``, angle ``theta``, width px."""

    def __init__(self, peak, theta, width_px):
        self.peak, self.theta, self.width_px = peak, theta, width_px

    def __call__(self, x, observation, crop):
        size = x.shape[-1]
        q = bumps((size, size), [(*self.peak, 1.0)])[None, None]
        full = torch.ones_like(q)
        cos, sin = math.cos(2 * self.theta) * full, math.sin(2 * self.theta) * full
        return q, cos, sin, full * self.width_px / 150


def test_input_crop_takes_the_centred_square_and_maps_grasps_back():
    crop = InputCrop.centred((80, 120), 40)
    assert (crop.top, crop.left, crop.side, crop.factor) == (0, 20, 80, 0.5)
    assert crop.image(np.zeros((80, 120, 3), np.uint8)).shape == (40, 40, 3)
    back = crop.grasps_to_camera(one_grasp(10, 15, 0.3, opening=20.0, jaw=10.0))
    assert np.allclose(back.centres, [[20, 50]]) and np.allclose(back.openings, [40])
    assert np.allclose(back.angles, [0.3]) and crop.point_to_input(20, 50) == (10, 15)


def test_grasper_step_targets_the_world_position_of_the_detected_grasp():
    intrinsics = PinholeCamera.from_fov(96, 96, 40.0)
    theta = math.radians(30)
    grasper = ClosedLoopGrasper(
        StubNetwork((24, 40), theta, 30.0), "d", 64, intrinsics, pipeline="crop"
    )
    depth = np.full((96, 96), 0.5, np.float32)
    camera = top_down(height=0.5)
    ee = make_pose(TOP_DOWN, [0.0, 0.0, 0.45])
    command = grasper.step(None, depth, camera, ee)
    # input (24, 40) at 64 px is camera pixel (36, 60) at 96 px, 0.5 m below the camera
    expected = camera_to_world(intrinsics.back_project(36.0, 60.0, 0.5), camera)
    assert np.allclose(command.target.position, expected, atol=1e-6)
    assert expected[0] > 0 and expected[1] > 0  # right of and above the image centre
    assert command.target.yaw == pytest.approx(theta, abs=1e-5)
    assert command.target.opening_m == pytest.approx(45.0 * 0.5 / intrinsics.fx, rel=1e-4)
    assert np.allclose(command.pregrasp[:3, 3], expected + [0.0, 0.0, grasper.approach_m])
    assert np.dot(command.velocity[:2], expected[:2]) > 0 and not command.done
    assert set(command.timings) == set(STAGES) and min(command.timings.values()) >= 0


def test_grasper_keeps_its_target_on_a_frame_without_grasps_and_stops_when_reached():
    intrinsics = PinholeCamera.from_fov(64, 64, 40.0)
    grasper = ClosedLoopGrasper(
        StubNetwork((32, 32), 0.0, 20.0), "d", 64, intrinsics, pipeline="crop"
    )
    depth = np.full((64, 64), 0.5, np.float32)
    camera = top_down(height=0.5)
    first = grasper.step(None, depth, camera, camera)
    grasper.predictor = lambda x, observation, crop: [torch.zeros(1, 1, 64, 64)] * 4
    lost = grasper.step(None, depth, camera, camera)
    assert lost.lost and lost.grasp is None and lost.target is first.target
    done = grasper.step(None, depth, camera, first.pregrasp)
    assert done.done and np.allclose(done.velocity, 0.0)


def test_a_committed_target_ignores_jitter_but_follows_a_moved_object():
    intrinsics = PinholeCamera.from_fov(64, 64, 40.0)
    network = StubNetwork((32, 32), 0.0, 20.0)
    grasper = ClosedLoopGrasper(network, "d", 64, intrinsics, smoothing=0.0, pipeline="crop")
    depth = np.full((64, 64), 0.5, np.float32)
    camera = top_down(height=0.5)
    far = grasper.step(None, depth, camera, camera)  # the camera 0.2 m above the pre-grasp
    assert not grasper.committed
    network.peak, network.theta = (33, 33), math.radians(8)  # jitter: 1 px, 8 degrees
    moved = grasper.step(None, depth, camera, camera)  # not committed: the target follows
    assert not np.allclose(moved.target.position, far.target.position)
    assert moved.target.yaw == pytest.approx(math.radians(8), abs=1e-5)
    near = make_pose(TOP_DOWN, moved.pregrasp[:3, 3] + [0.02, 0.0, 0.0])  # 2 cm from it
    committed = grasper.step(None, depth, camera, near).target
    assert grasper.committed
    network.peak, network.theta = (32, 32), 0.0  # jitter back: ignored once committed
    held = grasper.step(None, depth, camera, near)
    assert held.target is committed and not held.lost
    assert held.target.yaw == pytest.approx(math.radians(8), abs=1e-5)
    assert held.done is False and np.linalg.norm(held.velocity[:3]) > 0  # PBVS goes on to it
    network.peak = (32, 42)  # the object moved 10 px (about 6 cm): the target follows
    followed = grasper.step(None, depth, camera, near)
    assert followed.target.position[0] > moved.target.position[0] + 0.04
    assert grasper.committed is False
    grasper.reset()
    assert grasper.committed is False and grasper.target is None
    with pytest.raises(ValueError, match="commit_m must be >= 0"):
        ClosedLoopGrasper(network, "d", 64, intrinsics, commit_m=-1.0, pipeline="crop")


def test_commit_zero_never_commits():
    intrinsics = PinholeCamera.from_fov(64, 64, 40.0)
    grasper = ClosedLoopGrasper(
        StubNetwork((32, 32), 0.0, 20.0), "d", 64, intrinsics, commit_m=0, pipeline="crop"
    )
    depth = np.full((64, 64), 0.5, np.float32)
    camera = top_down(height=0.5)
    first = grasper.step(None, depth, camera, camera)
    grasper.step(None, depth, camera, first.pregrasp)
    assert not grasper.committed


# --- dependencies --------------------------------------------------------------------------------


def test_pegg_control_imports_without_pybullet_the_generator_or_the_simulator():
    script = textwrap.dedent(
        """
        import importlib.abc
        import sys

        class NoPybullet(importlib.abc.MetaPathFinder):
            def find_spec(self, name, path=None, target=None):
                if name.startswith("pybullet"):
                    raise ImportError(f"{name} is not installed on this robot")
                return None

        sys.meta_path.insert(0, NoPybullet())
        import pegg.control.grasper, pegg.control.pbvs, pegg.control.tracking
        import pegg.control.transforms

        later = ("pybullet", "pegg.data.synthetic", "pegg.world", "pegg.sim", "pegg.training")
        print("loaded:", sorted(name for name in sys.modules if name.startswith(later)))
        """
    )
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120, check=False
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "loaded: []"


def test_from_checkpoint_runs_the_saved_network_at_its_modality_and_input_size(tmp_path):
    import lightning

    from pegg.training.module import GraspModule

    module = GraspModule({"name": "ggcnn"}, modality="d", input_size=64)
    path = tmp_path / "net.ckpt"
    torch.save(
        {
            "state_dict": module.state_dict(),
            "hyper_parameters": dict(module.hparams),
            "pytorch-lightning_version": lightning.__version__,
        },
        path,
    )
    camera = PinholeCamera.from_fov(96, 96, 40.0)
    grasper = ClosedLoopGrasper.from_checkpoint(path, camera, pipeline="crop")
    assert (grasper.modality, grasper.input_size) == ("d", 64)
    x = torch.randn(1, 1, 64, 64)
    with torch.inference_mode():
        expected = module.eval()(x)
    maps = grasper.predictor.maps(x)
    assert all(torch.equal(a, b) for a, b in zip(maps, expected, strict=True))


def test_grasper_takes_modality_and_input_size_from_its_predictor():
    from pegg.inference import GraspPredictor
    from pegg.models import build_model

    intrinsics = PinholeCamera.from_fov(96, 96, 40.0)
    predictor = GraspPredictor(build_model("ggcnn", in_channels=1), input_size=48)
    grasper = ClosedLoopGrasper(predictor, intrinsics=intrinsics, pipeline="crop")
    assert (grasper.modality, grasper.input_size) == ("d", 48)
    command = grasper.step(None, np.full((96, 96), 0.5, np.float32), top_down(), top_down())
    assert set(command.timings) == set(STAGES)
    with pytest.raises(ValueError, match="input_size=64 but the network takes 48"):
        ClosedLoopGrasper(predictor, "d", 64, intrinsics, pipeline="crop")
    with pytest.raises(ValueError, match="give the camera's intrinsics="):
        ClosedLoopGrasper(predictor)
