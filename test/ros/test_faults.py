"""Faults (issue 8): solver failures offline and in the node, a dying controller, bad commands.

Forced solver failure: stiff deployment springs (50 N m/rad) drive the panels into a BISTOP
of stiffness 1e12 N m/rad^3 (exponent 3) while Newton may take only 3 iterations: at dt = 2 ms
the step that meets the stop fails even after 6 halvings, at t = 0.368 s offline (the node's
pacing chunks of 5 ms put it at 0.391 s). Nothing of this is a model bug: the limits are the
point of the test.

Not duplicated from test_ros_nodes.py (first-step failure without recorder, NaN / 2e4
commands counted in the paced run) nor test_recorder_node.py / test_bag.py (SIGINT, SIGTERM,
SIGKILL + recover): here the failure comes mid-run with a recorder attached and the bag is
checked against the failure time; the rejected commands are +-inf, NaN, beyond a small
max_command_torque, and checked never to be applied nor to revive a timed-out command.

ROS sessions use this file's ROS_DOMAIN_IDs (ros_domains.py) with localhost discovery.
"""
from __future__ import annotations

import csv
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import ros_domains
import ros_helpers
from spacecraft_sim.config import load_config
from spacecraft_sim.config.schema import BY_NAME
from spacecraft_sim.simulation import CSV_COLUMNS, Simulation, SolverError, csv_row

ROOT = Path(__file__).resolve().parents[2]
# (the velocity-violation check would stop this run first, at t ~ 0.3 s: it is switched off
# here so that these tests exercise the Newton-failure path; test_properties.py tests it)
FAIL = {'joint_1.spring_stiffness': 50.0, 'joint_k.spring_stiffness': 50.0, 'latch.stiffness': 1e12,
        'latch.exponent': 3.0, 'solver.max_iterations': 3, 'dt': 0.002,
        'solver.max_velocity_violation': 1e3}
SAMPLE = 0.01
BACKENDS = list(BY_NAME['solver.backend'].choices) if 'solver.backend' in BY_NAME else [None]


def _over(backend):
    return {} if backend is None else {'solver.backend': backend}


# --- offline -----------------------------------------------------------------------------------
def test_offline_solver_failure_keeps_csv(tmp_path):
    out = tmp_path / 'run.csv'
    sets = []
    for k, v in FAIL.items():
        sets += ['--set', f'{k}={v}']
    p = subprocess.run([sys.executable, '-m', 'spacecraft_sim', 'simulate', '--config',
                        str(ROOT / 'config/rigid_ideal.yaml'), '--duration', '5', '--sample',
                        str(SAMPLE), '--csv', str(out), '--quiet', *sets],
                       cwd=ROOT, capture_output=True, text=True, timeout=300)
    err = p.stderr.strip()
    print(err)
    assert p.returncode == 1, (p.returncode, p.stderr, p.stdout)
    assert 'Traceback' not in err and len(err.splitlines()) == 1, err
    assert err.startswith('error: solver failed at t = ') and 'Newton did not converge' in err
    assert f'CSV kept up to t = ' in err and str(out) in err
    t_fail = float(err.split('solver failed at t = ')[1].split(' s')[0])
    assert 0.1 < t_fail < 5.0
    with open(out) as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == CSV_COLUMNS
    data = np.array(rows[1:], dtype=float)
    assert np.all(np.isfinite(data))
    t = data[:, 0]
    # every sample up to the failure, none after
    assert np.allclose(t, SAMPLE * np.arange(len(t)), atol=1e-9)
    assert t[-1] <= t_fail < t[-1] + SAMPLE + 1e-9, (t[-1], t_fail)
    # and they are the run's real rows: recompute them in process
    sim = Simulation(load_config(ROOT / 'config/rigid_ideal.yaml', FAIL))
    ref = [csv_row(sim.outputs())]
    for i in range(1, len(t)):
        sim.advance(i * SAMPLE)
        ref.append(csv_row(sim.outputs()))
    assert np.allclose(data, np.array(ref), rtol=1e-8, atol=1e-12)


@pytest.mark.parametrize('backend', BACKENDS)
def test_solver_error_carries_time_and_reason(backend):
    sim = Simulation(load_config(None, {**FAIL, **_over(backend)}))
    with pytest.raises(SolverError) as err:
        sim.advance(5.0)
    e = err.value
    assert 0.1 < e.t < 5.0 and f'{e.t:.6f}' in str(e) and 'did not converge' in str(e)
    assert np.all(np.isfinite(sim.solver.q))     # the state at the failure stays inspectable


@pytest.mark.parametrize('backend', BACKENDS)
def test_non_finite_input_fails_loudly(backend):
    """A NaN hub torque (the node rejects such commands; the model must not run on one
    silently) or a NaN in the state makes the next advance raise SolverError."""
    sim = Simulation(load_config(None, {'dt': 0.002, **_over(backend)}))
    sim.advance(0.02)
    sim.set_hub_torque(math.nan)
    with pytest.raises(SolverError) as err:
        sim.advance(0.04)
    assert err.value.t == pytest.approx(0.02) and 'solver failed at t = 0.02' in str(err.value)
    sim = Simulation(load_config(None, {'dt': 0.002, **_over(backend)}))
    sim.advance(0.02)
    sim.solver.v[1] = math.inf
    with pytest.raises(SolverError):
        sim.advance(0.04)


# --- ROS sessions ------------------------------------------------------------------------------
class Probe(ros_helpers.Probe):
    """The integration tests' probe node, keeping /diagnostics as (wall, level, message, values)."""

    def __init__(self, domain: int) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        super().__init__(domain, 'fault_probe')
        self.diags: list = []
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 100)

    def _on_diag(self, msg) -> None:
        st = msg.status[0]
        self.diags.append((time.monotonic(), st.level[0] if isinstance(st.level, bytes)
                           else int(st.level), st.message, {kv.key: kv.value for kv in st.values}))

    def wait_diag(self, pred, timeout: float, procs=(), what='diagnostics', since=0.0):
        end = time.monotonic() + timeout
        while True:
            for d in list(self.diags):
                if d[0] >= since and pred(d):
                    return d
            for p in procs:
                assert p.alive(), f'process exited while waiting for {what}:\n{p.output()}'
            if time.monotonic() > end:
                logs = '\n'.join(p.output()[-2000:] for p in procs)
                raise AssertionError(f'timeout waiting for {what}; last diagnostics '
                                     f'{self.diags[-2:]}\n{logs}')
            time.sleep(0.02)


Proc = ros_helpers.Proc


OK, WARN, ERROR = 0, 1, 2
TIMEOUT = 0.5          # command_timeout [s]
MAX_TORQUE = 1000.0    # max_command_torque [N m]


@pytest.mark.ros
def test_controller_death_and_bad_commands(tmp_path):
    """pd_controller closes the loop -> SIGKILL: zero torque after command_timeout, WARN ->
    NaN / +-inf / beyond-limit commands: rejected, counted, never applied, and they do not
    revive the timed-out command -> a new pd_controller: closed loop again."""
    from geometry_msgs.msg import WrenchStamped
    dom = ros_domains.domain_id('test_faults', 0)
    sim = Proc('spacecraft_sim.ros.simulator_node', [
        '--params-file', str(ROOT / 'config/rigid_ideal.yaml'), '-p', 'dt:=0.002',
        '-p', 'real_time_factor:=0.5', '-p', f'command_timeout:={TIMEOUT}',
        '-p', f'max_command_torque:={MAX_TORQUE}'], dom, tmp_path / 'sim.log')
    ctl_args = ['-p', 'control.max_torque:=900.0']
    ctl = Proc('spacecraft_sim_controller.pd_controller', ctl_args, dom, tmp_path / 'ctl1.log')
    probe = Probe(dom)
    ctl2 = None
    try:
        def active(d):
            return d[3].get('command_state') == 'active' and float(d[3]['command_torque']) != 0
        probe.wait_diag(active, 40.0, [sim, ctl], 'closed loop (command_state active)')
        # the controller dies
        t_kill = time.monotonic()
        ctl.stop(signal.SIGKILL)
        d = probe.wait_diag(lambda d: d[3].get('command_state') == 'timed out', 10.0, [sim],
                            'command time-out', since=t_kill)
        dt_detect = d[0] - t_kill
        print(f'time-out reported {dt_detect:.2f} s after the kill: {d[1]} {d[2]!r}')
        assert d[1] >= WARN and 'torque command timed out: zero torque' in d[2], d
        assert float(d[3]['command_torque']) == 0.0
        assert TIMEOUT - 0.1 < dt_detect < TIMEOUT + 1.5     # diagnostics come at 1 Hz
        early = [x for x in probe.diags if t_kill < x[0] < t_kill + TIMEOUT - 0.1]
        assert all(x[3].get('command_state') != 'timed out' for x in early), early
        assert 'holding zero torque' in sim.output()
        # bad commands while timed out
        pub = probe.node.create_publisher(WrenchStamped, '/spacecraft/torque_command', 100)
        end = time.monotonic() + 20
        while pub.get_subscription_count() < 1:
            assert time.monotonic() < end, 'simulator did not subscribe to torque commands'
            time.sleep(0.02)
        rejected0 = int(probe.diags[-1][3]['commands_rejected'])
        bad = [math.nan, math.inf, -math.inf, 1.5 * MAX_TORQUE, -1.5 * MAX_TORQUE, 1e300]
        for tau in bad:
            msg = WrenchStamped()
            msg.header.frame_id = 'hub'
            msg.wrench.torque.z = tau
            pub.publish(msg)
            time.sleep(0.02)
        t_bad = time.monotonic()
        d = probe.wait_diag(
            lambda d: int(d[3]['commands_rejected']) == rejected0 + len(bad), 10.0, [sim],
            'rejections counted', since=t_bad)
        print('after bad commands:', d[1], repr(d[2]), d[3]['commands_rejected'],
              d[3]['last_rejection'])
        assert d[1] >= WARN and f'{len(bad)} torque commands rejected' in \
            ' '.join(x[2] for x in probe.diags if x[0] >= t_bad), probe.diags[-3:]
        assert d[3]['command_state'] == 'timed out' and float(d[3]['command_torque']) == 0.0
        assert '1e+300' in d[3]['last_rejection'], d[3]['last_rejection']
        assert 'rejected torque command' in sim.output()
        # the controller returns
        t_back = time.monotonic()
        ctl2 = Proc('spacecraft_sim_controller.pd_controller', ctl_args, dom, tmp_path / 'ctl2.log')
        d = probe.wait_diag(active, 30.0, [sim, ctl2], 'closed loop again', since=t_back)
        assert 'timed out' not in d[2] and d[1] != ERROR, d
        assert 'torque commands resumed' in sim.output()
        assert int(d[3]['commands_rejected']) == rejected0 + len(bad)   # PD output in range
        for p in (ctl2, sim):
            assert p.stop(signal.SIGINT) == 0, p.output()
            assert 'Traceback' not in p.output(), p.output()
    finally:
        probe.close()
        for p in (ctl, ctl2, sim):
            if p is not None:
                p.close()


@pytest.mark.ros
def test_node_solver_failure_with_recorder(tmp_path):
    """Mid-run solver failure in the node: ERROR diagnostics with time and reason, stepping
    stops, the node stays alive and answers services, and the recorder's bag holds every
    published sample up to the failure and nothing after it."""
    from rosbags.highlevel import AnyReader
    from std_srvs.srv import SetBool
    dom = ros_domains.domain_id('test_faults', 1)
    bag = tmp_path / 'bag'
    args = ['--params-file', str(ROOT / 'config/rigid_ideal.yaml'), '-p', 'pause:=true',
            '-p', 'real_time_factor:=0.25', '-p', 'publish_rate:=100.0']
    for k, v in FAIL.items():
        args += ['-p', f'{k}:={v}']
    sim = Proc('spacecraft_sim.ros.simulator_node', args, dom, tmp_path / 'sim.log')
    rec = Proc('spacecraft_sim.ros.recorder_node', ['-p', f'output:={bag}', '-p', 'flush_period:=0.2'],
               dom, tmp_path / 'rec.log')
    probe = Probe(dom)
    try:
        topics = ['/clock', '/spacecraft/odom', '/spacecraft/joint_states', '/diagnostics']
        end = time.monotonic() + 40
        while not all(probe.node.count_subscribers(t) >= (2 if t == '/diagnostics' else 1)
                      for t in topics):
            assert sim.alive() and rec.alive(), sim.output() + rec.output()
            assert time.monotonic() < end, 'recorder did not subscribe'
            time.sleep(0.05)
        time.sleep(0.3)            # the recorder polls the graph every 0.1 s
        assert probe.call(SetBool, '/simulator/pause', SetBool.Request(data=False)).success
        d = probe.wait_diag(lambda d: d[1] == ERROR, 60.0, [sim, rec], 'ERROR diagnostics')
        values = d[3]
        t_fail = float(values['failure_time'])
        print(f'node failure at t = {t_fail}: {d[2]!r}')
        assert 0.1 < t_fail < 5.0
        assert 'solver failure at t = ' in d[2] and 'did not converge' in values['failure_reason']
        assert f'{t_fail:.6f}' in d[2]
        assert float(values['sim_time']) == pytest.approx(t_fail)
        time.sleep(1.5)           # stays alive, stops stepping, keeps reporting ERROR
        assert sim.alive()
        later = [x for x in probe.diags if x[0] > d[0]]
        assert later and all(x[1] == ERROR and float(x[3]['sim_time']) == pytest.approx(t_fail)
                             for x in later), later
        assert probe.call(SetBool, '/simulator/pause', SetBool.Request(data=True)).success
        assert 'solver failure, stepping stopped' in sim.output()
        assert rec.stop(signal.SIGINT) == 0, rec.output()
        assert sim.stop(signal.SIGINT) == 0, sim.output()
        for p in (sim, rec):
            assert 'Traceback' not in p.output(), p.output()
        # the bag, read with an independent reader
        stamps, diag_levels = {}, []
        with AnyReader([bag]) as reader:
            for conn, _, raw in reader.messages():
                msg = reader.deserialize(raw, conn.msgtype)
                if conn.topic == '/clock':
                    s = msg.clock
                elif conn.topic == '/diagnostics':
                    diag_levels.append(msg.status[0].level)
                    continue
                elif conn.topic in topics:
                    s = msg.header.stamp
                else:
                    continue
                stamps.setdefault(conn.topic, []).append(s.sec * 10**9 + s.nanosec)
        last_k = int(math.floor(t_fail * 100 + 1e-9))
        for topic in topics[:3]:
            ks = sorted(round(ns / 1e7) for ns in stamps[topic])
            # t = 0 goes out before the pause takes hold and may precede the match
            assert ks == list(range(ks[0], last_k + 1)) and ks[0] <= 1, (topic, ks[:3], ks[-3:])
            assert max(stamps[topic]) <= t_fail * 1e9 + 1
        assert 2 in [lv[0] if isinstance(lv, bytes) else lv for lv in diag_levels]
        print({t: len(v) for t, v in stamps.items()}, 'samples up to', last_k / 100)
    finally:
        probe.close()
        for p in (rec, sim):
            p.close()


def test_penetration_beyond_the_bound_stops_the_run():
    """A journal that sinks into its bearing far beyond any physical contact (a contact
    stiffness of 1 N/m^1.5 instead of ~7e10) is a failed run, not a result."""
    cfg = load_config('config/rigid_clearance.yaml', {'joint_1.contact_stiffness': 1.0,
                                                       'solver.max_penetration': 1e-5})
    sim = Simulation(cfg)
    with pytest.raises(SolverError) as err:
        sim.advance(2.0)
    assert 'penetration of joint 1' in str(err.value) and 'solver.max_penetration' in str(err.value)
    assert sim.model.contacts[0].penetration > 1e-5
