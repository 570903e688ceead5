"""ROS messages of rosbags' type stores (ROS 1 Noetic, ROS 2 Humble) for the source and adapter
tests: headers, CameraInfo, Image and CompressedImage of numpy frames."""

from __future__ import annotations

import cv2
import numpy as np

from pegg.camera import PinholeCamera

ENCODINGS = {"rgb8": (np.uint8, 3), "bgr8": (np.uint8, 3), "16UC1": (np.uint16, 1)}
ENCODINGS |= {"32FC1": (np.float32, 1), "mono8": (np.uint8, 1)}


def header(types, stamp_ns: int, frame_id: str = "camera_color_optical_frame"):
    """A std_msgs/Header of either store (ROS 1 has ``seq``)."""
    header_type, time_type = types["std_msgs/msg/Header"], types["builtin_interfaces/msg/Time"]
    stamp = time_type(stamp_ns // 10**9, stamp_ns % 10**9)
    extra = {"seq": 0} if "seq" in header_type.__dataclass_fields__ else {}
    return header_type(**extra, stamp=stamp, frame_id=frame_id)


def camera_info(types, camera: PinholeCamera, stamp_ns: int = 0, k=None):
    """sensor_msgs/CameraInfo of ``camera`` (``k``: nine numbers instead of its matrix)."""
    info = types["sensor_msgs/msg/CameraInfo"]
    upper = "K" in info.__dataclass_fields__
    matrix = [camera.fx, 0.0, camera.cx, 0.0, camera.fy, camera.cy, 0.0, 0.0, 1.0]
    fields = {
        "d": np.zeros(5),
        "k": np.array(matrix if k is None else k, dtype=np.float64),
        "r": np.eye(3).reshape(-1),
        "p": np.zeros(12),
    }
    roi = types["sensor_msgs/msg/RegionOfInterest"](0, 0, 0, 0, False)
    return info(
        header=header(types, stamp_ns),
        height=camera.height,
        width=camera.width,
        distortion_model="plumb_bob",
        **{(name.upper() if upper else name): value for name, value in fields.items()},
        binning_x=0,
        binning_y=0,
        roi=roi,
    )


def image(types, array: np.ndarray, encoding: str, stamp_ns: int = 0, frame_id: str = "camera"):
    """sensor_msgs/Image of ``array`` in ``encoding`` (rows padded to an even step for 8-bit
    images, as some drivers do)."""
    dtype, channels = ENCODINGS[encoding]
    array = np.ascontiguousarray(array.astype(dtype))
    height, width = array.shape[:2]
    row_bytes = width * channels * array.itemsize
    step = row_bytes + (row_bytes % 2 if dtype == np.uint8 else 0)
    rows = array.reshape(height, row_bytes // array.itemsize).view(np.uint8)
    data = np.zeros((height, step), np.uint8)
    data[:, :row_bytes] = rows
    return types["sensor_msgs/msg/Image"](
        header=header(types, stamp_ns, frame_id),
        height=height,
        width=width,
        encoding=encoding,
        is_bigendian=0,
        step=step,
        data=data.reshape(-1),
    )


def compressed(types, rgb: np.ndarray, stamp_ns: int = 0, suffix: str = ".png"):
    """sensor_msgs/CompressedImage of an RGB frame (image_transport's ``png`` / ``jpeg``)."""
    ok, data = cv2.imencode(suffix, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    assert ok
    return types["sensor_msgs/msg/CompressedImage"](
        header=header(types, stamp_ns), format=f"rgb8; {suffix[1:]} compressed bgr8", data=data
    )


def compressed_depth(types, depth_mm: np.ndarray, stamp_ns: int = 0):
    """sensor_msgs/CompressedImage of 16-bit depth as compressed_depth_image_transport writes
    it: a 12-byte header, then a PNG."""
    ok, data = cv2.imencode(".png", depth_mm.astype(np.uint16))
    assert ok
    payload = np.concatenate([np.zeros(12, np.uint8), data.reshape(-1)])
    return types["sensor_msgs/msg/CompressedImage"](
        header=header(types, stamp_ns), format="16UC1; compressedDepth png", data=payload
    )


def typestore(ros: int):
    """rosbags' type store of ROS 1 Noetic (``ros=1``) or ROS 2 Humble (``ros=2``)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS1_NOETIC if ros == 1 else Stores.ROS2_HUMBLE)


def write_bag(path, ros: int, messages) -> None:
    """A ROS 1 ``.bag`` (``ros=1``) or ROS 2 bag folder of ``messages``: ``(topic, msgtype,
    stamp_ns, message)`` in order, written with rosbags' writers."""
    store = typestore(ros)
    if ros == 1:
        from rosbags.rosbag1 import Writer as Writer1

        writer = Writer1(path)
        serialise = store.serialize_ros1
    else:
        from rosbags.rosbag2 import Writer as Writer2

        writer = Writer2(path, version=9)
        serialise = store.serialize_cdr
    connections = {}
    with writer:
        for topic, msgtype, stamp, message in messages:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(connections[topic], stamp, serialise(message, msgtype))
