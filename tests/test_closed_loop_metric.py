"""Specification of the closed loop on the metric path: the table plane from the camera pose,
tracking in metres, the oracle and a shipped network through ``predict_metric``, and short
simulated trials."""

import math

import numpy as np
import pytest

from pegg.camera import PinholeCamera
from pegg.control import ClosedLoopGrasper, GraspTracker, Observation
from pegg.control.tracking import MetricTracker
from pegg.control.transforms import (
    TOP_DOWN,
    camera_to_world,
    make_pose,
    rotation_x,
    rotation_z,
    table_plane,
)
from pegg.inference.metric.plane import fit_plane
from pegg.sim import OraclePredictor, SimConfig, run_trial
from pegg.sim.graspers import grasper_factory


def table_depth(camera: PinholeCamera, T_world_camera: np.ndarray) -> np.ndarray:
    """The z-depth of the table ``z = 0`` seen from ``T_world_camera`` (metres)."""
    rows, cols = np.indices((camera.height, camera.width))
    rays = camera.back_project(rows, cols, 1.0)  # z = 1 in the camera frame
    down = rays @ T_world_camera[:3, :3].T
    return (-T_world_camera[2, 3] / down[..., 2]).astype(np.float32)


def test_the_table_plane_from_a_tilted_pose_is_the_plane_fitted_to_its_depth():
    camera = PinholeCamera.from_fov(96, 96, 40.0)
    pose = make_pose(rotation_z(0.4) @ TOP_DOWN @ rotation_x(math.radians(12)), [0.05, 0, 0.42])
    known = table_plane(pose)
    fitted = fit_plane(table_depth(camera, pose), camera)
    assert np.allclose(known.normal, fitted.normal, atol=1e-4)
    assert known.distance_m == pytest.approx(fitted.distance_m, abs=1e-4)
    assert known.normal[2] == pytest.approx(math.cos(math.radians(12)), abs=1e-6)
    assert known.distance_m == pytest.approx(0.42)
    with pytest.raises(ValueError, match="does not look down"):
        table_plane(make_pose(np.eye(3), [0, 0, 0.4]))  # looking up


def test_metric_tracker_takes_the_best_then_the_nearest_in_metres():
    tracker = MetricTracker(k=3, gate_m=None)
    first = np.array([[0.0, 0.0, 0.02], [0.10, 0.0, 0.02], [0.0, 0.05, 0.02]])
    assert tracker.update(first)[0] == 0
    later = np.array([[0.10, 0.0, 0.02], [0.012, 0.005, 0.02], [0.2, 0.2, 0.0]])
    index, distance = tracker.update(later)
    assert index == 1 and distance == pytest.approx(math.hypot(0.012, 0.005))
    index, distance = tracker.update(later, reference_m=np.array([0.09, 0.0, 0.02]))
    assert index == 0 and distance == pytest.approx(0.01)
    assert tracker.update(np.zeros((0, 3))) == (-1, pytest.approx(math.nan, nan_ok=True))
    far = np.array([[0.5, 0.5, 0.0], [0.0, 0.0, 0.0]])
    assert (
        MetricTracker(k=1, gate_m=None).update(far, np.zeros(3))[0] == 0
    )  # only the k best compete


def bar_scene(size: int = 96, centre: tuple[int, int] = (48, 56)):
    """A top-down frame 0.5 m above a table with a bar 3 cm tall, 36 x 8 px (rows x cols)."""
    depth = np.full((size, size), 0.5, np.float32)
    labels = np.zeros((size, size), np.int32)
    r, c = centre
    depth[r - 18 : r + 18, c - 4 : c + 4] = 0.47
    labels[r - 18 : r + 18, c - 4 : c + 4] = 1
    camera = PinholeCamera.from_fov(size, size, 40.0)
    pose = make_pose(TOP_DOWN, [0.0, 0.0, 0.5])
    return camera, pose, depth, labels


def test_the_metric_oracle_grasper_targets_the_bar_across_its_short_side():
    camera, pose, depth, labels = bar_scene()
    oracle = OraclePredictor(camera, np.random.default_rng(0), m_per_px=0.5 / camera.fx)
    grasper = ClosedLoopGrasper(oracle, intrinsics=camera)
    command = grasper.step(None, depth, pose, pose, labels)
    bar = camera_to_world(camera.back_project(47.5, 55.5, 0.47), pose)
    assert not command.lost and math.isnan(command.track_m)
    assert np.linalg.norm(command.target.position[:2] - bar[:2]) < 0.01  # within 1 cm
    assert command.target.position[2] == pytest.approx(0.03, abs=0.002)  # the bar's top
    assert abs(command.target.yaw) < math.radians(15)  # across the bar (along image columns)
    bar_width_m = 8 * 0.47 / camera.fx
    assert bar_width_m < command.target.opening_m <= 0.085  # the jaw check's opening
    again = grasper.step(None, depth, pose, pose, labels)
    # a grasp on the same bar (36 px, 7.7 cm long): within half its length, in metres
    assert again.track_m < 0.0385
    assert set(command.timings) == {"input", "network", "postprocess", "track", "control"}


def test_a_network_without_a_training_scale_needs_the_crop_pipeline():
    from pegg.inference import GraspPredictor
    from pegg.models import build_model

    predictor = GraspPredictor(build_model("ggcnn", in_channels=1), input_size=48)
    camera = PinholeCamera.from_fov(96, 96, 40.0)
    with pytest.raises(ValueError, match="records no training scale"):
        ClosedLoopGrasper(predictor, intrinsics=camera)
    with pytest.raises(ValueError, match="tracks with a MetricTracker"):
        ClosedLoopGrasper(
            OraclePredictor(camera, np.random.default_rng(0)),
            intrinsics=camera,
            tracker=GraspTracker(),
        )
    with pytest.raises(ValueError, match="needs a\\s+metric"):
        ClosedLoopGrasper(lambda x, o, c: None, "d", 64, camera)


def test_the_windowed_search_follows_a_bar_that_moved_out_of_the_window():
    camera, pose, depth, labels = bar_scene(centre=(48, 30))
    oracle = OraclePredictor(camera, np.random.default_rng(0), m_per_px=0.5 / camera.fx)
    grasper = ClosedLoopGrasper(oracle, intrinsics=camera, window_m=0.03, smoothing=0.0)
    first = grasper.step(None, depth, pose, pose, labels).target.position.copy()
    _, _, moved_depth, moved_labels = bar_scene(centre=(48, 70))  # 40 px, about 9 cm
    frames = [grasper.step(None, moved_depth, pose, pose, moved_labels) for _ in range(6)]
    assert all(f.lost for f in frames[:5]) and frames[0].track_m > 0.07  # the gate's patience
    assert not frames[5].lost and frames[5].target.position[0] > first[0] + 0.07


def block_scene(*columns: int, size: int = 96):
    """A top-down frame 0.5 m above a table with a block 3 cm tall, 10 x 10 px (about 4 cm),
    centred on row 48 at each of ``columns``."""
    camera, pose, depth, labels = bar_scene(size)
    depth[:], labels[:] = 0.5, 0
    for label, c in enumerate(columns, 1):
        depth[43:53, c - 5 : c + 5] = 0.47
        labels[43:53, c - 5 : c + 5] = label
    return camera, pose, depth, labels


def test_a_missed_grasp_is_passed_over_until_a_lift_and_retried_when_alone():
    camera, pose, depth, labels = block_scene(26, 66)  # 40 px apart, about 15 cm
    oracle = OraclePredictor(camera, np.random.default_rng(0), m_per_px=0.5 / camera.fx)
    grasper = ClosedLoopGrasper(oracle, intrinsics=camera, smoothing=0.0, avoid_m=0.03)

    def block() -> int:
        """The block (1 left, 2 right) of a new attempt's first target."""
        grasper.reset()
        x = grasper.step(None, depth, pose, pose, labels).target.position[0]
        return 1 if x < 0 else 2

    first = block()
    assert block() == first  # no outcome noted: the same block
    grasper.note_outcome(False)  # missed
    assert block() == 3 - first  # the other block
    grasper.note_outcome(False)  # missed too: both tried, so the best again
    assert block() == first and len(grasper.missed_m) == 2
    grasper.note_outcome(True)  # a lift forgets the misses
    assert grasper.missed_m == [] and block() == first
    camera, pose, depth, labels = block_scene(66)
    assert block() == 2
    grasper.note_outcome(False)
    assert block() == 2  # nothing else to try: retried
    with pytest.raises(ValueError, match="avoid_m must be >= 0"):
        ClosedLoopGrasper(oracle, intrinsics=camera, avoid_m=-0.01)
    camera, pose, depth, labels = block_scene(26, 66)
    grasper = ClosedLoopGrasper(oracle, intrinsics=camera, smoothing=0.0)
    first = block()
    grasper.note_outcome(False)
    assert block() == first  # the default avoid_m=0: retried unchanged


def test_the_rescue_finds_a_grasp_where_no_candidate_passes_the_jaw_check():
    """The simulator's cube of static trial 10 (seed 0) seen by ``real_ggcnn2_rgbd`` from the
    start pose: the network's one candidate there is too wide for the jaws."""
    import warnings

    from pegg.control.transforms import table_plane
    from pegg.inference import GraspPredictor
    from pegg.sim.world import GraspWorld

    predictor = GraspPredictor("pretrained:real_ggcnn2_rgbd")
    rng = np.random.default_rng(np.random.SeedSequence([0, 10]))
    with GraspWorld(SimConfig(stereo=True)) as world:
        world.build(rng, 1)
        world.gripper.teleport(world.start_pose(), world.gripper.full_opening_m)
        seen = world.observe(rng)
        camera = world.intrinsics
    plane = table_plane(seen["T_world_camera"], 0.0)
    frame = (seen["rgb"], seen["depth"], camera, 5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plain = predictor.predict_metric(*frame, plane=plane, checks=False)
        rescued = predictor.predict_metric(*frame, plane=plane, checks=False, rescue=True)
        checked = predictor.predict_metric(*frame, plane=plane, checks=True)
    assert len(plain.grasps) == 0 and plain.counts["jaws_blocked"] >= 1
    assert rescued.counts.get("rescued") == 1 and len(rescued.grasps) >= 1
    assert np.array_equal(rescued.grasps.centres, checked.grasps.centres)  # the checks' search
    assert rescued.clearance_m is not None and np.all(rescued.clearance_m >= 0)


def test_a_short_static_oracle_trial_on_the_metric_path_lifts_the_object():
    config = SimConfig(camera_size=96)
    result, attempts = run_trial("static", 0, 0, config, grasper_factory(config), record=True)
    assert result.success and attempts[0].outcome == "lifted"
    assert 10 < result.cycles < config.max_cycles
    seen = [shot.grasp is not None for shot in attempts[0].snapshots]
    assert np.mean(seen) > 0.8  # a grasp in most frames as the camera descends


def test_a_short_clutter_oracle_trial_on_the_metric_path_clears_objects():
    config = SimConfig(camera_size=96, clutter_objects=2, attempts_per_object=1.0)
    result, _ = run_trial("clutter", 0, 0, config, grasper_factory(config))
    assert result.attempts <= 2 and result.cleared >= 1


@pytest.mark.slow
def test_a_shipped_network_lifts_a_static_object_on_the_metric_path():
    from pegg.inference import GraspPredictor

    config = SimConfig(camera_size=96, stereo=True)
    predictor = GraspPredictor("pretrained:sim_ggcnn2_rgbd")
    result, _ = run_trial("static", 1, 0, config, grasper_factory(config, predictor))
    assert result.success


def test_the_crop_pipeline_stays_available_for_the_oracle():
    config = SimConfig(camera_size=96)
    make = grasper_factory(config, pipeline="crop")
    grasper = make(PinholeCamera.from_fov(96, 96, 40.0), np.random.default_rng(0))
    assert grasper.pipeline == "crop" and isinstance(grasper.tracker, GraspTracker)
    with pytest.raises(ValueError, match="pipeline must be one of metric, crop"):
        grasper_factory(config, pipeline="tiles")


def test_the_observation_keeps_the_frame_it_was_given():
    camera, pose, depth, labels = bar_scene()
    observation = Observation(None, depth, pose, pose, labels)
    oracle = OraclePredictor(camera, np.random.default_rng(0))
    before = depth.copy()
    oracle.metric(observation, camera, table_plane(pose), 3)
    assert np.array_equal(depth, before)


def test_the_simulator_renders_the_sensor_each_shipped_network_was_trained_on():
    from pegg.cli.sim import parse_args
    from pegg.sim.graspers import network_depth
    from pegg.sim.table import trained_noise

    assert network_depth("auto", "pretrained:sim_pegg_d") == "stereo"
    assert network_depth("auto", None) == "perfect"  # the oracle
    assert network_depth("perfect", "pretrained:sim_pegg_d") == "perfect"
    assert trained_noise("real_pegg_rgbd") == "on" and trained_noise("oracle") == "off"
    args = parse_args(["--ckpt", "pretrained:sim_pegg_d"])
    assert args.source == "pretrained:sim_pegg_d" and args.ckpt.suffix == ".ckpt"


def test_metric_tracker_refuses_a_far_jump_for_its_patience_then_follows():
    tracker = MetricTracker(k=5, gate_m=0.03, patience=2)
    tracker.update(np.array([[0.0, 0.0, 0.05]]))
    jump = np.array([[0.037, 0.0, 0.05]])  # the other corner of a cube's top, 3.7 cm away
    assert tracker.update(jump) == (-1, pytest.approx(0.037))
    assert tracker.update(jump) == (-1, pytest.approx(0.037))
    assert tracker.update(jump) == (0, pytest.approx(0.037))  # after 2 frames: followed
    assert tracker.update(np.array([[0.05, 0.0, 0.05]])) == (0, pytest.approx(0.013))
    assert MetricTracker(gate_m=None).update(jump, np.zeros(3))[0] == 0
