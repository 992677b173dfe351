"""Kelvin-Voigt damping of the ANCF panels in the compiled assembly.

``assemble`` at a = 0, mu = 0 returns the residual r = -bh2 Q(q, v) and the iteration
matrix M - bh2 dQ/dq - gh dQ/dv (natural ordering), so with (bh2, gh) = (1, 0) and (0, 1)
it gives Q and both tangents. They are checked against the numpy model
(SpacecraftModel.forces with AncfBeam.damping_force / damping_jacobians), against central
differences of the compiled residual, and against the Kelvin-Voigt property that at a
straight, unstretched panel d f_d / dv = c K_tangent.
"""
import numpy as np
import pytest

from spacecraft_sim.config import load_config
from spacecraft_sim.model.spacecraft import SpacecraftModel
from spacecraft_sim.solver.compiled.arrays import build_arrays
from spacecraft_sim.solver.compiled.assemble import assemble, make_work

C_DAMP = 2e-3          # s


def _model(damping):
    cfg = load_config('config/flexible_ideal.yaml', {'panels.damping': damping,
                                                     'panels.elements': 2,
                                                     'control.mode': 'pd'})
    return SpacecraftModel(cfg)


def _state(model, seed=0):
    rng = np.random.default_rng(seed)
    q = model.chain.q0 + 1e-3 * rng.standard_normal(model.n)
    v = rng.standard_normal(model.n)
    model.theta_ref = model.chain.joint_angles.angles(q)
    model.yaw_ref = model.chain.yaw(q)
    return q, v


def _compiled(model, q, v):
    """(Q, dQ/dq, dQ/dv) from the compiled assembly."""
    P = build_arrays(model)
    n, m = model.n, model.n_constraints
    W = make_work(n, m, len(P.ang_a), P.dir_idx.shape[0])
    out = []
    for bh2, gh in ((1.0, 0.0), (0.0, 1.0)):
        r, J = np.zeros(n + m), np.zeros((n + m, n + m))
        assemble(P, W, q, v, np.zeros(n), np.zeros(m), bh2, gh,
                 np.ascontiguousarray(model.theta_ref, float), float(model.yaw_ref),
                 model.latches.engaged.copy(), 0.0, r, J, True, True)
        out.append((r[:n].copy(), J[:n, :n].copy()))
    (r1, J1), (_, J2) = out
    return -r1, model.M - J1, model.M - J2


def test_compiled_forces_and_tangents_with_damping_equal_the_numpy_model():
    model = _model(C_DAMP)
    q, v = _state(model)
    Q, Kq, Cv = _compiled(model, q, v)
    Q_ref, Kq_ref, Cv_ref = model.forces(0.0, q, v)
    assert np.max(np.abs(Q - Q_ref)) <= 1e-12 * np.max(np.abs(Q_ref))
    assert np.max(np.abs(Kq - Kq_ref)) <= 1e-12 * np.max(np.abs(Kq_ref))
    assert np.max(np.abs(Cv - Cv_ref)) <= 1e-12 * np.max(np.abs(Cv_ref))
    # the damping is really exercised: it changes the force and the velocity tangent
    Q0, _, Cv0 = _compiled(_model(0.0), q, v)
    assert np.max(np.abs(Q - Q0)) > 1e-3 * np.max(np.abs(Q_ref))
    assert np.max(np.abs(Cv - Cv0)) > 1e3


def test_compiled_damping_tangents_match_finite_differences():
    """The damping part D = Q(c) - Q(0) is quadratic in q and linear in v, so central
    differences are exact up to round-off."""
    damped, plain = _model(C_DAMP), _model(0.0)
    q, v = _state(damped, seed=1)
    plain.theta_ref, plain.yaw_ref = damped.theta_ref, damped.yaw_ref

    def part(qq, vv):
        Qc, Kc, Cc = _compiled(damped, qq, vv)
        Q0, K0, C0 = _compiled(plain, qq, vv)
        return Qc - Q0, Kc - K0, Cc - C0

    D, Dq, Dv = part(q, v)
    h = 1e-4
    fd_q = np.zeros_like(Dq)
    fd_v = np.zeros_like(Dv)
    for k in range(damped.n):
        e = np.zeros(damped.n)
        e[k] = h
        fd_q[:, k] = (part(q + e, v)[0] - part(q - e, v)[0]) / (2 * h)
        fd_v[:, k] = (part(q, v + e)[0] - part(q, v - e)[0]) / (2 * h)
    assert np.max(np.abs(Dq - fd_q)) <= 1e-7 * np.max(np.abs(Dq))
    assert np.max(np.abs(Dv - fd_v)) <= 1e-7 * np.max(np.abs(Dv))


def test_damping_at_the_straight_panel_is_c_times_the_tangent_stiffness():
    damped, plain = _model(C_DAMP), _model(0.0)
    q = damped.chain.q0.copy()
    v = np.zeros(damped.n)
    damped.theta_ref = plain.theta_ref = damped.chain.joint_angles.angles(q)
    _, _, Cc = _compiled(damped, q, v)
    _, _, C0 = _compiled(plain, q, v)
    for body in damped.chain.bodies[1:]:
        sl = body.slice
        K = body.beam.stiffness(q[sl])          # eps = 0: EA int S'^T r' r'^T S' + K_b
        np.testing.assert_allclose(-(Cc - C0)[sl, sl], C_DAMP * K, rtol=0,
                                   atol=1e-12 * C_DAMP * np.max(np.abs(K)))


@pytest.mark.parametrize('seed', [2, 3])
def test_no_damping_leaves_the_assembly_unchanged(seed):
    """c = 0 skips the damping terms: the undamped compiled forces equal numpy's."""
    model = _model(0.0)
    q, v = _state(model, seed)
    Q, Kq, Cv = _compiled(model, q, v)
    Q_ref, Kq_ref, Cv_ref = model.forces(0.0, q, v)
    assert np.max(np.abs(Q - Q_ref)) <= 1e-12 * np.max(np.abs(Q_ref))
    assert np.max(np.abs(Cv - Cv_ref)) <= 1e-12 * (1.0 + np.max(np.abs(Cv_ref)))


def test_interpreted_assembly_equals_the_compiled_one():
    """The same kernel source run uncompiled (jit.interpreted), damping and PD on, every
    latch engaged near its stop, and a clearance joint in contact."""
    from spacecraft_sim.jit import interpreted
    from spacecraft_sim.solver.compiled.contact import add_contacts
    cfg = load_config('config/flexible_clearance.yaml', {'panels.damping': C_DAMP,
                                                         'panels.elements': 2,
                                                         'control.mode': 'pd'})
    model = SpacecraftModel(cfg)
    q, v = _state(model, seed=4)
    n_c = np.array([0.6, 0.8])
    for c in model.contacts:            # journal 5 um into its bearing, closing and sliding
        b, j = c.ports
        q[j.pos] = q[b.pos] + (c.params.c + 5e-6) * n_c
        v[j.pos] = v[b.pos] + 0.01 * n_c + 0.02 * np.array([-n_c[1], n_c[0]])
    P = build_arrays(model)
    P = P._replace(lat_angle=np.ascontiguousarray(model.theta_ref - 0.0015))
    n, m = model.n, model.n_constraints
    out = []
    for asm, con in ((assemble, add_contacts), (interpreted(assemble), interpreted(add_contacts))):
        W = make_work(n, m, len(P.ang_a), P.dir_idx.shape[0])
        r, J = np.zeros(n + m), np.zeros((n + m, n + m))
        asm(P, W, q, v, np.zeros(n), np.zeros(m), 1.0, 1.0, model.theta_ref,
            float(model.yaw_ref), np.ones(len(model.theta_ref), bool), 0.5, r, J, True, True)
        rc, Jc = np.zeros(n + m), np.zeros((n + m, n + m))
        con(P, W, q, v, 1.0, 1.0, rc, Jc, True)
        out.append((r, J, rc, Jc))
    for x0, x1 in zip(*out):
        assert np.max(np.abs(x0)) > 0.0
        np.testing.assert_allclose(x1, x0, rtol=0, atol=1e-13 * np.max(np.abs(x0)))
