"""ROS 2 node 'recorder': records topics into a rosbag2-compatible MCAP bag (no rosbag2 needed).

Parameters (all read once at start-up, read-only):

``output`` (string)
    bag directory; default ``bags/<scenario>-<YYYYmmdd-HHMMSS>`` (relative to the working
    directory). It must not exist or be empty. The file is ``<output>/<name>_0.mcap``.
``scenario`` (string, default ``run``)
    only used to name the default ``output``; also stored in metadata.yaml custom_data.
``topics`` (string array)
    topics to record; default :data:`DEFAULT_TOPICS`.
``flush_period`` (double, seconds, default 1.0, > 0; an integer such as ``1`` is accepted)
    the bag file is flushed at least this often, which bounds what a SIGKILL can lose.

Like ``ros2 bag record`` the recorder subscribes to a topic once a publisher of it is
discovered (polled every 0.1 s), with raw (CDR) subscriptions whose QoS is adapted to the
publishers' offers (reliable if every publisher is reliable, transient_local if every one is),
and stamps each message with its receive time (wall clock, ns). The message type comes from
the graph; :data:`DEFAULT_TOPICS` gives the expected type of the default topics and a
mismatch is reported.

SIGINT, SIGTERM and SIGHUP stop the recording cleanly: pending messages are drained and the
bag is finalised (summary, footer, metadata.yaml). After a SIGKILL use
``python -m spacecraft_sim recover <bag dir>`` (see :func:`spacecraft_sim.bag.recover`).

Run: ``python -m spacecraft_sim.ros.recorder_node --ros-args -p output:=bags/demo``.
"""
from __future__ import annotations

import importlib
import os
import signal
import sys
import time
from typing import Dict, List, Optional

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.signals import SignalHandlerOptions

from spacecraft_sim.bag import BagError, BagWriter, qos_profile
from spacecraft_sim.errors import ConfigError

#: topic -> expected message type of the default recording.
DEFAULT_TOPICS: Dict[str, str] = {
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/spacecraft/odom': 'nav_msgs/msg/Odometry',
    '/spacecraft/joint_states': 'sensor_msgs/msg/JointState',
    '/spacecraft/joint_1/contact': 'geometry_msgs/msg/WrenchStamped',
    '/spacecraft/joint_2/contact': 'geometry_msgs/msg/WrenchStamped',
    '/spacecraft/hub_wrench': 'geometry_msgs/msg/WrenchStamped',
    '/spacecraft/panels': 'visualization_msgs/msg/MarkerArray',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    '/spacecraft/torque_command': 'geometry_msgs/msg/WrenchStamped',
}

DISCOVERY_PERIOD = 0.1      # s, like ros2 bag record's --topic-polling-interval
SPIN_TIMEOUT = 0.1          # s, bounds how long a signal waits for the main loop
SUBSCRIPTION_DEPTH = 1000   # history kept per topic while the callback catches up
STOP_SIGNALS = tuple(s for s in (signal.SIGINT, signal.SIGTERM, getattr(signal, 'SIGHUP', None))
                     if s is not None)


def message_class(msgtype: str):
    """Python class of 'pkg/msg/Type'."""
    pkg, ns, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.{ns}'), name)


def _offered(qos: QoSProfile) -> dict:
    """rclpy QoSProfile -> metadata.yaml (version 9) profile dict."""
    def ns(d) -> int:
        return int(getattr(d, 'nanoseconds', d))

    def name(policy) -> str:
        return getattr(policy, 'name', str(policy)).lower()

    return qos_profile(
        history=name(qos.history), depth=qos.depth, reliability=name(qos.reliability),
        durability=name(qos.durability), deadline_ns=ns(qos.deadline),
        lifespan_ns=ns(qos.lifespan), liveliness=name(qos.liveliness),
        liveliness_lease_duration_ns=ns(qos.liveliness_lease_duration),
        avoid_ros_namespace_conventions=qos.avoid_ros_namespace_conventions)


def adapted_qos(offers: List[QoSProfile]) -> QoSProfile:
    """Subscription QoS compatible with every offer (rosbag2's adapt_request_to_offers)."""
    reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in offers)
    latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=SUBSCRIPTION_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


class Recorder(Node):
    """Records the configured topics into one bag; call :meth:`close` to finalise it."""

    def __init__(self, **kwargs) -> None:
        super().__init__('recorder', **kwargs)
        self.declare_parameter('scenario', 'run', ParameterDescriptor(
            read_only=True, description='scenario name used in the default output path'))
        self.declare_parameter('output', '', ParameterDescriptor(
            read_only=True, description="bag directory (default bags/<scenario>-<stamp>)"))
        self.declare_parameter('topics', list(DEFAULT_TOPICS), ParameterDescriptor(
            read_only=True, description='topics to record'))
        self.declare_parameter('flush_period', 1.0, ParameterDescriptor(
            read_only=True, dynamic_typing=True,   # accept flush_period:=1 as well as 1.0
            description='seconds between forced flushes of the bag (> 0)'))
        scenario = self.get_parameter('scenario').value or 'run'
        output = self.get_parameter('output').value or os.path.join(
            'bags', f'{scenario}-{time.strftime("%Y%m%d-%H%M%S")}')
        flush_period = self.get_parameter('flush_period').value
        if isinstance(flush_period, bool) or not isinstance(flush_period, (int, float)) \
                or not flush_period > 0:
            raise ConfigError(f'parameter flush_period = {flush_period!r}: allowed a number > 0 (s)')
        topics = self.get_parameter('topics').get_parameter_value().string_array_value
        self._topics: List[str] = []
        for topic in topics:
            resolved = self.resolve_topic_name(topic)
            if resolved not in self._topics:
                self._topics.append(resolved)
        if not self._topics:
            raise ConfigError('parameter topics = []: allowed a non-empty list of topic names '
                              '(nothing to record)')

        self.bag = BagWriter(output, flush_period=float(flush_period), custom_data={
            'scenario': scenario, 'recorder': self.get_fully_qualified_name(),
            'receive_clock': 'system'})
        self.bag.open()
        self.output = os.path.abspath(output)
        self.received = 0
        self._raw_subscriptions: Dict[str, object] = {}   # Node has its own _subscriptions
        self._pending = list(self._topics)
        self._poll = None
        try:
            self.get_logger().info(
                f'recording {len(self._topics)} topics to {self.output}/{self.bag.file_name} '
                f'(flush every {self.bag.flush_period:g} s)')
            self._discover()
            self._poll = self.create_timer(DISCOVERY_PERIOD, self._discover)
        except BaseException:
            self.bag.close()
            raise

    # discovery -------------------------------------------------------------------------
    def _discover(self) -> None:
        for topic in list(self._pending):
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            types = sorted({p.topic_type for p in publishers})
            expected = DEFAULT_TOPICS.get(topic)
            msgtype = expected if expected in types else types[0]
            if expected and expected not in types:
                self.get_logger().warning(
                    f'{topic}: expected {expected}, publishers offer {", ".join(types)}; '
                    f'recording {msgtype}')
            elif len(types) > 1:
                self.get_logger().warning(f'{topic}: publishers disagree on the type '
                                          f'({", ".join(types)}); recording {msgtype}')
            offers = [p.qos_profile for p in publishers if p.topic_type == msgtype]
            try:
                cls = message_class(msgtype)
                self.bag.add_topic(topic, msgtype, [_offered(q) for q in offers])
            except (ImportError, AttributeError, ValueError, BagError) as err:
                self.get_logger().error(f'{topic}: cannot record {msgtype}: {err}')
                self._pending.remove(topic)
                continue
            qos = adapted_qos(offers)
            self._raw_subscriptions[topic] = self.create_subscription(
                cls, topic, self._callback(topic), qos, raw=True)
            self._pending.remove(topic)
            self.get_logger().info(
                f'subscribed to {topic} [{msgtype}] '
                f'({qos.reliability.name.lower()}, {qos.durability.name.lower()})')

    def _callback(self, topic: str):
        write = self.bag.write

        def on_message(data: bytes) -> None:
            write(topic, time.time_ns(), data)
            self.received += 1
        return on_message

    # shutdown --------------------------------------------------------------------------
    def stop_discovery(self) -> None:
        if self._poll is not None:
            self.destroy_timer(self._poll)
            self._poll = None

    def close(self) -> None:
        """Finalise the bag (idempotent) and log where it is."""
        if self.bag.closed:
            return
        self.stop_discovery()
        self.bag.close()
        counts = self.bag.topic_counts()
        missing = [t for t in self._topics if t not in counts]
        self.get_logger().info(
            f'bag complete: {self.output} ({self.bag.message_count} messages on '
            f'{len(counts)} topics' + (f'; never published: {", ".join(missing)}'
                                       if missing else '') + ')')


def _drain(executor, recorder: Recorder, budget_s: float = 1.0) -> None:
    """Take the messages already delivered to the subscriptions before closing."""
    recorder.stop_discovery()
    deadline = time.monotonic() + budget_s
    while time.monotonic() < deadline:
        before = recorder.received
        executor.spin_once(timeout_sec=0.02)
        if recorder.received == before:
            break


def main(args: Optional[List[str]] = None) -> int:
    """Entry point (console script ``recorder``). Returns the exit status."""
    stop = {'signal': None}

    def request_stop(signum, _frame) -> None:
        # Never raise from here: an exception in the middle of a write could damage the chunk
        # being built. The main loop sees the flag within SPIN_TIMEOUT and closes cleanly.
        stop['signal'] = signum

    # rclpy's own handlers would turn SIGINT into KeyboardInterrupt/ExternalShutdownException
    # at an arbitrary point; ours only set a flag (SIGINT, SIGTERM and SIGHUP alike).
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    previous = {s: signal.signal(s, request_stop) for s in STOP_SIGNALS}
    recorder = None
    status = 0
    try:
        try:
            recorder = Recorder()
        except Exception as err:  # bad parameters or output directory: say why, exit 2
            rclpy.logging.get_logger('recorder').error(f'{type(err).__name__}: {err}')
            return 2
        executor = SingleThreadedExecutor()
        executor.add_node(recorder)
        try:
            while stop['signal'] is None and rclpy.ok():
                executor.spin_once(timeout_sec=SPIN_TIMEOUT)
            if rclpy.ok():
                _drain(executor, recorder)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        if stop['signal'] is not None:
            recorder.get_logger().info(
                f'{signal.Signals(stop["signal"]).name} received, finalising the bag')
    finally:
        if recorder is not None:
            try:
                recorder.close()
            finally:
                recorder.destroy_node()
        rclpy.try_shutdown()
        for s, handler in previous.items():
            signal.signal(s, handler)
    return status


if __name__ == '__main__':
    sys.exit(main(sys.argv))
