"""A ROS 2 node publishing grasp poses: a thin ``rclpy`` wrapper of
:class:`pegg.ros.adapter.GraspAdapter` (``rclpy`` and ``message_filters`` come with a ROS 2
installation; they are imported only when the node starts).

Subscribes the colour and depth ``sensor_msgs/Image`` topics (depth registered to colour;
matched by ``message_filters.ApproximateTimeSynchronizer`` within ``--sync-tolerance``
seconds) and the colour camera's ``CameraInfo``; publishes ``~/grasps``
(``geometry_msgs/PoseArray``, best first, in the colour image's frame), ``~/best_grasp``
(``geometry_msgs/PoseStamped``) and ``~/grasps_image`` (``sensor_msgs/Image``, ``rgb8``).
Options (``--help``) are pegg's; anything after ``--ros-args`` goes to ROS::

    python -m pegg.ros.node --model pretrained:real_pegg_rgbd --backend openvino \\
        --colour-topic /camera/camera/color/image_raw \\
        --depth-topic /camera/camera/aligned_depth_to_color/image_raw \\
        --info-topic /camera/camera/color/camera_info
"""

from __future__ import annotations

import argparse
import array as array_module
import sys
from typing import Any

from pegg.errors import one_line_errors

__all__ = ["main"]


def _pose(message: dict[str, Any], pose_type: Any) -> Any:
    pose = pose_type()
    for axis in "xyz":
        setattr(pose.position, axis, message["pose"]["position"][axis])
    for axis in "xyzw":
        setattr(pose.orientation, axis, message["pose"]["orientation"][axis])
    return pose


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m pegg.ros.node", description="Publish grasp poses of a ROS 2 camera."
    )
    parser.add_argument("--model", default="pretrained:real_pegg_rgbd", help="the network")
    parser.add_argument("--backend", default=None, help="torch, onnxruntime or openvino")
    parser.add_argument("--threads", type=int, default=None, help="CPU threads of the runtime")
    parser.add_argument("--colour-topic", default="/camera/camera/color/image_raw")
    parser.add_argument("--depth-topic", default="/camera/camera/aligned_depth_to_color/image_raw")
    parser.add_argument("--info-topic", default="/camera/camera/color/camera_info")
    parser.add_argument("--top-k", type=int, default=5, help="grasps per frame (default 5)")
    parser.add_argument("--max-opening", default=None, help="the gripper's largest opening: 8cm")
    parser.add_argument("--approach", choices=("camera", "normal"), default="camera")
    parser.add_argument("--sync-tolerance", type=float, default=0.02, help="seconds")
    return parser


@one_line_errors
def main(argv: list[str] | None = None) -> int:
    """Run the node until shut down (module docstring)."""
    options, ros_args = build_parser().parse_known_args(argv)
    # after parsing, so that --help and a bad flag load neither torch nor ROS
    from pegg.inference.errors import BackendUnavailable, InputError
    from pegg.inference.files.records import parse_max_opening
    from pegg.ros.adapter import AdapterResult, GraspAdapter
    from pegg.sources.messages import image_fields

    try:
        import message_filters
        import rclpy
        from geometry_msgs.msg import Pose, PoseArray, PoseStamped
        from rclpy.node import Node
        from sensor_msgs.msg import CameraInfo, Image
    except ImportError as error:
        raise BackendUnavailable(
            f"the ROS 2 node needs rclpy and message_filters ({error.name} is missing): source "
            "your ROS 2 installation first (source /opt/ros/<distro>/setup.bash)"
        ) from None
    try:
        opening = parse_max_opening(options.max_opening) if options.max_opening else None
    except ValueError as error:
        raise InputError(f"--max-opening {error}") from None
    adapter = GraspAdapter.from_model(
        options.model,
        top_k=options.top_k,
        max_opening=opening,
        backend=options.backend,
        threads=options.threads,
        approach=options.approach,
    )

    class GraspNode(Node):
        def __init__(self) -> None:
            super().__init__("pegg_grasps")
            self.adapter = adapter
            self.create_subscription(CameraInfo, options.info_topic, adapter.camera_info, 1)
            colour = message_filters.Subscriber(self, Image, options.colour_topic)
            depth = message_filters.Subscriber(self, Image, options.depth_topic)
            self.sync = message_filters.ApproximateTimeSynchronizer(
                [colour, depth], 5, options.sync_tolerance
            )
            self.sync.registerCallback(self.on_frame)
            self.grasps = self.create_publisher(PoseArray, "~/grasps", 1)
            self.best = self.create_publisher(PoseStamped, "~/best_grasp", 1)
            self.picture = self.create_publisher(Image, "~/grasps_image", 1)

        def on_frame(self, colour: Any, depth: Any) -> None:
            if self.adapter.intrinsics is None:
                self.get_logger().warn(f"waiting for {options.info_topic}", once=True)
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

    rclpy.init(args=[sys.argv[0], *ros_args])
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
