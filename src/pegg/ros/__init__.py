"""ROS: a ROS-free adapter from image messages to grasp poses (:mod:`pegg.ros.adapter`) and
the thin ROS 2 node that wraps it (:mod:`pegg.ros.node`, needs ``rclpy``)."""
