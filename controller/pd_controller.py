"""ROS 2 node 'pd_controller': the spec's PD attitude law on /spacecraft/odom (paper Sec. 6).

    torque.z = clip(kp (yaw_ref - yaw) - kd yaw_rate, -max_torque, +max_torque)

Parameters (read at start) are entries of spacecraft_sim's schema
(``spacecraft_sim.config.schema``), declared by the simulator's own helper
(``spacecraft_sim.ros.params.declare_schema``), so defaults, ranges and error messages are
the simulator's: ``control.kp``, ``control.kd``, ``control.yaw_ref`` (shared with the
in-model PD of offline runs), ``control.rate`` (0 = answer each odometry message, for
lockstep) and ``control.max_torque``; see the README's parameter table. A bad value exits
with status 2 and one message naming the parameter, the value and the allowed range.

Publishes /spacecraft/torque_command (geometry_msgs/WrenchStamped, frame ``hub``) with
header.stamp = the stamp of the odometry it answered, which is what the simulator's lockstep
mode waits for. With ``control.rate`` > 0 the timer runs on the node clock, so it follows
/clock under ``use_sim_time``.

Run: ``python -m spacecraft_sim_controller.pd_controller --ros-args -p control.rate:=0.0``.
"""
from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry

from spacecraft_sim.errors import ConfigError
from spacecraft_sim.ros.params import declare_schema
from spacecraft_sim.jit import interpreted
from spacecraft_sim.model.quaternion import quaternion_yaw
from spacecraft_sim.model.laws import pd_torque

_pd_torque = interpreted(pd_torque)      # the model's PD law, uncompiled (no compile delay)

NODE = 'pd_controller'


yaw_of = quaternion_yaw      # yaw of the odometry orientation (z, w)


def pd_law(yaw: float, yaw_rate: float, kp: float = 1000.0, kd: float = 200.0,
           yaw_ref: float = 0.0, max_torque: float = 1e4) -> float:
    """tau = clip(kp (yaw_ref - yaw) - kd yaw_rate, +-max_torque) [N m]."""
    tau = _pd_torque(yaw, yaw_rate, kp, kd, yaw_ref, 0.0)
    return max(-max_torque, min(max_torque, tau))


class PDController(Node):
    """The PD node; raises ConfigError for a bad parameter (before any topic is created)."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE, **kwargs)
        cfg = declare_schema(self, NODE)
        self.kp, self.kd = cfg['control.kp'], cfg['control.kd']
        self.yaw_ref = cfg['control.yaw_ref']
        self.rate, self.max_torque = cfg['control.rate'], cfg['control.max_torque']
        self.last = None
        self.sent = 0
        qos = QoSProfile(depth=100)
        self.pub = self.create_publisher(WrenchStamped, '/spacecraft/torque_command', qos)
        self.create_subscription(Odometry, '/spacecraft/odom', self._on_odom, qos)
        if self.rate > 0:
            self.create_timer(1.0 / self.rate, self._on_timer)
        self.get_logger().info(
            f'PD kp {self.kp:g}, kd {self.kd:g}, yaw_ref {self.yaw_ref:g}, '
            + (f'rate {self.rate:g} Hz' if self.rate > 0 else 'one command per odometry'))

    def command(self, odom: Odometry) -> WrenchStamped:
        o = odom.pose.pose.orientation
        tau = pd_law(yaw_of(o.z, o.w), odom.twist.twist.angular.z, self.kp, self.kd,
                     self.yaw_ref, self.max_torque)
        msg = WrenchStamped()
        msg.header.stamp = odom.header.stamp
        msg.header.frame_id = 'hub'
        msg.wrench.torque.z = tau
        return msg

    def _on_odom(self, msg: Odometry) -> None:
        self.last = msg
        if self.rate <= 0:
            self.pub.publish(self.command(msg))
            self.sent += 1

    def _on_timer(self) -> None:
        if self.last is not None:
            self.pub.publish(self.command(self.last))
            self.sent += 1


def main(args=None) -> int:
    rclpy.init(args=args)
    node = None
    try:
        try:
            node = PDController()
        except ConfigError as err:
            rclpy.logging.get_logger(NODE).error(str(err))
            return 2
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
