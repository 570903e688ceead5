"""Intrinsics in every format people have, and one IntrinsicsError naming the file and the field
for anything else (pegg.inference.files.intrinsics)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from ros_messages import camera_info
from scipy.io import savemat

from pegg.camera import PinholeCamera
from pegg.inference.errors import IntrinsicsError
from pegg.inference.files.frames import image_camera, read_intrinsics
from pegg.inference.files.intrinsics import FORMATS, intrinsics_from_message

FX, FY, CX, CY, W, H = 615.25, 612.5, 321.75, 238.5, 640, 480
CAMERA = PinholeCamera(W, H, FX, FY, CX, CY)
K = [[FX, 0.0, CX], [0.0, FY, CY], [0.0, 0.0, 1.0]]
FLAT = [v for row in K for v in row]

CAMERA_CALIBRATION_YAML = f"""image_width: {W}
image_height: {H}
camera_name: narrow_stereo
camera_matrix:
  rows: 3
  cols: 3
  data: [{", ".join(str(v) for v in FLAT)}]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.0, 0.0, 0.0, 0.0, 0.0]
"""
OPENCV_YAML = f"""%YAML:1.0
---
image_width: {W}
image_height: {H}
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ {", ".join(str(v) for v in FLAT)} ]
dist_coeffs: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
"""
ROS2_MESSAGE_YAML = f"""header:
  stamp: {{sec: 1, nanosec: 0}}
  frame_id: camera_color_optical_frame
height: {H}
width: {W}
distortion_model: plumb_bob
d: [0.0, 0.0, 0.0, 0.0, 0.0]
k: [{", ".join(str(v) for v in FLAT)}]
r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
p: [{FX}, 0.0, {CX}, 0.0, 0.0, {FY}, {CY}, 0.0, 0.0, 0.0, 1.0, 0.0]
"""

TEXT_FORMATS = {
    "fx_fy_cx_cy.json": (json.dumps({"fx": FX, "fy": FY, "cx": CX, "cy": CY}), FORMATS[0], None),
    "realsense.json": (
        json.dumps({"width": W, "height": H, "ppx": CX, "ppy": CY, "fx": FX, "fy": FY, "model": 2}),
        FORMATS[1],
        (W, H),
    ),
    "realsense_streams.json": (
        json.dumps(
            {
                "depth": {"fx": 380.0, "fy": 380.0, "ppx": 320.0, "ppy": 240.0},
                "color": {"width": W, "height": H, "ppx": CX, "ppy": CY, "fx": FX, "fy": FY},
            }
        ),
        FORMATS[1],
        (W, H),
    ),
    "k_nested.json": (json.dumps({"K": K, "width": W, "height": H}), FORMATS[3], (W, H)),
    "camera_matrix.json": (json.dumps({"camera_matrix": K}), FORMATS[2], None),
    "opencv.yaml": (OPENCV_YAML, FORMATS[2], (W, H)),
    "camera_info.yaml": (CAMERA_CALIBRATION_YAML, FORMATS[3], (W, H)),
    "ros2_message.yaml": (ROS2_MESSAGE_YAML, FORMATS[3], (W, H)),
    "ros1_message.yaml": (
        ROS2_MESSAGE_YAML.replace("\nk:", "\nK:").replace("\nd:", "\nD:"),
        FORMATS[3],
        (W, H),
    ),
    "open3d.json": (
        json.dumps(
            {
                "width": W,
                "height": H,
                "intrinsic_matrix": np.array(K).T.reshape(-1).tolist(),  # column-major
            }
        ),
        FORMATS[4],
        (W, H),
    ),
}


@pytest.mark.parametrize("name", sorted(TEXT_FORMATS))
def test_every_text_format_gives_the_same_focal_lengths_and_principal_point(tmp_path, name):
    text, format_name, size = TEXT_FORMATS[name]
    path = tmp_path / name
    path.write_text(text)
    intrinsics = read_intrinsics(path)
    assert intrinsics.format == format_name
    values = intrinsics.values
    assert (values["fx"], values["fy"], values["cx"], values["cy"]) == (FX, FY, CX, CY)
    stated = (values.get("width"), values.get("height"))
    assert stated == (size or (None, None))
    camera = image_camera(intrinsics, (H, W), Path("depth.png"))
    assert (camera.fx, camera.fy, camera.cx, camera.cy) == (FX, FY, CX, CY)


def test_graspnet_meta_mat_gives_the_matrix_and_the_depth_scale(tmp_path):
    path = tmp_path / "meta.mat"
    savemat(path, {"intrinsic_matrix": np.array(K), "factor_depth": np.array([[1000.0]])})
    intrinsics = read_intrinsics(path)
    assert intrinsics.format == "GraspNet meta.mat"
    assert intrinsics.values == {"fx": FX, "fy": FY, "cx": CX, "cy": CY}
    assert intrinsics.depth_scale == pytest.approx(0.001)


def test_a_graspnet_camk_npy_is_its_camera_matrix(tmp_path):
    np.save(tmp_path / "camK.npy", np.array(K))
    intrinsics = read_intrinsics(tmp_path / "camK.npy")
    assert intrinsics.values == {"fx": FX, "fy": FY, "cx": CX, "cy": CY}
    np.save(tmp_path / "camK.npy", np.zeros(4))
    with pytest.raises(IntrinsicsError, match=r"camK.npy: an array of float64 \(4,\); expected"):
        read_intrinsics(tmp_path / "camK.npy")


def test_a_graspnet_meta_mat_without_a_matrix_names_what_it_holds(tmp_path):
    path = tmp_path / "meta.mat"
    savemat(path, {"poses": np.zeros((3, 4, 1))})
    with pytest.raises(
        IntrinsicsError, match=r"meta.mat: no intrinsic_matrix .*\(variables: poses\)"
    ):
        read_intrinsics(path)


def test_a_camera_info_message_of_ros1_and_ros2_gives_its_camera():
    from rosbags.typesys import Stores, get_typestore

    for store, field in ((Stores.ROS2_HUMBLE, "k"), (Stores.ROS1_NOETIC, "K")):
        message = camera_info(get_typestore(store).types, CAMERA)
        assert hasattr(message, field)
        intrinsics = intrinsics_from_message(message)
        assert intrinsics.values == {
            "fx": FX,
            "fy": FY,
            "cx": CX,
            "cy": CY,
            "width": W,
            "height": H,
        }


def test_an_uncalibrated_camera_info_is_refused():
    from rosbags.typesys import Stores, get_typestore

    types = get_typestore(Stores.ROS2_HUMBLE).types
    with pytest.raises(IntrinsicsError, match="uncalibrated camera"):
        intrinsics_from_message(camera_info(types, CAMERA, k=[0.0] * 9))


def test_a_resolution_the_file_states_must_be_the_frames_and_the_file_is_named_first(tmp_path):
    path = tmp_path / "camera_info.yaml"
    path.write_text(CAMERA_CALIBRATION_YAML)
    with pytest.raises(IntrinsicsError) as error:
        image_camera(read_intrinsics(path), (720, 1280), Path("scene/depth.png"))
    message = str(error.value)
    assert message.startswith(f"--intrinsics {path}")
    assert "describe a 640x480 image but scene/depth.png is 1280x720" in message


def test_a_principal_point_outside_the_frame_names_the_intrinsics_file(tmp_path):
    path = tmp_path / "cam.json"
    path.write_text(json.dumps({"fx": FX, "fy": FY, "cx": 900, "cy": CY}))
    with pytest.raises(IntrinsicsError, match=r"cam.json: .*principal point \(cx 900"):
        image_camera(read_intrinsics(path), (H, W), Path("depth.png"))


MALFORMED = {
    "boolean_focal": (json.dumps({"fx": True, "fy": FY, "cx": CX, "cy": CY}), "fx is true"),
    "string_focal": (json.dumps({"fx": "615", "fy": FY, "cx": CX, "cy": CY}), 'fx is "615"'),
    "nan_centre": ('{"fx": 600, "fy": 600, "cx": NaN, "cy": 240}', "cx is nan"),
    "infinite_focal": ('{"fx": Infinity, "fy": 600, "cx": 320, "cy": 240}', "fx is inf"),
    "zero_focal": (
        json.dumps({"fx": 0, "fy": 100, "cx": CX, "cy": CY}),
        "fx 0, fy 100: focal lengths must be > 0",
    ),
    "negative_focal": (
        json.dumps({"fx": FX, "fy": -3, "cx": CX, "cy": CY}),
        "focal lengths must be > 0",
    ),
    "tiny_focal": (
        json.dumps({"fx": 1e-300, "fy": FY, "cx": CX, "cy": CY}),
        "focal lengths below 1 px are no camera's",
    ),
    "missing_field": (json.dumps({"fx": FX, "cy": CY}), "missing fy, cx"),
    "deep_nesting": ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
    "deep_yaml": ("a: " + "[" * 20_000 + "]" * 20_000, "intrinsics"),
    "not_json": ('{"fx": 600,', "not valid JSON"),
    "json_list": (json.dumps([1, 2, 3]), "none of the formats read"),
    "unknown_keys": (json.dumps({"focal": 600}), "none of the formats read"),
    "transposed_k": (json.dumps({"K": np.array(K).T.tolist()}), "K read row-major is not a camera"),
    "row_major_open3d": (
        json.dumps({"width": W, "height": H, "intrinsic_matrix": FLAT}),
        "intrinsic_matrix read column-major (Open3D) is not a camera matrix",
    ),
    "short_k": (json.dumps({"K": [FX, 0, CX]}), "K has 3 numbers; expected a 3x3"),
    "fractional_width": (
        json.dumps({"fx": FX, "fy": FY, "cx": CX, "cy": CY, "width": 640.5}),
        "width is 640.5",
    ),
    "empty": ("", "an empty file"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_a_malformed_file_is_one_intrinsics_error_naming_the_file(tmp_path, case):
    text, message = MALFORMED[case]
    path = tmp_path / f"{case}.json"
    path.write_text(text)
    with pytest.raises(IntrinsicsError) as error:
        read_intrinsics(path)
    assert str(error.value).startswith(f"--intrinsics {path}: ")
    assert message in str(error.value)
    assert "\n" not in str(error.value)


def test_a_binary_file_and_a_missing_file_are_one_line(tmp_path):
    binary = tmp_path / "camera.json"
    binary.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(IntrinsicsError, match=r"camera.json: a binary file, not intrinsics"):
        read_intrinsics(binary)
    with pytest.raises(IntrinsicsError, match=r"missing.json: cannot read the file"):
        read_intrinsics(tmp_path / "missing.json")
    not_mat = tmp_path / "meta.mat"
    not_mat.write_bytes(b"\x00\x01 not matlab")
    with pytest.raises(IntrinsicsError, match=r"meta.mat: not a readable MATLAB file"):
        read_intrinsics(not_mat)


def test_a_file_in_no_format_names_every_format_read(tmp_path):
    path = tmp_path / "camera.yaml"
    path.write_text("camera: realsense\nserial: 1234\n")
    with pytest.raises(IntrinsicsError) as error:
        read_intrinsics(path)
    for name in FORMATS:
        assert name in str(error.value)


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    import torch
    from test_export import write_checkpoint

    path = tmp_path_factory.mktemp("model") / "tiny.ckpt"
    torch.manual_seed(0)
    write_checkpoint(path, name="ggcnn2", modality="rgbd", size=32)
    return path


@pytest.mark.parametrize(
    ("intrinsics", "message"),
    [
        (
            {"fx": True, "fy": 100, "cx": 47.5, "cy": 35.5},
            "intr.json: fx is true; expected a number",
        ),
        (
            {"fx": 100, "fy": 100, "cx": 47.5, "cy": 35.5, "width": 640, "height": 480},
            "intr.json (fx/fy/cx/cy JSON or YAML): describe a 640x480 image but",
        ),
        ({"fx": 1e-300, "fy": 100, "cx": 47.5, "cy": 35.5}, "intr.json: fx 1e-300, fy 100: focal"),
    ],
    ids=["boolean", "resolution", "tiny_focal"],
)
def test_pegg_predict_names_the_intrinsics_file_in_one_line_and_writes_nothing(
    model, tmp_path, capsys, monkeypatch, intrinsics, message
):
    import cv2

    from pegg.cli.predict import main

    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    cv2.imwrite(str(tmp_path / "color.png"), np.zeros((72, 96, 3), np.uint8))
    cv2.imwrite(str(tmp_path / "depth.png"), np.full((72, 96), 500, np.uint16))
    (tmp_path / "intr.json").write_text(json.dumps(intrinsics))
    argv = [str(model), str(tmp_path), "--depth-scale", "0.001", "--scale", "0.004", "--quiet"]
    with pytest.raises(SystemExit) as code:
        main([*argv, "--intrinsics", str(tmp_path / "intr.json"), "--out", str(tmp_path / "o")])
    assert code.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("pegg: intrinsics error: --intrinsics ") and message in err, err
    assert "\n" not in err and not (tmp_path / "o").exists()
