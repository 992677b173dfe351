"""ROS 2 node 'simulator': the spacecraft model paced to the wall clock, standard messages only.

Run: ``python -m spacecraft_sim.ros.simulator_node --ros-args --params-file config/rigid_ideal.yaml``
(or ``ros2 run spacecraft_sim simulator ...``). Every key of ``schema.py`` is a parameter
(``ros_params.py``); a bad value makes the node log one message naming the parameter, the
value and the allowed range, and exit with status 2.

Design: one stepping thread owns the time line. It advances the Simulation from event to
event in simulated time (publish ticks k / publish_rate, marker ticks, lockstep control
boundaries, and at most MAX_CHUNK apart; ``sim_schedule.py``), sleeps until the wall clock
has caught up with ``sim_t / real_time_factor`` (no sleep for factor 0), then publishes what
is due, stamped with simulation time. So ``publish_rate`` and ``marker_rate`` count per
simulated second (equal to wall Hz at factor 1) and stamps are exact multiples of the
period. Subscriptions, services, parameter changes and the 1 Hz diagnostics
(``sim_diagnostics.py``) run in the executor (main thread); shared state is guarded by one
Condition.

Lockstep (``lockstep: true``): at each control boundary t = k control_period the node
publishes /clock and /spacecraft/odom stamped t, then advances only after a
/spacecraft/torque_command whose header.stamp equals t (the command for [t, t + period));
the odometry is republished every LOCKSTEP_RESEND s of wall time while it waits, so a
message lost before discovery completes does not deadlock the loop. Odometry is published
only at control boundaries in this mode; command_timeout does not apply.
"""
from __future__ import annotations

import math
import sys
import threading
import time

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rcl_interfaces.msg import SetParametersResult
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger
from visualization_msgs.msg import MarkerArray

from spacecraft_sim.ros import messages as rm
from spacecraft_sim.config.loader import ConfigError
from spacecraft_sim.ros.params import declare_schema, runtime_check
from spacecraft_sim.ros.diagnostics import NodeSnapshot, diagnostic_status
from spacecraft_sim.ros.schedule import EventSchedule
# .simulation (numpy/numba model) is imported in SimulatorNode.__init__, after rclpy.init has
# installed its signal handlers: a SIGINT during a slow import (a numba compile) is not lost.

LOCKSTEP_RESEND = 0.25     # s wall: odometry resend period while waiting for a command
BEHIND_RESYNC = 1.0        # s wall behind schedule after which pacing re-anchors


class SimulatorNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('simulator', **kwargs)
        self.cfg = cfg = declare_schema(self)           # ConfigError on a bad parameter
        from spacecraft_sim.simulation import Simulation, SolverError
        self._solver_error = SolverError
        self.n = cfg.n_panels
        self._joint_models = tuple(cfg[f'joint_{k}.model'] for k in range(1, self.n + 1))
        if cfg['solver.backend'] == 'numba':    # compile before real-time pacing starts
            from spacecraft_sim.solver import warm_up
            self.get_logger().info(f'numba kernels ready in {warm_up():.1f} s')
        self.sim = Simulation(cfg)
        self.lockstep = cfg['lockstep']
        self.control_period = cfg['control_period']
        self.command_timeout = cfg['command_timeout']
        self.max_command_torque = cfg['max_command_torque']
        self.rtf = cfg['real_time_factor']
        self.paused = cfg['pause']
        self.schedule = EventSchedule(self.sim.t, cfg['publish_rate'], 1.0 / cfg['marker_rate'],
                                      self.control_period, self.lockstep)

        self._cv = threading.Condition()
        self._stop = threading.Event()
        self._thread = None
        self.failure = None                      # (t, reason) after a SolverError
        self.rejected = 0
        self.last_rejection = ''
        self._command = 0.0
        self._command_wall = None                # monotonic receive time of the held command
        self._timed_out = False
        self._lock_cmds: dict[int, float] = {}   # lockstep: stamp ns -> torque
        self.last_outputs = None
        self._odom_walls: list[float] = []      # wall times of the odometry publications
        self._reset_schedule()                  # (since the last diagnostics or anchor)
        self._diag_prev = None

        qos = QoSProfile(depth=100)
        self.pub_clock = self.create_publisher(ClockMsg, '/clock', qos)
        self.pub_odom = self.create_publisher(Odometry, '/spacecraft/odom', qos)
        self.pub_joints = self.create_publisher(JointState, '/spacecraft/joint_states', qos)
        self.pub_contact = [self.create_publisher(
            WrenchStamped, f'/spacecraft/joint_{k}/contact', qos) for k in range(1, self.n + 1)]
        self.pub_hub = self.create_publisher(WrenchStamped, '/spacecraft/hub_wrench', qos)
        self.pub_markers = self.create_publisher(MarkerArray, '/spacecraft/panels', 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_subscription(WrenchStamped, '/spacecraft/torque_command',
                                 self._on_command, qos)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_service(SetBool, '~/pause', self._on_pause)
        self.create_timer(1.0, self._publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.get_logger().info(
            f"scenario {cfg['scenario']}: {cfg['panels.model']} panels x {self.n}, "
            f"dt {cfg['dt']:g} s, real_time_factor {self.rtf:g}, publish_rate "
            f"{cfg['publish_rate']:g} Hz{', lockstep every %g s' % self.control_period if self.lockstep else ''}")

    # --- schedule -------------------------------------------------------------------------
    def _reset_schedule(self) -> None:
        """Event indices from the current sim time (call with the lock held)."""
        self.schedule.reset(self.sim.t)
        self._phase = 'publish'
        self._due = None                         # events taken by _advance, not yet published
        self._await_ns = None
        self._anchor()

    def _anchor(self) -> None:
        self._wall0, self._sim0 = time.monotonic(), self.sim.t
        self._diag_prev = None
        self._odom_walls = []

    # --- stepping thread ------------------------------------------------------------------
    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name='stepping', daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        with self._cv:
            self._cv.notify_all()
        if self._thread is not None:
            self._thread.join(timeout=5.0)

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                phase = self._phase
                if phase == 'publish':
                    self._publish_due()
                elif phase == 'await':
                    self._await_command()
                elif phase == 'advance':
                    self._advance()
                elif phase == 'pace':
                    self._pace()
        except Exception as err:    # publishing after shutdown, or a bug: never hang the node
            if not self._stop.is_set() and rclpy.ok(context=self.context):
                self.get_logger().error(f'stepping thread stopped: {type(err).__name__}: {err}')
                with self._cv:
                    self.failure = (self.sim.t, f'internal error: {err}')

    def _take_due(self) -> tuple:
        """(t, publish, marker, control boundary, outputs or None, q or None) of the events
        due now (lock held). _advance calls it before pacing, so that the ~0.5 ms of
        Simulation.outputs() is spent before the sleep, not between wake-up and publish."""
        t = self.sim.t
        pub, mark, ctrl = self.schedule.take_due(t)
        o = self.sim.outputs() if (pub or mark or ctrl) else None
        return t, pub, mark, ctrl, o, self.sim.solver.q.copy() if mark else None

    def _publish_due(self) -> None:
        with self._cv:
            if self._phase != 'publish':
                return
            due, self._due = self._due, None
            t, pub, mark, ctrl, o, q = due if due is not None else self._take_due()
            if o is not None:
                self.last_outputs = o
            if ctrl:
                self._phase, self._await_ns = 'await', rm.stamp_ns(rm.stamp(t))
                self._sent_wall = time.monotonic()
            else:
                self._phase = 'advance'
        if o is None:
            return
        st = rm.stamp(t)
        self.pub_clock.publish(rm.clock(t))
        if ctrl or (pub and not self.lockstep):
            self._odom_msg = rm.odometry(o, st)
            self.pub_odom.publish(self._odom_msg)
            with self._cv:
                self._odom_walls.append(time.monotonic())
        if pub:
            self.pub_joints.publish(rm.joint_state(o, st))
            for p, msg in zip(self.pub_contact, rm.contact_wrenches(o, st)):
                p.publish(msg)
            self.pub_hub.publish(rm.hub_wrench(o, st))
        if mark:
            self.pub_markers.publish(rm.panel_markers(self.sim.model.chain, q, st))

    def _await_command(self) -> None:
        resend = None
        with self._cv:
            if self._phase != 'await':
                return
            tau = self._lock_cmds.pop(self._await_ns, None)
            if tau is not None:
                self._lock_cmds = {k: v for k, v in self._lock_cmds.items()
                                   if k > self._await_ns}
                self._command = tau
                self._phase = 'advance'
                if time.monotonic() - self._sent_wall > 0.1:
                    self._anchor()          # a long wait: do not burst to catch up
                return
            if time.monotonic() - self._sent_wall > LOCKSTEP_RESEND:
                resend, self._sent_wall = self._odom_msg, time.monotonic()
            else:
                self._cv.wait(0.02)
        if resend is not None:
            self.pub_odom.publish(resend)

    def _advance(self) -> None:
        with self._cv:
            if self._phase != 'advance':
                return
            if self.paused or self.failure is not None:
                self._cv.wait(0.05)
                return
            t = self.sim.t
            t_next = self.schedule.next_event(t)
            self.sim.set_hub_torque(self._held_command())
            try:
                self.sim.advance(t_next)
            except self._solver_error as err:
                self.failure = (err.t, str(err))
                self.get_logger().error(f'solver failure, stepping stopped: {err} '
                                        f'(call ~/reset to start again)')
                fail = True
            else:
                fail = False
                self._phase = 'pace'
                self._due = self._take_due()
        if fail:
            self._publish_diagnostics()

    def _held_command(self) -> float:
        if self.lockstep or self._command_wall is None:
            return self._command
        if time.monotonic() - self._command_wall > self.command_timeout:
            if not self._timed_out:
                self._timed_out = True
                self.get_logger().warning(
                    f'torque command older than command_timeout = {self.command_timeout:g} s: '
                    f'holding zero torque until a new command arrives')
            return 0.0
        return self._command

    def _pace(self) -> None:
        with self._cv:
            if self._phase != 'pace':
                return
            self._phase = 'publish'
            rtf, t = self.rtf, self.sim.t
            target = self._wall0 + (t - self._sim0) / rtf if rtf > 0 else None
        if target is None:
            return
        delay = target - time.monotonic()
        if delay > 0:
            self._stop.wait(delay)
        elif delay < -BEHIND_RESYNC:
            with self._cv:
                self._wall0, self._sim0 = time.monotonic(), self.sim.t

    # --- executor callbacks ---------------------------------------------------------------
    def _on_command(self, msg: WrenchStamped) -> None:
        tau = msg.wrench.torque.z
        if not math.isfinite(tau) or abs(tau) > self.max_command_torque:
            with self._cv:
                self.rejected += 1
                self.last_rejection = (f'torque.z = {tau!r} at stamp '
                                       f'{rm.stamp_seconds(msg.header.stamp):.6f} s')
            self.get_logger().warning(
                f'rejected torque command {tau!r} N m (not finite or beyond '
                f'max_command_torque = {self.max_command_torque:g} N m)',
                throttle_duration_sec=1.0)
            return
        with self._cv:
            if self.lockstep:
                ns = rm.stamp_ns(msg.header.stamp)
                if self._await_ns is None or ns >= self._await_ns:
                    self._lock_cmds[ns] = tau
                    self._cv.notify_all()
            else:
                self._command, self._command_wall = tau, time.monotonic()
                if self._timed_out:
                    self.get_logger().info('torque commands resumed')
                self._timed_out = False

    def _on_reset(self, request, response):
        with self._cv:
            self.sim.reset()
            self.failure = None
            self._command, self._command_wall, self._timed_out = 0.0, None, False
            self._lock_cmds.clear()
            self.last_outputs = None
            self._reset_schedule()
            self._cv.notify_all()
        self.get_logger().info('simulation reset to t = 0')
        response.success, response.message = True, 'reset to t = 0'
        return response

    def _on_pause(self, request, response):
        result = self.set_parameters([Parameter('pause', value=bool(request.data))])[0]
        response.success = result.successful
        response.message = ('paused' if request.data else 'running') if result.successful \
            else result.reason
        return response

    def _on_set_parameters(self, params) -> SetParametersResult:
        checked = []
        for p in params:
            ok, reason, value = runtime_check(p.name, p.value)
            if not ok:
                return SetParametersResult(successful=False, reason=reason)
            checked.append((p.name, value))
        with self._cv:
            for name, value in checked:
                if name == 'real_time_factor':
                    self.rtf = value
                    self._anchor()
                elif name == 'publish_rate':
                    self.schedule.set_publish_rate(self.sim.t, value)
                elif name == 'pause':
                    if self.paused and not value:
                        self._anchor()
                    self.paused = value
            self._cv.notify_all()
        return SetParametersResult(successful=True)

    # --- diagnostics ----------------------------------------------------------------------
    def _publish_diagnostics(self) -> None:
        with self._cv:
            command_state = ('lockstep' if self.lockstep else 'none' if self._command_wall is None
                             else 'timed out' if self._timed_out else 'active')
            snap = NodeSnapshot(
                wall=time.monotonic(), t=self.sim.t, stats=self.sim.stats(),
                outputs=self.last_outputs, failure=self.failure, paused=self.paused,
                rtf=self.rtf, lockstep=self.lockstep, waiting=self._phase == 'await',
                command_state=command_state,
                held=self._command if command_state in ('lockstep', 'active') else 0.0,
                rejected=self.rejected, last_rejection=self.last_rejection,
                publish_intervals=tuple(b - a for a, b in zip(self._odom_walls,
                                                               self._odom_walls[1:])))
            self._odom_walls = self._odom_walls[-1:]
            prev, self._diag_prev = self._diag_prev, snap
        level, message, values = diagnostic_status(snap, prev, self._joint_models)
        try:
            self.pub_diag.publish(rm.diagnostics(rm.stamp(snap.t), level, message, values))
        except Exception:   # context already shut down
            pass


def main(args=None) -> int:
    rclpy.init(args=args)
    node = None
    status = 0
    try:
        try:
            node = SimulatorNode()
        except ConfigError as err:
            rclpy.logging.get_logger('simulator').error(str(err))
            return 2
        except Exception:
            if not rclpy.ok():          # SIGINT/SIGTERM while starting: a quiet exit
                return 0
            raise
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        node.start()
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.stop()
            node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == '__main__':
    sys.exit(main())
