"""Equations of motion of the oracle (``oracle_minimal.py``): parameters, torques, M(q), rhs.

Like the rest of the oracle it imports nothing from ``spacecraft_sim``; every number comes
from ``/work/shared/model-spec.md``. Coordinates ``q = (x, y, psi, theta1, theta2)`` as in
``oracle_minimal``.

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
"""

from __future__ import annotations

import math

import numpy as np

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

