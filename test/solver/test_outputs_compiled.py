"""The compiled outputs (``solver/compiled/outputs.py``, used by ``Simulation.outputs``)
against the outputs computed on the vectorised model (``Simulation.outputs_reference``):
every field, at states in clearance contact, with latches engaged, with PD control."""
import numpy as np
import pytest

from spacecraft_sim.config import load_config
from spacecraft_sim.simulation import Simulation

FIELDS = ('x', 'y', 'yaw', 'vx', 'vy', 'yaw_rate', 'theta', 'theta_rate', 'joint_torque',
          'ccl_torque', 'hub_force', 'hub_torque', 'control_torque', 'contact_force',
          'friction_moment', 'penetration', 'energy')


def _compare(sim, rtol):
    a, b = sim.outputs(), sim.outputs_reference()
    worst = 0.0
    for name in FIELDS:
        x, y = np.atleast_1d(getattr(a, name)), np.atleast_1d(getattr(b, name))
        scale = max(float(np.max(np.abs(y))), 1e-300)
        err = float(np.max(np.abs(x - y))) / scale
        assert err <= rtol, (name, x, y)
        worst = max(worst, err)
    assert np.array_equal(a.latched, b.latched)
    return a, b


@pytest.mark.parametrize('scenario, over, t', [
    ('flexible_clearance', {}, 0.02),
    ('rigid_clearance', {'control.mode': 'pd'}, 0.05),
    ('flexible_ideal', {'control.mode': 'pd', 'panels.elements': 2}, 0.05),
    ('rigid_ideal', {}, 0.05),
])
def test_compiled_outputs_equal_the_model_outputs(scenario, over, t):
    sim = Simulation(load_config(f'config/{scenario}.yaml', over))
    sim.set_hub_torque(3.0)
    sim.advance(t)
    if 'clearance' in scenario:      # on to a state in contact
        while sim.t < t + 0.3 and np.max(sim.solver.P.cl_out[:, 0]) < 1.0:
            sim.advance(sim.t + 1e-4)
    a, _ = _compare(sim, 1e-10)
    if 'clearance' in scenario:
        assert np.max(np.linalg.norm(a.contact_force, axis=1)) > 1.0     # in contact
    # with the latches engaged (stop potential and torques), near and inside a stop
    m = sim.model
    m.latches.engaged[:] = True
    m.latches.angle[:] = m.theta_ref + np.array([0.004, -0.0008, 0.015])[:len(m.theta_ref)]
    sim.solver.P.lat_angle[:] = m.latches.angle
    a, _ = _compare(sim, 1e-10)
    assert np.max(np.abs(a.joint_torque)) > 0.0
