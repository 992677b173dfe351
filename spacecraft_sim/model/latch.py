"""Latch mechanisms (paper Eqs. 5-7): ADAMS STEP and BISTOP, engaged for good at the latch angle.

Unlocked, a latch exerts nothing (Eq. 5). It engages the first time theta >= theta_L; from
then on (Eq. 5-7, values in model-spec)

    T_lock = STEP(theta, theta_L - 0.02, 0, theta_L - 0.01, 1)
             * BISTOP(theta, theta_dot, theta_L - gap, theta_L + gap, K_bs, e, C_max, d)

STEP (Eq. 6) is the cubic h0 + (h1 - h0) s^2 (3 - 2 s), s = (x - x0)/(x1 - x0) clipped to
[0, 1]. BISTOP (Eq. 7) is free between x3 and x4 and outside pushes back with
K_bs * depth^e minus a damping ramped in over depth d (the paper's garbled upper branch is
read as ADAMS defines it: STEP(theta, x4, 0, x4 + d, C_max)); the lower branch is clipped
at >= 0, the upper at <= 0. Everything is vectorised over joints and returns the
derivatives Newton needs.
"""
from __future__ import annotations

import numpy as np

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)     # the ramp quadrature of potential()


def step(x, x0, h0, x1, h1):
    """ADAMS STEP (Eq. 6) and its derivative d/dx."""
    s = np.clip((x - x0) / (x1 - x0), 0.0, 1.0)
    inside = (s > 0.0) & (s < 1.0)
    value = h0 + (h1 - h0) * s * s * (3.0 - 2.0 * s)
    slope = np.where(inside, (h1 - h0) * 6.0 * s * (1.0 - s) / (x1 - x0), 0.0)
    return value, slope


def bistop(x, xdot, x3, x4, k, e, cmax, d):
    """ADAMS BISTOP (Eq. 7) -> (torque, d/dx, d/dxdot), vectorised."""
    x = np.asarray(x, float)
    below, above = x < x3, x > x4
    pen = np.where(below, x3 - x, np.where(above, x - x4, 0.0))
    c_lo, dc_lo = step(x, x3 - d, cmax, x3, 0.0)
    c_hi, dc_hi = step(x, x4, 0.0, x4 + d, cmax)
    c = np.where(below, c_lo, c_hi)
    dc = np.where(below, dc_lo, dc_hi)
    sign = np.where(below, 1.0, -1.0)
    spring = sign * k * pen ** e
    dspring = -k * e * pen ** (e - 1.0)                   # d(spring)/dx on both branches
    raw = spring - xdot * c
    active = (below & (raw > 0.0)) | (above & (raw < 0.0))
    torque = np.where(active, raw, 0.0)
    d_x = np.where(active, dspring - xdot * dc, 0.0)
    d_xdot = np.where(active, -c, 0.0)
    return torque, d_x, d_xdot


class Latches:
    """One latch per joint; ``engaged`` flips once, when theta first reaches theta_L."""

    def __init__(self, angle, stiffness, exponent, damping, depth, gap,
                 ramp_start=0.02, ramp_end=0.01):
        self.angle = np.asarray(angle, float)
        self.k, self.e, self.cmax, self.d, self.gap = stiffness, exponent, damping, depth, gap
        self.ramp_start, self.ramp_end = ramp_start, ramp_end
        self.engaged = np.zeros(len(self.angle), bool)

    def torque(self, theta, theta_dot):
        """T_lock per joint and its diagonal derivatives d/dtheta, d/dtheta_dot."""
        if not self.engaged.any():
            zero = np.zeros_like(self.angle)
            return zero, zero, zero
        theta_l = self.angle
        w, dw = step(theta, theta_l - self.ramp_start, 0.0, theta_l - self.ramp_end, 1.0)
        b, db, dbv = bistop(theta, theta_dot, theta_l - self.gap, theta_l + self.gap,
                            self.k, self.e, self.cmax, self.d)
        on = self.engaged
        return (np.where(on, w * b, 0.0), np.where(on, dw * b + w * db, 0.0),
                np.where(on, w * dbv, 0.0))

    def potential(self, theta) -> float:
        """Elastic potential of the engaged latches: V with -dV/dtheta = STEP weight times
        the BISTOP spring term (the damping term is not conservative), zero in the free band.

        Above the band (theta > theta_L - 0.01: weight 1) V = K pen^(e+1) / (e+1). Below it
        V(theta) = int_theta^x3 w(s) K (x3 - s)^e ds: closed form down to theta_L - 0.01, the
        STEP ramp by 8-point Gauss-Legendre (a smooth integrand there: x3 - s >= 0.009 rad),
        constant below theta_L - 0.02 where the weight is 0."""
        if not self.engaged.any():
            return 0.0
        theta = np.asarray(theta, float)
        k, e, tl = self.k, self.e, self.angle
        x3, x4 = tl - self.gap, tl + self.gap
        lo, hi = tl - self.ramp_start, tl - self.ramp_end
        upper = k * np.maximum(theta - x4, 0.0) ** (e + 1) / (e + 1)
        full = k * np.maximum(x3 - np.maximum(theta, hi), 0.0) ** (e + 1) / (e + 1)
        a = np.clip(theta, lo, hi)                        # ramp part: int_a^hi w(s) K (x3-s)^e
        s = 0.5 * (a + hi)[:, None] + 0.5 * (hi - a)[:, None] * _GL_X[None, :]
        w, _ = step(s, lo[:, None], 0.0, hi[:, None], 1.0)
        ramp = 0.5 * (hi - a) * np.sum(_GL_W * w * k * (x3[:, None] - s) ** e, axis=1)
        return float(np.sum(np.where(self.engaged, upper + full + ramp, 0.0)))

    def engage(self, theta) -> np.ndarray:
        """Engage latches whose joint reached its latch angle; returns the newly engaged mask."""
        new = ~self.engaged & (theta >= self.angle)
        self.engaged |= new
        return new
