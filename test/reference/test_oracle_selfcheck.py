"""Sanity checks of the independent minimal-coordinate oracle (test/reference/oracle_minimal.py)."""

import math
import numpy as np
import pytest

import oracle_minimal as om


@pytest.fixture(scope='module')
def free_run():
    return om.simulate(t_end=24.0, control=False)


@pytest.fixture(scope='module')
def pd_run():
    # 14 s covers both latchings and the peak yaw (near 11.8 s)
    return om.simulate(t_end=14.0, control=True, t_eval=np.linspace(0.0, 14.0, 14001))


def test_folded_and_deployed_geometry():
    # folded: hinge 2 at (1, -1), panel 2 tip back at hinge 1 (1, 0.5)
    q = np.array([0.5, 0.0, 0.0, 0.0, 0.0])
    kin = om.body_kinematics(q, np.zeros(5))
    assert np.allclose(kin[1][2], [1.0, -0.25], atol=1e-15)   # panel 1 CoM
    assert np.allclose(kin[2][2], [1.0, -0.25], atol=1e-15)   # panel 2 CoM
    # deployed: both panels along +X beside the hub
    q = np.array([0.5, 0.0, 0.0, math.pi / 2, math.pi])
    kin = om.body_kinematics(q, np.zeros(5))
    assert np.allclose(kin[1][2], [1.75, 0.5], atol=1e-15)
    assert np.allclose(kin[2][2], [3.25, 0.5], atol=1e-15)


def test_closed_form_matches_generic_and_lagrange():
    """Hand-derived M, h agree with the term-by-term assembly, and h equals
    Mdot qdot - dT/dq (Lagrange), checked by central differences."""
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = rng.normal(size=5) * 2.0
        qd = rng.normal(size=5)
        M1, h1 = om.mass_and_bias_closed(q, qd)
        M2, h2 = om.mass_and_bias_generic(q, qd)
        assert np.max(np.abs(M1 - M1.T)) < 1e-12
        assert np.all(np.linalg.eigvalsh(M1) > 0)
        assert np.max(np.abs(M1 - M2)) < 1e-12
        assert np.max(np.abs(h1 - h2)) < 1e-12
        eps = 1e-6
        Mdot = sum((om.mass_matrix(q + eps * e) - om.mass_matrix(q - eps * e)) / (2 * eps) * qd[k]
                   for k, e in enumerate(np.eye(5)))
        dTdq = np.array([(om.kinetic_energy(q + eps * e, qd) - om.kinetic_energy(q - eps * e, qd))
                         / (2 * eps) for e in np.eye(5)])
        assert np.max(np.abs(h1 - (Mdot @ qd - dTdq))) < 1e-6


def test_expected_behaviour(free_run, pd_run):
    r = free_run
    t1, t2 = r['latch_times']
    assert 10.0 < t1 < 12.0 and 10.0 < t2 < 12.0
    assert abs(r['theta1'][-1] - math.pi / 2) < 0.005
    assert abs(r['theta2'][-1] - math.pi) < 0.005
    assert 0.487 < r['x'][-1] < 0.490
    assert 0.05 < np.max(np.abs(r['yaw'])) < 0.07
    assert 0.005 < np.max(np.abs(pd_run['yaw'])) < 0.015
    # PD delays latching
    assert pd_run['latch_times'][0] > t1 and pd_run['latch_times'][1] > t2


@pytest.fixture(scope='module')
def pd_steps():
    """The PD run at the integrator's own steps: the invariants are properties of the steps;
    DOP853's dense output between the long steps over the stiff latch stop interpolates
    only to ~3e-6 kg m/s (measured at 10.606-10.609 s, right after latch 2 engages)."""
    return om.simulate(t_end=14.0, control=True)


def test_linear_momentum_zero(free_run, pd_steps):
    for r in (free_run, pd_steps):   # the PD torque is a pure couple
        P, _H, com = om.momentum_history(r)
        assert np.max(np.abs(P)) < 1e-9          # panel momenta are O(1) kg m/s
        assert np.max(np.abs(com - com[0])) < 1e-9


def test_angular_momentum(free_run, pd_run):
    _P, H, _ = om.momentum_history(free_run)
    assert np.max(np.abs(H)) < 1e-9
    # with PD control, H(t) = integral of the hub torque
    #   = -Kd (psi(t) - psi(0)) - Kp * integral psi dt
    r = pd_run
    _P, H, _ = om.momentum_history(r)
    t, psi = r['t'], r['yaw']
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (psi[1:] + psi[:-1]) * np.diff(t))])
    H_pred = -om.KD * (psi - psi[0]) - om.KP * cum
    assert np.max(np.abs(H)) > 1.0                # the check is not vacuous
    assert np.max(np.abs(H - H_pred)) < 1e-5      # trapezoid error at dt = 1 ms


def test_energy_conserved_before_latch(free_run):
    r = free_run
    pre = r['t'] < min(r['latch_times'])
    E = om.energy_history(r)
    E0 = E[0]
    q0 = om.initial_state()[:5]
    assert E0 == pytest.approx(om.potential_energy(q0), rel=1e-15)
    assert np.max(np.abs(E[pre] - E0)) / E0 < 1e-8
    # not vacuous: a sizeable part of the energy is kinetic before the latch
    ke = np.array([om.kinetic_energy(np.array([r[n][k] for n in ('x', 'y', 'yaw', 'theta1', 'theta2')]),
                                     np.array([r[n + '_rate'][k] for n in ('x', 'y', 'yaw', 'theta1', 'theta2')]))
                   for k in np.where(pre)[0]])
    assert ke.max() > 0.1 * E0
    # latch damping only removes energy
    assert E[-1] < E0


def test_latch_times_tolerance_independent(free_run):
    coarse = om.simulate(t_end=11.5, rtol=1e-8, atol=1e-10)
    for a, b in zip(free_run['latch_times'], coarse['latch_times']):
        assert abs(a - b) < 1e-4
    assert np.isfinite(coarse['latch_times']).all()
