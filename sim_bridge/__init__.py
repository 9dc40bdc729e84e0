"""PyBullet SEA biped and its ROS 2 bridge (ros2_control-like interface)."""
