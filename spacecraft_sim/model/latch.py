"""Latch mechanisms of the joints (paper Eqs. 5-7, values in model-spec, Mechanisms).

Unlocked, a latch exerts nothing (Eq. 5). It engages, for good, the first time
theta >= theta_L (``laws.latch_engages``); from then on it exerts

    T_lock = STEP(theta, theta_L - 0.02, 0, theta_L - 0.01, 1)
             * BISTOP(theta, theta_dot, theta_L - gap, theta_L + gap, K_bs, e, C_max, d)

(``laws.latch_torque`` with ``laws.step``, Eq. 6, and ``laws.bistop``, Eq. 7). This module
holds the latches' parameters and engagement state, evaluates the law per joint, and
integrates its elastic part into the stop's potential energy.
"""
from __future__ import annotations

import numpy as np

from spacecraft_sim.model.laws import latch_engages, latch_potential, latch_torque


class Latches:
    """One latch per joint; ``engaged`` flips once, when theta first reaches theta_L."""

    def __init__(self, angle, stiffness, exponent, damping, depth, gap,
                 ramp_start=0.02, ramp_end=0.01):
        self.angle = np.asarray(angle, float)
        self.k, self.e, self.cmax = float(stiffness), float(exponent), float(damping)
        self.d, self.gap = float(depth), float(gap)
        self.ramp_start, self.ramp_end = float(ramp_start), float(ramp_end)
        self.engaged = np.zeros(len(self.angle), bool)

    def torque(self, theta, theta_dot):
        """T_lock per joint and its diagonal derivatives d/dtheta, d/dtheta_dot."""
        out = np.zeros((3, len(self.angle)))
        for j in np.flatnonzero(self.engaged):
            out[:, j] = latch_torque(float(theta[j]), float(theta_dot[j]), self.angle[j],
                                     self.k, self.e, self.cmax, self.d, self.gap,
                                     self.ramp_start, self.ramp_end)
        return out[0], out[1], out[2]

    def potential(self, theta) -> float:
        """Elastic potential of the engaged latches (``laws.latch_potential``)."""
        return float(sum(latch_potential(float(theta[j]), self.angle[j], self.k, self.e,
                                         self.gap, self.ramp_start, self.ramp_end)
                         for j in np.flatnonzero(self.engaged)))

    def engage(self, theta) -> np.ndarray:
        """Engage latches whose joint reached its latch angle; returns the newly engaged mask."""
        new = np.array([latch_engages(bool(on), float(th), tl)
                        for on, th, tl in zip(self.engaged, theta, self.angle)], bool)
        self.engaged |= new
        return new
