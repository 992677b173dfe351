"""The hub attitude as a quaternion about Z, as published on /spacecraft/odom (plain Python:
no numba, so the ROS adapters import it cheaply)."""
from __future__ import annotations

import math


def yaw_quaternion(yaw: float) -> tuple[float, float]:
    """(z, w) of the unit quaternion of a rotation by yaw about Z (x = y = 0): the hub
    attitude as published on /spacecraft/odom."""
    return math.sin(0.5 * yaw), math.cos(0.5 * yaw)


def quaternion_yaw(z: float, w: float) -> float:
    """Yaw of a rotation about Z given by its quaternion's (z, w): 2 atan2(z, w), the
    inverse of :func:`yaw_quaternion`."""
    return 2.0 * math.atan2(z, w)
