"""Integration: simulator, pd_controller and recorder as separate processes over DDS.

Each session uses its own ROS_DOMAIN_ID in 60..89 with localhost discovery (ros_helpers).
These runs use rigid_ideal with dt = 2 ms (peak yaw 0.05905 rad uncontrolled, 0.010506 rad
with PD: the same to 4 digits as at dt = 1e-3 and 5e-4), so that the nodes keep up with
their real-time factors on a loaded 2-core machine; clearance joints: test_ros_clearance.py.
"""
import math
import signal
import time
from concurrent.futures import ProcessPoolExecutor
import multiprocessing

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rosbags.highlevel import AnyReader
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger
from visualization_msgs.msg import MarkerArray

from spacecraft_sim_controller.pd_controller import pd_law, yaw_of
from ros_helpers import STARTUP, Probe, Proc, diag_values, domain_id, offline_run, simulator_args

pytestmark = pytest.mark.ros

DT = 0.002
RTF = 0.5                    # paced run: comfortably below what the machine holds at DT
PUBLISH_RATE = 100.0
WINDOW = 10.0                # s of wall time measured

TOPICS = {
    '/clock': Clock,
    '/spacecraft/odom': Odometry,
    '/spacecraft/joint_states': JointState,
    '/spacecraft/joint_1/contact': WrenchStamped,
    '/spacecraft/joint_2/contact': WrenchStamped,
    '/spacecraft/hub_wrench': WrenchStamped,
    '/spacecraft/panels': MarkerArray,
    '/diagnostics': DiagnosticArray,
}
TYPE_NAMES = {
    '/clock': 'rosgraph_msgs/msg/Clock', '/spacecraft/odom': 'nav_msgs/msg/Odometry',
    '/spacecraft/joint_states': 'sensor_msgs/msg/JointState',
    '/spacecraft/joint_1/contact': 'geometry_msgs/msg/WrenchStamped',
    '/spacecraft/joint_2/contact': 'geometry_msgs/msg/WrenchStamped',
    '/spacecraft/hub_wrench': 'geometry_msgs/msg/WrenchStamped',
    '/spacecraft/panels': 'visualization_msgs/msg/MarkerArray',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    '/spacecraft/torque_command': 'geometry_msgs/msg/WrenchStamped',
}


def stamp_ns(topic, msg):
    s = msg.clock if topic == '/clock' else (
        msg.markers[0].header.stamp if topic == '/spacecraft/panels' else msg.header.stamp)
    return s.sec * 1_000_000_000 + s.nanosec


# --- paced run: topics, rates, pacing, services, recorder ----------------------------------
@pytest.fixture(scope='module')
def paced(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('paced')
    dom = domain_id(0)
    procs, probe = [], None
    result = {'bag': tmp / 'bag'}
    try:
        sim = Proc('spacecraft_sim.ros.simulator_node', simulator_args(
            f'dt:={DT}', f'real_time_factor:={RTF}', f'publish_rate:={PUBLISH_RATE}'),
            dom, tmp / 'simulator.log')
        rec = Proc('spacecraft_sim.ros.recorder_node', ['-p', f'output:={result["bag"]}',
                                                    '-p', 'flush_period:=0.2'],
                   dom, tmp / 'recorder.log')
        procs += [sim, rec]
        probe = Probe(dom)
        for topic, typ in TOPICS.items():
            probe.subscribe(topic, typ)
        cmd_pub = probe.node.create_publisher(WrenchStamped, '/spacecraft/torque_command', 100)
        node = probe.node
        # every topic delivers to the probe, and the recorder has subscribed to all of them
        probe.wait_for(lambda: all(probe.received[t] for t in TOPICS)
                       and all(node.count_subscribers(t) >= 2 for t in TOPICS)
                       and cmd_pub.get_subscription_count() >= 2, STARTUP, procs,
                       'topics delivered and recorder subscribed')
        result['graph'] = dict(node.get_topic_names_and_types())
        # measurement window, with zero-torque commands at 20 Hz and two bad ones
        t0 = time.monotonic()
        sent = 0
        while time.monotonic() - t0 < WINDOW:
            msg = WrenchStamped()
            msg.header.stamp = probe.received['/clock'][-1][1].clock
            msg.header.frame_id = 'hub'
            if sent in (20, 40):
                msg.wrench.torque.z = math.nan if sent == 20 else 2e4
            cmd_pub.publish(msg)
            sent += 1
            time.sleep(0.05)
        t1 = time.monotonic()
        result.update(window=(t0, t1), sent=sent)
        # services and runtime parameters
        ps = '/simulator/set_parameters'
        bad = probe.call(SetParameters, ps, SetParameters.Request(parameters=[ParameterMsg(
            name='real_time_factor', value=ParameterValue(
                type=ParameterType.PARAMETER_DOUBLE, double_value=-2.0))]))
        ro = probe.call(SetParameters, ps, SetParameters.Request(parameters=[ParameterMsg(
            name='hub.mass', value=ParameterValue(
                type=ParameterType.PARAMETER_DOUBLE, double_value=10.0))]))
        result['param_results'] = (bad.results[0], ro.results[0])
        pause = probe.call(SetBool, '/simulator/pause', SetBool.Request(data=True))
        time.sleep(0.3)
        c_paused = probe.received['/clock'][-1][1].clock.sec, \
            probe.received['/clock'][-1][1].clock.nanosec
        time.sleep(0.7)
        c_later = probe.received['/clock'][-1][1].clock.sec, \
            probe.received['/clock'][-1][1].clock.nanosec
        probe.call(SetBool, '/simulator/pause', SetBool.Request(data=False))
        result['pause'] = (pause.success, c_paused, c_later)
        # stop the recorder (SIGINT finalises the bag), then check reset and SIGTERM
        result['recorder_rc'] = rec.stop(signal.SIGINT)
        result['reset_wall'] = time.monotonic()
        reset = probe.call(Trigger, '/simulator/reset', Trigger.Request())
        n0 = len(probe.received['/clock'])
        probe.wait_for(lambda: len(probe.received['/clock']) > n0 + 5, 10.0, [sim], 'clock')
        result['after_reset'] = (reset.success, min(
            m.clock.sec + 1e-9 * m.clock.nanosec for _, m in probe.received['/clock'][n0:]))
        result['sim_rc'] = sim.stop(signal.SIGTERM)
        result['sim_log'] = sim.output()
        result['received'] = {t: list(v) for t, v in probe.received.items()}
        yield result
    finally:
        if probe is not None:
            probe.close()
        for p in procs:
            p.close()


def test_topic_names_and_types(paced):
    for topic, name in TYPE_NAMES.items():
        assert paced['graph'].get(topic) == [name], (topic, paced['graph'].get(topic))


def test_publish_rates(paced):
    """Counts over the wall window: rate / real_time_factor within 10% of publish_rate
    (rates count per simulated second); stamps exactly 1/publish_rate apart."""
    t0, t1 = paced['window']
    rates = {}
    for topic, nominal in [('/clock', PUBLISH_RATE), ('/spacecraft/odom', PUBLISH_RATE),
                           ('/spacecraft/joint_states', PUBLISH_RATE),
                           ('/spacecraft/joint_1/contact', PUBLISH_RATE),
                           ('/spacecraft/joint_2/contact', PUBLISH_RATE),
                           ('/spacecraft/hub_wrench', PUBLISH_RATE),
                           ('/spacecraft/panels', 10.0)]:
        n = sum(1 for w, _ in paced['received'][topic] if t0 <= w < t1)
        rates[topic] = n / (t1 - t0) / RTF
        assert abs(rates[topic] / nominal - 1) < 0.10, (topic, rates[topic])
    stamps = [stamp_ns('/spacecraft/odom', m) for w, m in paced['received']['/spacecraft/odom']
              if t0 <= w < t1]
    assert {b - a for a, b in zip(stamps, stamps[1:])} == {10_000_000}
    n_diag = sum(1 for w, _ in paced['received']['/diagnostics'] if t0 <= w < t1)
    assert abs(n_diag - WINDOW) <= 1.5, n_diag            # 1 Hz of wall time
    print('rates per simulated s:', {k: round(v, 2) for k, v in rates.items()},
          'diagnostics in 10 s:', n_diag)


def test_real_time_pacing(paced):
    t0, t1 = paced['window']
    clk = [(w, m.clock.sec + 1e-9 * m.clock.nanosec) for w, m in paced['received']['/clock']
           if t0 <= w < t1]
    factor = (clk[-1][1] - clk[0][1]) / (clk[-1][0] - clk[0][0])
    print(f'achieved real-time factor {factor:.4f} (requested {RTF}) over '
          f'{clk[-1][0] - clk[0][0]:.2f} s')
    assert abs(factor / RTF - 1) < 0.05
    level, _, values = diag_values(paced['received']['/diagnostics'][-3][1])
    assert abs(float(values['achieved_real_time_factor']) / RTF - 1) < 0.1, values


def test_messages_content_and_diagnostics(paced):
    _, odom = paced['received']['/spacecraft/odom'][-1]
    assert odom.header.frame_id == 'world' and odom.child_frame_id == 'hub'
    assert abs(odom.pose.pose.position.x - 0.5) < 0.02
    _, js = paced['received']['/spacecraft/joint_states'][-1]
    assert list(js.name) == ['deploy_joint_1', 'deploy_joint_2']
    assert len(js.position) == len(js.velocity) == len(js.effort) == 2
    assert js.position[0] > 0 and js.position[1] > 0           # deploying
    _, markers = paced['received']['/spacecraft/panels'][-1]
    assert [m.ns for m in markers.markers] == ['hub', 'panels', 'panels']
    assert len(markers.markers[0].points) == 5
    diags = [diag_values(m) for _, m in paced['received']['/diagnostics']]
    final = [d for d in diags if 'commands_rejected' in d[2]][-2]
    assert final[2]['commands_rejected'] == '2', final
    assert any(lv == b'\x01' and 'rejected' in msg for lv, msg, _ in diags)   # WARN then
    assert 'newton_iterations_per_step' in final[2] and 'energy' in final[2]
    assert final[2]['joint_1_contact'] == 'ideal joint'
    # the node's own odometry publication intervals: 1 / (100 Hz x factor 0.5) = 20 ms
    period_ms = 1e3 / (PUBLISH_RATE * RTF)
    assert abs(float(final[2]['odom_interval_mean_ms']) / period_ms - 1) < 0.05, final[2]
    assert float(final[2]['odom_interval_std_ms']) < period_ms / 2, final[2]
    assert float(final[2]['odom_interval_max_ms']) >= float(final[2]['odom_interval_mean_ms'])


def test_services_parameters_and_shutdown(paced):
    bad, ro = paced['param_results']
    assert not bad.successful and 'real_time_factor' in bad.reason and '-2.0' in bad.reason
    assert not ro.successful and 'read-only' in ro.reason
    ok, c_paused, c_later = paced['pause']
    assert ok and c_paused == c_later                         # /clock stops while paused
    ok, t_min = paced['after_reset']
    assert ok and t_min < 1.0
    assert paced['recorder_rc'] == 0
    assert paced['sim_rc'] == 0 and 'Traceback' not in paced['sim_log'], paced['sim_log']


def test_recorder_bag_matches_probe(paced):
    """Every topic is in the bag; per topic, within the stamps both the bag and the probe
    cover (each matched the publisher at its own moment of discovery, up to ~1.6 s apart, and
    the recorder was stopped before the reset, so stamps are unique and increasing), the
    counts are equal; 1 message of slack for one in flight at an edge. Torque commands: the
    probe published them only after the recorder had matched, so all must be recorded."""
    counts, stamps = {}, {}
    with AnyReader([paced['bag']]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic in TOPICS:
                stamps.setdefault(conn.topic, []).append(stamp_ns(conn.topic, msg))
    assert types == TYPE_NAMES
    report = {}
    for topic in TOPICS:
        t_reset = paced['reset_wall']             # probe messages before the reset only
        probe_stamps = [stamp_ns(topic, m) for w, m in paced['received'][topic] if w < t_reset]
        # the common window: recorder and probe match the publisher at different moments
        lo = max(min(stamps[topic]), min(probe_stamps))
        hi = min(max(stamps[topic]), max(probe_stamps))
        bag_n = sum(1 for s in stamps[topic] if lo <= s <= hi)
        probe_n = sum(1 for s in probe_stamps if lo <= s <= hi)
        report[topic] = (bag_n, probe_n, len(stamps[topic]))
        assert abs(bag_n - probe_n) <= 1, (topic, bag_n, probe_n)
        # the common window holds all of the measurement window (both had matched by then;
        # how much earlier each matched depends on discovery and the machine's load)
        t0, t1 = paced['window']
        during = [stamp_ns(topic, m) for w, m in paced['received'][topic] if t0 <= w <= t1]
        assert during and lo <= min(during) and max(during) <= hi, (topic, lo, hi)
    assert counts['/spacecraft/torque_command'] == paced['sent']
    print('bag vs probe counts:', report, 'commands', counts['/spacecraft/torque_command'],
          paced['sent'])


# --- bad parameters ------------------------------------------------------------------------
def test_bad_parameters_exit_nonzero(tmp_path):
    cases = {'hub.mass:=-1.0': 'hub.mass', 'panels.model:=soft': 'panels.model',
             'bogus:=1': 'bogus', 'real_time_factor:=-1.0': 'real_time_factor'}
    procs = {o: Proc('spacecraft_sim.ros.simulator_node', simulator_args(o), domain_id(1 + i),
                     tmp_path / f'{i}.log') for i, o in enumerate(cases)}
    try:
        for o, name in cases.items():
            rc = procs[o].proc.wait(timeout=30)
            out = procs[o].output()
            assert rc == 2, (o, rc, out)
            assert f"'{name}'" in out and 'Traceback' not in out, out
    finally:
        for p in procs.values():
            p.close()


# --- pd controller ----------------------------------------------------------------------
def test_pd_law():
    assert pd_law(0.01, 0.0) == pytest.approx(-10.0)
    assert pd_law(0.0, 0.1) == pytest.approx(-20.0)
    assert pd_law(-1.0, 0.0, max_torque=50.0) == 50.0
    assert pd_law(0.2, 0.0, yaw_ref=0.3, kp=10.0) == pytest.approx(1.0)
    assert yaw_of(math.sin(0.15), math.cos(0.15)) == pytest.approx(0.3)


def _lockstep_session(tmp, slot, t_end, sim_extra=()):
    dom = domain_id(slot)
    sim = Proc('spacecraft_sim.ros.simulator_node', simulator_args(
        f'dt:={DT}', 'real_time_factor:=0.0', 'lockstep:=true', 'control_period:=0.01',
        *sim_extra), dom, tmp / f'sim{slot}.log')
    probe = Probe(dom, f'probe{slot}')
    probe.subscribe('/spacecraft/odom', Odometry, depth=10000)
    return sim, probe


def _start_controller(tmp, slot, sim, probe):
    # the simulator resends its t = 0 odometry while it waits for the first command: once the
    # probe has it, the probe is matched and will see every later message
    probe.wait_for(lambda: probe.received['/spacecraft/odom'], STARTUP, [sim], 'first odometry')
    return Proc('spacecraft_sim_controller.pd_controller', ['-p', 'control.rate:=0.0'], domain_id(slot),
                tmp / f'ctl{slot}.log')


def _odom_by_stamp(received, t_end):
    """Odometry keyed by stamp (lockstep resends repeat a stamp: they must be identical)."""
    out = {}
    for _, m in received:
        key = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        if key > t_end * 1e9 + 1:
            continue
        p, tw = m.pose.pose, m.twist.twist
        row = (p.position.x, p.position.y, p.orientation.z, p.orientation.w,
               tw.linear.x, tw.linear.y, tw.angular.z)
        assert out.setdefault(key, row) == row
    return out


def _run_lockstep(tmp, slots, t_end, timeout):
    started = [_lockstep_session(tmp, s, t_end) for s in slots]
    sessions = []
    try:
        for slot, (sim, probe) in zip(slots, started):
            sessions.append((sim, None, probe))
            sessions[-1] = (sim, _start_controller(tmp, slot, sim, probe), probe)
        for sim, ctl, probe in sessions:
            probe.wait_for(lambda p=probe: p.received['/spacecraft/odom'] and
                           p.received['/spacecraft/odom'][-1][1].header.stamp.sec
                           + 1e-9 * p.received['/spacecraft/odom'][-1][1].header.stamp.nanosec
                           >= t_end - 1e-9, timeout, [sim, ctl], f'odometry up to {t_end} s')
        return [_odom_by_stamp(probe.received['/spacecraft/odom'], t_end)
                for _, _, probe in sessions]
    finally:
        for sim, probe in started:
            probe.close()
            sim.close()
        for _, ctl, _ in sessions:
            if ctl is not None:
                ctl.close()


def test_lockstep_bit_identical(tmp_path):
    t_end = 3.0
    start = time.monotonic()
    a, b = _run_lockstep(tmp_path, (5, 6), t_end, 60.0)
    assert len(a) == len(b) == int(round(t_end / 0.01)) + 1
    assert a == b                                           # bit for bit
    print(f'lockstep: {len(a)} odometry samples identical; two runs took '
          f'{time.monotonic() - start:.1f} s')


def test_closed_loop_peak_yaw(tmp_path):
    """Simulator + pd_controller in lockstep (factor 0) through deployment and latching
    (latches ~10.8 s, controlled peak ~11.8 s) versus the offline model without control and
    with the in-model PD (references computed in parallel in spawned processes)."""
    t_end = 14.0
    start = time.monotonic()
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context('spawn')) as pool:
        ref_none = pool.submit(offline_run, DT, 'none', t_end)
        ref_pd = pool.submit(offline_run, DT, 'pd', t_end)
        (odom,) = _run_lockstep(tmp_path, (8,), t_end, 150.0)
        none, pd = ref_none.result(timeout=300), ref_pd.result(timeout=300)
    wall = time.monotonic() - start
    yaw = {k: 2 * math.atan2(r[2], r[3]) for k, r in odom.items()}
    peak = max(abs(v) for v in yaw.values())
    peak_none = max(abs(v) for v in none['yaw'])
    peak_pd = max(abs(v) for v in pd['yaw'])
    ref = {int(round(t * 100)) * 10_000_000: y for t, y in zip(pd['t'], pd['yaw'])}
    diff = max(abs(yaw[k] - ref[k]) for k in yaw if k in ref)
    print(f'closed loop: peak |yaw| node {peak:.6f}, offline PD {peak_pd:.6f}, '
          f'uncontrolled {peak_none:.6f} rad (ratio {peak_none / peak:.2f}); max |yaw - '
          f'offline PD| {diff:.2e} rad; {wall:.1f} s wall')
    assert len(yaw) == int(round(t_end / 0.01)) + 1
    assert peak_none / peak >= 4.0
    assert abs(peak / peak_pd - 1) < 0.05
    assert diff < 0.1 * peak_pd


def test_solver_failure_keeps_node_alive(tmp_path):
    """An unreachable Newton tolerance makes the first step fail: stepping stops, /diagnostics
    says ERROR with the time and reason, services still answer, SIGINT exits cleanly."""
    dom = domain_id(9)
    sim = Proc('spacecraft_sim.ros.simulator_node', simulator_args(
        f'dt:={DT}', 'solver.tolerance:=1e-300', 'real_time_factor:=0.0'), dom,
        tmp_path / 'sim.log')
    probe = Probe(dom)
    try:
        probe.subscribe('/diagnostics', DiagnosticArray)
        probe.wait_for(lambda: any(m.status[0].level == b'\x02'
                                   for _, m in probe.received['/diagnostics']),
                       STARTUP, [sim], 'ERROR diagnostics')
        _, msg, values = diag_values(next(m for _, m in probe.received['/diagnostics']
                                          if m.status[0].level == b'\x02'))
        assert 'solver failure' in msg and 'failure_time' in values, (msg, values)
        assert probe.call(Trigger, '/simulator/reset', Trigger.Request()).success
        assert sim.alive()
        assert sim.stop(signal.SIGINT) == 0
        assert 'Traceback' not in sim.output()
    finally:
        probe.close()
        sim.close()

