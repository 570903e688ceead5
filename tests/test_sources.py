"""Camera sources (pegg.sources): ROS 1 and ROS 2 bags written here with rosbags, a fake
RealSense pipeline standing in for the device, files with the metadata beside them; and
pegg-predict turning a bag into grasp poses."""

from __future__ import annotations

import json
from types import SimpleNamespace

import cv2
import numpy as np
import pytest
import torch
from ros_messages import camera_info, compressed, compressed_depth, image, typestore, write_bag
from scipy.io import savemat
from test_export import write_checkpoint

from pegg.camera import PinholeCamera
from pegg.cli.predict import main
from pegg.inference import GraspPredictor
from pegg.inference.errors import InputError, IntrinsicsError
from pegg.inference.files.records import keep_fitting
from pegg.outputs import grasp_poses
from pegg.sources.bag import BagSource
from pegg.sources.folder import FolderSource
from pegg.sources.realsense import RealSenseSource

H, W = 72, 96
CAMERA = PinholeCamera(W, H, 90.0, 90.0, 47.5, 35.5)
COLOUR, DEPTH, INFO = (
    "/camera/color/image_raw",
    "/camera/aligned_depth_to_color/image_raw",
    "/camera/color/camera_info",
)
IMAGE, INFO_TYPE = "sensor_msgs/msg/Image", "sensor_msgs/msg/CameraInfo"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
T0 = 1_700_000_000 * 10**9


def scene(index: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A table 0.5 m away with a box 30 mm tall (its place moves with ``index``), colour
    (H, W, 3) uint8 RGB and millimetre depth (H, W) uint16."""
    rng = np.random.default_rng(index)
    rgb = cv2.GaussianBlur(rng.integers(60, 200, (H, W, 3), dtype=np.uint8), (0, 0), 2)
    depth = np.full((H, W), 500, np.uint16)
    top, left = 24 + index % 3, 30 + 4 * (index % 4)
    depth[top : top + 20, left : left + 12] = 470
    rgb[top : top + 20, left : left + 12] = (200, 40, 40)
    return rgb, depth


def bag_messages(ros: int, frames: int = 3, period_ns: int = 33_000_000, depth_lag: int = 4000):
    types = typestore(ros).types
    messages = []
    for i in range(frames):
        stamp = T0 + i * period_ns
        rgb, depth = scene(i)
        messages += [
            (INFO, INFO_TYPE, stamp, camera_info(types, CAMERA, stamp)),
            (COLOUR, IMAGE, stamp, image(types, rgb[..., ::-1], "bgr8", stamp, "cam_optical")),
            (DEPTH, IMAGE, stamp + depth_lag, image(types, depth, "16UC1", stamp + depth_lag)),
        ]
    return messages


@pytest.mark.parametrize("ros", [1, 2])
def test_a_bag_gives_its_frames_in_rgb_metres_and_the_camera_info(tmp_path, ros):
    path = tmp_path / ("run.bag" if ros == 1 else "run")
    write_bag(path, ros, bag_messages(ros))
    source = BagSource(path)  # one colour, one aligned depth and one info topic: found
    assert (source.colour_topic, source.depth_topic, source.info_topic) == (COLOUR, DEPTH, INFO)
    frames = list(source)
    assert source.count == 3 and len(frames) == 3 and source.skipped == 0
    for i, frame in enumerate(frames):
        rgb, depth = scene(i)
        assert np.array_equal(frame.rgb, rgb)  # bgr8 on the wire, RGB out
        assert frame.depth.dtype == np.float32
        assert np.allclose(frame.depth, depth / 1000.0, atol=1e-6)
        assert frame.camera == CAMERA
        assert frame.stamp_ns == T0 + i * 33_000_000 and frame.frame_id == "cam_optical"
        assert frame.name == f"{i:06d}"


def test_colour_is_matched_with_the_nearest_depth_within_the_tolerance(tmp_path):
    types = typestore(2).types
    rgb, depth = scene()
    messages = [(INFO, INFO_TYPE, T0, camera_info(types, CAMERA, T0))]
    colour_ms, depth_ms = (0, 33, 66, 100), (8, 30, 41, 180)
    events = [(c, COLOUR, None) for c in colour_ms] + [(d, DEPTH, d) for d in depth_ms]
    for ms, topic, marker in sorted(events):
        stamp = T0 + ms * 10**6
        if topic == COLOUR:
            messages.append((topic, IMAGE, stamp, image(types, rgb, "rgb8", stamp)))
        else:  # each depth image says when it was taken: 500 mm + its milliseconds
            messages.append(
                (topic, IMAGE, stamp, image(types, depth * 0 + 500 + marker, "16UC1", stamp))
            )
    write_bag(tmp_path / "b", 2, messages)
    source = BagSource(tmp_path / "b", tolerance_s=0.012)
    matched = [(f.stamp_ns - T0) // 10**6 for f in source]
    taken = [
        round(f.depth[0, 0] * 1000) - 500 for f in BagSource(tmp_path / "b", tolerance_s=0.012)
    ]
    # 0 ms -> 8 ms; 33 ms -> 30 ms (nearer than 41); 66 ms: 41 is 25 ms away; 100 ms: none
    assert matched == [0, 33] and taken == [8, 30]
    assert source.skipped == 2


def test_compressed_colour_float_and_compressed_depth_read_alike(tmp_path):
    types = typestore(2).types
    rgb, depth = scene()
    metres = (depth / 1000.0).astype(np.float32)
    messages = [
        (INFO, INFO_TYPE, T0, camera_info(types, CAMERA, T0)),
        ("/c/compressed", COMPRESSED, T0, compressed(types, rgb, T0)),
        ("/depth_float", IMAGE, T0, image(types, metres, "32FC1", T0)),
        ("/depth_png", COMPRESSED, T0, compressed_depth(types, depth, T0)),
    ]
    write_bag(tmp_path / "c", 2, messages)
    for topic in ("/depth_float", "/depth_png"):
        (frame,) = BagSource(tmp_path / "c", "/c/compressed", topic, INFO)
        assert np.array_equal(frame.rgb, rgb)  # PNG is lossless
        assert np.allclose(frame.depth, metres, atol=1e-6)


def test_a_bag_with_max_frames_gives_the_first_frames_only(tmp_path):
    write_bag(tmp_path / "b", 2, bag_messages(2))
    frames = list(BagSource(tmp_path / "b", max_frames=2))
    assert [f.name for f in frames] == ["000000", "000001"]
    assert [f.stamp_ns for f in frames] == [T0, T0 + 33_000_000]


def test_topics_the_bag_leaves_in_doubt_are_asked_for_with_the_bags_topics(tmp_path):
    messages = bag_messages(2, frames=1)
    types = typestore(2).types
    rgb, _ = scene()
    messages.append(("/camera/infra1/image_raw", IMAGE, T0, image(types, rgb, "rgb8", T0)))
    write_bag(tmp_path / "b", 2, messages)
    with pytest.raises(InputError) as error:
        BagSource(tmp_path / "b")
    assert "give --colour-topic" in str(error.value)
    assert f"{COLOUR} (Image)" in str(error.value) and "/camera/infra1/image_raw" in str(
        error.value
    )
    with pytest.raises(InputError, match=r"--depth-topic /nope is not in the bag"):
        BagSource(tmp_path / "b", COLOUR, "/nope")
    with pytest.raises(InputError, match=r"--info-topic /camera/color/image_raw is not a Camera"):
        BagSource(tmp_path / "b", COLOUR, DEPTH, COLOUR)
    assert BagSource(tmp_path / "b", COLOUR).depth_topic == DEPTH


def test_depth_not_aligned_to_colour_says_which_topic_to_record(tmp_path):
    types = typestore(2).types
    rgb, depth = scene()
    messages = [
        (INFO, INFO_TYPE, T0, camera_info(types, CAMERA, T0)),
        (COLOUR, IMAGE, T0, image(types, rgb, "rgb8", T0)),
        ("/camera/depth/image_rect_raw", IMAGE, T0, image(types, depth[:, :80], "16UC1", T0)),
    ]
    write_bag(tmp_path / "b", 2, messages)
    with pytest.raises(InputError, match=r"is 80x72 but colour .* is 96x72; record the depth al"):
        list(BagSource(tmp_path / "b"))


def test_camera_info_of_another_resolution_and_a_bag_without_one_are_refused(tmp_path):
    types = typestore(2).types
    rgb, depth = scene()
    other = PinholeCamera(640, 480, 600.0, 600.0, 319.5, 239.5)
    messages = [
        (INFO, INFO_TYPE, T0, camera_info(types, other, T0)),
        (COLOUR, IMAGE, T0, image(types, rgb, "rgb8", T0)),
        (DEPTH, IMAGE, T0, image(types, depth, "16UC1", T0)),
    ]
    write_bag(tmp_path / "b", 2, messages)
    with pytest.raises(IntrinsicsError, match=r"--info-topic .*: describe a 640x480 image but"):
        list(BagSource(tmp_path / "b"))
    write_bag(tmp_path / "n", 2, messages[1:])
    with pytest.raises(InputError, match=r"give --info-topic, the colour camera's CameraInfo"):
        BagSource(tmp_path / "n")
    (tmp_path / "junk.bag").write_bytes(b"not a bag")
    with pytest.raises(InputError, match=r"junk.bag: not a readable ROS 1 or ROS 2 bag"):
        BagSource(tmp_path / "junk.bag")


# --- RealSense: a fake pipeline; only the SDK's frame objects are stood in for ----------------


class FakeFrame:
    def __init__(self, data: np.ndarray, number: int = 0, stamp_ms: float = 0.0, fmt: str = ""):
        self.data, self.number, self.stamp_ms = data, number, stamp_ms
        intrinsics = SimpleNamespace(
            width=W, height=H, fx=CAMERA.fx, fy=CAMERA.fy, ppx=CAMERA.cx, ppy=CAMERA.cy
        )
        video = SimpleNamespace(intrinsics=intrinsics)
        self.profile = SimpleNamespace(
            format=lambda: f"format.{fmt}", as_video_stream_profile=lambda: video
        )

    def __bool__(self) -> bool:
        return self.data is not None

    def get_data(self):
        return self.data

    def get_frame_number(self) -> int:
        return self.number

    def get_timestamp(self) -> float:
        return self.stamp_ms


class FakeFrameSet:
    def __init__(self, colour: FakeFrame, depth: FakeFrame):
        self.colour, self.depth = colour, depth

    def get_color_frame(self):
        return self.colour

    def get_depth_frame(self):
        return self.depth


class FakePipeline:
    """A started pipeline: frame sets, a device with its depth scale (100 um units, as a
    D405's) and a record of the waits."""

    def __init__(self, sets: list[FakeFrameSet]):
        self.sets, self.waits = list(sets), []
        sensor = SimpleNamespace(get_depth_scale=lambda: 1e-4)
        device = SimpleNamespace(first_depth_sensor=lambda: sensor)
        self.profile = SimpleNamespace(get_device=lambda: device)

    def get_active_profile(self):
        return self.profile

    def wait_for_frames(self, timeout_ms: int):
        self.waits.append(timeout_ms)
        return self.sets.pop(0)


class FakeAlign:
    """rs.align(rs.stream.color): the frame set with depth registered to colour (here it
    already is, and the fake counts the calls)."""

    def __init__(self):
        self.calls = 0

    def process(self, frames):
        self.calls += 1
        return frames


def test_a_realsense_pipeline_gives_aligned_rgb_frames_in_metres_with_the_device_camera():
    rgb, millimetres = scene()
    units = millimetres.astype(np.uint16) * 10  # 100 um units
    sets = [
        FakeFrameSet(FakeFrame(rgb[..., ::-1].copy(), 41, 1000.5, "bgr8"), FakeFrame(units)),
        FakeFrameSet(FakeFrame(rgb, 42, 1033.5, "rgb8"), FakeFrame(None)),  # no depth: skipped
        FakeFrameSet(FakeFrame(rgb, 43, 1066.5, "rgb8"), FakeFrame(units)),
    ]
    pipeline, align = FakePipeline(sets), FakeAlign()
    source = RealSenseSource(pipeline, align, max_frames=2)
    frames = list(source)
    assert [f.name for f in frames] == ["000041", "000043"]
    assert align.calls == 3 and pipeline.waits == [5000] * 3
    for frame in frames:
        assert np.array_equal(frame.rgb, rgb)  # bgr8 and rgb8 streams alike
        assert np.allclose(frame.depth, millimetres / 1000.0, atol=1e-6)
        assert frame.camera == CAMERA
    assert frames[0].stamp_ns == 1_000_500_000


def test_a_realsense_colour_stream_in_another_format_says_how_to_enable_it():
    rgb, millimetres = scene()
    sets = [FakeFrameSet(FakeFrame(rgb[..., 0], 1, 0.0, "y16"), FakeFrame(millimetres))]
    with pytest.raises(InputError, match=r"colour format y16: .*rs.format.rgb8"):
        list(RealSenseSource(FakePipeline(sets), FakeAlign(), max_frames=1))


# --- Files with their metadata -----------------------------------------------------------------


def test_a_graspnet_folder_gives_its_meta_camera_depth_scale_and_mask(tmp_path):
    rgb, millimetres = scene()
    folder = tmp_path / "scene_0000"
    folder.mkdir()
    cv2.imwrite(str(folder / "color.png"), rgb[..., ::-1])
    cv2.imwrite(str(folder / "depth.png"), millimetres)
    mask = np.zeros((H, W), np.uint8)
    mask[10:60, 20:80] = 255
    cv2.imwrite(str(folder / "workspace_mask.png"), mask)
    matrix = [[CAMERA.fx, 0, CAMERA.cx], [0, CAMERA.fy, CAMERA.cy], [0, 0, 1]]
    savemat(folder / "meta.mat", {"intrinsic_matrix": np.array(matrix), "factor_depth": 1000.0})
    (frame,) = FolderSource([folder], found_metadata=True)
    assert frame.name == "scene_0000" and frame.camera == CAMERA
    assert np.allclose(frame.depth, millimetres / 1000.0, atol=1e-6)
    assert np.array_equal(frame.rgb, rgb)
    assert np.array_equal(frame.mask, mask > 0)
    (plain,) = FolderSource([folder], depth_scale=0.001)  # nothing used unasked
    assert plain.camera is None and plain.mask is None
    with pytest.raises(
        IntrinsicsError, match=r"--depth-scale 0.01 but \S*meta.mat \(GraspNet meta.mat\) states"
    ):
        list(FolderSource([folder], depth_scale=0.01, found_metadata=True))


# --- pegg-predict on a bag -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    path = tmp_path_factory.mktemp("model") / "tiny.ckpt"
    torch.manual_seed(0)
    write_checkpoint(path, name="ggcnn2", modality="rgbd", size=32)
    return path


# random weights: every peak, no executability checks (they would reject most of them)
ARGS = ["--threshold", "-100", "--min-distance", "4", "--scale", "0.004", "--no-checks", "--quiet"]


@pytest.mark.parametrize("ros", [1, 2])
def test_pegg_predict_turns_a_bag_into_the_predictors_grasp_poses(model, tmp_path, ros):
    path = tmp_path / ("run.bag" if ros == 1 else "run")
    write_bag(path, ros, bag_messages(ros, frames=2))
    out = tmp_path / "out"
    argv = [str(model), "--bag", str(path), "--format", "poses", "--format", "graspnet"]
    assert main([*argv, "--no-jaw-check", "--top-k", "3", *ARGS, "--out", str(out)]) == 0
    poses = json.loads((out / "poses.json").read_text())
    assert sorted(p.name for p in out.iterdir()) == [
        "000000.json",
        "000000.npy",
        "000000.png",
        "000001.json",
        "000001.npy",
        "000001.png",
        "grasps.csv",
        "poses.json",
    ]
    predictor = GraspPredictor(model, k=3, threshold=-100, min_distance=4, scale=0.004)
    for i in range(2):
        rgb, millimetres = scene(i)
        expected = predictor.predict(
            rgb, millimetres / 1000.0, intrinsics=CAMERA, jaws=False, checks=False
        ).records()
        expected = keep_fitting(expected, None, 3)
        mine = [p for p in poses if p["image"] == f"{i:06d}"]
        assert len(mine) == len(expected) > 0
        record = json.loads((out / f"{i:06d}.json").read_text())
        assert [g["row"] for g in record["grasps"]] == pytest.approx([g["row"] for g in expected])
        matrices = grasp_poses(expected, CAMERA)
        for pose, message in zip(matrices, mine, strict=True):
            position = message["pose"]["position"]
            assert [position[a] for a in "xyz"] == pytest.approx(pose[:3, 3].tolist())
            assert message["header"]["frame_id"] == "cam_optical"
            stamp = message["header"]["stamp"]
            assert stamp["sec"] * 10**9 + stamp["nanosec"] == T0 + i * 33_000_000
        array = np.load(out / f"{i:06d}.npy")
        assert array.shape == (len(expected), 17) and array.dtype == np.float32
        assert array[:, 13:16] == pytest.approx(matrices[:, :3, 3], abs=1e-6)


def test_pegg_predict_refuses_two_sources_and_a_stream_without_camera_for_poses(
    model, tmp_path, capsys, monkeypatch
):
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    write_bag(tmp_path / "b", 2, bag_messages(2, frames=1))
    with pytest.raises(SystemExit) as code:
        main(
            [str(model), str(tmp_path), "--bag", str(tmp_path / "b"), "--out", str(tmp_path / "o")]
        )
    assert code.value.code == 2
    assert "INPUT files and --bag/--realsense: give one source" in capsys.readouterr().err
    rgb, millimetres = scene()
    cv2.imwrite(str(tmp_path / "a.png"), rgb)
    cv2.imwrite(str(tmp_path / "a_depth.png"), millimetres)
    with pytest.raises(SystemExit):
        main([str(model), str(tmp_path / "a.png"), "--depth-scale", "0.001", "--format", "poses",
              *ARGS, "--out", str(tmp_path / "o2")])  # fmt: skip
    assert "a: --format poses needs the camera's intrinsics" in capsys.readouterr().err
    assert not (tmp_path / "o2").exists()  # refused at the first frame: nothing stays


def test_ctrl_c_ends_a_stream_as_its_last_frame_does(model, tmp_path):
    from pegg.inference.files.predictions import PredictionRequest
    from pegg.sources.frame import CameraFrame
    from pegg.streaming import predict_stream

    def camera():
        for i in range(3):
            if i == 2:
                raise KeyboardInterrupt
            rgb, millimetres = scene(i)
            yield CameraFrame(f"{i:06d}", rgb, millimetres / 1000.0, CAMERA, T0 + i, "cam")

    request = PredictionRequest(
        model,
        (),
        tmp_path / "out",
        scale=0.004,
        threshold=-100,
        min_distance=4,
        top_k=2,
        jaw_check=False,
        checks=False,
    )
    summary = predict_stream(camera(), request, ("poses",), progress=False, pictures=False)
    assert summary.frames == 2 and "note: stopped by Ctrl-C after 2 frame(s)" in summary.notes
    poses = json.loads((tmp_path / "out" / "poses.json").read_text())
    assert [p["image"] for p in poses] == ["000000", "000000", "000001", "000001"]
    rows = (tmp_path / "out" / "grasps.csv").read_text().splitlines()
    assert len(rows) == 1 + 4
    assert not (tmp_path / "out" / "000000.png").exists()
