"""The spacecraft's equations of motion as a problem for the Newmark solver (paper Sec. 5).

    M q_dd + Phi_q^T lambda = Q(q, q_d),   Phi(q) = 0

Q gathers the joint torques (springs, cable loop, latches: ``springs.py``, ``latch.py``)
applied through the joint angles' gradients, the hub torque (command or PD law, Sec. 6),
the ANCF elastic forces (Eqs. 21-30) and the clearance-joint contact forces (Eqs. 31-43).
``forces`` returns Q with its Jacobians dQ/dq and dQ/dq_d for Newton. State that changes
only between steps (angle unwrapping references, latch engagement, contact onset) is
frozen during a step and advanced by ``accept``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from spacecraft_sim.config.loader import Config
from spacecraft_sim.model.angles import direction_gradient, direction_hessian
from spacecraft_sim.model.chain import Chain
from spacecraft_sim.model.latch import Latches
from spacecraft_sim.model.laws import pd_torque
from spacecraft_sim.model.springs import SpringsAndCable


@dataclass
class HubTorque:
    """Torque on the hub about Z: a held command plus, optionally, the PD law of Sec. 6
    (``laws.pd_torque``: tau_c = K_p (psi_ref - psi) - K_d psi_dot, psi_dot_ref = 0)."""

    command: float = 0.0
    pd: bool = False
    kp: float = 0.0
    kd: float = 0.0
    yaw_ref: float = 0.0

    def __call__(self, psi: float, psi_dot: float) -> tuple[float, float, float]:
        """(tau, d tau / d psi, d tau / d psi_dot)."""
        if not self.pd:
            return self.command, 0.0, 0.0
        return (pd_torque(float(psi), float(psi_dot), float(self.kp), float(self.kd),
                          float(self.yaw_ref), float(self.command)), -self.kp, -self.kd)


class SpacecraftModel:
    """Chain + mechanisms + inputs; the ``problem`` the Newmark solver advances."""

    def __init__(self, cfg: Config):
        self.cfg = cfg
        self.chain = chain = Chain(cfg)
        n_j = cfg.n_panels
        self.M = chain.M
        self.n = chain.n
        self.n_constraints = chain.n_constraints
        joints = range(1, n_j + 1)
        k = [cfg.joint(i, 'spring_stiffness') for i in joints]
        th0 = [cfg.joint(i, 'spring_preload_angle') for i in joints]
        self.springs = SpringsAndCable(np.array(k), np.array(th0), cfg['ccl.stiffness'])
        self.latches = Latches([cfg.joint(i, 'latch_angle') for i in joints],
                               cfg['latch.stiffness'], cfg['latch.exponent'],
                               cfg['latch.damping'], cfg['latch.depth'], cfg['latch.gap'])
        self.hub_torque = HubTorque(pd=cfg['control.mode'] == 'pd', kp=cfg['control.kp'],
                                    kd=cfg['control.kd'], yaw_ref=cfg['control.yaw_ref'])
        self.beams = [(b.slice, b.beam) for b in chain.bodies if b.beam is not None]
        self.contacts = self._clearance_elements()
        self.theta_ref = np.zeros(n_j)
        self.yaw_ref = cfg['hub.yaw']

    def _clearance_elements(self) -> list:
        joints = [k for k in range(1, self.cfg.n_panels + 1)
                  if self.cfg.joint(k, 'model') == 'clearance']
        if not joints:
            return []
        from spacecraft_sim.model.clearance_joint import ClearanceJoint
        return [ClearanceJoint.from_config(self.cfg, k, self.chain) for k in joints]

    # --- kinematics -------------------------------------------------------------------------
    def angles(self, q: np.ndarray) -> np.ndarray:
        return self.chain.joint_angles.angles(q, self.theta_ref)

    def yaw(self, q: np.ndarray) -> float:
        return self.chain.yaw(q, self.yaw_ref)

    # --- generalized forces -----------------------------------------------------------------
    def joint_torques(self, theta, theta_dot):
        """Net torque per joint and its derivatives: springs + cable loop + latches."""
        t_l, dl, dlv = self.latches.torque(theta, theta_dot)
        return (self.springs.torque(theta) + t_l, self.springs.slope + np.diag(dl), np.diag(dlv))

    def forces(self, t: float, q: np.ndarray, v: np.ndarray):
        """Q(q, v), dQ/dq, dQ/dv."""
        amap = self.chain.joint_angles
        theta = amap.angles(q, self.theta_ref)
        G = amap.jacobian(q)
        tau, dtau, dtau_v = self.joint_torques(theta, G @ v)
        Q = G.T @ tau
        Kq = G.T @ dtau @ G + amap.weighted_hessian(q, tau)
        Cv = G.T @ dtau_v @ G
        # hub torque through the hub direction d_h = r_j - r_i
        Dh = self.chain.D_hub
        g = direction_gradient(Dh, q)
        tau_h, dpsi, dpsidot = self.hub_torque(self.yaw(q) if self.hub_torque.pd else 0.0, g @ v)
        if tau_h or dpsi or dpsidot:
            Q += tau_h * g
            Kq += dpsi * np.outer(g, g) + tau_h * direction_hessian(Dh, q)
            Cv += dpsidot * np.outer(g, g)
        for sl, beam in self.beams:
            Q[sl] -= beam.elastic_force(q[sl])
            Kq[sl, sl] -= beam.stiffness(q[sl])
            if beam.damping:
                d_q, d_v = beam.damping_jacobians(q[sl], v[sl])
                Q[sl] -= beam.damping_force(q[sl], v[sl])
                Kq[sl, sl] -= d_q
                Cv[sl, sl] -= d_v
        for c in self.contacts:
            c.add_forces(q, v, Q, Kq, Cv)
        return Q, Kq, Cv

    def constraints(self, q):
        return self.chain.constraints(q)

    def constraint_hessian(self, q, lam):
        return self.chain.constraint_hessian(lam)

    # --- between steps ------------------------------------------------------------------------
    def accept(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Advance the frozen state after an accepted step; returns newly engaged latches."""
        self.theta_ref = self.angles(q)
        self.yaw_ref = self.yaw(q)
        for c in self.contacts:
            c.accept(q, v)
        return self.latches.engage(self.theta_ref)

    # --- outputs --------------------------------------------------------------------------------
    def energy(self, q, v) -> float:
        """Kinetic + spring + cable + latch-stop + strain (+ contact) energy."""
        theta = self.angles(q)
        e = 0.5 * v @ self.M @ v + self.springs.potential(theta) + self.latches.potential(theta)
        e += sum(beam.strain_energy(q[sl]) for sl, beam in self.beams)
        e += sum(c.potential(q) for c in self.contacts)
        return float(e)

    def hub_loads(self, q, v, lam) -> tuple[np.ndarray, float]:
        """Force and torque (about the hub centre) the arrays exert on the hub.

        The arrays act on the hub coordinates through joint 1: its reaction -Phi_q^T lambda
        (ideal) or contact force (clearance) and its joint torque. Rigid virtual motions of
        the hub turn that generalized force [Q_i, Q_j] into F = Q_i + Q_j and
        T = perp(r_j - r_i) . Q_j."""
        amap = self.chain.joint_angles
        theta = amap.angles(q, self.theta_ref)
        G = amap.jacobian(q)
        tau, _, _ = self.joint_torques(theta, G @ v)
        Qh = G[0, :4] * tau[0]
        _, Phi_q = self.chain.constraints(q)
        n_rig = len(self.chain.rig_l2)
        Qh -= Phi_q[n_rig:, :4].T @ lam[n_rig:]
        for c in self.contacts:
            Qh += c.hub_generalized_force(q, v)
        d = q[2:4] - q[0:2]
        return Qh[0:2] + Qh[2:4], float(-d[1] * Qh[2] + d[0] * Qh[3])
