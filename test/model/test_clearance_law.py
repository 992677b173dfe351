"""Checks of the clearance-joint contact law (model/contact.py over laws.contact_law, paper
Eqs. 31-43).

Every assertion is against a number that does not come from the module: the stiffness
values of the model spec / paper Sec. 7.5, Hertz's closed-form impact, the restitution
coefficient, the hand-derived friction moment, central finite differences, and the
conservation laws of a free two-body system.
"""
import math

import numpy as np
import pytest

from spacecraft_sim.model.contact import (ClearanceParams, ContactState, contact_force,
                                      contact_jacobian, material_stiffness)

Z2 = np.zeros(2)


# ---------------------------------------------------------------- 1. Eq. 41 stiffness
# materials as the model spec states them (E [Pa], nu), written here, not imported
SPEC_MATERIALS = {'steel': (207e9, 0.30), 'brass': (105e9, 0.34), 'aluminium': (72e9, 0.33)}


def spec_eq41(journal, bearing, R_j=0.0100, R_b=0.0102):
    """K = 4 / (3 pi (s_j + s_b)) sqrt(R_j R_b / (R_b - R_j)), s = (1 - nu^2) / (pi E)."""
    s = [(1.0 - nu * nu) / (math.pi * E) for E, nu in (SPEC_MATERIALS[journal],
                                                         SPEC_MATERIALS[bearing])]
    return 4.0 / (3.0 * math.pi * sum(s)) * math.sqrt(R_j * R_b / (R_b - R_j))


@pytest.mark.parametrize('journal, bearing, quoted', [
    ('steel', 'brass', 7.43e10),          # the spec's 3-digit values
    ('steel', 'steel', 1.08e11),
    ('aluminium', 'aluminium', 3.85e10),  # "aluminium" = both journal and bearing
])
def test_eq41_stiffness(journal, bearing, quoted):
    K = material_stiffness(journal, bearing, R_j=0.0100, R_b=0.0102)
    assert K == pytest.approx(spec_eq41(journal, bearing), rel=1e-12)
    half_unit = 0.5 * 10.0 ** (math.floor(math.log10(quoted)) - 2)    # of the 3rd digit
    assert abs(K - quoted) <= half_unit


def test_eq41_against_the_paper():
    """The paper's Sec. 6 quotes 7.39e10 N/m^1.5 for steel in brass (0.5 % below Eq. 41 with
    the spec's materials, 7.428e10)."""
    K = material_stiffness('steel', 'brass', R_j=0.0100, R_b=0.0102)
    assert K == pytest.approx(7.428e10, rel=1e-4)
    assert K == pytest.approx(7.39e10, rel=0.006)


def test_default_params_are_steel_in_brass():
    p = ClearanceParams()
    assert p.c == pytest.approx(2e-4, rel=1e-12)
    assert p.K == pytest.approx(spec_eq41('steel', 'brass'), rel=1e-12)
    assert ClearanceParams.from_materials('aluminium', 'aluminium').K == pytest.approx(
        spec_eq41('aluminium', 'aluminium'), rel=1e-12)


# ------------------------------------------- local trapezoidal Newmark with Newton
def newmark_step(x, v, a, dt, mass, force_and_jac, tol=1e-13, max_iter=30):
    """One beta = 1/4, gamma = 1/2 step of M a = Q(x, v), Newton on a_{n+1}.

    force_and_jac(x, v) -> (Q, dQ/dx, dQ/dv); mass is the diagonal of M.
    """
    a1 = a.copy()
    for _ in range(max_iter):
        x1 = x + dt * v + 0.25 * dt * dt * (a + a1)
        v1 = v + 0.5 * dt * (a + a1)
        Q, Kx, Cv = force_and_jac(x1, v1)
        r = mass * a1 - Q
        if np.max(np.abs(r)) <= tol * (1.0 + np.max(np.abs(Q))):
            break
        S = np.diag(mass) - 0.25 * dt * dt * Kx - 0.5 * dt * Cv
        a1 = a1 - np.linalg.solve(S, r)
    else:
        raise RuntimeError('Newton did not converge')
    return x1, v1, a1


# ------------------------------------- 2. journal striking a fixed bearing (Hertz)
def journal_impact(v_in, C_e, mass=6.0, dt=2e-7, rule='paper'):
    """Journal (free point mass) moving along +x, bearing fixed at the origin, c_f = 0."""
    p = ClearanceParams(C_e=C_e, c_f=0.0)
    state = ContactState(p.delta_dot_minus_floor, rule)
    direction = np.array([math.cos(0.3), math.sin(0.3)])  # oblique in the world frame
    x = (p.c - 2e-6) * direction
    v = v_in * direction
    a = np.zeros(2)
    m = np.full(2, mass)

    def fj(xj, vj):
        jac = contact_jacobian(Z2, Z2, 0.0, xj, vj, 0.0, p, state)
        return jac.result.F, jac.block('F', 'r_j'), jac.block('F', 'v_j')

    delta_max, started = -1.0, False
    for _ in range(200000):
        x, v, a = newmark_step(x, v, a, dt, m, fj)
        res = contact_force(Z2, Z2, 0.0, x, v, 0.0, p, state)
        state.accept(res.delta, res.delta_dot)
        delta_max = max(delta_max, res.delta)
        started |= res.in_contact
        if started and not res.in_contact:
            break
    else:
        raise RuntimeError('no rebound')
    return p, delta_max, v @ direction, np.linalg.norm(v)


@pytest.mark.parametrize('v_in', [0.01, 0.1])
def test_elastic_impact_matches_hertz(v_in):
    mass = 6.0
    p, delta_max, v_out, speed = journal_impact(v_in, C_e=1.0, mass=mass)
    hertz = (5.0 * mass * v_in ** 2 / (4.0 * p.K)) ** 0.4
    print(f'v={v_in}: delta_max={delta_max:.6e} Hertz={hertz:.6e} '
          f'ratio-1={delta_max / hertz - 1:.2e} rebound/v-1={-v_out / v_in - 1:.2e}')
    assert delta_max == pytest.approx(hertz, rel=0.01)
    assert -v_out == pytest.approx(v_in, rel=0.005)
    assert speed == pytest.approx(v_in, rel=0.005)  # no tangential velocity created


@pytest.mark.parametrize('rule', ['paper', 'interpolate'])
def test_dissipative_impact_restitution(rule):
    v_in = 0.05
    _, _, v_out, _ = journal_impact(v_in, C_e=0.9, rule=rule)
    print(f'{rule}: rebound/v = {-v_out / v_in:.5f}')
    assert -v_out == pytest.approx(0.9 * v_in, rel=0.03)


# ----------------------------------------------------------- 3. friction moment
@pytest.mark.parametrize('v_slide, c_d', [(5e-3, 1.0), (2e-3, 1.0), (5e-5, 0.0), (1e-4, 0.0),
                                          (5.5e-4, 0.5), (3.25e-4, 0.25)])
@pytest.mark.parametrize('sense', [1.0, -1.0])
def test_friction_moment_on_rotating_journal(v_slide, c_d, sense):
    p = ClearanceParams()  # c_f = 0.01, v_0 = 1e-4, v_1 = 1e-3
    delta = 3e-6
    phi = 2.1
    n = np.array([math.cos(phi), math.sin(phi)])
    r_b = np.array([0.4, -0.3])
    r_j = r_b + (p.c + delta) * n
    omega_j = sense * v_slide / p.R_j  # journal spins about its centre, rest at rest
    res = contact_force(r_b, Z2, 0.0, r_j, Z2, omega_j, p, 0.05)
    F_n = p.K * delta ** 1.5  # delta_dot = 0: Hertz term only
    expected = -sense * c_d * p.c_f * F_n * p.R_j  # opposes the spin
    print(f'v_t={v_slide:g} sense={sense:+g}: M_j={res.M_j:.6e} expected={expected:.6e}')
    assert res.F_n == pytest.approx(F_n, rel=1e-9)
    assert res.M_j == pytest.approx(expected, rel=1e-3, abs=1e-15)
    # exact lever arm of the single contact point: |C - r_j| = R_j - delta/2
    assert res.M_j == pytest.approx(expected * (1 - delta / (2 * p.R_j)), rel=1e-9, abs=1e-15)
    # the bearing's moment about its own centre, lever R_b + delta/2, same sense
    assert res.M_b == pytest.approx(-expected * (p.R_b + delta / 2) / p.R_j, rel=1e-9, abs=1e-15)
    assert res.M_j * omega_j <= 0.0


def test_bearing_rotation_drags_journal():
    p = ClearanceParams()
    delta = 3e-6
    r_j = np.array([p.c + delta, 0.0])
    res = contact_force(Z2, Z2, 2.0, r_j, Z2, 0.0, p, 0.05)  # bearing spins ccw, v_P = +y
    F_n = p.K * delta ** 1.5
    assert res.F[0] == pytest.approx(-F_n, rel=1e-12)      # normal: journal pushed to -x
    assert res.F[1] == pytest.approx(p.c_f * F_n, rel=1e-12)  # dragged along +y by the bearing
    assert res.M_j > 0.0 and res.M_b < 0.0


def test_rigid_rotation_of_the_pair_does_not_slide():
    """Whole joint rotating rigidly about the bearing centre: v_Q - v_P = Omega x (delta n)."""
    p = ClearanceParams()
    delta, Omega = 3e-6, 3.0
    n = np.array([0.6, 0.8])
    d = (p.c + delta) * n
    v_j = Omega * np.array([-d[1], d[0]])
    res = contact_force(Z2, Z2, Omega, d, v_j, Omega, p, 0.05)
    assert res.v_t == pytest.approx(Omega * delta, rel=1e-6)  # 9e-6 m/s < v_0
    assert res.F_t == 0.0


# ---------------------------------------------------- 4. Jacobian vs central FD
def fd_jacobian(x, p, onset, h):
    def f(xx):
        if isinstance(onset, ContactState):
            o = onset.copy()
        else:
            o = onset
        r = contact_force(xx[0:2], xx[4:6], xx[8], xx[2:4], xx[6:8], xx[9], p, o)
        return np.array([r.F[0], r.F[1], r.M_j, r.M_b])
    J = np.zeros((4, 10))
    for k in range(10):
        e = np.zeros(10)
        e[k] = h[k]
        J[:, k] = (f(x + e) - f(x - e)) / (2 * h[k])
    return J


def jac_state(p, delta, rate, slide, rng):
    phi = rng.uniform(0, 2 * math.pi)
    n = np.array([math.cos(phi), math.sin(phi)])
    t = np.array([-n[1], n[0]])
    r_b = rng.normal(size=2) * 0.3
    r_j = r_b + (p.c + delta) * n
    v_b = rng.normal(size=2) * 0.02
    w_b, w_j = rng.normal() * 0.5, rng.normal() * 0.5
    # choose v_j to give the wanted penetration rate and sliding speed
    v_t_rot = w_j * p.R_j - w_b * p.R_b
    v_j = v_b + rate * n + (slide - v_t_rot) * t
    return np.concatenate([r_b, r_j, v_b, v_j, [w_b, w_j]])


def analytic(x, p, onset):
    return contact_jacobian(x[0:2], x[4:6], x[8], x[2:4], x[6:8], x[9], p, onset).J


H = np.array([1e-10] * 4 + [1e-7] * 4 + [1e-6, 1e-6])


def assert_jac_close(J, Jfd, rtol):
    for i in range(J.shape[0]):  # row-wise, relative to the row's largest entry
        scale = np.max(np.abs(Jfd[i]))
        assert scale > 0
        np.testing.assert_allclose(J[i], Jfd[i], rtol=0, atol=rtol * scale)


@pytest.mark.parametrize('seed', range(4))
@pytest.mark.parametrize('rate', [0.03, -0.02])
def test_jacobian_normal_part(seed, rate):
    rng = np.random.default_rng(seed)
    p = ClearanceParams(c_f=0.0)
    x = jac_state(p, 4e-6, rate, 0.0, rng)
    J, Jfd = analytic(x, p, 0.05), fd_jacobian(x, p, 0.05, H)
    assert_jac_close(J[0:2], Jfd[0:2], 1e-6)
    assert np.all(J[2:] == 0)
    assert np.max(np.abs(J[0:2, 0:4])) > 1e7  # the stiff part really is there


@pytest.mark.parametrize('seed', range(3))
@pytest.mark.parametrize('slide', [5e-3, -4e-3, 5e-4, -3e-4])  # full friction and ramp
def test_jacobian_with_friction(seed, slide):
    rng = np.random.default_rng(10 + seed)
    p = ClearanceParams(c_f=0.3)
    x = jac_state(p, 4e-6, 0.01, slide, rng)
    J, Jfd = analytic(x, p, 0.05), fd_jacobian(x, p, 0.05, H)
    assert_jac_close(J, Jfd, 1e-6)


@pytest.mark.parametrize('rule', ['paper', 'interpolate'])
def test_jacobian_at_onset_step(rule):
    """delta_dot_minus depends on the trial state at the onset step; the Jacobian includes it."""
    rng = np.random.default_rng(7)
    p = ClearanceParams(c_f=0.1)
    state = ContactState(p.delta_dot_minus_floor, rule)
    state.accept(-1e-6, 0.04)  # last accepted step: no contact
    x = jac_state(p, 2e-6, 0.05, 3e-3, rng)
    J, Jfd = analytic(x, p, state), fd_jacobian(x, p, state, H)
    assert_jac_close(J, Jfd, 1e-6)


# ------------------------------------------------------ 5. momentum of a free pair
def free_pair_impact(p, single_point=True, dt=5e-7):
    """Bearing body (m 10 kg, I 0.5) and journal body (m 6 kg, I 0.02), oblique impact.

    q = (r_b, theta_b, r_j, theta_j); returns arrays of linear and angular momentum.
    single_point=False uses Eq. 38 literally (P on the bearing, Q on the journal).
    """
    mass = np.array([10.0, 10.0, 0.5, 6.0, 6.0, 0.02])
    state = ContactState(p.delta_dot_minus_floor)

    def Q_and_jac(q, u):
        jac = contact_jacobian(q[0:2], u[0:2], u[2], q[3:5], u[3:5], u[5], p, state)
        res, J = jac.result, jac.J
        M_j, M_b = res.M_j, res.M_b
        if not single_point and res.in_contact:
            M_j, M_b = p.R_j * res.F_t, -p.R_b * res.F_t  # (Q - r_j) x F, (P - r_b) x (-F)
        Q = np.array([-res.F[0], -res.F[1], M_b, res.F[0], res.F[1], M_j])
        rows = np.array([-J[0], -J[1], J[3], J[0], J[1], J[2]])  # (6, 10)
        Kx = np.zeros((6, 6))
        Cv = np.zeros((6, 6))
        Kx[:, [0, 1, 3, 4]] = rows[:, 0:4]
        Cv[:, [0, 1, 3, 4]] = rows[:, 4:8]
        Cv[:, 2], Cv[:, 5] = rows[:, 8], rows[:, 9]
        return Q, Kx, Cv

    q = np.array([0.3, -0.2, 0.0, 0.3 + p.c - 1e-6, -0.2, 0.0])
    u = np.array([-0.01, 0.02, 1.5, 0.06, -0.04, -4.0])
    a = np.zeros(6)

    def momenta(q, u):
        P = mass[0] * u[0:2] + mass[3] * u[3:5]
        L = (mass[0] * (q[0] * u[1] - q[1] * u[0]) + mass[2] * u[2]
             + mass[3] * (q[3] * u[4] - q[4] * u[3]) + mass[5] * u[5])
        return P, L

    P0, L0 = momenta(q, u)
    dP, dL, started, F_peak, spin0 = 0.0, 0.0, False, 0.0, u[5]
    for _ in range(100000):
        q, u, a = newmark_step(q, u, a, dt, mass, Q_and_jac)
        res = contact_force(q[0:2], u[0:2], u[2], q[3:5], u[3:5], u[5], p, state)
        state.accept(res.delta, res.delta_dot)
        P, L = momenta(q, u)
        dP, dL = max(dP, np.max(np.abs(P - P0))), max(dL, abs(L - L0))
        F_peak = max(F_peak, res.F_n)
        started |= res.in_contact
        if started and not res.in_contact:
            break
    return dP, dL, L0, F_peak, u[5] - spin0


def test_momentum_conserved_with_single_contact_point():
    p = ClearanceParams(c_f=0.2)
    dP, dL, L0, F_peak, dspin = free_pair_impact(p, single_point=True, dt=5e-7)
    dP2, dL2, *_ = free_pair_impact(p, single_point=True, dt=1e-6)
    dP_q, dL_q, *_ = free_pair_impact(p, single_point=False, dt=5e-7)
    dP_q2, dL_q2, *_ = free_pair_impact(p, single_point=False, dt=1e-6)
    print(f'single point: |dP|={dP:.2e} |dL|={dL:.2e} (dt 1e-6: {dL2:.2e}; L0={L0:.4e}, '
          f'F_peak={F_peak:.0f} N, journal spin change {dspin:.3f} rad/s); '
          f'P/Q rule: |dP|={dP_q:.2e} |dL|={dL_q:.2e} (dt 1e-6: {dL_q2:.2e})')
    assert F_peak > 100.0 and abs(dspin) > 0.01  # a real impact with sliding friction
    assert max(dP, dP2, dP_q, dP_q2) < 1e-12     # both rules: forces equal and opposite
    # single point: only the trapezoidal rule's O(dt^2) error remains (halving dt -> / 4)
    assert dL < 2e-11 * abs(L0)
    assert 3.5 < dL2 / dL < 4.5
    # literal Eq. 38 (P, Q): a spurious couple delta * F_t, independent of the step size
    assert dL_q > 1e4 * dL
    assert dL_q2 == pytest.approx(dL_q, rel=0.01)


# ------------------------------------------------------- onset bookkeeping, clip
def test_contact_state_freezes_onset_rate_and_floors_it():
    s = ContactState(floor=1e-4, rule='paper')
    assert s.onset_rate(1e-7, 0.03)[0] == 0.03       # trial at a potential onset step
    s.accept(-5e-7, 0.03)                            # no contact yet
    s.accept(1e-7, 0.029)                            # first accepted step with delta > 0
    assert s.in_contact and s.delta_dot_minus == 0.029
    s.accept(2e-7, 0.01)                             # later steps keep the onset value
    assert s.onset_rate(2e-7, -0.02) == (0.029, 0.0, 0.0)
    s.accept(-1e-8, -0.028)                          # separation clears it
    assert not s.in_contact and s.delta_dot_minus is None
    s.accept(1e-9, 1e-6)                             # grazing onset: floored
    assert s.delta_dot_minus == 1e-4
    si = ContactState(floor=1e-4, rule='interpolate')
    si.accept(-1e-7, 0.02)
    si.accept(3e-7, 0.06)                            # crossing at 1/4 of the step
    assert si.delta_dot_minus == pytest.approx(0.03, rel=1e-12)


def test_normal_force_never_pulls():
    p = ClearanceParams(C_e=0.9, c_f=0.0)
    delta, ddm = 2e-6, 0.05
    r_j = np.array([p.c + delta, 0.0])
    limit = -4 * ddm / (3 * (1 - 0.81))              # rate at which Eq. 39 reaches zero
    for rate, expected in [(0.5 * limit, p.K * delta ** 1.5 * 0.5), (1.5 * limit, 0.0)]:
        res = contact_force(Z2, Z2, 0.0, r_j, np.array([rate, 0.0]), 0.0, p, ddm)
        assert res.F_n == pytest.approx(expected, rel=1e-9, abs=1e-12)
    res = contact_force(Z2, Z2, 0.0, np.array([p.c - 1e-9, 0.0]), Z2, 0.0, p, ddm)
    assert not res.in_contact and np.all(res.F == 0)
    res = contact_force(Z2, Z2, 0.0, Z2, Z2, 0.0, p, ddm)  # centred journal (t = 0)
    assert not res.in_contact and res.delta == pytest.approx(-p.c)


def test_bad_parameters_raise_config_errors_naming_them():
    from spacecraft_sim.errors import ConfigError
    with pytest.raises(ConfigError, match='R_b'):
        ClearanceParams(R_j=0.0100, R_b=0.0099)
    from spacecraft_sim.config import load_config      # v0 < v1 is a rule of the config
    with pytest.raises(ConfigError, match='joint_1.v0'):
        load_config('config/rigid_clearance.yaml', {'joint_1.v0': 1e-3, 'joint_1.v1': 1e-4})
    with pytest.raises(ConfigError, match='onset rule'):
        ContactState(rule='linear')
