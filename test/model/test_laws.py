"""The scalar laws of spacecraft_sim/model/laws.py against closed forms, finite differences
of independent formulations written here, and the numbers of the model spec and the paper.

Every test runs twice: on the compiled functions (numba, when installed) and on the same
source run uncompiled (jit.interpreted), so both backends of the one source are checked.
"""
import math

import numpy as np
import pytest

from spacecraft_sim.jit import interpreted
from spacecraft_sim.model import laws as compiled_laws

NAMES = [n for n in dir(compiled_laws) if not n.startswith('_')
         and getattr(getattr(compiled_laws, n), '__module__', '') == compiled_laws.__name__]


class _Interpreted:
    def __getattr__(self, name):
        return interpreted(getattr(compiled_laws, name))


@pytest.fixture(params=['compiled', 'interpreted'])
def laws(request):
    return compiled_laws if request.param == 'compiled' else _Interpreted()


# ------------------------------------------------------------------------- angles
@pytest.mark.parametrize('a, expected', [(math.pi, math.pi), (-math.pi, math.pi),
                                         (1.5 * math.pi, -0.5 * math.pi), (0.3, 0.3),
                                         (-7.0, -7.0 + 2 * math.pi), (4 * math.pi + 0.1, 0.1)])
def test_wrap_into_minus_pi_pi(laws, a, expected):
    assert laws.wrap(a) == pytest.approx(expected, abs=1e-14)


def test_unwrap_picks_the_nearest_branch(laws):
    assert laws.unwrap(-3.1, 3.1) == pytest.approx(2 * math.pi - 3.1, abs=1e-14)
    assert laws.unwrap(0.2 + 6 * math.pi, 0.0) == pytest.approx(0.2, abs=1e-12)


@pytest.mark.parametrize('a, b', [((0.3, -1.2), (1.0, 0.4)), ((-2.0, 0.1), (-1.0, -0.3)),
                                  ((0.0, 1.0), (1.0, 0.0))])
def test_angle_between_is_the_difference_of_atan2(laws, a, b):
    diff = math.atan2(a[1], a[0]) - math.atan2(b[1], b[0])
    diff = math.atan2(math.sin(diff), math.cos(diff))
    assert laws.angle_between(*a, *b) == pytest.approx(diff, abs=1e-14)
    assert laws.direction_angle(*a) == math.atan2(a[1], a[0])


@pytest.mark.parametrize('d', [(0.3, -1.2), (-2.0, 0.7), (1e-3, 2e-3)])
def test_angle_gradient_and_hessian_match_finite_differences_of_atan2(laws, d):
    dx, dy = d
    r = math.hypot(dx, dy)
    h = 1e-6 * r
    alpha = lambda x, y: math.atan2(y, x)                                 # noqa: E731
    fd_g = ((alpha(dx + h, dy) - alpha(dx - h, dy)) / (2 * h),
            (alpha(dx, dy + h) - alpha(dx, dy - h)) / (2 * h))
    assert laws.angle_gradient(dx, dy) == pytest.approx(fd_g, rel=1e-8)
    hxx, hxy = laws.angle_hessian(dx, dy)
    f = alpha
    h = 1e-4 * r
    fd_xx = (f(dx + h, dy) - 2 * f(dx, dy) + f(dx - h, dy)) / h ** 2
    fd_xy = (f(dx + h, dy + h) - f(dx + h, dy - h) - f(dx - h, dy + h)
             + f(dx - h, dy - h)) / (4 * h * h)
    fd_yy = (f(dx, dy + h) - 2 * f(dx, dy) + f(dx, dy - h)) / h ** 2
    scale = 1.0 / r ** 2
    assert hxx == pytest.approx(fd_xx, abs=1e-5 * scale)
    assert hxy == pytest.approx(fd_xy, abs=1e-5 * scale)
    assert -hxx == pytest.approx(fd_yy, abs=1e-5 * scale)   # the Hessian is trace-free


# --------------------------------------------------------------------- STEP, BISTOP
def test_adams_step_cubic(laws):
    """STEP(x, 0, 1, 1, 3) = 1 + 2 s^2 (3 - 2 s), slope 12 s (1 - s), flat outside."""
    for x, value, slope in [(-0.5, 1.0, 0.0), (0.0, 1.0, 0.0), (0.25, 1 + 2 * 0.0625 * 2.5,
                                                                 12 * 0.25 * 0.75),
                            (0.5, 2.0, 3.0), (1.0, 3.0, 0.0), (2.0, 3.0, 0.0)]:
        v, dv = laws.step(x, 0.0, 1.0, 1.0, 3.0)
        assert v == pytest.approx(value, rel=1e-14) and dv == pytest.approx(slope, rel=1e-14)


K_BS, E_BS, C_MAX, DEPTH, GAP = 5e5, 1.5, 50.0, 1e-3, 1e-3      # model-spec, Latches


def test_bistop_branches(laws):
    x3, x4 = -GAP, GAP
    args = (x3, x4, K_BS, E_BS, C_MAX, DEPTH)
    assert laws.bistop(0.0, 5.0, *args) == (0.0, 0.0, 0.0)              # free band
    # beyond the upper stop by more than d, moving out: full damping
    t, dx, dv = laws.bistop(x4 + 2e-3, 0.1, *args)
    assert t == pytest.approx(-K_BS * 2e-3 ** 1.5 - C_MAX * 0.1, rel=1e-14)
    assert dx == pytest.approx(-K_BS * 1.5 * 2e-3 ** 0.5, rel=1e-14)
    assert dv == -C_MAX
    # below the lower stop, moving further down: pushes up
    t, _, _ = laws.bistop(x3 - 4e-3, -0.2, *args)
    assert t == pytest.approx(K_BS * 4e-3 ** 1.5 + C_MAX * 0.2, rel=1e-14)
    # half-way into the damping ramp: STEP(., x4, 0, x4 + d, C_max) = C_max / 2
    t, _, dv = laws.bistop(x4 + 0.5 * DEPTH, 0.1, *args)
    assert t == pytest.approx(-K_BS * (0.5 * DEPTH) ** 1.5 - 0.5 * C_MAX * 0.1, rel=1e-12)
    assert dv == pytest.approx(-0.5 * C_MAX, rel=1e-12)
    # a stop never pulls: a fast rebound whose damping exceeds the spring is clipped to 0
    assert laws.bistop(x4 + 1e-5, -100.0, *args) == (0.0, 0.0, 0.0)


@pytest.mark.parametrize('offset, theta_dot', [(-0.015, 0.0), (-0.012, -0.3), (0.0005, 2.0),
                                               (0.003, 0.4), (-0.0015, -0.01)])
def test_latch_torque_is_the_step_weighted_bistop_and_its_derivatives(laws, offset, theta_dot):
    tl = math.pi
    th = tl + offset

    def independent(theta, rate):
        s = min(max((theta - (tl - 0.02)) / 0.01, 0.0), 1.0)
        w = s * s * (3 - 2 * s)
        if theta < tl - GAP:
            pen = tl - GAP - theta
            u = min(pen / DEPTH, 1.0)           # damping ramped in over the depth d
            c = C_MAX * u * u * (3 - 2 * u)
            return w * max(K_BS * pen ** E_BS - rate * c, 0.0)
        if theta > tl + GAP:
            pen = theta - tl - GAP
            u = min(pen / DEPTH, 1.0)
            c = C_MAX * u * u * (3 - 2 * u)
            return w * min(-K_BS * pen ** E_BS - rate * c, 0.0)
        return 0.0

    t, dt, dtv = laws.latch_torque(th, theta_dot, tl, K_BS, E_BS, C_MAX, DEPTH, GAP, 0.02, 0.01)
    assert t == pytest.approx(independent(th, theta_dot), rel=1e-12, abs=1e-12)
    h, hv = 1e-8, 1e-6
    fd = (independent(th + h, theta_dot) - independent(th - h, theta_dot)) / (2 * h)
    fdv = (independent(th, theta_dot + hv) - independent(th, theta_dot - hv)) / (2 * hv)
    assert dt == pytest.approx(fd, rel=1e-5, abs=1e-6)
    assert dtv == pytest.approx(fdv, rel=1e-6, abs=1e-9)


def test_latch_engagement_rule(laws):
    assert laws.latch_engages(False, math.pi / 2, math.pi / 2)           # at theta_L
    assert not laws.latch_engages(False, math.pi / 2 - 1e-12, math.pi / 2)
    assert not laws.latch_engages(True, 2.0, math.pi / 2)               # only once


# ---------------------------------------------------------- springs, cable loop, PD
def test_springs_and_cable_loop_are_the_spec_torques(laws):
    th = np.array([0.4, 0.5])
    tau = np.array([laws.spring_torque(0.1, 0.75 * math.pi, th[0]),
                    laws.spring_torque(0.075, 1.25 * math.pi, th[1])])
    laws.cable_loop_torque(np.array([[2.0, -1.0]]), 10.0, th, tau)
    k = 2 * th[0] - th[1]
    assert tau == pytest.approx([0.1 * (0.75 * math.pi - 0.4) - 2 * 10 * k,
                                 0.075 * (1.25 * math.pi - 0.5) + 10 * k], rel=1e-14)


def test_pd_law_is_the_spec_law(laws):
    """tau_c = K_p (psi_ref - psi) + K_d (0 - psi_dot), K_p 1000, K_d 200 (model-spec)."""
    assert laws.pd_torque(0.01, -0.02, 1000.0, 200.0, 0.0, 0.0) == pytest.approx(-10.0 + 4.0)
    assert laws.pd_torque(0.0, 0.0, 1000.0, 200.0, 0.1, 2.5) == pytest.approx(100.0 + 2.5)


# ------------------------------------------------------------------------- contact
K_SB = 7.43e10                                  # steel in brass, model-spec (Eq. 41)


@pytest.mark.parametrize('delta, rate', [(2e-6, 0.03), (5e-6, -0.01), (1e-7, 0.0)])
def test_normal_force_is_eq39(laws, delta, rate):
    C_e, ddm = 0.9, 0.05
    expected = K_SB * delta ** 1.5 * (1 + 3 * (1 - C_e ** 2) * rate / (4 * ddm))
    F, dF_dd, dF_dr = laws.normal_force(delta, rate, K_SB, C_e, ddm, 0.0, 0.0)
    assert F == pytest.approx(expected, rel=1e-13)
    assert dF_dd == pytest.approx(1.5 * expected / delta, rel=1e-12)
    assert dF_dr == pytest.approx(K_SB * delta ** 1.5 * 3 * (1 - C_e ** 2) / (4 * ddm), rel=1e-12)


def test_normal_force_never_pulls(laws):
    ddm = 0.05
    limit = -4 * ddm / (3 * (1 - 0.81))             # rate at which Eq. 39 reaches zero
    assert laws.normal_force(2e-6, 1.01 * limit, K_SB, 0.9, ddm, 0.0, 0.0) == (0.0, 0.0, 0.0)


def test_normal_force_includes_the_onset_rate_dependence(laws):
    """With delta_dot_minus = delta_dot (the 'paper' onset rule) the bracket is constant:
    F_n = K delta^1.5 (1 + 3 (1 - C_e^2) / 4), so dF_n/d delta_dot = 0."""
    F, _, dF_dr = laws.normal_force(3e-6, 0.04, K_SB, 0.9, 0.04, 0.0, 1.0)
    assert F == pytest.approx(K_SB * 3e-6 ** 1.5 * (1 + 3 * 0.19 / 4), rel=1e-13)
    assert dF_dr == pytest.approx(0.0, abs=1e-12 * F)


@pytest.mark.parametrize('v_t, c_d, slope', [(5e-5, 0.0, 0.0), (1e-4, 0.0, 0.0),
                                             (3.25e-4, 0.25, 1.0), (5.5e-4, 0.5, 1.0),
                                             (1e-3, 1.0, 0.0), (4e-3, 1.0, 0.0)])
@pytest.mark.parametrize('sense', [1.0, -1.0])
def test_modified_coulomb_friction_eqs_42_43(laws, v_t, c_d, slope, sense):
    """c_f 0.01, v_0 1e-4, v_1 1e-3 m/s (model-spec): F_t / F_n = -c_f c_d sign(v_t)."""
    assert laws.friction_ramp(v_t, 1e-4, 1e-3) == pytest.approx(c_d, rel=1e-12, abs=1e-15)
    g, gp = laws.friction_coefficient(sense * v_t, 0.01, 1e-4, 1e-3)
    assert g == pytest.approx(-0.01 * c_d * sense, rel=1e-12, abs=1e-15)
    assert gp == pytest.approx(-0.01 * slope / 9e-4, rel=1e-12)


def test_onset_rate_rules(laws):
    nan = math.nan
    free = np.array([0.0, nan, -1e-7, 0.02])        # last accepted: outside, closing
    assert laws.onset_rate(free, 1e-4, False, 3e-7, 0.06) == (0.06, 0.0, 1.0)   # Eq. 40
    v, dv_dd, dv_dr = laws.onset_rate(free, 1e-4, True, 3e-7, 0.06)           # crossing at 1/4
    assert v == pytest.approx(0.03, rel=1e-12)
    assert dv_dr == pytest.approx(0.25, rel=1e-12)
    assert dv_dd == pytest.approx((0.06 - 0.02) * -1e-7 / 4e-7 ** 2, rel=1e-12)
    assert laws.onset_rate(free, 1e-4, False, 1e-9, 1e-6) == (1e-4, 0.0, 0.0)  # floored
    held = np.array([1.0, 0.029, 2e-7, 0.01])
    assert laws.onset_rate(held, 1e-4, True, 3e-7, -0.5) == (0.029, 0.0, 0.0)


def test_onset_accept_freezes_and_clears(laws):
    st = np.array([0.0, math.nan, -math.inf, 0.0])
    assert not laws.onset_accept(st, 1e-4, False, -5e-7, 0.03)
    assert laws.onset_accept(st, 1e-4, False, 1e-7, 0.029)               # impact
    assert st[0] == 1.0 and st[1] == 0.029
    assert not laws.onset_accept(st, 1e-4, False, 2e-7, 0.01)            # held
    assert st[1] == 0.029 and st[2] == 2e-7 and st[3] == 0.01
    assert not laws.onset_accept(st, 1e-4, False, -1e-8, -0.028)         # separation
    assert st[0] == 0.0 and math.isnan(st[1])


def _par(c_f=0.01, interpolate=0.0):
    return np.array([0.0100, 0.0102, K_SB, 0.9, c_f, 1e-4, 1e-3, 1e-4, interpolate])


def test_contact_law_against_the_paper_equations(laws):
    """A journal 3 um into its bearing along n, closing at 0.02 m/s, sliding at 5 mm/s
    (full friction) while both rotate: Eqs. 33, 39, 42-43 and the moments of Eq. 38 about
    the single contact point C."""
    R_j, R_b, c = 0.0100, 0.0102, 2e-4
    delta, rate, ddm = 3e-6, 0.02, 0.05
    n = np.array([math.cos(2.1), math.sin(2.1)])
    t = np.array([-n[1], n[0]])
    wb, wj = 0.4, -0.3
    slide = 5e-3
    w = rate * n + (slide - (wj * R_j - wb * R_b)) * t      # v_j - v_b
    d = (c + delta) * n
    st = np.array([1.0, ddm, delta, 0.0])                    # in contact since onset at ddm
    Jc = np.zeros((4, 10))
    Fx, Fy, M_j, M_b, dl, dd, F_n, F_t, v_t, ddm_used, inside = laws.contact_law(
        _par(), st, d[0], d[1], w[0], w[1], wb, wj, Jc, False)
    F_n_ref = K_SB * delta ** 1.5 * (1 + 3 * (1 - 0.81) * rate / (4 * ddm))
    F_t_ref = -0.01 * 1.0 * F_n_ref
    assert inside and ddm_used == ddm
    assert dl == pytest.approx(delta, rel=1e-9) and dd == pytest.approx(rate, rel=1e-12)
    assert v_t == pytest.approx(slide, rel=1e-12)
    assert F_n == pytest.approx(F_n_ref, rel=1e-9)
    assert F_t == pytest.approx(F_t_ref, rel=1e-9)
    F_ref = -F_n_ref * n + F_t_ref * t
    assert (Fx, Fy) == pytest.approx(tuple(F_ref), rel=1e-9)
    P, Q = R_b * n, d + R_j * n                              # bearing centre at the origin
    C = 0.5 * (P + Q)
    cross = lambda a, b: a[0] * b[1] - a[1] * b[0]            # noqa: E731
    assert M_j == pytest.approx(cross(C - d, F_ref), rel=1e-9)
    assert M_b == pytest.approx(cross(C, -F_ref), rel=1e-9)


def test_contact_law_without_contact_is_zero(laws):
    Jc = np.ones((4, 10))
    out = laws.contact_law(_par(), np.array([0.0, math.nan, -1e-6, 0.0]), 1.9e-4, 0.0,
                           0.1, 0.0, 0.0, 0.0, Jc, True)
    assert out[:4] == (0.0, 0.0, 0.0, 0.0) and not out[-1]
    assert out[4] == pytest.approx(-1e-5, rel=1e-9) and math.isnan(out[9])
    assert not np.any(Jc)
    assert laws.penetration(3e-4, -4e-4, 2e-4) == pytest.approx((5e-4, 3e-4), rel=1e-12)


@pytest.mark.parametrize('interpolate', [0.0, 1.0])
@pytest.mark.parametrize('slide', [5e-3, 4e-4])
def test_contact_law_jacobian_matches_finite_differences(laws, interpolate, slide):
    """At an onset trial (last accepted step outside), friction on the ramp and at full."""
    rng = np.random.default_rng(3)
    par = _par(c_f=0.2, interpolate=interpolate)
    st = np.array([0.0, math.nan, -1e-6, 0.03])
    n = np.array([0.6, -0.8])
    t = np.array([-n[1], n[0]])
    wb, wj = rng.normal(), rng.normal()
    z = np.concatenate([rng.normal(size=2), (2e-4 + 4e-6) * n, np.zeros(2),
                        0.04 * n + (slide - (wj * 0.01 - wb * 0.0102)) * t, [wb, wj]])
    z[2:4] += z[0:2]                                         # r_j = r_b + d

    def f(zz):
        Jc = np.zeros((4, 10))
        r = laws.contact_law(par, st.copy(), zz[2] - zz[0], zz[3] - zz[1], zz[6] - zz[4],
                             zz[7] - zz[5], zz[8], zz[9], Jc, True)
        return np.array(r[:4]), Jc

    _, J = f(z)
    h = np.array([1e-10] * 4 + [1e-7] * 4 + [1e-6] * 2)
    for k in range(10):
        e = np.zeros(10)
        e[k] = h[k]
        fd = (f(z + e)[0] - f(z - e)[0]) / (2 * h[k])
        for i in range(4):
            scale = np.max(np.abs(J[i])) + 1e-30
            assert J[i, k] == pytest.approx(fd[i], abs=1e-6 * scale), (i, k)


def test_every_law_is_tested():
    tested = {'wrap', 'unwrap', 'direction_angle', 'angle_between', 'angle_gradient',
              'angle_hessian', 'step', 'bistop', 'latch_torque', 'latch_engages',
              'spring_torque', 'cable_loop_torque', 'pd_torque', 'penetration', 'onset_rate',
              'onset_accept', 'normal_force', 'friction_ramp', 'friction_coefficient',
              'contact_law',
              'latch_potential'}          # test_mechanisms.py: the work of the weighted stop
    assert set(NAMES) <= tested | {'jit'}
