"""ROS 2 node 'pd_controller': the spec's PD attitude law on /spacecraft/odom (paper Sec. 6).

    torque.z = clip(kp (yaw_ref - yaw) - kd yaw_rate, -max_torque, +max_torque)

Parameters (double; read at start): ``kp`` [N m/rad] 1000, ``kd`` [N m s/rad] 200,
``yaw_ref`` [rad] 0, ``rate`` [Hz] 100 (0 = answer each odometry message, for lockstep),
``max_torque`` [N m] 1e4. Publishes /spacecraft/torque_command (geometry_msgs/WrenchStamped,
frame ``hub``) with header.stamp = the stamp of the odometry it answered, which is what the
simulator's lockstep mode waits for. With ``rate`` > 0 the timer runs on the node clock, so
it follows /clock under ``use_sim_time``.

Run: ``python -m controller.pd_controller --ros-args -p rate:=0.0``.
"""
from __future__ import annotations

import math
import sys

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry

from spacecraft_sim.jit import interpreted
from spacecraft_sim.model.laws import pd_torque

_pd_torque = interpreted(pd_torque)      # the model's PD law, uncompiled (no compile delay)


def yaw_of(qz: float, qw: float) -> float:
    """Yaw of a quaternion about Z: 2 atan2(z, w)."""
    return 2.0 * math.atan2(qz, qw)


def pd_law(yaw: float, yaw_rate: float, kp: float = 1000.0, kd: float = 200.0,
           yaw_ref: float = 0.0, max_torque: float = 1e4) -> float:
    """tau = clip(kp (yaw_ref - yaw) - kd yaw_rate, +-max_torque) [N m]."""
    tau = _pd_torque(yaw, yaw_rate, kp, kd, yaw_ref, 0.0)
    return max(-max_torque, min(max_torque, tau))


PARAMETERS = {   # name: (default, unit, low, high, description)
    'kp': (1000.0, 'N m/rad', 0.0, 1e9, 'proportional gain'),
    'kd': (200.0, 'N m s/rad', 0.0, 1e9, 'derivative gain'),
    'yaw_ref': (0.0, 'rad', -math.pi, math.pi, 'yaw reference'),
    'rate': (100.0, 'Hz', 0.0, 1e4, 'command rate; 0 = one command per odometry message'),
    'max_torque': (1e4, 'N m', 0.0, 1e9, 'torque saturation'),
}


class PDController(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('pd_controller', **kwargs)
        values = {}
        for name, (default, unit, lo, hi, text) in PARAMETERS.items():
            self.declare_parameter(name, default, ParameterDescriptor(
                description=f'{text} [{unit}]', read_only=True,
                floating_point_range=[FloatingPointRange(from_value=lo, to_value=hi)]))
            values[name] = float(self.get_parameter(name).value)
        self.kp, self.kd, self.yaw_ref = values['kp'], values['kd'], values['yaw_ref']
        self.rate, self.max_torque = values['rate'], values['max_torque']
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
        except (InvalidParameterTypeException, InvalidParameterValueException) as err:
            rclpy.logging.get_logger('pd_controller').error(
                f'{err} (parameters kp, kd, yaw_ref, rate, max_torque are doubles: write 1.0)')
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
