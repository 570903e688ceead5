"""Frames from a recorded ROS 1 ``.bag`` file or ROS 2 bag folder (``rosbags``, the ``ros``
extra; no ROS installation needed).

Colour comes from a ``sensor_msgs/Image`` (``rgb8``, ``bgr8``, ...) or ``CompressedImage``
topic, depth from a depth topic registered to the colour camera (a RealSense driver's
``aligned_depth_to_color``; ``16UC1`` millimetres, ``32FC1`` metres or ``compressedDepth``),
intrinsics from the colour camera's ``CameraInfo`` topic (or a file). Each colour image is
matched with the depth image nearest in header time, within ``tolerance_s``; colour images
without one are skipped and counted (:attr:`BagSource.skipped`). Topics that are not given
are found when the bag leaves no doubt (one colour, one depth, one camera info topic, or the
``aligned`` depth and the colour camera's own info); otherwise the error lists them.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Generator, Iterator
from itertools import islice
from pathlib import Path
from typing import Any

from pegg.inference.errors import BackendUnavailable, InputError
from pegg.inference.files.frames import image_camera
from pegg.inference.files.intrinsics import Intrinsics, intrinsics_from_message
from pegg.sources.frame import CameraFrame
from pegg.sources.messages import colour_rgb, depth_metres, stamp_ns

__all__ = ["BagSource", "IMAGE_TYPES", "INFO_TYPE"]

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
INFO_TYPE = "sensor_msgs/msg/CameraInfo"
MAX_PENDING = 64  # colour images waiting for their depth before the oldest is given up


def _reader(path: Path) -> Any:
    try:
        from rosbags.highlevel import AnyReader
    except ImportError:
        raise BackendUnavailable(
            "reading ROS bags needs rosbags: pip install 'pegg[ros]'"
        ) from None
    from rosbags.typesys import Stores, get_typestore

    if not path.exists():
        raise InputError(f"--bag {path}: no such bag file or folder")
    try:
        # ROS 1 bags embed their message definitions; a ROS 2 bag without them reads as Humble
        reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except Exception as error:  # rosbags raises its own errors per storage format
        first = (str(error).splitlines() or [type(error).__name__])[0]
        raise InputError(f"--bag {path}: not a readable ROS 1 or ROS 2 bag ({first})") from None
    return reader


class BagSource:
    """The frames of the bag ``path`` (module docstring).

    ``colour_topic``, ``depth_topic``, ``info_topic``: the topics (found when ``None`` and
    unambiguous); ``intrinsics``: a file's intrinsics instead of a CameraInfo topic;
    ``depth_scale``: metres per unit of integer depth (default ROS's millimetre);
    ``tolerance_s``: the largest colour-depth time difference of a frame; ``max_frames``:
    stop after so many frames."""

    def __init__(
        self,
        path: Path,
        colour_topic: str | None = None,
        depth_topic: str | None = None,
        info_topic: str | None = None,
        intrinsics: Intrinsics | None = None,
        depth_scale: float | None = None,
        tolerance_s: float = 0.02,
        max_frames: int | None = None,
    ) -> None:
        if not tolerance_s >= 0:
            raise InputError(f"--sync-tolerance {tolerance_s}: expected seconds >= 0")
        if depth_scale is not None and not depth_scale > 0:
            raise InputError(f"--depth-scale {depth_scale}: expected metres per unit > 0")
        self.path, self.intrinsics, self.depth_scale = Path(path), intrinsics, depth_scale
        self.tolerance_ns = int(round(tolerance_s * 1e9))
        self.max_frames = max_frames
        reader = _reader(self.path)
        try:
            topics = {name: info.msgtype for name, info in reader.topics.items()}
            counts = {name: info.msgcount for name, info in reader.topics.items()}
        finally:
            reader.close()
        self.colour_topic, self.depth_topic = self._image_topics(topics, colour_topic, depth_topic)
        self.info_topic = None if intrinsics is not None else self._info_topic(topics, info_topic)
        self.count: int | None = counts[self.colour_topic]
        if max_frames is not None:
            self.count = min(self.count, max_frames)
        self.skipped = 0

    def describe(self) -> str:
        info = self.info_topic or (self.intrinsics.describe() if self.intrinsics else "")
        return f"{self.path}: {self.colour_topic} + {self.depth_topic}, camera {info}"

    def _listing(self, topics: dict[str, str], types: tuple[str, ...]) -> str:
        names = [t for t in sorted(topics) if topics[t] in types]
        found = [f"{t} ({topics[t].rsplit('/', 1)[-1]})" for t in names]
        return ", ".join(found) or "none"

    def _image_topics(
        self, topics: dict[str, str], colour: str | None, depth: str | None
    ) -> tuple[str, str]:
        images = [t for t in sorted(topics) if topics[t] in IMAGE_TYPES]
        for flag, topic in (("--colour-topic", colour), ("--depth-topic", depth)):
            if topic is not None and topics.get(topic) not in IMAGE_TYPES:
                state = "is not in the bag" if topic not in topics else f"is a {topics[topic]}"
                raise InputError(
                    f"--bag {self.path}: {flag} {topic} {state}; its image topics: "
                    f"{self._listing(topics, IMAGE_TYPES)}"
                )
        if depth is None:
            depths = [t for t in images if "depth" in t.lower() and t != colour]
            aligned = [t for t in depths if "align" in t.lower()]
            if len(aligned) == 1:
                depth = aligned[0]
            elif len(depths) == 1:
                depth = depths[0]
        if colour is None:
            colours = [t for t in images if "depth" not in t.lower() and t != depth]
            colour = colours[0] if len(colours) == 1 else None
        if colour is None or depth is None:
            missing = "--colour-topic" if colour is None else "--depth-topic"
            raise InputError(
                f"--bag {self.path}: give {missing} (image topics: "
                f"{self._listing(topics, IMAGE_TYPES)})"
            )
        return colour, depth

    def _info_topic(self, topics: dict[str, str], info: str | None) -> str:
        infos = [t for t in sorted(topics) if topics[t] == INFO_TYPE]
        if info is not None:
            if topics.get(info) != INFO_TYPE:
                raise InputError(
                    f"--bag {self.path}: --info-topic {info} is not a CameraInfo topic of the "
                    f"bag (its CameraInfo topics: {', '.join(infos) or 'none'})"
                )
            return info
        own = self.colour_topic.rsplit("/", 1)[0] + "/camera_info"
        if own in infos:
            return own
        if len(infos) == 1:
            return infos[0]
        raise InputError(
            f"--bag {self.path}: give --info-topic, the colour camera's CameraInfo (found: "
            f"{', '.join(infos) or 'none'}), or --intrinsics FILE"
        )

    def _frame(self, index: int, colour: Any, depth: Any, info: Intrinsics) -> CameraFrame:
        rgb = colour_rgb(colour, f"--colour-topic {self.colour_topic}")
        metres = depth_metres(depth, self.depth_scale, f"--depth-topic {self.depth_topic}")
        if metres.shape != rgb.shape[:2]:
            raise InputError(
                f"--bag {self.path}: depth {self.depth_topic} is {metres.shape[1]}x"
                f"{metres.shape[0]} but colour {self.colour_topic} is {rgb.shape[1]}x"
                f"{rgb.shape[0]}; record the depth aligned to colour (a RealSense driver's "
                "aligned_depth_to_color topic, align_depth:=true)"
            )
        camera = image_camera(info, rgb.shape, Path(f"colour topic {self.colour_topic}"))
        return CameraFrame(
            f"{index:06d}", rgb, metres, camera, stamp_ns(colour), str(colour.header.frame_id)
        )

    def __iter__(self) -> Iterator[CameraFrame]:
        frames = self._matched()
        try:
            yield from islice(frames, self.max_frames)
        finally:
            frames.close()  # the bag's reader closes as soon as enough frames were given

    def _matched(self) -> Generator[CameraFrame, None, None]:
        """Every colour image of the bag with its depth, in order (:meth:`_match`)."""
        reader = _reader(self.path)
        wanted = {self.colour_topic, self.depth_topic, self.info_topic} - {None}
        colours: deque[tuple[int, Any]] = deque()
        depths: deque[tuple[int, Any]] = deque()
        latest_depth = -1
        info = self.intrinsics
        emitted = 0
        self.skipped = 0
        try:
            connections = [c for c in reader.connections if c.topic in wanted]
            for connection, _, raw in reader.messages(connections=connections):
                if connection.topic == self.info_topic:  # the first CameraInfo serves all
                    if info is None:
                        message = reader.deserialize(raw, connection.msgtype)
                        info = intrinsics_from_message(message, f"--info-topic {self.info_topic}")
                    continue
                message = reader.deserialize(raw, connection.msgtype)
                stamp = stamp_ns(message)
                if connection.topic == self.colour_topic:
                    colours.append((stamp, message))
                else:
                    depths.append((stamp, message))
                    latest_depth = max(latest_depth, stamp)
                while (
                    colours
                    and info is not None
                    and (
                        latest_depth > colours[0][0] + self.tolerance_ns
                        or len(colours) > MAX_PENDING
                    )
                ):
                    frame = self._match(colours.popleft(), depths, emitted, info)
                    if frame is not None:
                        yield frame
                        emitted += 1
            if colours and info is None:
                raise InputError(
                    f"--bag {self.path}: no CameraInfo message on {self.info_topic}; give "
                    "--info-topic or --intrinsics FILE"
                )
            while colours and info is not None:
                frame = self._match(colours.popleft(), depths, emitted, info)
                if frame is not None:
                    yield frame
                    emitted += 1
        finally:
            reader.close()

    def _match(
        self, colour: tuple[int, Any], depths: deque[tuple[int, Any]], index: int, info: Intrinsics
    ) -> CameraFrame | None:
        """The frame of ``colour`` and the depth nearest in time (used depths and older ones
        are dropped), or ``None`` (counted in :attr:`skipped`) without one within tolerance."""
        stamp, message = colour
        while depths and depths[0][0] < stamp - self.tolerance_ns:
            depths.popleft()
        best = min(range(len(depths)), key=lambda i: abs(depths[i][0] - stamp), default=None)
        if best is None or abs(depths[best][0] - stamp) > self.tolerance_ns:
            self.skipped += 1
            return None
        depth = depths[best][1]
        for _ in range(best + 1):
            depths.popleft()
        return self._frame(index, message, depth, info)
