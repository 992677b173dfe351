"""Integration: the recorder as a separate process over DDS, stopped by SIGINT/SIGTERM/SIGKILL.

Each test uses its own ROS_DOMAIN_ID (ros_domains.py) and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST;
the publisher lives in the test process and waits for the recorder's subscription before it
publishes (volatile messages sent before matching would be lost).
"""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
import ros_domains
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosbags.highlevel import AnyReader
from std_msgs.msg import String

from spacecraft_sim.bag import recover

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[2]
RATE = 100.0                               # Hz
FLUSH_PERIOD = 0.2                         # s


class Session:
    """Recorder process + publisher node in this process, on one private domain."""

    def __init__(self, tmp_path: Path, slot: int, topics, monkeypatch) -> None:
        self.domain = ros_domains.domain_id('test_recorder_node', slot)
        self.bag = tmp_path / 'bag'
        self.log = tmp_path / 'recorder.log'
        env = dict(os.environ, ROS_DOMAIN_ID=str(self.domain),
                   ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
        env['PYTHONPATH'] = os.pathsep.join(filter(None, [str(ROOT), env.get('PYTHONPATH')]))
        with open(self.log, 'wb') as log:
            self.proc = subprocess.Popen(
                [sys.executable, '-m', 'spacecraft_sim.ros.recorder_node', '--ros-args',
                 '-p', f'output:={self.bag}', '-p', f'topics:=[{", ".join(topics)}]',
                 '-p', f'flush_period:={FLUSH_PERIOD}'],
                cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT,
                start_new_session=True, preexec_fn=ros_domains.die_with_parent)
        monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        self.context = Context()
        rclpy.init(context=self.context, domain_id=self.domain)
        self.node = Node('test_publisher', context=self.context)

    def publisher(self, msg_type, topic, **qos):
        return self.node.create_publisher(msg_type, topic, QoSProfile(depth=1000, **qos))

    def wait_for_subscribers(self, *publishers, timeout=20.0) -> float:
        start = time.monotonic()
        while not all(p.get_subscription_count() > 0 for p in publishers):
            assert self.proc.poll() is None, f'recorder exited early:\n{self.output()}'
            assert time.monotonic() - start < timeout, f'no match:\n{self.output()}'
            time.sleep(0.01)
        return time.monotonic() - start

    def signal(self, signum) -> int:
        os.killpg(self.proc.pid, signum)
        return self.proc.wait(timeout=15)

    def output(self) -> str:
        return self.log.read_text(errors='replace')

    def close(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(timeout=10)
        self.node.destroy_node()
        self.context.try_shutdown()


@pytest.fixture()
def session_factory(tmp_path, monkeypatch):
    sessions = []

    def make(slot, topics):
        sessions.append(Session(tmp_path, slot, topics, monkeypatch))
        return sessions[-1]
    yield make
    for s in sessions:
        s.close()


def _publish_odom(pub, n, start_index=0):
    """n Odometry messages at RATE; message i carries i in header.stamp.sec and pose x."""
    msg = Odometry()
    msg.header.frame_id = 'world'
    t0 = time.monotonic()
    for k in range(n):
        i = start_index + k
        msg.header.stamp.sec = i
        msg.pose.pose.position.x = float(i)
        pub.publish(msg)
        time.sleep(max(0.0, t0 + (k + 1) / RATE - time.monotonic()))


def _read_rosbags(bag):
    values = {}
    with AnyReader([bag]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for conn, _, raw in reader.messages():
            values.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    return types, values


def _count_mcap(mcap_file):
    counts = {}
    with open(mcap_file, 'rb') as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _, channel, _, _ in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts


@pytest.mark.parametrize('signum, slot', [(signal.SIGINT, 0), (signal.SIGTERM, 1)],
                         ids=['SIGINT', 'SIGTERM'])
def test_signal_gives_complete_bag(session_factory, signum, slot):
    n = 150
    s = session_factory(slot, ['/spacecraft/odom', '/extra/status'])
    odom = s.publisher(Odometry, '/spacecraft/odom')
    # not in the default table (type discovered) and latched: published before the recorder
    # subscribes, received because the recorder adapts its QoS to transient_local
    extra = s.publisher(String, '/extra/status', durability=DurabilityPolicy.TRANSIENT_LOCAL)
    for i in range(5):
        extra.publish(String(data=f'status {i}'))
    waited = s.wait_for_subscribers(odom, extra)
    _publish_odom(odom, n)
    assert odom.wait_for_all_acked(Duration(seconds=5))
    assert extra.wait_for_all_acked(Duration(seconds=5))
    rc = s.signal(signum)
    out = s.output()
    print(f'{signal.Signals(signum).name}: matched after {waited:.2f} s, rc {rc}')
    assert rc == 0, out
    assert f'recording 2 topics to {s.bag}' in out and 'bag complete' in out

    info = yaml.safe_load((s.bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['message_count'] == n + 5
    offered = {t['topic_metadata']['name']: t['topic_metadata']['offered_qos_profiles']
               for t in info['topics_with_message_count']}
    assert [q['durability'] for q in offered['/extra/status']] == ['transient_local']
    assert [q['reliability'] for q in offered['/spacecraft/odom']] == ['reliable']
    types, values = _read_rosbags(s.bag)
    assert types == {'/spacecraft/odom': 'nav_msgs/msg/Odometry',
                     '/extra/status': 'std_msgs/msg/String'}
    assert [m.header.stamp.sec for m in values['/spacecraft/odom']] == list(range(n))
    assert [m.data for m in values['/extra/status']] == [f'status {i}' for i in range(5)]
    assert _count_mcap(s.bag / 'bag_0.mcap') == {'/spacecraft/odom': n, '/extra/status': 5}


def test_sigkill_then_recover(session_factory):
    s = session_factory(2, ['/spacecraft/odom'])
    odom = s.publisher(Odometry, '/spacecraft/odom')
    s.wait_for_subscribers(odom)
    n = int(2.05 * RATE)
    _publish_odom(odom, n)               # killed right after the last publish, mid-period
    killed = time.monotonic()
    assert s.signal(signal.SIGKILL) == -signal.SIGKILL
    assert not (s.bag / 'metadata.yaml').exists()
    summary = recover(s.bag)
    assert summary.truncated
    _, values = _read_rosbags(s.bag)
    got = [m.header.stamp.sec for m in values.get('/spacecraft/odom', [])]
    assert got == list(range(len(got)))  # a gap-free prefix of what was published
    lost = n - len(got)
    print(f'SIGKILL: published {n}, recovered {len(got)}, lost {lost} '
          f'= {lost / RATE:.2f} s (flush_period {FLUSH_PERIOD} s)')
    # at most ~one flush_period of data (plus a little delivery latency) is lost
    assert lost <= RATE * (FLUSH_PERIOD + 0.1)
    assert summary.message_count == len(got)
    assert time.monotonic() - killed < 10
