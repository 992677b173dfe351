"""Orientation of body directions and the joint angles built from them.

Every orientation in the model is the angle of a *direction vector* that is linear in the
coordinates: d = D q. For an NCF body d is the difference of two of its points; for an ANCF
node it is the slope dr/dx (paper Eq. 20 applies torques through it). The angle
alpha = atan2(d_y, d_x) then has the gradient and Hessian

    d alpha / d d   = perp(d) / |d|^2,      perp(d) = (-d_y, d_x)
    d^2 alpha / d d^2 = [[2 d_x d_y, d_y^2 - d_x^2], [d_y^2 - d_x^2, -2 d_x d_y]] / |d|^4,

so a torque T on a direction does the virtual work T delta alpha: its generalized force is
T (d alpha/dq)^T, the force pair of the paper's Eqs. 13-15 (exact while |d| is constant).
Joint angles (model-spec, "deployment angles") are offsets plus signed differences of such
angles, unwrapped to stay continuous.
"""
from __future__ import annotations

import numpy as np


def perp(d: np.ndarray) -> np.ndarray:
    """Rotate 2-vectors (rows) by +90 degrees."""
    return np.stack([-d[..., 1], d[..., 0]], axis=-1)


def wrap(a):
    """Angle(s) into (-pi, pi]."""
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def angle_gradient(d: np.ndarray) -> np.ndarray:
    """d alpha / d d for direction vectors d (k, 2) -> (k, 2)."""
    return perp(d) / np.einsum('ki,ki->k', d, d)[:, None]


def angle_hessian(d: np.ndarray) -> np.ndarray:
    """d^2 alpha / d d^2 for direction vectors d (k, 2) -> (k, 2, 2)."""
    dx, dy = d[:, 0], d[:, 1]
    r4 = (dx * dx + dy * dy) ** 2
    off = (dy * dy - dx * dx) / r4
    diag = 2.0 * dx * dy / r4
    return np.stack([np.stack([diag, off], -1), np.stack([off, -diag], -1)], -2)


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

    def directions(self, q: np.ndarray) -> np.ndarray:
        return (self.D @ q).reshape(-1, 2)

    def angles(self, q: np.ndarray, reference: np.ndarray | None = None) -> np.ndarray:
        """theta (k,), continuous: unwrapped to the branch nearest ``reference``."""
        d = self.directions(q)
        da, db = d[self.a], d[self.b]
        rel = np.arctan2(da[:, 1] * db[:, 0] - da[:, 0] * db[:, 1], np.einsum('ki,ki->k', da, db))
        theta = self.offset + self.sign * rel
        if reference is not None:
            theta = reference + wrap(theta - reference)
        return theta

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """G = d theta / d q, (k, n)."""
        g = angle_gradient(self.directions(q))                       # (m, 2)
        per_dir = np.einsum('mi,min->mn', g, self.D.reshape(-1, 2, self.D.shape[1]))
        return self.S @ per_dir

    def weighted_hessian(self, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """sum_k w_k d^2 theta_k / d q^2, (n, n): the geometric stiffness of joint torques w."""
        h = angle_hessian(self.directions(q))                        # (m, 2, 2)
        wm = self.S.T @ w                                            # weight per direction
        Dm = self.D.reshape(-1, 2, self.D.shape[1])
        return np.einsum('mia,mij,mjb->ab', Dm, h * wm[:, None, None], Dm)
