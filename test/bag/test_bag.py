"""spacecraft_sim.bag: rosbag2-compatible MCAP writer, metadata.yaml, crash recovery.

No ROS processes: messages are real rclpy message objects serialised with
rclpy.serialization.serialize_message; bags are read back with rosbags (AnyReader on the
folder) and with mcap_ros2's reader.
"""
import io
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import yaml
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from mcap.stream_reader import StreamReader
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

from spacecraft_sim.bag import (BagError, BagWriter, message_definition, qos_profile, recover,
                                recover_main)

ROOT = Path(__file__).resolve().parents[2]
T0 = 1_700_000_000_000_000_000

TOPICS = {
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/spacecraft/odom': 'nav_msgs/msg/Odometry',
    '/spacecraft/joint_states': 'sensor_msgs/msg/JointState',
    '/spacecraft/hub_wrench': 'geometry_msgs/msg/WrenchStamped',
    '/spacecraft/panels': 'visualization_msgs/msg/MarkerArray',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
}


def _odom(i):
    msg = Odometry()
    msg.header.stamp = Time(sec=i, nanosec=500)
    msg.header.frame_id = 'world'
    msg.child_frame_id = 'hub'
    msg.pose.pose.position.x = 0.5 * i
    msg.pose.pose.orientation.w = 1.0
    msg.twist.twist.angular.z = -0.25 * i
    return msg


def _messages(i):
    joints = JointState(name=['joint_1', 'joint_2'], position=[0.1 * i, -0.2 * i],
                        velocity=[1.0, 2.0], effort=[0.0, 0.5])
    joints.header.stamp = Time(sec=i)
    wrench = WrenchStamped()
    wrench.header.frame_id = 'hub'
    wrench.wrench.torque.z = 3.0 + i
    marker = Marker(ns='panel', id=i, type=Marker.CUBE)
    marker.scale.x = 2.0
    diag = DiagnosticArray(status=[DiagnosticStatus(
        level=DiagnosticStatus.OK, name='sim', message='ok',
        values=[KeyValue(key='step', value=str(i))])])
    return {
        '/clock': Clock(clock=Time(sec=i, nanosec=7)),
        '/spacecraft/odom': _odom(i),
        '/spacecraft/joint_states': joints,
        '/spacecraft/hub_wrench': wrench,
        '/spacecraft/panels': MarkerArray(markers=[marker]),
        '/diagnostics': diag,
    }


N = 25


def read_ros2_messages(path):
    """(schema, channel, message, decoded) from mcap's reader with mcap_ros2's decoder."""
    with open(path, 'rb') as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        yield from reader.iter_decoded_messages(log_time_order=True)


def _write_full(bag, flush_every=None):
    with BagWriter(bag, flush_period=0.5, custom_data={'scenario': 'unit'}) as writer:
        for topic, msgtype in TOPICS.items():
            writer.add_topic(topic, msgtype, [qos_profile(depth=7)])
        for i in range(N):
            for k, (topic, msg) in enumerate(_messages(i).items()):
                writer.write(topic, T0 + i * 10_000_000 + k, serialize_message(msg))
            if flush_every and i % flush_every == 0:
                writer.flush()             # one chunk per flush
    return bag


@pytest.fixture()
def full_bag(tmp_path):
    return _write_full(tmp_path / 'full')


def test_layout_and_metadata(full_bag):
    assert sorted(p.name for p in full_bag.iterdir()) == ['full_0.mcap', 'metadata.yaml']
    info = yaml.safe_load((full_bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9
    assert info['storage_identifier'] == 'mcap'
    assert info['relative_file_paths'] == ['full_0.mcap']
    assert info['message_count'] == N * len(TOPICS)
    assert info['starting_time']['nanoseconds_since_epoch'] == T0
    assert info['duration']['nanoseconds'] == (N - 1) * 10_000_000 + len(TOPICS) - 1
    assert info['ros_distro'] == 'jazzy'
    assert info['compression_format'] == '' and info['compression_mode'] == ''
    assert info['custom_data'] == {'scenario': 'unit'}
    assert info['files'][0]['path'] == 'full_0.mcap'
    assert info['files'][0]['message_count'] == N * len(TOPICS)
    topics = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    assert set(topics) == set(TOPICS)
    for name, entry in topics.items():
        meta = entry['topic_metadata']
        assert entry['message_count'] == N
        assert meta['type'] == TOPICS[name]
        assert meta['serialization_format'] == 'cdr'
        assert meta['offered_qos_profiles'][0]['depth'] == 7
        assert meta['offered_qos_profiles'][0]['reliability'] == 'reliable'
        assert meta['type_description_hash'].startswith('RIHS01_')


def test_rosbags_reads_folder(full_bag):
    seen = {}
    with AnyReader([full_bag]) as reader:
        assert reader.message_count == N * len(TOPICS)
        conns = {c.topic: c for c in reader.connections}
        assert {t: c.msgtype for t, c in conns.items()} == TOPICS
        assert conns['/spacecraft/odom'].ext.offered_qos_profiles[0].depth == 7
        for conn, timestamp, raw in reader.messages():
            seen.setdefault(conn.topic, []).append((timestamp, reader.deserialize(raw,
                                                                                  conn.msgtype)))
    assert {t: len(v) for t, v in seen.items()} == {t: N for t in TOPICS}
    odom = [m for _, m in seen['/spacecraft/odom']]
    assert [m.pose.pose.position.x for m in odom] == [0.5 * i for i in range(N)]
    assert odom[3].header.frame_id == 'world' and odom[3].child_frame_id == 'hub'
    assert odom[3].header.stamp.sec == 3 and odom[3].header.stamp.nanosec == 500
    assert odom[4].twist.twist.angular.z == -1.0
    joints = seen['/spacecraft/joint_states'][2][1]
    assert list(joints.name) == ['joint_1', 'joint_2']
    assert list(joints.position) == pytest.approx([0.2, -0.4])
    assert seen['/spacecraft/hub_wrench'][5][1].wrench.torque.z == 8.0
    assert seen['/spacecraft/panels'][6][1].markers[0].id == 6
    assert seen['/diagnostics'][9][1].status[0].values[0].value == '9'
    assert seen['/clock'][0][0] == T0
    assert seen['/clock'][1][1].clock.sec == 1


def test_mcap_ros2_reader_and_schemas(full_bag):
    mcap_file = full_bag / 'full_0.mcap'
    counts = {}
    odom_x = []
    for schema_rec, channel, _, decoded in read_ros2_messages(str(mcap_file)):
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
        assert schema_rec.encoding == 'ros2msg'
        assert channel.message_encoding == 'cdr'
        assert schema_rec.name == TOPICS[channel.topic]
        assert 'offered_qos_profiles' in channel.metadata
        if channel.topic == '/spacecraft/odom':
            odom_x.append(decoded.pose.pose.position.x)
            schema = schema_rec.data.decode()
    assert counts == {t: N for t in TOPICS}
    assert odom_x == [0.5 * i for i in range(N)]
    for nested in ('MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time',
                   'MSG: geometry_msgs/PoseWithCovariance', 'MSG: geometry_msgs/Vector3'):
        assert '\n' + '=' * 80 + '\n' + nested + '\n' in schema
    assert schema.count('MSG: geometry_msgs/Vector3') == 1  # each nested type once
    own_text = Path(sys.prefix, 'share', 'nav_msgs', 'msg', 'Odometry.msg').read_text()
    assert schema.startswith(own_text + '\n' + '=' * 80 + '\n')   # own text first, verbatim
    # the file is complete: strict stream reading with CRCs reaches the footer
    records = list(StreamReader(str(mcap_file), validate_crcs=True).records)
    assert type(records[-1]).__name__ == 'Footer'


def test_fastcdr_padding_pitfall(tmp_path):
    """A trailing empty float64[] (JointState.effort=[]) gets 4 pad bytes from Fast-CDR.

    The bytes are stored as received (as rosbag2 does). mcap_ros2 and rclpy decode them, but
    rosbags (0.11.9) rejects them with 'CDR message size mismatch': publishers should fill
    effort (e.g. zeros) if the bags are to be read with rosbags.
    """
    msg = JointState(name=['joint_1'], position=[0.1], velocity=[1.0], effort=[])
    with BagWriter(tmp_path / 'pad') as writer:
        writer.add_topic('/js', 'sensor_msgs/msg/JointState')
        writer.write('/js', T0, serialize_message(msg))
    [(_, _, _, decoded)] = list(read_ros2_messages(str(tmp_path / 'pad' / 'pad_0.mcap')))
    assert list(decoded.velocity) == [1.0] and list(decoded.effort) == []
    with AnyReader([tmp_path / 'pad']) as reader:
        [(conn, _, raw)] = list(reader.messages())
        with pytest.raises(Exception, match='size mismatch'):
            reader.deserialize(raw, conn.msgtype)


def test_message_definition_order_matches_rosbag2():
    encoding, text = message_definition('geometry_msgs/msg/WrenchStamped')
    assert encoding == 'ros2msg'
    headers = [line for line in text.splitlines() if line.startswith('MSG: ')]
    # depth first, dependencies of each type sorted, each type once
    assert headers == ['MSG: geometry_msgs/Wrench', 'MSG: geometry_msgs/Vector3',
                       'MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time']
    with pytest.raises(BagError):
        message_definition('no_such_pkg/msg/Nothing')


def test_errors(tmp_path):
    with pytest.raises(BagError):
        BagWriter(tmp_path / 'x', flush_period=0)
    (tmp_path / 'busy').mkdir()
    (tmp_path / 'busy' / 'file').write_text('x')
    with pytest.raises(BagError):
        BagWriter(tmp_path / 'busy').open()
    with BagWriter(tmp_path / 'ok') as writer:
        with pytest.raises(BagError):
            writer.write('/nope', 1, b'')
        with pytest.raises(BagError):
            writer.add_topic('/a', 'nav_msgs/Odometry')
        writer.add_topic('/a', 'nav_msgs/msg/Odometry')
        with pytest.raises(BagError):
            writer.add_topic('/a', 'std_msgs/msg/Header')
    # an empty bag is still a valid bag
    with AnyReader([tmp_path / 'ok']) as reader:
        assert reader.message_count == 0


def test_flushes_within_flush_period(tmp_path):
    """While the writer is open, what was written is in the file after one flush_period."""
    bag = tmp_path / 'live'
    with BagWriter(bag, flush_period=0.2) as writer:
        writer.add_topic('/spacecraft/odom', 'nav_msgs/msg/Odometry')
        for i in range(40):
            writer.write('/spacecraft/odom', T0 + i, serialize_message(_odom(i)))
        time.sleep(0.45)
        data = (bag / 'live_0.mcap').read_bytes()   # another reader, writer still open
        n = 0
        try:
            for record in StreamReader(io.BytesIO(data), validate_crcs=True).records:
                n += type(record).__name__ == 'Message'
        except Exception:
            pass                                   # no footer yet: the stream just ends
        assert n == 40
        assert writer.flush_count >= 2


WRITER_CHILD = textwrap.dedent('''
    import sys, time
    from rclpy.serialization import serialize_message
    from nav_msgs.msg import Odometry
    from spacecraft_sim.bag import BagWriter
    bag, rate = sys.argv[1], float(sys.argv[2])
    writer = BagWriter(bag, flush_period=0.2, custom_data={'scenario': 'kill'})
    writer.open()
    writer.add_topic('/spacecraft/odom', 'nav_msgs/msg/Odometry')
    msg = Odometry()
    print('ready', flush=True)
    i = 0
    start = time.monotonic()
    while True:
        msg.header.stamp.sec = i
        msg.pose.pose.position.x = float(i)
        writer.write('/spacecraft/odom', time.time_ns(), serialize_message(msg))
        i += 1
        time.sleep(max(0.0, start + i / rate - time.monotonic()))
''')


def test_sigkill_then_recover(tmp_path):
    bag = tmp_path / 'killed'
    rate, flush_period = 200.0, 0.2
    proc = subprocess.Popen([sys.executable, '-c', WRITER_CHILD, str(bag), str(rate)],
                            cwd=ROOT, stdout=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        assert proc.stdout.readline().strip() == 'ready'
        time.sleep(2.1)        # not a multiple of flush_period: kill between two flushes
        killed_ns = time.time_ns()
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert not (bag / 'metadata.yaml').exists()
    with pytest.raises(Exception):                 # truncated: readers reject it as it is
        with AnyReader([bag / 'killed_0.mcap']) as reader:
            list(reader.messages())

    summary = recover(bag)
    assert summary.truncated and summary.backup.exists()
    with AnyReader([bag]) as reader:
        stamps, values = [], []
        for conn, timestamp, raw in reader.messages():
            stamps.append(timestamp)
            values.append(reader.deserialize(raw, conn.msgtype).header.stamp.sec)
    assert len(values) == summary.message_count == summary.topics['/spacecraft/odom']
    assert values == list(range(len(values)))      # a gap-free prefix of what was written
    lost_s = (killed_ns - stamps[-1]) / 1e9
    print(f'SIGKILL: kept {len(values)} messages, newest {lost_s:.3f} s before the kill '
          f'(flush_period {flush_period} s)')
    assert lost_s <= flush_period + 0.1            # at most ~one flush_period lost
    assert len(values) >= rate * (2.0 - flush_period - 0.3)
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['message_count'] == len(values)
    assert info['custom_data'] == {'scenario': 'kill', 'recovered_by': 'spacecraft_sim.bag'}
    # mcap's own reader accepts the rewritten file too
    assert sum(1 for _ in read_ros2_messages(str(bag / 'killed_0.mcap'))) == len(values)
    # recovering again finds an intact file and changes nothing
    before = (bag / 'metadata.yaml').read_text()
    again = recover(bag)
    assert again.truncated is False and again.metadata_written is False
    assert again.message_count == len(values)
    assert (bag / 'metadata.yaml').read_text() == before


def test_recover_intact_bag_without_metadata(full_bag):
    original = (full_bag / 'metadata.yaml').read_text()
    (full_bag / 'metadata.yaml').unlink()
    summary = recover(full_bag)
    assert not summary.truncated and summary.metadata_written
    assert summary.message_count == N * len(TOPICS)
    assert yaml.safe_load((full_bag / 'metadata.yaml').read_text()) == yaml.safe_load(original)
    assert sorted(p.name for p in full_bag.iterdir()) == ['full_0.mcap', 'metadata.yaml']


def test_recover_main(tmp_path, capsys):
    full_bag = _write_full(tmp_path / 'full', flush_every=2)
    mcap_file = full_bag / 'full_0.mcap'
    data = mcap_file.read_bytes()
    mcap_file.write_bytes(data[:len(data) * 2 // 3])       # cut mid-file
    (full_bag / 'metadata.yaml').unlink()
    assert recover_main([str(full_bag)]) == 0
    line = capsys.readouterr().out.strip()
    assert line.startswith('recovered ') and '\n' not in line
    with AnyReader([full_bag]) as reader:
        assert 0 < reader.message_count < N * len(TOPICS)
    empty = tmp_path / 'empty'
    empty.mkdir()
    (empty / 'empty_0.mcap').write_bytes(b'')
    assert recover_main([str(empty)]) == 1
    assert recover_main([str(tmp_path / 'missing')]) == 1
