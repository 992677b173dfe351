"""Invariants of the oracle (``oracle_minimal.py``): energy and momenta of states and runs.

Energy is kinetic + torsion springs + closed cable loop (latches excluded); momenta are the
linear momentum, the angular momentum about the system centre of mass and that centre.
The ``*_history`` functions take the result dict of ``oracle_minimal.simulate``.
"""

from __future__ import annotations

import numpy as np

from oracle_model import (K_C, K_S1, K_S2, M_TOT, TH0_S1, TH0_S2, body_kinematics,
                          mass_matrix)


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

