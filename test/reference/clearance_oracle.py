"""Independent reference for the ``rigid_clearance`` scenario: three free rigid bodies.

A test helper that imports nothing from ``spacecraft_sim``; every number comes from
``/work/shared/model-spec.md`` and the paper's Sec. 4 (Eqs. 31-43). The springs, cable
loop and latch functions (STEP, BISTOP) are taken from ``oracle_model`` (itself
independent of the package); the free-body dynamics and the clearance-joint contact and
friction laws are written here.

Bodies and coordinates (world frame, 9 DOF): hub (b = 0), panel 1 (b = 1), panel 2
(b = 2), each by its centre of mass (x_b, y_b) and its angle phi_b: the hub's yaw psi, the
panels' axis angles alpha_1, alpha_2 (root-to-tip direction). The mass matrix is diagonal,

    m_b (x_b, y_b)'' = F_b,      I_b phi_b'' = M_b    (moments about the centre of mass),

hub m = 1500 kg, I = 250 kg m^2; panels m = 6 kg, I = m L^2 / 12, L = 1.5 m. Points:
bearing 1 = hub-frame (0.5, 0.5) on the hub; journal 1 = root of panel 1, bearing 2 = tip
of panel 1; journal 2 = root of panel 2. Joint angles (model-spec):
theta_1 = alpha_1 - psi + pi/2, theta_2 = pi + alpha_1 - alpha_2; a joint torque tau_i acts
+tau_i on the body whose angle raises theta_i and -tau_i on the other (hub -tau_1, panel 1
+tau_1 + tau_2, panel 2 -tau_2).

Clearance joint (bearing centre r_b on body B, journal centre r_j on body J), Eqs. 31-43:

    d = r_j - r_b,  n = d/|d|,  t = (-n_y, n_x),  delta = |d| - c,  c = R_b - R_j  (31-33)
    P = r_b + R_b n (on B),  Q = r_j + R_j n (on J)                                   (34)
    delta_dot = n . (v_j - v_b)                    (rate of |d|; v_j, v_b: centre velocities)
    F_n = K delta^1.5 (1 + 3 (1 - C_e^2) delta_dot / (4 delta_dot_minus)),  F_n >= 0   (39)
    K = 4 / (3 pi (s_j + s_b)) sqrt(R_j R_b / (R_b - R_j)),  s_k = (1 - nu_k^2)/(pi E_k) (41)
    v_t = (v_Q - v_P) . t, the sliding speed of the two MATERIAL points Q and P
          (rigid-body velocities of the two bodies at Q and P, rotation included)
    F_t = -c_f c_d(|v_t|) F_n sign(v_t),  c_d: 0 below v_0, linear to 1 at v_1      (42-43)

The force F = -F_n n + F_t t acts on body J and -F on body B, both at the midpoint
C = (P + Q)/2 (model-spec: one point, so the contact exerts no net couple and angular
momentum is conserved exactly); the moment about each centre of mass is (C - com) x F.

Contact onset and exit are located as terminal ``solve_ivp`` events on delta = +-BAND
(upward crossing of +BAND while out of contact, downward crossing of -BAND while in
contact; the band keeps a grazing exit followed by an immediate re-entry from hiding
between two step ends); delta_dot_minus is the penetration rate
at the located onset, floored at 1e-4 m/s (model-spec), and held until the exit. The
force is zero outside contact (a trial stage of a step with delta > 0 before the onset
event is located sees no force; the event restarts the integration at the crossing).
Latches engage for good at the located crossing theta_i = theta_Li. Contacts whose
penetration stays positive for less than one accepted step (grazing) can go unseen:
their force is of order K delta^1.5 with delta below the step's resolution.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from oracle_model import (HINGE1_HUB, HUB0, I_HUB, I_P, K_C, K_S1, K_S2, KD, KP, L_P,
                          M_HUB, M_P, TH0_S1, TH0_S2, TH_L, latch_torque)

# --------------------------------------------------------------------------
# Clearance-joint parameters (model-spec "Joints")
# --------------------------------------------------------------------------
MATERIALS = {'steel': (207e9, 0.30), 'brass': (105e9, 0.34), 'aluminium': (72e9, 0.33)}
R_J = 0.0100
R_B = 0.0102
C_E = 0.9
C_F = 0.01
V0 = 1e-4
V1 = 1e-3
DDM_FLOOR = 1e-4
N_EXP = 1.5
#: hysteresis of the contact events [m]: onset located at delta = +BAND, exit at -BAND,
#: so each segment starts 2 BAND away from the next switch (delta's round-off is ~2e-16 m
#: with coordinates of order 1 m); the force there is below 1e-10 N.
BAND = 1e-14


def stiffness(journal='steel', bearing='brass', r_j=R_J, r_b=R_B):
    """Eq. 41: K [N/m^1.5] of a journal of radius r_j in a bearing of radius r_b."""
    sig = sum((1.0 - nu * nu) / (math.pi * E)
              for E, nu in (MATERIALS[journal], MATERIALS[bearing]))
    return 4.0 / (3.0 * math.pi * sig) * math.sqrt(r_j * r_b / (r_b - r_j))


K_SB = stiffness()
MASS = (M_HUB, M_P, M_P)
INERTIA = (I_HUB, I_P, I_P)
HALF = 0.5 * L_P
NB = 3
N = 3 * NB


def initial_state():
    """Folded, at rest, journals centred: 18 values (positions then velocities)."""
    y = np.zeros(2 * N)
    y[0:3] = HUB0[0], HUB0[1], 0.0
    hinge = (HUB0[0] + HINGE1_HUB[0], HUB0[1] + HINGE1_HUB[1])        # (1.0, 0.5)
    y[3:6] = hinge[0], hinge[1] - HALF, -0.5 * math.pi                  # panel 1 down
    y[6:9] = hinge[0], hinge[1] - HALF, 0.5 * math.pi                   # panel 2 back up
    return y


def _points(y):
    """Centres and velocities of (bearing 1, journal 1, bearing 2, journal 2) as tuples
    (body, x, y, vx, vy) plus the bodies' angles and rates."""
    xh, yh, ps, x1, y1, a1, x2, y2, a2 = y[:N]
    uh, wh, oh, u1, w1, o1, u2, w2, o2 = y[N:]
    c, s = math.cos(ps), math.sin(ps)
    rx, ry = c * HINGE1_HUB[0] - s * HINGE1_HUB[1], s * HINGE1_HUB[0] + c * HINGE1_HUB[1]
    b1 = (0, xh + rx, yh + ry, uh - oh * ry, wh + oh * rx)
    c1, s1 = math.cos(a1) * HALF, math.sin(a1) * HALF
    j1 = (1, x1 - c1, y1 - s1, u1 + o1 * s1, w1 - o1 * c1)
    b2 = (1, x1 + c1, y1 + s1, u1 - o1 * s1, w1 + o1 * c1)
    c2, s2 = math.cos(a2) * HALF, math.sin(a2) * HALF
    j2 = (2, x2 - c2, y2 - s2, u2 + o2 * s2, w2 - o2 * c2)
    return (b1, j1), (b2, j2)


def penetration(y, joint):
    """(delta, delta_dot) of joint 0 or 1."""
    b, j = _points(y)[joint]
    dx, dy = j[1] - b[1], j[2] - b[2]
    e = math.hypot(dx, dy)
    return e - (R_B - R_J), (dx * (j[3] - b[3]) + dy * (j[4] - b[4])) / e if e else 0.0


def friction_ramp(speed):
    """c_d of Eq. 43."""
    if speed <= V0:
        return 0.0
    if speed >= V1:
        return 1.0
    return (speed - V0) / (V1 - V0)


def contact(y, joint, ddm, K=K_SB):
    """Force on the journal (Fx, Fy), application point C, F_n, F_t, v_t; zero if delta <= 0."""
    b, j = _points(y)[joint]
    dx, dy = j[1] - b[1], j[2] - b[2]
    e = math.hypot(dx, dy)
    delta = e - (R_B - R_J)
    if delta <= 0.0:
        return 0.0, 0.0, (0.0, 0.0), 0.0, 0.0, 0.0
    nx, ny = dx / e, dy / e
    tx, ty = -ny, nx
    rate = nx * (j[3] - b[3]) + ny * (j[4] - b[4])
    fn = K * delta ** N_EXP * (1.0 + 3.0 * (1.0 - C_E * C_E) * rate / (4.0 * ddm))
    fn = max(fn, 0.0)
    # material points P (bearing body) and Q (journal body)
    px, py = b[1] + R_B * nx, b[2] + R_B * ny
    qx, qy = j[1] + R_J * nx, j[2] + R_J * ny
    vel = _body_point_velocity
    vpx, vpy = vel(y, b[0], px, py)
    vqx, vqy = vel(y, j[0], qx, qy)
    vt = (vqx - vpx) * tx + (vqy - vpy) * ty
    ft = -C_F * friction_ramp(abs(vt)) * fn * (1.0 if vt > 0.0 else -1.0)
    return (-fn * nx + ft * tx, -fn * ny + ft * ty, (0.5 * (px + qx), 0.5 * (py + qy)),
            fn, ft, vt)


def _body_point_velocity(y, body, px, py):
    k = 3 * body
    cx, cy, om = y[k], y[k + 1], y[N + k + 2]
    return y[N + k] - om * (py - cy), y[N + k + 1] + om * (px - cx)


def angles(y):
    """(theta_1, theta_2, theta_1_dot, theta_2_dot)."""
    return (y[5] - y[2] + 0.5 * math.pi, math.pi + y[5] - y[8],
            y[N + 5] - y[N + 2], y[N + 5] - y[N + 8])


def joint_torques(y, latched):
    th1, th2, th1d, th2d = angles(y)
    g = 2.0 * th1 - th2
    tau1 = K_S1 * (TH0_S1 - th1) - 2.0 * K_C * g
    tau2 = K_S2 * (TH0_S2 - th2) + K_C * g
    if latched[0]:
        tau1 += latch_torque(th1, th1d, TH_L[0])
    if latched[1]:
        tau2 += latch_torque(th2, th2d, TH_L[1])
    return tau1, tau2


def rhs(t, y, mode):
    """d/dt of the 18-vector (see _rhs); NaN where a far-off trial stage of a step
    overflows, which makes the integrator reject and shorten that step."""
    try:
        return _rhs(t, y, mode)
    except OverflowError:
        return np.full(2 * N, np.nan)


def _rhs(t, y, mode):
    """``mode`` = (latched1, latched2, ddm1, ddm2, control), ddm None
    when that joint is out of contact."""
    latched, ddms, control = mode[:2], mode[2:4], mode[4]
    y = y.tolist()          # Python floats: faster than numpy scalars here
    F = [0.0] * N
    tau1, tau2 = joint_torques(y, latched)
    F[2] -= tau1
    F[5] += tau1 + tau2
    F[8] -= tau2
    if control:
        F[2] += KP * (0.0 - y[2]) + KD * (0.0 - y[N + 2])
    for joint in (0, 1):
        if ddms[joint] is None:
            continue
        fx, fy, (cx, cy), fn, _, _ = contact(y, joint, ddms[joint])
        if fn == 0.0:
            continue
        for body, sgn in ((joint + 1, 1.0), (joint, -1.0)):   # journal body, bearing body
            k = 3 * body
            F[k] += sgn * fx
            F[k + 1] += sgn * fy
            F[k + 2] += sgn * ((cx - y[k]) * fy - (cy - y[k + 1]) * fx)
    out = np.empty(2 * N)
    out[:N] = y[N:]
    for b in range(NB):
        k = 3 * b
        out[N + k] = F[k] / MASS[b]
        out[N + k + 1] = F[k + 1] / MASS[b]
        out[N + k + 2] = F[k + 2] / INERTIA[b]
    return out


def momenta(y):
    """(p_x, p_y, angular momentum about the world origin)."""
    px = py = h = 0.0
    for b in range(NB):
        k = 3 * b
        m = MASS[b]
        px += m * y[N + k]
        py += m * y[N + k + 1]
        h += m * (y[k] * y[N + k + 1] - y[k + 1] * y[N + k]) + INERTIA[b] * y[N + k + 2]
    return px, py, h


def _events(mode):
    evs = []
    for joint in (0, 1):
        inside = mode[2 + joint] is not None
        offset = BAND if inside else -BAND

        def ev(t, y, joint=joint, offset=offset):
            return penetration(y.tolist(), joint)[0] + offset
        ev.terminal = True
        ev.direction = -1.0 if inside else 1.0
        ev.tag = ('contact', joint)
        evs.append(ev)
    for i in (0, 1):
        if not mode[i]:
            def ev(t, y, i=i):
                return angles(y)[i] - TH_L[i]
            ev.terminal = True
            ev.direction = 1.0
            ev.tag = ('latch', i)
            evs.append(ev)
    return evs


def simulate(t_end, t_eval, control=False, rtol=1e-10, atol=1e-13, method='DOP853',
             max_segments=500000, y0=None):
    """Integrate from ``y0`` (default: the folded state, journals centred, out of contact)
    to ``t_end``; samples at ``t_eval`` (sorted, within [0, t_end]).

    Returns a dict: 't', 'y' (samples x 18), 'theta' (samples x 2), 'x', 'y_hub', 'yaw',
    'latch_times' (nan if not engaged), 'impacts' (onsets per joint), 'nfev',
    'segments', 'onsets' (list of (t, joint, delta_dot_minus)).
    """
    t_eval = np.asarray(t_eval, float)
    t_samples = t_eval.copy()
    mode = [False, False, None, None, bool(control)]
    latch_times = [math.nan, math.nan]
    y0 = initial_state() if y0 is None else np.array(y0, float)
    t0 = 0.0
    samples = []
    onsets = []
    nfev = nseg = 0
    if t_eval.size and t_eval[0] <= 0.0:
        samples.append(y0.copy())
        t_eval = t_eval[1:]
    while t0 < t_end:
        nseg += 1
        if nseg > max_segments:
            raise RuntimeError('too many segments')
        evs = _events(mode)
        te = t_eval[t_eval > t0]
        frozen = tuple(mode)
        with np.errstate(invalid='ignore', over='ignore'):   # NaN trials (see rhs)
            sol = solve_ivp(lambda t, y: rhs(t, y, frozen), (t0, t_end), y0, method=method,
                            rtol=rtol, atol=atol, t_eval=te, events=evs)
        nfev += sol.nfev
        if sol.status < 0:
            raise RuntimeError(f'solve_ivp failed at t = {sol.t[-1] if sol.t.size else t0}: '
                               f'{sol.message}')
        ys = np.asarray(sol.y, float).reshape(2 * N, -1) if len(sol.t) else np.zeros((2 * N, 0))
        ts = np.asarray(sol.t, float)
        fired = [(sol.t_events[k][0], k) for k in range(len(evs)) if sol.t_events[k].size]
        if not fired:
            samples.extend(ys.T)
            break
        t_ev, k = min(fired)
        y_ev = sol.y_events[k][0]
        keep = ts <= t_ev
        samples.extend(ys[:, keep].T)
        t_eval = t_eval[t_eval > (ts[keep][-1] if keep.any() else t0)]
        kind, i = evs[k].tag
        if kind == 'latch':
            mode[i] = True
            latch_times[i] = t_ev
        elif mode[2 + i] is None:
            rate = penetration(y_ev.tolist(), i)[1]
            mode[2 + i] = max(float(rate), DDM_FLOOR)
            onsets.append((t_ev, i, mode[2 + i]))
        else:
            mode[2 + i] = None
        t0, y0 = t_ev, y_ev
    Y = np.array(samples)
    th = np.array([angles(r)[:2] for r in Y])
    imp = [sum(1 for o in onsets if o[1] == j) for j in (0, 1)]
    return {'t': t_samples, 'y': Y, 'theta': th, 'x': Y[:, 0], 'y_hub': Y[:, 1], 'yaw': Y[:, 2],
            'latch_times': np.array(latch_times), 'impacts': imp, 'nfev': nfev,
            'segments': nseg, 'onsets': onsets}
