"""Independent minimal-coordinate oracle for the ``rigid_ideal`` scenario.

This module is a *test helper*: it deliberately imports nothing from
``spacecraft_sim`` so that it can serve as an independent check of the main
natural-coordinate / Newmark model.  Every number comes from
``/work/shared/model-spec.md``.

Generalized coordinates ``q = (x, y, psi, theta1, theta2)``:

* ``x, y``   hub centre (world), ``psi`` hub yaw;
* ``theta1`` deployment angle of joint 1 (hub - panel 1);
* ``theta2`` deployment angle of joint 2 (panel 1 - panel 2).

Kinematics (``e(phi) = (cos phi, sin phi)``)::

    hinge1 = (x, y) + r0 e(psi + pi/4),          r0 = sqrt(0.5)
    alpha1 = psi + theta1 - pi/2                  (panel 1 axis)
    hinge2 = hinge1 + L e(alpha1)
    alpha2 = pi + alpha1 - theta2 = psi + theta1 - theta2 + pi/2
    com1   = hinge1 + L/2 e(alpha1)
    com2   = hinge2 + L/2 e(alpha2)

Every body centre of mass is ``(x, y) + sum_k a_k e(c_k . q + d_k)``, so
``J = [I2 | 0] + sum_k a_k e_perp(phi_k) c_k^T`` and
``Jdot qdot = -sum_k a_k (c_k . qdot)^2 e(phi_k)``, all in closed form.
The equations of motion (Lagrange / projected Newton-Euler) are

    M(q) qdd = Q(q, qdot) - sum_b m_b J_b^T (Jdot_b qdot),
    M(q)     = sum_b m_b J_b^T J_b + I_b j_b j_b^T,

with the joint torques entering directly as generalized forces on theta1,
theta2 (they act equal and opposite on the two bodies of a joint, in the sense
that increases theta) and the optional PD torque as a generalized force on psi.

Latches engage for good the first time ``theta_i >= theta_Li``; this is found
with a terminal ``solve_ivp`` event, after which the integration is restarted
with the latch torque switched on.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

# --------------------------------------------------------------------------
# Parameters (model-spec.md)
# --------------------------------------------------------------------------
M_HUB = 1500.0
I_HUB = 250.0
HUB0 = (0.5, 0.0)
HINGE1_HUB = (0.5, 0.5)          # hinge 1 in hub frame
R0 = math.hypot(*HINGE1_HUB)     # sqrt(0.5)
PHI0 = math.atan2(HINGE1_HUB[1], HINGE1_HUB[0])  # pi/4

M_P = 6.0
L_P = 1.5
I_P = M_P * L_P ** 2 / 12.0      # slender rod about its centre

K_S1, TH0_S1 = 0.1, 0.75 * math.pi
K_S2, TH0_S2 = 0.075, 1.25 * math.pi
K_C = 10.0

TH_L = (0.5 * math.pi, math.pi)
K_BS = 5.0e5
E_BS = 1.5
C_MAX = 50.0
D_BS = 1.0e-3

KP = 1000.0
KD = 200.0

NQ = 5

# Body descriptions: (mass, inertia, angular Jacobian, terms), where each term
# is (a, c, d): position contribution a * e(c . q + d).
_C_PSI = np.array([0.0, 0.0, 1.0, 0.0, 0.0])
_C_A1 = np.array([0.0, 0.0, 1.0, 1.0, 0.0])
_C_A2 = np.array([0.0, 0.0, 1.0, 1.0, -1.0])

BODIES = (
    # hub
    (M_HUB, I_HUB, _C_PSI, ()),
    # panel 1
    (M_P, I_P, _C_A1, ((R0, _C_PSI, PHI0), (0.5 * L_P, _C_A1, -0.5 * math.pi))),
    # panel 2
    (M_P, I_P, _C_A2, ((R0, _C_PSI, PHI0), (L_P, _C_A1, -0.5 * math.pi),
                       (0.5 * L_P, _C_A2, 0.5 * math.pi))),
)
M_TOT = sum(b[0] for b in BODIES)


# --------------------------------------------------------------------------
# ADAMS functions
# --------------------------------------------------------------------------
def step(x, x0, h0, x1, h1):
    """ADAMS STEP: cubic step from h0 (x <= x0) to h1 (x >= x1)."""
    if x <= x0:
        return h0
    if x >= x1:
        return h1
    s = (x - x0) / (x1 - x0)
    return h0 + (h1 - h0) * s * s * (3.0 - 2.0 * s)


def bistop(x, xdot, x3, x4, k, e, cmax, d):
    """ADAMS BISTOP: two-sided stop, free for x3 <= x <= x4."""
    if x < x3:
        return max(k * (x3 - x) ** e - xdot * step(x, x3 - d, cmax, x3, 0.0), 0.0)
    if x > x4:
        return min(-k * (x - x4) ** e - xdot * step(x, x4, 0.0, x4 + d, cmax), 0.0)
    return 0.0


def latch_torque(theta, theta_dot, theta_l):
    """Engaged latch torque (spec: STEP * BISTOP)."""
    return step(theta, theta_l - 0.02, 0.0, theta_l - 0.01, 1.0) * bistop(
        theta, theta_dot, theta_l - 0.001, theta_l + 0.001, K_BS, E_BS, C_MAX, D_BS)


# --------------------------------------------------------------------------
# Kinematics and mass matrix
# --------------------------------------------------------------------------
def _e(phi):
    return np.array([math.cos(phi), math.sin(phi)])


def _eperp(phi):
    return np.array([-math.sin(phi), math.cos(phi)])


def body_kinematics(q, qd):
    """Per body: (m, I, p, v, omega, J, j, Jdot qdot)."""
    out = []
    for m, inertia, jang, terms in BODIES:
        p = np.array([q[0], q[1]])
        J = np.zeros((2, NQ))
        J[0, 0] = 1.0
        J[1, 1] = 1.0
        acc = np.zeros(2)
        for a, c, d in terms:
            phi = float(c @ q) + d
            phid = float(c @ qd)
            ep = _e(phi)
            p = p + a * ep
            J += a * np.outer(_eperp(phi), c)
            acc -= a * phid * phid * ep
        out.append((m, inertia, p, J @ qd, float(jang @ qd), J, jang, acc))
    return out


def mass_matrix(q):
    M = np.zeros((NQ, NQ))
    for m, inertia, _p, _v, _w, J, jang, _a in body_kinematics(q, np.zeros(NQ)):
        M += m * J.T @ J + inertia * np.outer(jang, jang)
    return M


def joint_torques(q, qd, latched=(False, False)):
    """Spring + CCL (+ latch) torques (tau1, tau2)."""
    th1, th2 = q[3], q[4]
    g = 2.0 * th1 - th2
    tau1 = K_S1 * (TH0_S1 - th1) - 2.0 * K_C * g
    tau2 = K_S2 * (TH0_S2 - th2) + K_C * g
    if latched[0]:
        tau1 += latch_torque(th1, qd[3], TH_L[0])
    if latched[1]:
        tau2 += latch_torque(th2, qd[4], TH_L[1])
    return tau1, tau2


# Constant map z = A q (+ const) to absolute angles z = (x, y, psi, alpha1, alpha2).
A_ZQ = np.array([[1.0, 0, 0, 0, 0],
                 [0, 1.0, 0, 0, 0],
                 [0, 0, 1.0, 0, 0],
                 [0, 0, 1.0, 1.0, 0],
                 [0, 0, 1.0, 1.0, -1.0]])
_LH = 0.5 * L_P
_S1 = M_P * _LH + M_P * L_P      # first moment of the chain beyond hinge 1 about it, panel-1 direction
_S2 = M_P * _LH                  # panel 2 first moment about hinge 2
_MP2 = 2.0 * M_P


def mass_and_bias_closed(q, qd):
    """Closed-form M(q) and bias h = sum m J^T (Jdot qdot), in q coordinates.

    Derived by hand in the absolute-angle coordinates z = (x, y, psi, alpha1,
    alpha2) with beta = psi + pi/4 (direction of hinge 1 from the hub centre),
    then mapped with the constant matrix A (z = A q + const):
    M_q = A^T M_z A and h_q = A^T h_z.  Independent of ``body_kinematics``
    (the self-check tests compare the two).
    """
    psi, th1, th2 = q[2], q[3], q[4]
    psid, th1d, th2d = qd[2], qd[3], qd[4]
    b = psi + PHI0
    a1 = psi + th1 - 0.5 * math.pi
    a2 = a1 + math.pi - th2
    bd, a1d, a2d = psid, psid + th1d, psid + th1d - th2d
    sb, cb = math.sin(b), math.cos(b)
    s1, c1 = math.sin(a1), math.cos(a1)
    s2, c2 = math.sin(a2), math.cos(a2)
    Mz = np.empty((5, 5))
    Mz[0, 0] = Mz[1, 1] = M_TOT
    Mz[0, 1] = 0.0
    Mz[0, 2] = -_MP2 * R0 * sb
    Mz[1, 2] = _MP2 * R0 * cb
    Mz[0, 3] = -_S1 * s1
    Mz[1, 3] = _S1 * c1
    Mz[0, 4] = -_S2 * s2
    Mz[1, 4] = _S2 * c2
    Mz[2, 2] = I_HUB + _MP2 * R0 * R0
    Mz[2, 3] = _S1 * R0 * math.cos(b - a1)
    Mz[2, 4] = _S2 * R0 * math.cos(b - a2)
    Mz[3, 3] = I_P + M_P * _LH * _LH + M_P * L_P * L_P
    Mz[3, 4] = M_P * L_P * _LH * math.cos(a1 - a2)
    Mz[4, 4] = I_P + M_P * _LH * _LH
    for i in range(5):
        for j in range(i):
            Mz[i, j] = Mz[j, i]
    # centripetal accelerations (Jdot zdot) of the panel centres of mass
    wb, w1, w2 = R0 * bd * bd, a1d * a1d, a2d * a2d
    acc1x = -(wb * cb + _LH * w1 * c1)
    acc1y = -(wb * sb + _LH * w1 * s1)
    acc2x = -(wb * cb + L_P * w1 * c1 + _LH * w2 * c2)
    acc2y = -(wb * sb + L_P * w1 * s1 + _LH * w2 * s2)
    fx = M_P * (acc1x + acc2x)
    fy = M_P * (acc1y + acc2y)
    hz = np.array([
        fx,
        fy,
        R0 * (-sb * fx + cb * fy),
        (-s1 * (_LH * M_P * acc1x + L_P * M_P * acc2x)
         + c1 * (_LH * M_P * acc1y + L_P * M_P * acc2y)),
        _S2 * (-s2 * acc2x + c2 * acc2y),
    ])
    return A_ZQ.T @ Mz @ A_ZQ, A_ZQ.T @ hz


def mass_and_bias_generic(q, qd):
    """Same quantities assembled term by term from ``BODIES`` (slower)."""
    M = np.zeros((NQ, NQ))
    h = np.zeros(NQ)
    for m, inertia, _p, _v, _w, J, jang, acc in body_kinematics(q, qd):
        M += m * J.T @ J + inertia * np.outer(jang, jang)
        h += m * J.T @ acc
    return M, h


def generalized_forces(q, qd, latched=(False, False), control=False):
    Q = np.zeros(NQ)
    Q[3], Q[4] = joint_torques(q, qd, latched)
    if control:
        Q[2] = KP * (0.0 - q[2]) + KD * (0.0 - qd[2])
    return Q


def rhs(t, state, latched=(False, False), control=False, generic=False):
    q = state[:NQ]
    qd = state[NQ:]
    M, h = (mass_and_bias_generic if generic else mass_and_bias_closed)(q, qd)
    qdd = np.linalg.solve(M, generalized_forces(q, qd, latched, control) - h)
    return np.concatenate([qd, qdd])


# --------------------------------------------------------------------------
# Invariants
# --------------------------------------------------------------------------
def kinetic_energy(q, qd):
    q = np.asarray(q, float)
    qd = np.asarray(qd, float)
    return 0.5 * qd @ mass_matrix(q) @ qd


def potential_energy(q):
    """Torsion springs + closed cable loop (latches excluded)."""
    th1, th2 = q[3], q[4]
    return (0.5 * K_S1 * (TH0_S1 - th1) ** 2 + 0.5 * K_S2 * (TH0_S2 - th2) ** 2
            + 0.5 * K_C * (2.0 * th1 - th2) ** 2)


def energy(q, qd):
    """Kinetic + spring + CCL potential energy [J] of one state."""
    return kinetic_energy(q, qd) + potential_energy(q)


def momenta(q, qd):
    """(P [2], H_z about the system CoM, CoM position [2]) of one state."""
    q = np.asarray(q, float)
    qd = np.asarray(qd, float)
    kin = body_kinematics(q, qd)
    P = np.zeros(2)
    mp = np.zeros(2)
    H0 = 0.0
    for m, inertia, p, v, w, *_ in kin:
        P += m * v
        mp += m * p
        H0 += m * (p[0] * v[1] - p[1] * v[0]) + inertia * w
    com = mp / M_TOT
    H = H0 - (com[0] * P[1] - com[1] * P[0])
    return P, H, com


def _q_arrays(res):
    q = np.column_stack([res['x'], res['y'], res['yaw'], res['theta1'], res['theta2']])
    qd = np.column_stack([res['x_rate'], res['y_rate'], res['yaw_rate'],
                          res['theta1_rate'], res['theta2_rate']])
    return q, qd


def energy_history(res):
    """Energy (kinetic + spring + CCL) at every output sample of ``simulate``."""
    q, qd = _q_arrays(res)
    return np.array([energy(a, b) for a, b in zip(q, qd)])


def momentum_history(res):
    """(P [n,2], H [n], CoM [n,2]) at every output sample of ``simulate``."""
    q, qd = _q_arrays(res)
    Ps, Hs, Cs = [], [], []
    for a, b in zip(q, qd):
        P, H, c = momenta(a, b)
        Ps.append(P)
        Hs.append(H)
        Cs.append(c)
    return np.array(Ps), np.array(Hs), np.array(Cs)


# --------------------------------------------------------------------------
# Simulation
# --------------------------------------------------------------------------
def initial_state():
    s = np.zeros(2 * NQ)
    s[0], s[1] = HUB0
    return s


def _switch_functions(i):
    """Scalar functions of the state whose zeros are the points where the
    engaged latch torque of joint ``i`` changes its formula (STEP ramp edges,
    stop contact onset/exit, damping-ramp edges, and the no-pull clip of
    BISTOP).  Restarting the integrator at each of them keeps every segment
    smooth, so the adaptive error control stays honest through the contacts.
    """
    thl = TH_L[i]
    x3, x4 = thl - 0.001, thl + 0.001
    iq, iv = 3 + i, NQ + 3 + i
    fs = [lambda s, c=c: s[iq] - c
          for c in (thl - 0.02, thl - 0.01, x3 - D_BS, x3, x4, x4 + D_BS)]

    def clip_lo(s):
        x, xd = s[iq], s[iv]
        if x >= x3:
            return 1.0
        return K_BS * (x3 - x) ** E_BS - xd * step(x, x3 - D_BS, C_MAX, x3, 0.0)

    def clip_hi(s):
        x, xd = s[iq], s[iv]
        if x <= x4:
            return 1.0
        return K_BS * (x - x4) ** E_BS + xd * step(x, x4, 0.0, x4 + D_BS, C_MAX)

    return fs + [clip_lo, clip_hi]


def simulate(t_end=24.0, control=False, t_eval=None, rtol=1e-10, atol=1e-12,
             method='DOP853', max_step=np.inf, split_contacts=False):
    """Integrate the rigid_ideal spacecraft from the folded state.

    Returns a dict of numpy arrays 't', 'x', 'y', 'yaw', 'x_rate', 'y_rate',
    'yaw_rate', 'theta1', 'theta2', 'theta1_rate', 'theta2_rate', plus
    'latch_times' (tuple of two floats, nan if a latch never engaged),
    'nfev' and 'n_segments'.  With ``t_eval=None`` the samples are the
    solver's own steps (segment-boundary duplicates removed).

    ``split_contacts`` (default False): after a latch engages, restart the
    integration at every switching point of its torque (see
    ``_switch_functions``) instead of letting the step control ride over the
    kinks.  Tried and kept as an option only: over rtol 1e-8..1e-12 it did
    not tighten the spread of the post-latch results (the rattle of the
    panels inside the +-1 mrad latch dead band is very sensitive to
    perturbations), while the default run did (yaw(24) spread ~5e-6 rad).

    Accuracy (default DOP853): pre-latch quantities and the latch times are
    converged to ~1e-8 s or better; after latching, the rattle in the dead
    band makes the theta_i at 24 s reproducible only to ~1e-4 rad, hub x to
    ~1e-8 m, yaw (uncontrolled) to ~5e-6 rad.
    """
    latched = [False, False]
    latch_times = [math.nan, math.nan]
    t0 = 0.0
    s0 = initial_state()
    ts, ys = [], []
    nfev = 0
    nseg = 0
    t_eval_arr = None if t_eval is None else np.asarray(t_eval, float)
    last_fired = None  # (tag, direction to use next segment)

    while True:
        nseg += 1
        if nseg > 200000:
            raise RuntimeError('too many integration segments')
        # engage immediately a latch already past its angle at a restart
        for i in range(2):
            if not latched[i] and s0[3 + i] >= TH_L[i] and t0 > 0.0:
                latched[i] = True
                latch_times[i] = t0
        events, tags, funcs = [], [], []
        for i in range(2):
            if not latched[i]:
                f = (lambda s, i=i: s[3 + i] - TH_L[i])
                tags.append(('latch', i))
                funcs.append(f)
                events.append((f, 1.0))
            elif split_contacts:
                for k, f in enumerate(_switch_functions(i)):
                    tags.append(('switch', i, k))
                    funcs.append(f)
                    events.append((f, 0.0))
        ev_list = []
        for tag, (f, direction) in zip(tags, events):
            bias = 0.0
            if last_fired is not None and last_fired[0] == tag:
                # the segment starts on this function's zero: accept only the
                # opposite crossing, and move the start off the zero by a
                # negligible bias so that it is not re-detected at t0
                direction = last_fired[1]
                bias = -direction * 1e-12

            def ev(t, s, f=f, bias=bias):
                return f(s) + bias
            ev.terminal = True
            ev.direction = direction
            ev_list.append(ev)
        lat = tuple(latched)
        sol = solve_ivp(lambda t, s: rhs(t, s, lat, control), (t0, t_end), s0,
                        method=method, rtol=rtol, atol=atol, events=ev_list or None,
                        dense_output=t_eval_arr is not None, max_step=max_step)
        if sol.status < 0:
            raise RuntimeError(sol.message)
        nfev += sol.nfev
        t1 = sol.t[-1]
        if t_eval_arr is None:
            sl = slice(1, None) if ts else slice(None)
            ts.append(sol.t[sl])
            ys.append(sol.y[:, sl])
        else:
            if ts:
                mask = (t_eval_arr > t0) & (t_eval_arr <= t1)
            else:
                mask = (t_eval_arr >= t0) & (t_eval_arr <= t1)
            if mask.any():
                ts.append(t_eval_arr[mask])
                ys.append(sol.sol(t_eval_arr[mask]))
        if sol.status != 1:
            break
        # a terminal event ended this segment
        fired = [k for k in range(len(tags))
                 if len(sol.t_events[k]) and sol.t_events[k][0] >= t1 - 1e-12 * max(1.0, t1)]
        if not fired:
            raise RuntimeError('terminal event not found')
        s_prev = sol.y[:, -2] if sol.y.shape[1] >= 2 else s0
        last_fired = None
        for k in fired:
            tag = tags[k]
            if tag[0] == 'latch':
                latched[tag[1]] = True
                latch_times[tag[1]] = float(sol.t_events[k][0])
            else:
                # forbid an immediate spurious re-detection of the same crossing
                before = funcs[k](s_prev)
                last_fired = (tag, 1.0 if before > 0 else -1.0)
        t0 = t1
        s0 = sol.y[:, -1].copy()
        if t0 >= t_end:
            break

    t = np.concatenate(ts) if ts else np.zeros(0)
    y = np.concatenate(ys, axis=1) if ys else np.zeros((2 * NQ, 0))
    names = ('x', 'y', 'yaw', 'theta1', 'theta2')
    out = {'t': t}
    for k, n in enumerate(names):
        out[n] = y[k]
        out[n + '_rate'] = y[NQ + k]
    out['latch_times'] = (float(latch_times[0]), float(latch_times[1]))
    out['nfev'] = nfev
    out['n_segments'] = nseg
    return out


if __name__ == '__main__':  # pragma: no cover
    import time
    for ctrl in (False, True):
        t_start = time.time()
        r = simulate(control=ctrl)
        dt = time.time() - t_start
        E = energy_history(r)
        P, H, _ = momentum_history(r)
        print(f'control={ctrl}: latch={r["latch_times"]} x(24)={r["x"][-1]:.6f} '
              f'y(24)={r["y"][-1]:.6f} yaw(24)={r["yaw"][-1]:.6f} '
              f'peak|yaw|={np.abs(r["yaw"]).max():.6f} th=({r["theta1"][-1]:.6f}, '
              f'{r["theta2"][-1]:.6f}) |P|max={np.abs(P).max():.2e} |H|max={np.abs(H).max():.2e} '
              f'nfev={r["nfev"]} steps={len(r["t"])} {dt:.1f}s')
