"""Integration: the simulator with clearance joints as a separate process over DDS
(its own ROS_DOMAIN_ID, localhost discovery: ros_helpers)."""
import math

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rosgraph_msgs.msg import Clock

from ros_helpers import STARTUP, Probe, Proc, diag_values, domain_id, simulator_args

pytestmark = pytest.mark.ros

def test_clearance_contact_topics(tmp_path):
    """rigid_clearance in real time: the contact topics carry the journals' contact forces,
    within the friction law's bound on the moment (|M| = lambda_j |F_t| <= R_j c_f F_n <=
    R_j c_f |F|, lambda_j = R_j - delta/2), and the diagnostics report the contact state.

    Between impacts the journal rides in sustained contact carrying the load that turns the
    panel: the spring torque ~0.24 N m over the panel's inertia about its root (6 kg,
    1.5 m: 4.5 kg m^2) gives a_cm ~ 0.04 m/s^2, F ~ 0.2 N (offline, the median of the
    samples in contact over 3 s is 0.42 / 0.30 N at joints 1 / 2). The impacts last ~0.5 ms and
    rarely fall on a 10 ms sample (offline, 1 sample of joint 1 in 5 s exceeds 1 N, and
    which one depends on the chaotic impact sequence), so the force asserted is that load."""
    dom = domain_id(0, 'test_ros_clearance')
    sim = Proc('spacecraft_sim.ros.simulator_node', simulator_args(
        'real_time_factor:=1.0', params_file='config/rigid_clearance.yaml'), dom,
        tmp_path / 'simulator.log')
    probe = Probe(dom)
    try:
        for k in (1, 2):
            probe.subscribe(f'/spacecraft/joint_{k}/contact', WrenchStamped)
        probe.subscribe('/diagnostics', DiagnosticArray)
        probe.subscribe('/clock', Clock)

        def sim_time():
            c = probe.received['/clock']
            return c[-1][1].clock.sec + 1e-9 * c[-1][1].clock.nanosec if c else 0.0
        def contact_diagnostics():
            return [diag_values(m)[2].get('joint_1_contact', '')
                    for _, m in probe.received['/diagnostics']]
        # /diagnostics is published at 1 Hz of wall time: wait for one that reports the joints
        probe.wait_for(lambda: sim_time() > 2.0 and any(contact_diagnostics()), STARTUP, [sim],
                       '2 s of simulated time and a diagnostics status with the joints')
        R_j, c_f = 0.01, 0.01                            # config/rigid_clearance.yaml
        for k in (1, 2):
            msgs = [m for _, m in probe.received[f'/spacecraft/joint_{k}/contact']]
            force = [math.hypot(m.wrench.force.x, m.wrench.force.y) for m in msgs]
            assert all(math.isfinite(f) for f in force)
            assert max(force) > 0.1, f'joint {k}: no contact force in {len(msgs)} messages'
            assert sum(f > 0.05 for f in force) >= 5
            for m, f in zip(msgs, force):
                assert abs(m.wrench.torque.z) <= R_j * c_f * f * (1 + 1e-9) + 1e-12
                assert m.header.frame_id
        states = set(contact_diagnostics())
        assert any(s.startswith('contact, penetration') or s == 'free flight' for s in states), \
            states
    finally:
        probe.close()
        sim.close()
