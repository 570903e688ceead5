"""A ROS 2 node publishing grasp poses: a thin ``rclpy`` wrapper of
:class:`pegg.ros.adapter.GraspAdapter` (``rclpy`` and ``message_filters`` come with a ROS 2
installation; they are imported only when the node starts).

Subscribes ``colour/image_raw`` and ``depth/image_raw`` (``sensor_msgs/Image``, depth
registered to colour; matched by ``message_filters.ApproximateTimeSynchronizer`` within
``sync_tolerance`` seconds) and ``colour/camera_info``; publishes ``~/grasps``
(``geometry_msgs/PoseArray``, best first), ``~/best_grasp`` (``geometry_msgs/PoseStamped``)
and ``~/grasps_image`` (``sensor_msgs/Image``, ``rgb8``). Parameters: ``model`` (a checkpoint,
an export or ``pretrained:NAME``), ``backend``, ``threads``, ``top_k``, ``max_opening``
(``8cm``), ``approach`` (``camera`` or ``normal``), ``sync_tolerance``. Launch (remap the
topics to your camera's)::

    python -m pegg.ros.node --ros-args -p model:=pretrained:real_pegg_rgbd \\
        -p backend:=openvino -r colour/image_raw:=/camera/camera/color/image_raw \\
        -r depth/image_raw:=/camera/camera/aligned_depth_to_color/image_raw \\
        -r colour/camera_info:=/camera/camera/color/camera_info
"""

from __future__ import annotations

import array as array_module
import sys
from typing import Any

from pegg.inference.errors import InputError
from pegg.inference.grasp_records import parse_max_opening
from pegg.ros.adapter import AdapterResult, GraspAdapter
from pegg.sources.messages import image_fields

__all__ = ["main"]


def _pose(message: dict[str, Any], pose_type: Any) -> Any:
    pose = pose_type()
    for axis in "xyz":
        setattr(pose.position, axis, message["pose"]["position"][axis])
    for axis in "xyzw":
        setattr(pose.orientation, axis, message["pose"]["orientation"][axis])
    return pose


def main(argv: list[str] | None = None) -> int:
    """Run the node until shut down (module docstring)."""
    import message_filters
    import rclpy
    from geometry_msgs.msg import Pose, PoseArray, PoseStamped
    from rclpy.node import Node
    from sensor_msgs.msg import CameraInfo, Image

    class GraspNode(Node):
        def __init__(self) -> None:
            super().__init__("pegg_grasps")
            get = self.declare_parameter
            model = get("model", "pretrained:real_pegg_rgbd").value
            backend = get("backend", "").value or None
            threads = get("threads", 0).value or None
            top_k = int(get("top_k", 5).value)
            opening = get("max_opening", "").value
            approach = get("approach", "camera").value
            tolerance = float(get("sync_tolerance", 0.02).value)
            self.adapter = GraspAdapter.from_model(
                model,
                top_k=top_k,
                max_opening=parse_max_opening(opening) if opening else None,
                backend=backend,
                threads=threads,
                approach=approach,
            )
            self.create_subscription(CameraInfo, "colour/camera_info", self.adapter.camera_info, 1)
            colour = message_filters.Subscriber(self, Image, "colour/image_raw")
            depth = message_filters.Subscriber(self, Image, "depth/image_raw")
            self.sync = message_filters.ApproximateTimeSynchronizer([colour, depth], 5, tolerance)
            self.sync.registerCallback(self.on_frame)
            self.grasps = self.create_publisher(PoseArray, "~/grasps", 1)
            self.best = self.create_publisher(PoseStamped, "~/best_grasp", 1)
            self.picture = self.create_publisher(Image, "~/grasps_image", 1)

        def on_frame(self, colour: Any, depth: Any) -> None:
            if self.adapter.intrinsics is None:
                self.get_logger().warn("waiting for colour/camera_info", once=True)
                return
            try:
                result: AdapterResult = self.adapter.process(colour, depth)
            except InputError as error:
                self.get_logger().error(str(error), throttle_duration_sec=5.0)
                return
            header = colour.header
            header.frame_id = result.frame_id
            array = PoseArray(header=header, poses=[_pose(m, Pose) for m in result.messages])
            self.grasps.publish(array)
            if result.messages:
                self.best.publish(PoseStamped(header=header, pose=array.poses[0]))
            fields = image_fields(result.picture)
            fields["data"] = array_module.array("B", fields["data"].tobytes())
            self.picture.publish(Image(header=header, **fields))

    rclpy.init(args=argv)
    node = GraspNode()
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
