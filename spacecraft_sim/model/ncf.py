"""Planar rigid bodies in Natural Coordinates (paper Sec. 3.1, Eqs. 8-15).

A body is described by two points i, j (q_e = [r_i, r_j], Eq. 8). A material point with
body coordinates (c1, c2) in the basis (r_j - r_i, perp(r_j - r_i)) sits at
r_p = C_p q_e with C_p = [(1 - c1) I - c2 R, c1 I + c2 R], R the +90 degree rotation
(Eqs. 9-10). Hence

* the mass matrix M = rho int C^T C dV (Eq. 11) is constant and needs only the mass and the
  first and second moments of (c1, c2);
* a point force f at (c1, c2) has the generalized force C_p^T f (Eq. 12);
* a torque acts through the direction r_j - r_i (``angles.py``; Eqs. 13-15);
* rigidity is one quadratic constraint |r_j - r_i|^2 = l^2.
"""
from __future__ import annotations

import numpy as np

R90 = np.array([[0.0, -1.0], [1.0, 0.0]])
I2 = np.eye(2)


def point_matrix(c1: float, c2: float) -> np.ndarray:
    """C_p of Eq. 10: r_p = C_p [r_i, r_j]."""
    return np.hstack([(1.0 - c1) * I2 - c2 * R90, c1 * I2 + c2 * R90])


def mass_matrix(m: float, s1: float, s2: float, j11: float, j22: float) -> np.ndarray:
    """M = int C^T C dm (Eq. 11) from the moments of the body coordinates (c1, c2).

    m = int dm, s_k = int c_k dm, j_kk = int c_k^2 dm. Expanding C^T C with R^T R = I and
    R^T = -R gives A^T A = ((1-c1)^2 + c2^2) I, A^T B = (c1 - c1^2 - c2^2) I + c2 R and
    B^T B = (c1^2 + c2^2) I (the product c1 c2 drops out in the plane).
    """
    mii = (m - 2.0 * s1 + j11 + j22) * I2
    mij = (s1 - j11 - j22) * I2 + s2 * R90
    mjj = (j11 + j22) * I2
    return np.block([[mii, mij], [mij.T, mjj]])


def centred_body_mass(m: float, inertia: float, arm: float) -> np.ndarray:
    """Body whose point i is its centre of mass, with polar inertia ``inertia`` about it,
    isotropic (a square), and point j at distance ``arm``: s = 0, j11 = j22 = I / (2 arm^2)."""
    j = inertia / (2.0 * arm * arm)
    return mass_matrix(m, 0.0, 0.0, j, j)


def slender_rod_mass(m: float) -> np.ndarray:
    """Uniform rod from point i (c1 = 0) to j (c1 = 1): s1 = m/2, j11 = m/3 -> m/6 [[2, 1], [1, 2]].

    Like the Euler-Bernoulli ANCF panel, the rod keeps no rotary inertia of its thickness."""
    return mass_matrix(m, m / 2.0, 0.0, m / 3.0, 0.0)
