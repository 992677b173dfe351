"""The constitutive laws of the model, each written once as a scalar function.

Every function here is decorated with :func:`spacecraft_sim.jit.jit`: the compiled kernels
(``solver/compiled``) call them from numba, the vectorised model (``model/``) calls the
same functions from Python for outputs, energy and the modal analysis, and
:func:`spacecraft_sim.jit.interpreted` runs them uncompiled. Arguments are floats (or the
small float arrays named in a docstring); SI units, angles in rad.

* Angles: :func:`wrap`, :func:`unwrap`, :func:`direction_angle`, :func:`angle_between`,
  :func:`angle_gradient`, :func:`angle_hessian` of a planar direction vector d.
* Latches (paper Eqs. 5-7): :func:`step`, :func:`bistop`, :func:`latch_torque`,
  :func:`latch_engages`.
* Springs and cable loop (paper Sec. 2.1-2.2): :func:`spring_torque`,
  :func:`cable_loop_torque`.
* Hub attitude control (paper Sec. 6): :func:`pd_torque`.
* Clearance-joint contact (paper Eqs. 31-43): :func:`penetration`, :func:`onset_rate`,
  :func:`onset_accept`, :func:`normal_force`, :func:`friction_ramp`,
  :func:`friction_coefficient`, :func:`contact_law`.
"""
from __future__ import annotations

import math

import numpy as np

from spacecraft_sim.jit import jit

# ---------------------------------------------------------------------------- angles


@jit
def wrap(a):
    """The angle a mapped into (-pi, pi]: pi - mod(pi - a, 2 pi)."""
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


@jit
def unwrap(a, reference):
    """The branch of the angle a nearest reference: reference + wrap(a - reference)."""
    return reference + wrap(a - reference)


@jit
def direction_angle(dx, dy):
    """alpha = atan2(d_y, d_x) of the direction d = (dx, dy), in [-pi, pi]."""
    return math.atan2(dy, dx)


@jit
def angle_between(ax, ay, bx, by):
    """alpha_a - alpha_b of two directions a, b, in [-pi, pi]:
    atan2(a x b reversed, a . b) = atan2(a_y b_x - a_x b_y, a_x b_x + a_y b_y)."""
    return math.atan2(ay * bx - ax * by, ax * bx + ay * by)


@jit
def angle_gradient(dx, dy):
    """d alpha / d d = perp(d) / |d|^2 = (-d_y, d_x) / |d|^2 for alpha = atan2(d_y, d_x).

    A torque T on the direction does the virtual work T delta alpha, so its generalized
    force is T (d alpha / d d) D for d = D q: the force pair of paper Eqs. 13-15."""
    r2 = dx * dx + dy * dy
    return -dy / r2, dx / r2


@jit
def angle_hessian(dx, dy):
    """(h_xx, h_xy) of d^2 alpha / d d^2 = [[h_xx, h_xy], [h_xy, -h_xx]]:
    h_xx = 2 d_x d_y / |d|^4,  h_xy = (d_y^2 - d_x^2) / |d|^4."""
    r4 = (dx * dx + dy * dy) ** 2
    return 2.0 * dx * dy / r4, (dy * dy - dx * dx) / r4


# ---------------------------------------------------------------------------- latches


@jit
def step(x, x0, h0, x1, h1):
    """ADAMS STEP (paper Eq. 6) and its slope: (value, d value / dx).

    value = h0 + (h1 - h0) s^2 (3 - 2 s), s = (x - x0) / (x1 - x0) clipped to [0, 1];
    slope = (h1 - h0) 6 s (1 - s) / (x1 - x0) inside (0 < s < 1), 0 outside."""
    s = (x - x0) / (x1 - x0)
    s = min(max(s, 0.0), 1.0)
    value = h0 + (h1 - h0) * s * s * (3.0 - 2.0 * s)
    slope = (h1 - h0) * 6.0 * s * (1.0 - s) / (x1 - x0) if 0.0 < s < 1.0 else 0.0
    return value, slope


@jit
def bistop(x, xdot, x3, x4, k, e, cmax, d):
    """ADAMS BISTOP (paper Eq. 7): (torque, d torque / dx, d torque / d xdot).

    Free for x3 <= x <= x4. Below x3: max(k (x3 - x)^e - xdot STEP(x, x3 - d, cmax, x3, 0), 0);
    above x4: min(-k (x - x4)^e - xdot STEP(x, x4, 0, x4 + d, cmax), 0) (the upper damping
    ramp as ADAMS defines it). Clipped branches return zero derivatives."""
    below = x < x3
    above = x > x4
    if not (below or above):
        return 0.0, 0.0, 0.0
    if below:
        pen = x3 - x
        c, dc = step(x, x3 - d, cmax, x3, 0.0)
        spring = k * pen ** e
    else:
        pen = x - x4
        c, dc = step(x, x4, 0.0, x4 + d, cmax)
        spring = -k * pen ** e
    dspring = -k * e * pen ** (e - 1.0)
    raw = spring - xdot * c
    if (below and raw > 0.0) or (above and raw < 0.0):
        return raw, dspring - xdot * dc, -c
    return 0.0, 0.0, 0.0


@jit
def latch_torque(theta, theta_dot, theta_l, k, e, cmax, d, gap, ramp_start, ramp_end):
    """Torque of an engaged latch (paper Eq. 5, values in model-spec, Mechanisms):

        T_lock = STEP(theta, theta_L - ramp_start, 0, theta_L - ramp_end, 1)
                 * BISTOP(theta, theta_dot, theta_L - gap, theta_L + gap, k, e, cmax, d)

    Returns (T_lock, d T_lock / d theta, d T_lock / d theta_dot)."""
    w, dw = step(theta, theta_l - ramp_start, 0.0, theta_l - ramp_end, 1.0)
    b, db, dbv = bistop(theta, theta_dot, theta_l - gap, theta_l + gap, k, e, cmax, d)
    return w * b, dw * b + w * db, w * dbv


_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)     # the ramp quadrature of latch_potential


@jit
def latch_potential(theta, theta_l, k, e, gap, ramp_start, ramp_end):
    """Elastic potential V of an engaged latch, -dV/dtheta = the STEP weight times the
    BISTOP spring term of :func:`latch_torque` (the damping term is not conservative), zero
    in the free band. Above the band (theta > theta_L - ramp_end: weight 1)
    V = K pen^(e+1) / (e+1); below it V(theta) = int_theta^x3 w(s) K (x3 - s)^e ds, in
    closed form down to theta_L - ramp_end, the STEP ramp by 8-point Gauss-Legendre (a
    smooth integrand there: x3 - s >= ramp_end - gap), constant below theta_L - ramp_start
    where the weight is 0."""
    x3, x4 = theta_l - gap, theta_l + gap
    lo, hi = theta_l - ramp_start, theta_l - ramp_end
    upper = k * max(theta - x4, 0.0) ** (e + 1.0) / (e + 1.0)
    full = k * max(x3 - max(theta, hi), 0.0) ** (e + 1.0) / (e + 1.0)
    a = min(max(theta, lo), hi)
    ramp = 0.0
    for i in range(len(_GL_X)):
        s = 0.5 * (a + hi) + 0.5 * (hi - a) * _GL_X[i]
        ramp += _GL_W[i] * step(s, lo, 0.0, hi, 1.0)[0] * k * (x3 - s) ** e
    return upper + full + 0.5 * (hi - a) * ramp


@jit
def latch_engages(engaged, theta, theta_l):
    """Engagement rule (paper Eq. 5): an unlocked latch locks, for good, at the first
    accepted state with theta >= theta_L. True when it locks now."""
    return (not engaged) and theta >= theta_l


# ------------------------------------------------------------------ springs and cable


@jit
def spring_torque(k, theta_0, theta):
    """Driving torsion spring (paper Table 2): tau_s = k_s (theta_0 - theta)."""
    return k * (theta_0 - theta)


@jit
def cable_loop_torque(C, k_ccl, theta, tau):
    """Add the closed cable loop's torques -K_c C^T C theta into tau (both length n).

    Potential V = K_c |C theta|^2 / 2 with the coupling rows C (m x n, model-spec,
    Mechanisms: (2, -1, 0, ...), then (theta_(k-1) - theta_k) rows for longer chains)."""
    n = len(theta)
    for row in range(C.shape[0]):
        ct = 0.0
        for k in range(n):
            ct += C[row, k] * theta[k]
        for k in range(n):
            tau[k] -= k_ccl * C[row, k] * ct


# ------------------------------------------------------------------------- control


@jit
def pd_torque(psi, psi_dot, kp, kd, psi_ref, bias):
    """PD attitude law (paper Sec. 6, psi_dot_ref = 0) on top of a held torque bias:

        tau = bias + K_p (psi_ref - psi) - K_d psi_dot,
        d tau / d psi = -K_p,  d tau / d psi_dot = -K_d."""
    return bias + kp * (psi_ref - psi) - kd * psi_dot


# ------------------------------------------------------------------------- contact


@jit
def penetration(dx, dy, c):
    """(e, delta) of the eccentricity d = r_j - r_b (paper Eqs. 31-33): e = |d|,
    delta = e - c with the radial clearance c = R_b - R_j; contact while delta > 0."""
    e = math.hypot(dx, dy)
    return e, e - c


@jit
def onset_rate(st, floor, interpolate, delta, rate):
    """Onset penetration rate delta_dot_minus of paper Eq. 39 for a trial (delta, delta_dot):
    (value, d value / d delta, d value / d delta_dot).

    st = (in contact 0/1, frozen onset rate, last accepted delta, its rate). In contact:
    the frozen value. Otherwise the trial is a potential onset step (Eq. 40): the trial
    rate itself, or with ``interpolate`` the rate linearly interpolated to the crossing
    delta = 0 between the last accepted step and the trial. Floored at ``floor``."""
    if st[0] != 0.0:
        return st[1], 0.0, 0.0
    if interpolate and np.isfinite(st[2]) and delta > 0.0:
        d0, v0 = st[2], st[3]
        span = delta - d0
        s = -d0 / span
        v = v0 + s * (rate - v0)
        dv_dd, dv_dr = (rate - v0) * d0 / (span * span), s
    else:
        v, dv_dd, dv_dr = rate, 0.0, 1.0
    if v <= floor:
        return floor, 0.0, 0.0
    return v, dv_dd, dv_dr


@jit
def onset_accept(st, floor, interpolate, delta, rate):
    """Update st (see :func:`onset_rate`) for an accepted step with (delta, delta_dot):
    the first accepted step with delta > 0 freezes the onset rate, one with delta <= 0
    clears it. Returns True when contact starts at this step (an impact)."""
    started = False
    if delta > 0.0:
        if st[0] == 0.0:
            st[1] = onset_rate(st, floor, interpolate, delta, rate)[0]
            st[0] = 1.0
            started = True
    else:
        st[0] = 0.0
        st[1] = np.nan
    st[2] = delta
    st[3] = rate
    return started


@jit
def normal_force(delta, rate, K, C_e, ddm, ddm_dd, ddm_dr):
    """Lankarani-Nikravesh normal force (paper Eq. 39, exponent 1.5), never pulling:

        F_n = max(K delta^1.5 (1 + 3 (1 - C_e^2) delta_dot / (4 delta_dot_minus)), 0)

    for delta > 0, with the onset rate ddm = delta_dot_minus and its derivatives ddm_dd,
    ddm_dr with respect to delta and delta_dot (:func:`onset_rate`). Returns
    (F_n, total d F_n / d delta, total d F_n / d delta_dot); zero derivatives when clipped."""
    b = 3.0 * (1.0 - C_e * C_e) / 4.0
    k15 = K * delta ** 1.5
    bracket = 1.0 + b * rate / ddm
    F_n = k15 * bracket
    if F_n <= 0.0:
        return 0.0, 0.0, 0.0
    alpha = 1.5 * K * delta ** 0.5 * bracket - k15 * b * rate / ddm ** 2 * ddm_dd
    beta = k15 * b * (1.0 / ddm - rate / ddm ** 2 * ddm_dr)
    return F_n, alpha, beta


@jit
def friction_ramp(speed, v_0, v_1):
    """Dynamic correction coefficient c_d of paper Eq. 43 for a sliding speed |v_t|:
    0 for |v_t| <= v_0, (|v_t| - v_0) / (v_1 - v_0) between, 1 for |v_t| >= v_1."""
    if speed <= v_0:
        return 0.0
    if speed >= v_1:
        return 1.0
    return (speed - v_0) / (v_1 - v_0)


@jit
def friction_coefficient(v_t, c_f, v_0, v_1):
    """Modified Coulomb friction (paper Eq. 42): F_t = g(v_t) F_n with
    g = -c_f c_d(|v_t|) sign(v_t). Returns (g, dg / dv_t); dg/dv_t = -c_f / (v_1 - v_0)
    on the ramp v_0 < |v_t| < v_1, 0 elsewhere."""
    speed = abs(v_t)
    sgn = 1.0 if v_t > 0.0 else -1.0
    c_d = friction_ramp(speed, v_0, v_1)
    g = -c_f * c_d * sgn
    gp = -c_f / (v_1 - v_0) if v_0 < speed < v_1 else 0.0
    return g, gp


@jit
def contact_law(par, st, dx, dy, wx, wy, wb, wj, Jc, want_jac):
    """Force of a planar revolute clearance joint (paper Eqs. 31-43) and its Jacobian.

    par = (R_j, R_b, K, C_e, c_f, v_0, v_1, onset floor, interpolate 0/1); st: the onset
    state of :func:`onset_rate`; d = r_j - r_b, w = v_j - v_b, wb, wj the angular rates of
    bearing and journal. With n = d / |d|, t = (-n_y, n_x):

        delta_dot = n . w,  v_t = t . w + omega_j R_j - omega_b R_b  (the material points'
        sliding speed, keeping the rotation terms Eq. 35 omits, after Flores et al.),
        F = -F_n n + F_t t on the journal, -F on the bearing, both at the midpoint C of the
        contact points P = r_b + R_b n, Q = r_j + R_j n (model-spec, Joints), so that
        M_j = (R_j - delta/2) F_t,  M_b = -(R_b + delta/2) F_t  (Eq. 38 about C).

    Returns (F_x, F_y, M_j, M_b, delta, delta_dot, F_n, F_t, v_t, delta_dot_minus,
    in contact); delta_dot_minus is nan without contact. With want_jac, Jc (4 x 10) gets
    d(F_x, F_y, M_j, M_b) / d(r_b, r_j, v_b, v_j, omega_b, omega_j) (zeros without contact;
    the kinks of the clip and of the c_d ramp one-sided)."""
    R_j, R_b, K, C_e, c_f, v_0, v_1, floor = (par[0], par[1], par[2], par[3], par[4],
                                              par[5], par[6], par[7])
    e, delta = penetration(dx, dy, R_b - R_j)
    if want_jac:
        Jc[:, :] = 0.0
    if e == 0.0:
        return 0.0, 0.0, 0.0, 0.0, delta, 0.0, 0.0, 0.0, 0.0, np.nan, False
    nx, ny = dx / e, dy / e
    tx, ty = -ny, nx
    rate = nx * wx + ny * wy
    v_t = tx * wx + ty * wy + wj * R_j - wb * R_b
    if delta <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, delta, rate, 0.0, 0.0, v_t, np.nan, False
    ddm, ddm_dd, ddm_dr = onset_rate(st, floor, par[8] != 0.0, delta, rate)
    F_n, alpha, beta = normal_force(delta, rate, K, C_e, ddm, ddm_dd, ddm_dr)
    g, gp = friction_coefficient(v_t, c_f, v_0, v_1)
    F_t = g * F_n
    Fx, Fy = -F_n * nx + F_t * tx, -F_n * ny + F_t * ty
    lam_j, lam_b = 0.5 * (R_b + R_j - e), 0.5 * (R_b + R_j + e)
    M_j, M_b = lam_j * F_t, -lam_b * F_t
    if not want_jac:
        return Fx, Fy, M_j, M_b, delta, rate, F_n, F_t, v_t, ddm, True
    # In 2D I - n n^T = t t^T: dn/dd = t t^T / e, dt/dd = -n t^T / e; each derivative by d
    # is written a n^T + b t^T. d(delta)/dd = n^T, d(delta_dot)/dd = (t.w / e) t^T,
    # d(v_t)/dd = -(delta_dot / e) t^T; d and w enter as + for the journal, - for the bearing.
    wt = tx * wx + ty * wy
    Fgp = F_n * gp
    Fn_d0, Fn_d1 = alpha, beta * wt / e
    Ft_d0, Ft_d1 = g * alpha, g * beta * wt / e - Fgp * rate / e
    Ft_w0, Ft_w1 = g * beta, Fgp
    Ft_ob, Ft_oj = -Fgp * R_b, Fgp * R_j
    # rows (x, y) of C_nn n n^T + C_nt n t^T + C_tn t n^T + C_tt t t^T
    F_d = (-Fn_d0, -Fn_d1 - F_t / e, Ft_d0, Ft_d1 - F_n / e)
    F_w = (-beta, 0.0, Ft_w0, Ft_w1)
    for blk in range(2):
        C = F_d if blk == 0 else F_w
        ux, uy = C[0] * nx + C[1] * tx, C[0] * ny + C[1] * ty
        sx, sy = C[2] * nx + C[3] * tx, C[2] * ny + C[3] * ty
        col = 2 if blk == 0 else 6          # journal columns; the bearing's get the minus
        Jc[0, col] = nx * ux + tx * sx
        Jc[0, col + 1] = nx * uy + tx * sy
        Jc[1, col] = ny * ux + ty * sx
        Jc[1, col + 1] = ny * uy + ty * sy
    # moments: rows 2 (M_j, factor lam_j) and 3 (M_b, factor -lam_b)
    for row in range(2, 4):
        lam = lam_j if row == 2 else -lam_b
        cn_d, ct_d = lam * Ft_d0 - 0.5 * F_t, lam * Ft_d1
        cn_w, ct_w = lam * Ft_w0, lam * Ft_w1
        Jc[row, 2] = cn_d * nx + ct_d * tx
        Jc[row, 3] = cn_d * ny + ct_d * ty
        Jc[row, 6] = cn_w * nx + ct_w * tx
        Jc[row, 7] = cn_w * ny + ct_w * ty
        Jc[row, 8] = lam * Ft_ob
        Jc[row, 9] = lam * Ft_oj
    for row in range(2):
        tr = tx if row == 0 else ty
        Jc[row, 8] = tr * Ft_ob
        Jc[row, 9] = tr * Ft_oj
    for row in range(4):
        Jc[row, 0], Jc[row, 1] = -Jc[row, 2], -Jc[row, 3]
        Jc[row, 4], Jc[row, 5] = -Jc[row, 6], -Jc[row, 7]
    return Fx, Fy, M_j, M_b, delta, rate, F_n, F_t, v_t, ddm, True
