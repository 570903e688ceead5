"""Camera sources: one interface yielding frames from files, recorded ROS bags or a live
RealSense.

Every source is an iterable of :class:`~pegg.sources.frame.CameraFrame` (colour ``(H, W, 3)``
uint8 RGB, depth ``(H, W)`` float32 metres with holes kept, the frame's
:class:`~pegg.camera.PinholeCamera`, a timestamp and a frame id):

- :class:`~pegg.sources.folder.FolderSource`: files and folders, paired as ``pegg-predict``
  pairs them (:mod:`pegg.inference.files.images`);
- :class:`~pegg.sources.bag.BagSource`: a ROS 1 ``.bag`` or ROS 2 bag folder (``rosbags``,
  the ``ros`` extra): colour and depth ``sensor_msgs/Image`` or ``CompressedImage`` topics
  matched by nearest timestamp, intrinsics from a ``CameraInfo`` topic;
- :class:`~pegg.sources.realsense.RealSenseSource`: a RealSense pipeline (``pyrealsense2``,
  the ``realsense`` extra, imported only when a camera is opened), depth aligned to colour.

ROS message decoding, shared with the ROS adapter (:mod:`pegg.ros`), is
:mod:`pegg.sources.messages`.
"""

from pegg.sources.frame import CameraFrame, FrameSource

__all__ = ["CameraFrame", "FrameSource"]
