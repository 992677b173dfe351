"""Driving torsion springs and the closed cable loop (paper Sec. 2.1-2.2, Table 2).

Torques act on a joint's two bodies equal and opposite, positive in the sense that increases
that joint's deployment angle theta (model-spec, Mechanisms).

* torsion spring k (``laws.spring_torque``): tau_s = k_s (theta_0 - theta),
  V = k_s (theta_0 - theta)^2 / 2;
* closed cable loop (``laws.cable_loop_torque``): V = K_c |C theta|^2 / 2 with the coupling
  rows of C (2 theta_1 - theta_2) and, for longer chains, (theta_(k-1) - theta_k), k >= 3;
  tau_ccl = -K_c C^T C theta. "CCL torque" means tau_ccl of joint 2 = K_c (2 theta_1 - theta_2).
"""
from __future__ import annotations

import numpy as np

from spacecraft_sim.model.laws import cable_loop_torque, spring_torque


def ccl_coupling(n_joints: int) -> np.ndarray:
    """Rows of C: (2, -1, 0, ...) then (0, 1, -1, ...), ... ; none for a single joint."""
    rows = []
    if n_joints >= 2:
        r = np.zeros(n_joints)
        r[0], r[1] = 2.0, -1.0
        rows.append(r)
    for k in range(2, n_joints):
        r = np.zeros(n_joints)
        r[k - 1], r[k] = 1.0, -1.0
        rows.append(r)
    return np.array(rows).reshape(-1, n_joints)


class SpringsAndCable:
    """tau(theta) = k_s (theta_0 - theta) - K_c C^T C theta, a linear map with constant slope."""

    def __init__(self, stiffness: np.ndarray, free_angle: np.ndarray, k_ccl: float):
        self.k = np.asarray(stiffness, float)
        self.theta0 = np.asarray(free_angle, float)
        self.C = np.ascontiguousarray(ccl_coupling(len(self.k)))
        self.k_ccl = float(k_ccl)
        self.slope = -np.diag(self.k) - self.k_ccl * self.C.T @ self.C    # d tau / d theta

    def spring_torque(self, theta: np.ndarray) -> np.ndarray:
        theta = np.asarray(theta, float)
        return np.array([spring_torque(k, t0, t) for k, t0, t in zip(self.k, self.theta0, theta)])

    def ccl_torque(self, theta: np.ndarray) -> np.ndarray:
        tau = np.zeros(len(self.k))
        cable_loop_torque(self.C, self.k_ccl, np.ascontiguousarray(theta, float), tau)
        return tau

    def torque(self, theta: np.ndarray) -> np.ndarray:
        theta = np.ascontiguousarray(theta, float)
        tau = self.spring_torque(theta)
        cable_loop_torque(self.C, self.k_ccl, theta, tau)
        return tau

    def potential(self, theta: np.ndarray) -> float:
        c = self.C @ theta
        return 0.5 * float(self.k @ (self.theta0 - theta) ** 2 + self.k_ccl * c @ c)
