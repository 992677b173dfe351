"""Build the simulator's ROS 2 messages from :class:`simulation.Outputs` (standard types only)."""
from __future__ import annotations

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, WrenchStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from spacecraft_sim.model.quaternion import yaw_quaternion

WORLD = 'world'
HUB = 'hub'


def stamp(t: float) -> Time:
    """Simulation time (s) -> builtin_interfaces/Time (rounded to the nanosecond)."""
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_seconds(s: Time) -> float:
    return s.sec + s.nanosec * 1e-9


def stamp_ns(s: Time) -> int:
    return s.sec * 1_000_000_000 + s.nanosec


def clock(t: float) -> Clock:
    return Clock(clock=stamp(t))


def odometry(o, st: Time) -> Odometry:
    msg = Odometry()
    msg.header.stamp = st
    msg.header.frame_id = WORLD
    msg.child_frame_id = HUB
    p = msg.pose.pose
    p.position.x, p.position.y = o.x, o.y
    p.orientation.z, p.orientation.w = yaw_quaternion(o.yaw)
    msg.twist.twist.linear.x, msg.twist.twist.linear.y = o.vx, o.vy
    msg.twist.twist.angular.z = o.yaw_rate
    return msg


def joint_names(n: int) -> list[str]:
    return [f'deploy_joint_{k}' for k in range(1, n + 1)]


def joint_state(o, st: Time) -> JointState:
    msg = JointState()
    msg.header.stamp = st
    msg.name = joint_names(len(o.theta))
    msg.position = [float(v) for v in o.theta]
    msg.velocity = [float(v) for v in o.theta_rate]
    msg.effort = [float(v) for v in o.joint_torque]     # never empty: rosbags needs it
    return msg


def wrench(st: Time, fx: float, fy: float, tz: float, frame: str = WORLD) -> WrenchStamped:
    msg = WrenchStamped()
    msg.header.stamp = st
    msg.header.frame_id = frame
    msg.wrench.force.x, msg.wrench.force.y = float(fx), float(fy)
    msg.wrench.torque.z = float(tz)
    return msg


def contact_wrenches(o, st: Time) -> list[WrenchStamped]:
    """Per joint: contact force on the journal (world frame) and friction moment."""
    return [wrench(st, f[0], f[1], m) for f, m in zip(o.contact_force, o.friction_moment)]


def hub_wrench(o, st: Time) -> WrenchStamped:
    """Force (world frame) and torque about the hub centre that the arrays exert on the hub."""
    return wrench(st, o.hub_force[0], o.hub_force[1], o.hub_torque)


def _line(ns: str, mid: int, pts, st: Time, rgba, width: float) -> Marker:
    m = Marker()
    m.header.stamp = st
    m.header.frame_id = WORLD
    m.ns, m.id = ns, mid
    m.type, m.action = Marker.LINE_STRIP, Marker.ADD
    m.pose.orientation.w = 1.0
    m.scale.x = width
    m.color = ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
    m.points = [Point(x=float(p[0]), y=float(p[1]), z=0.0) for p in pts]
    return m


def panel_markers(chain, q, st: Time) -> MarkerArray:
    """Hub outline (closed LINE_STRIP) and each panel's centre-line, frame world."""
    hub = list(chain.hub_outline(q))
    arr = MarkerArray()
    arr.markers.append(_line('hub', 0, hub + hub[:1], st, (0.7, 0.7, 0.75, 1.0), 0.02))
    for k, line in enumerate(chain.panel_lines(q), start=1):
        arr.markers.append(_line('panels', k, line, st, (0.15, 0.35, 0.9, 1.0), 0.03))
    return arr


LEVELS = {'OK': DiagnosticStatus.OK, 'WARN': DiagnosticStatus.WARN,
          'ERROR': DiagnosticStatus.ERROR}


def diagnostics(st: Time, level: str, message: str, values: dict,
                name: str = 'spacecraft_sim: simulator') -> DiagnosticArray:
    status = DiagnosticStatus(level=LEVELS[level], name=name, message=message,
                              hardware_id='spacecraft_sim')
    status.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
    msg = DiagnosticArray()
    msg.header.stamp = st
    msg.status = [status]
    return msg
