"""The ROS-free adapter (pegg.ros.adapter) driven with rosbags' message types: Image and
CameraInfo in, PoseStamped-shaped grasp poses and a picture out."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from ros_messages import camera_info, compressed, image, typestore
from test_export import write_checkpoint
from test_sources import CAMERA, T0, H, W, scene

from pegg.inference import GraspPredictor
from pegg.inference.errors import InputError
from pegg.inference.files.records import MaxOpening, keep_fitting
from pegg.outputs import grasp_poses
from pegg.ros.adapter import GraspAdapter
from pegg.sources.messages import colour_rgb, image_fields


@pytest.fixture(scope="module")
def predictor(tmp_path_factory):
    path = tmp_path_factory.mktemp("model") / "tiny.ckpt"
    torch.manual_seed(0)
    write_checkpoint(path, name="ggcnn2", modality="rgbd", size=32)
    return GraspPredictor(path, k=4, threshold=-100, min_distance=4, scale=0.004)


@pytest.mark.parametrize("ros", [1, 2])
def test_image_and_camera_info_messages_give_the_predictors_grasp_poses(predictor, ros):
    types = typestore(ros).types
    rgb, millimetres = scene()
    adapter = GraspAdapter(predictor, top_k=4, jaw_check=False, checks=False)
    adapter.camera_info(camera_info(types, CAMERA, T0))
    colour = image(types, rgb[..., ::-1], "bgr8", T0, "camera_color_optical_frame")
    result = adapter.process(colour, image(types, millimetres, "16UC1", T0))
    expected = predictor.predict(
        rgb, millimetres / 1000.0, intrinsics=CAMERA, jaws=False, checks=False
    )
    rows = keep_fitting(expected.records(), None, 4)
    assert len(result.messages) == len(rows) == 4
    assert result.poses == pytest.approx(grasp_poses(rows, CAMERA))
    assert [m["quality"] for m in result.messages] == pytest.approx([r["quality"] for r in rows])
    assert {m["header"]["frame_id"] for m in result.messages} == {"camera_color_optical_frame"}
    assert result.messages[0]["header"]["stamp"] == {"sec": T0 // 10**9, "nanosec": 0}
    assert result.picture.dtype == np.uint8 and result.picture.shape[2] == 3
    assert result.picture.shape[0] >= H and result.picture.shape[1] >= W


def test_bgr_rgb_and_compressed_colour_give_the_same_grasps(predictor):
    types = typestore(2).types
    rgb, millimetres = scene(1)
    adapter = GraspAdapter(predictor, top_k=4, jaw_check=False, checks=False)
    adapter.camera_info(camera_info(types, CAMERA))
    depth = image(types, millimetres, "16UC1")
    results = [
        adapter.process(colour, depth)
        for colour in (
            image(types, rgb, "rgb8"),
            image(types, rgb[..., ::-1], "bgr8"),
            compressed(types, rgb),
        )
    ]
    for other in results[1:]:
        assert other.poses == pytest.approx(results[0].poses)


def test_a_metric_opening_limit_keeps_only_grasps_the_gripper_takes(predictor):
    types = typestore(2).types
    rgb, millimetres = scene()
    candidates = predictor.predict(
        rgb, millimetres / 1000.0, 100, intrinsics=CAMERA, jaws=False, checks=False
    )
    limit = float(np.median(candidates.openings_m))  # half the candidates are too wide
    adapter = GraspAdapter(
        predictor, top_k=4, max_opening=MaxOpening(limit, True), jaw_check=False, checks=False
    )
    adapter.camera_info(camera_info(types, CAMERA))
    colour, depth = image(types, rgb, "rgb8"), image(types, millimetres, "16UC1")
    result = adapter.process(colour, depth)
    assert len(result.messages) == 4 and all(m["opening_m"] <= limit for m in result.messages)
    kept = [r for r in candidates.records() if r["opening_m"] <= limit][:4]
    assert [m["quality"] for m in result.messages] == pytest.approx([r["quality"] for r in kept])


def test_frames_before_camera_info_swapped_topics_and_other_sizes_are_one_line(predictor):
    types = typestore(2).types
    rgb, millimetres = scene()
    adapter = GraspAdapter(predictor)
    colour, depth = image(types, rgb, "rgb8"), image(types, millimetres, "16UC1")
    with pytest.raises(InputError, match="no CameraInfo received yet"):
        adapter.process(colour, depth)
    adapter.camera_info(camera_info(types, CAMERA))
    with pytest.raises(InputError, match=r"encoding '16UC1' is not a colour image.*depth topic"):
        adapter.process(depth, colour)
    with pytest.raises(InputError, match="subscribe to the depth aligned to colour"):
        adapter.process(colour, image(types, millimetres[:, :64], "16UC1"))


def test_a_picture_becomes_the_fields_of_an_rgb8_image_that_reads_back():
    types = typestore(2).types
    rgb, _ = scene()
    fields = image_fields(rgb)
    message = types["sensor_msgs/msg/Image"](header=image(types, rgb, "rgb8").header, **fields)
    assert (fields["encoding"], fields["step"]) == ("rgb8", 3 * W)
    assert np.array_equal(colour_rgb(message), rgb)


def test_the_node_without_a_ros_installation_says_what_to_source(capsys, monkeypatch):
    try:
        import rclpy  # noqa: F401

        pytest.skip("this machine has rclpy")
    except ImportError:
        pass
    from pegg.ros.node import main

    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    with pytest.raises(SystemExit) as code:
        main(["--model", "pretrained:real_pegg_rgbd"])
    assert code.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("pegg: missing backend: the ROS 2 node needs rclpy") and "\n" not in err
