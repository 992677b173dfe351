"""ROS 2 adapters: the simulator and recorder nodes, their parameters, messages,
schedule and diagnostics, and the main job that launches them. The only layer that
imports rclpy."""
