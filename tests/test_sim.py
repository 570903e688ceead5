"""Specification of ``pegg.sim``: the gripper, its camera, the oracle and closed-loop episodes."""

import math

import numpy as np
import pybullet as p
import pytest
import torch

from pegg.camera import PinholeCamera
from pegg.cli.sim import main
from pegg.control import ClosedLoopGrasper, GraspTracker, InputCrop, Observation
from pegg.control.transforms import TOP_DOWN, make_pose, rotation_x, rotation_z, world_to_pixel
from pegg.encoding import postprocess
from pegg.geometry import angle_difference
from pegg.sim import (
    Disturbance,
    EyeInHandCamera,
    FloatingGripper,
    GraspWorld,
    OraclePredictor,
    SimConfig,
    run_trial,
)
from pegg.world import RenderCamera


@pytest.fixture
def client():
    c = p.connect(p.DIRECT)
    p.setGravity(0, 0, -9.81, physicsClientId=c)
    p.setTimeStep(1 / 240, physicsClientId=c)
    plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=c)
    p.createMultiBody(0, plane, physicsClientId=c)
    yield c
    p.disconnect(c)


def box(client, half, position, mass=0.1, rgba=(1, 0, 0, 1)) -> int:
    collision = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client)
    visual = p.createVisualShape(
        p.GEOM_BOX, halfExtents=half, rgbaColor=rgba, physicsClientId=client
    )
    body = p.createMultiBody(mass, collision, visual, position, physicsClientId=client)
    p.changeDynamics(body, -1, lateralFriction=0.8, physicsClientId=client)
    return body


def steps(client, n):
    for _ in range(n):
        p.stepSimulation(physicsClientId=client)


def test_gripper_closes_on_a_box_and_lifts_it(client):
    cube = box(client, [0.02, 0.02, 0.02], [0.05, 0.02, 0.02])
    rotation = rotation_z(0.3) @ TOP_DOWN
    gripper = FloatingGripper(client, make_pose(rotation, [0.05, 0.02, 0.15]))
    gripper.set_opening(0.07)
    for z in np.linspace(0.15, 0.005, 150):
        gripper.set_target(make_pose(rotation, [0.05, 0.02, z]))
        steps(client, 1)
    steps(client, 30)
    assert gripper.pose()[2, 3] == pytest.approx(0.005, abs=2e-3)  # the base pose is the TCP
    gripper.set_opening(0.0)
    steps(client, 240)
    # the 4 cm cube, turned by 0.3 rad: between its side and its width across (5 cm) at 0.3 rad
    assert gripper.touching(cube) and 0.038 < gripper.opening() < 0.051
    for z in np.linspace(0.005, 0.2, 240):  # 0.2 m/s
        gripper.set_target(make_pose(rotation, [0.05, 0.02, z]))
        steps(client, 1)
    steps(client, 120)
    assert p.getBasePositionAndOrientation(cube, physicsClientId=client)[0][2] > 0.15


def test_eye_in_hand_camera_sees_a_marker_where_the_camera_model_projects_it(client):
    marker = box(client, [0.01, 0.01, 0.0005], [0.04, -0.03, 0.0005], mass=0)
    camera = EyeInHandCamera(
        RenderCamera.from_fov(128, 128, 40.0, 0.5), make_pose(np.eye(3), [0, 0, -0.05])
    )
    ee = make_pose(rotation_z(0.6) @ rotation_x(0.1) @ TOP_DOWN, [0.01, 0.0, 0.35])
    gripper = FloatingGripper(client, ee)
    T_world_camera = camera.pose(gripper.pose())
    frame = camera.render(client, T_world_camera)
    rows, cols = np.nonzero(frame.body_ids == marker)
    pixel, z = world_to_pixel(np.array([0.04, -0.03, 0.001]), camera.intrinsics, T_world_camera)
    assert np.allclose([rows.mean(), cols.mean()], pixel, atol=0.5)
    assert frame.depth[int(round(pixel[0])), int(round(pixel[1]))] == pytest.approx(z, abs=2e-3)
    assert not np.any(frame.body_ids == gripper.body)  # the camera never sees the gripper


def test_the_render_camera_is_the_pinhole_camera_of_its_field_of_view():
    scene = RenderCamera.from_fov(160, 120, 45.0, 0.5)
    assert scene.pinhole == PinholeCamera.from_fov(160, 120, 45.0)
    assert (scene.near_m, scene.far_m, scene.height_m) == (0.05, 1.0, 0.5)


def test_dynamic_disturbance_moves_and_turns_the_object_enough():
    config = SimConfig(camera_size=64)
    with GraspWorld(config) as world:
        world.build(np.random.default_rng(3), 1)
        rng = np.random.default_rng(0)
        move = Disturbance.random(world, world.objects[0], rng, start_s=0.1)
        world.wait(0.1 + config.disturbance_duration_s + 0.1, move)
        moved, turned = move.measured()
    assert move.completed
    assert moved >= config.shift_m[0] - 0.005 and turned >= config.turn_deg[0] - 1.0


def test_oracle_grasps_an_elongated_object_across_its_short_side():
    depth = np.full((96, 96), 0.5, np.float32)
    segmentation = np.zeros((96, 96), np.int32)
    depth[30:66, 44:52] = 0.47  # a bar 36 px long (rows) and 8 px wide, 3 cm tall
    segmentation[30:66, 44:52] = 1
    intrinsics = PinholeCamera.from_fov(96, 96, 40.0)
    oracle = OraclePredictor(intrinsics, np.random.default_rng(0))
    camera = make_pose(TOP_DOWN, [0.0, 0.0, 0.5])
    observation = Observation(None, depth, camera, camera, segmentation)
    crop = InputCrop.centred((96, 96), 96)
    maps = oracle(None, observation, crop)
    grasp = GraspTracker().update(*(m[0] for m in postprocess(*maps))).grasp
    assert 30 <= float(grasp.centres[0, 0]) <= 66 and 44 <= float(grasp.centres[0, 1]) <= 52
    assert float(angle_difference(grasp.angles[0], torch.tensor(0.0))) < math.radians(15)
    assert 8 < float(grasp.openings[0]) < 22  # wider than the bar, within the 8 cm opening


def test_oracle_labels_the_noise_free_depth_when_the_sensor_is_noisy():
    true_depth = np.full((96, 96), 0.5, np.float32)
    segmentation = np.zeros((96, 96), np.int32)
    true_depth[30:66, 44:52] = 0.47
    segmentation[30:66, 44:52] = 1
    noisy = true_depth.copy()
    noisy[::2, ::2] -= 0.01  # a sensor reading the table 1 cm high at every other pixel
    intrinsics = PinholeCamera.from_fov(96, 96, 40.0)
    camera = make_pose(TOP_DOWN, [0.0, 0.0, 0.5])
    crop = InputCrop.centred((96, 96), 96)

    def quality(observation):
        oracle = OraclePredictor(intrinsics, np.random.default_rng(0))
        return float(oracle(None, observation, crop)[0].max())

    assert quality(Observation(None, noisy, camera, camera, segmentation, true_depth)) == 1.0
    assert quality(Observation(None, noisy, camera, camera, segmentation)) == 0.0  # fingers blocked


def oracle(config):
    def make(intrinsics, rng):
        predictor = OraclePredictor(intrinsics, rng)
        return ClosedLoopGrasper(predictor, "d", config.camera_size, intrinsics)

    return make


def test_a_static_oracle_episode_lifts_the_object():
    config = SimConfig(camera_size=96)
    result, attempts = run_trial("static", 0, 0, config, oracle(config), record=True)
    assert result.attempts == 1 and attempts[0].outcome == "lifted" and result.success
    assert 10 < result.cycles < config.max_cycles
    assert attempts[0].snapshots and attempts[0].side_view is not None


def test_cli_writes_per_trial_results_and_a_picture(tmp_path, capsys):
    assert (
        main(["--scenario", "static", "--trials", "1", "--size", "96", "--out", str(tmp_path)]) == 0
    )
    rows = (tmp_path / "trials.csv").read_text().splitlines()
    assert rows[0].startswith("trial,scenario,objects,attempts,cleared,success")
    assert len(rows) == 2 and (tmp_path / "episode.png").stat().st_size > 0
    assert "success rate 1/1 = 100.0 %" in capsys.readouterr().out


@pytest.mark.slow
def test_dynamic_and_clutter_oracle_trials_mostly_succeed():
    config = SimConfig(camera_size=128, clutter_objects=3)
    dynamic, _ = run_trial("dynamic", 0, 0, config, oracle(config))
    clutter, _ = run_trial("clutter", 0, 0, config, oracle(config))
    assert dynamic.success and dynamic.moved_m >= 0.095 and dynamic.turned_deg >= 24
    assert clutter.cleared >= 2 and clutter.attempts <= 6
    assert math.isfinite(clutter.ms_per_cycle)


@pytest.mark.runtimes
def test_an_episode_runs_with_an_exported_network_on_openvino_in_bf16(tmp_path, capsys):
    """The simulator drives the closed loop with an exported model (random weights: whether it
    lifts the object is not the point; that the exported backend runs every cycle is)."""
    from pegg.inference import export_model
    from pegg.models import build_model

    torch.manual_seed(0)
    net = build_model("ggcnn2", in_channels=1)
    export_model(net, tmp_path / "ov", "openvino", input_size=64, modality="d")
    argv = ["--scenario", "static", "--trials", "1", "--size", "96", "--seed", "0"]
    argv += ["--ckpt", str(tmp_path / "ov"), "--precision", "bf16", "--out", str(tmp_path / "s")]
    assert main([*argv, "--pipeline", "crop"]) == 0  # random weights record no training scale
    out = capsys.readouterr().out
    assert "GraspPredictor(ggcnn2, d, 64 px, openvino bf16 on cpu)" in out
    header, row = (tmp_path / "s" / "trials.csv").read_text().splitlines()
    record = dict(zip(header.split(","), row.split(","), strict=True))
    assert int(record["attempts"]) >= 1 and int(record["cycles"]) >= 1
