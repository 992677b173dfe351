"""Orientation of body directions and the joint angles built from them.

Every orientation in the model is the angle of a *direction vector* that is linear in the
coordinates: d = D q. For an NCF body d is the difference of two of its points; for an ANCF
node it is the slope dr/dx (paper Eq. 20 applies torques through it). The angle
alpha = atan2(d_y, d_x), its gradient and its Hessian are the laws
``laws.direction_angle``, ``laws.angle_gradient`` and ``laws.angle_hessian``; a torque T
on a direction does the virtual work T delta alpha, so its generalized force is
T (d alpha/dq)^T, the force pair of the paper's Eqs. 13-15 (exact while |d| is constant).
Joint angles (model-spec, "deployment angles") are offsets plus signed differences of such
angles, unwrapped to stay continuous (``laws.unwrap``).
"""
from __future__ import annotations

import numpy as np

from spacecraft_sim.model.laws import angle_between, angle_gradient, angle_hessian, unwrap


def direction_gradient(D: np.ndarray, q: np.ndarray) -> np.ndarray:
    """d alpha / d q (n,) of the one direction d = D q (D: 2 x n)."""
    d = D @ q
    gx, gy = angle_gradient(float(d[0]), float(d[1]))
    return gx * D[0] + gy * D[1]


def direction_hessian(D: np.ndarray, q: np.ndarray) -> np.ndarray:
    """d^2 alpha / d q^2 (n, n) = D^T H(d) D of the one direction d = D q."""
    d = D @ q
    hxx, hxy = angle_hessian(float(d[0]), float(d[1]))
    return D.T @ np.array([[hxx, hxy], [hxy, -hxx]]) @ D


class AngleMap:
    """Angles theta_k = offset_k + sign_k (alpha_a(k) - alpha_b(k)) of direction pairs.

    ``D`` (2 m x n) maps coordinates to m direction vectors; each angle names the two
    directions a, b it compares. Angles are unwrapped against a reference (the previous
    accepted value) so they stay continuous through +-pi.
    """

    def __init__(self, D: np.ndarray, a: np.ndarray, b: np.ndarray, sign: np.ndarray,
                 offset: np.ndarray):
        self.D = np.asarray(D, float)
        self.a, self.b = np.asarray(a), np.asarray(b)
        self.sign, self.offset = np.asarray(sign, float), np.asarray(offset, float)
        m = self.D.shape[0] // 2
        # S (k x m): theta = offset + S alpha
        self.S = np.zeros((len(self.a), m))
        self.S[np.arange(len(self.a)), self.a] += self.sign
        self.S[np.arange(len(self.a)), self.b] -= self.sign
        self._Dm = self.D.reshape(m, 2, -1)

    def directions(self, q: np.ndarray) -> np.ndarray:
        return (self.D @ q).reshape(-1, 2)

    def angles(self, q: np.ndarray, reference: np.ndarray | None = None) -> np.ndarray:
        """theta (k,), continuous: unwrapped to the branch nearest ``reference``."""
        d = self.directions(q)
        theta = np.empty(len(self.a))
        for k, (ia, ib) in enumerate(zip(self.a, self.b)):
            rel = angle_between(d[ia, 0], d[ia, 1], d[ib, 0], d[ib, 1])
            theta[k] = self.offset[k] + self.sign[k] * rel
            if reference is not None:
                theta[k] = unwrap(theta[k], float(reference[k]))
        return theta

    def _gradients(self, q: np.ndarray) -> np.ndarray:
        """d alpha_m / d d_m per direction, (m, 2)."""
        return np.array([angle_gradient(dx, dy) for dx, dy in self.directions(q)])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """G = d theta / d q, (k, n)."""
        g = self._gradients(q)
        per_dir = np.einsum('mi,min->mn', g, self._Dm)
        return self.S @ per_dir

    def weighted_hessian(self, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """sum_k w_k d^2 theta_k / d q^2, (n, n): the geometric stiffness of joint torques w."""
        wm = self.S.T @ w                                            # weight per direction
        out = np.zeros((self.D.shape[1], self.D.shape[1]))
        for m, (dx, dy) in enumerate(self.directions(q)):
            if wm[m] != 0.0:
                hxx, hxy = angle_hessian(dx, dy)
                out += self._Dm[m].T @ (wm[m] * np.array([[hxx, hxy], [hxy, -hxx]])) @ self._Dm[m]
        return out
