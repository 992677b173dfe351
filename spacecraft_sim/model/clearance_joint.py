"""Clearance revolute joint of the chain: the contact law (``contact.py``) on two ports.

Joint k joins body k-1 (the hub for k = 1) and panel k.  Bearing centre r_b = the tip port
of body k-1 (hub point j for joint 1), journal centre r_j = the root port of panel k
(model-spec, Joints).  A port carries node position indices ``pos`` and a direction vector
d = q[dir_plus] - q[dir_minus] (NCF: tip - root) or d = q[dir_plus] (ANCF node slope); both
are linear in q, d = D q, so the same code serves rigid and flexible panels.

Kinematics fed to the law:  r = q[pos], v = q_dot[pos] and the body's angular rate at the
port  omega = perp(d) . d_dot / |d|^2 = g(d) . D v  with g = d alpha / d d
(``laws.angle_gradient``).

Generalized forces (virtual work): the law's force F on the journal acts on the journal's
node positions, -F on the bearing's; the centre moments M_j, M_b act as torques on the two
direction vectors, i.e. D^T g M.  Stacked, Q_loc = W(q) f with f = (F_x, F_y, M_j, M_b).
Newton needs dQ/dq and dQ/dv: with z = (r_b, r_j, v_b, v_j, omega_b, omega_j) and the law's
Jacobian J = df/dz (4 x 10),

    dQ/dq = W J dz/dq + M_j D_j^T H_j D_j + M_b D_b^T H_b D_b,     dQ/dv = W J dz/dv,
    d omega/dq = (H(d) d_dot)^T D,   d omega/dv = g(d)^T D,

H = d^2 alpha / d d^2 (``laws.angle_hessian``).  All arrays are over the (at most 16)
coordinates the two ports touch.  Since F and -F act at one point, total linear and angular
momentum are conserved exactly by the pair (the net moment of (F, M_j, -F, M_b) about any
point is zero, and a torque T on a direction is the pure couple T for both NCF and ANCF).

The onset rate delta_dot_minus uses the 'interpolate' rule of ``contact.ContactState``
(the penetration rate linearly interpolated to the crossing delta = 0 between the last
accepted step and the trial step), which does not depend on where a step happens to land.
"""
from __future__ import annotations

import numpy as np

from spacecraft_sim.model.contact import (ClearanceParams, ContactState, contact_force,
                                          contact_jacobian)
from spacecraft_sim.model.laws import angle_gradient, angle_hessian, penetration

ONSET_RULE = 'interpolate'


def _hessian(d) -> np.ndarray:
    """d^2 alpha / d d^2 of one direction d (2,), from ``laws.angle_hessian``."""
    hxx, hxy = angle_hessian(float(d[0]), float(d[1]))
    return np.array([[hxx, hxy], [hxy, -hxx]])


class _PortMap:
    """Local index bookkeeping of one port: position selection and direction matrix."""

    def __init__(self, port, index_of: dict, n_loc: int):
        self.pos = np.asarray(port.pos, int)
        self.pos_loc = np.array([index_of[i] for i in self.pos])
        self.D = np.zeros((2, n_loc))                       # d = D q_loc
        self.D[[0, 1], [index_of[i] for i in port.dir_plus]] += 1.0
        if port.dir_minus is not None:
            self.D[[0, 1], [index_of[i] for i in port.dir_minus]] -= 1.0

    def kinematics(self, q_loc, v_loc):
        d, dd = self.D @ q_loc, self.D @ v_loc
        gx, gy = angle_gradient(float(d[0]), float(d[1]))
        return (q_loc[self.pos_loc], v_loc[self.pos_loc], d, dd, np.array([gx, gy]),
                gx * dd[0] + gy * dd[1])


class ClearanceJoint:
    """One clearance joint of the chain (see module docstring)."""

    def __init__(self, joint: int, bearing_port, journal_port, params: ClearanceParams):
        self.joint = int(joint)
        self.params = params
        self.ports = (bearing_port, journal_port)
        idx = []
        for p in (bearing_port, journal_port):
            for arr in (p.pos, p.dir_plus, p.dir_minus if p.dir_minus is not None else []):
                idx += [int(i) for i in arr if int(i) not in idx]
        self.idx = np.array(sorted(idx))
        index_of = {int(i): m for m, i in enumerate(self.idx)}
        n = len(self.idx)
        self.b = _PortMap(bearing_port, index_of, n)
        self.j = _PortMap(journal_port, index_of, n)
        self.S_rel = np.zeros((2, n))                       # r_j - r_b = S_rel q_loc
        self.S_rel[[0, 1], self.j.pos_loc] += 1.0
        self.S_rel[[0, 1], self.b.pos_loc] -= 1.0
        self.state = ContactState(params.delta_dot_minus_floor, ONSET_RULE)
        self.normal_force = 0.0          # at the last accepted step
        self.penetration = -params.c     # at the last accepted step (signed delta)
        self.n_impacts = 0               # accepted transitions out of contact -> into contact
        # hub coordinates (joint 1 only): the bearing is the hub
        self._hub_cols = None
        if self.joint == 1:
            self._hub_cols = np.array([m for m, i in enumerate(self.idx) if i < 4])

    @classmethod
    def from_config(cls, cfg, k: int, chain) -> 'ClearanceJoint':
        """Joint k (1-based) of ``chain`` from the ``joint_k.*`` keys (schema.py)."""
        c = cfg.joint(k, 'clearance')
        R_j = cfg.joint(k, 'journal_radius')
        params = ClearanceParams.from_materials(
            cfg.joint(k, 'journal_material'), cfg.joint(k, 'bearing_material'), R_j=R_j,
            clearance=c, K=cfg.joint(k, 'contact_stiffness'),
            C_e=cfg.joint(k, 'restitution'), c_f=cfg.joint(k, 'friction'),
            v_0=cfg.joint(k, 'v0'), v_1=cfg.joint(k, 'v1'))
        return cls(k, chain.bodies[k - 1].tip, chain.bodies[k].root, params)

    # --- kinematics --------------------------------------------------------------------
    def _kin(self, q, v):
        ql, vl = q[self.idx], v[self.idx]
        return self.b.kinematics(ql, vl), self.j.kinematics(ql, vl)

    def _force_map(self, gb, gj) -> np.ndarray:
        """W (n_loc, 4): Q_loc = W (F_x, F_y, M_j, M_b)."""
        W = np.empty((len(self.idx), 4))
        W[:, 0:2] = self.S_rel.T
        W[:, 2] = self.j.D.T @ gj
        W[:, 3] = self.b.D.T @ gb
        return W

    def eccentricity(self, q) -> np.ndarray:
        """d = r_j - r_b (2,)."""
        return self.S_rel @ q[self.idx]

    def _penetration(self, q) -> float:
        """delta = |d| - c (``laws.penetration``)."""
        e = self.eccentricity(q)
        return penetration(float(e[0]), float(e[1]), self.params.c)[1]

    def evaluate(self, q, v):
        """The law's ContactResult at (q, v) with the joint's current onset state."""
        (rb, vb, _, _, _, wb), (rj, vj, _, _, _, wj) = self._kin(q, v)
        return contact_force(rb, vb, wb, rj, vj, wj, self.params, self.state)

    # --- model interface ---------------------------------------------------------------
    def add_forces(self, q, v, Q, Kq, Cv) -> None:
        """Add the contact's generalized force and its Jacobians into Q, dQ/dq, dQ/dv."""
        if self._penetration(q) <= 0.0:                   # no contact: nothing at all
            return
        (rb, vb, db, ddb, gb, wb), (rj, vj, dj, ddj, gj, wj) = self._kin(q, v)
        cj = contact_jacobian(rb, vb, wb, rj, vj, wj, self.params, self.state)
        res, J = cj.result, cj.J
        if not res.in_contact:
            return
        f = np.array([res.F[0], res.F[1], res.M_j, res.M_b])
        W = self._force_map(gb, gj)
        ix = self.idx
        Q[ix] += W @ f
        n = len(ix)
        Zq = np.zeros((10, n))
        Zv = np.zeros((10, n))
        Zq[[0, 1], self.b.pos_loc] = 1.0
        Zq[[2, 3], self.j.pos_loc] = 1.0
        Zv[[4, 5], self.b.pos_loc] = 1.0
        Zv[[6, 7], self.j.pos_loc] = 1.0
        Hb, Hj = _hessian(db), _hessian(dj)
        Zq[8] = (Hb @ ddb) @ self.b.D
        Zq[9] = (Hj @ ddj) @ self.j.D
        Zv[8] = gb @ self.b.D
        Zv[9] = gj @ self.j.D
        WJ = W @ J
        dq = (WJ @ Zq + res.M_j * (self.j.D.T @ Hj @ self.j.D)
              + res.M_b * (self.b.D.T @ Hb @ self.b.D))
        Kq[np.ix_(ix, ix)] += dq
        Cv[np.ix_(ix, ix)] += WJ @ Zv

    def accept(self, q, v) -> None:
        """Freeze/clear the onset rate after an accepted step; record force and impacts."""
        res = self.evaluate(q, v)
        if self.state.accept(res.delta, res.delta_dot):
            self.n_impacts += 1
        self.normal_force = res.F_n
        self.penetration = res.delta

    def potential(self, q) -> float:
        """Elastic contact energy 2/5 K delta^2.5: the work of the law's elastic part
        K delta^1.5 (Eq. 39; the Lankarani-Nikravesh damping term dissipates)."""
        delta = self._penetration(q)
        return 0.4 * self.params.K * delta ** 2.5 if delta > 0.0 else 0.0

    def report(self, q, v):
        """(force on the journal (2,), friction moment on the journal, penetration >= 0)."""
        res = self.evaluate(q, v)
        return res.F.copy(), float(res.M_j), max(float(res.delta), 0.0)

    def hub_generalized_force(self, q, v) -> np.ndarray:
        """Generalized force on the hub's 4 coordinates (joint 1; zeros otherwise)."""
        out = np.zeros(4)
        if self._hub_cols is None:
            return out
        res = self.evaluate(q, v)
        if not res.in_contact:
            return out
        (_, _, _, _, gb, _), (_, _, _, _, gj, _) = self._kin(q, v)
        Ql = self._force_map(gb, gj) @ np.array([res.F[0], res.F[1], res.M_j, res.M_b])
        out[self.idx[self._hub_cols]] = Ql[self._hub_cols]
        return out
