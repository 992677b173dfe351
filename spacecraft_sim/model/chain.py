"""The spacecraft as a chain: hub, then panels 1..N, each joined to the previous body's tip.

This module owns the coordinate bookkeeping (which slice of q belongs to which body, where
each joint's nodes and directions are) and builds the constant pieces of the equations of
motion of Sec. 5,  M q_dd + Phi_q^T lambda = Q(q, q_d),  Phi(q) = 0:

* M: block diagonal, NCF bodies (Eq. 11, ``ncf.py``) and ANCF panels (``ancf.py``);
* Phi: rigidity of NCF bodies (quadratic) and ideal revolute joints (linear, 2 rows each);
* directions: one per body end, linear in q (``angles.py``), from which yaw and the
  deployment angles of model-spec follow.

Panels fold as an accordion (model-spec): panel k's axis points -Y for odd k, +Y for even k.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from spacecraft_sim.model import ncf
from spacecraft_sim.model.angles import AngleMap
from spacecraft_sim.model.laws import direction_angle, unwrap
from spacecraft_sim.config.loader import Config

from spacecraft_sim.model.ancf import AncfBeam


@dataclass
class Port:
    """A body end where a joint attaches: node position indices and its direction vector.

    The direction is d = q[dir_plus] - q[dir_minus] (NCF) or q[dir_plus] (ANCF slope)."""

    pos: np.ndarray
    dir_plus: np.ndarray
    dir_minus: np.ndarray | None


@dataclass
class Body:
    name: str
    start: int
    n: int
    mass_matrix: np.ndarray
    root: Port
    tip: Port
    q0: np.ndarray
    rigid_length: float | None = None     # NCF rigidity |tip - root| (points of root/tip ports)
    beam: object | None = None            # AncfBeam of a flexible panel
    translation: np.ndarray = field(default=None)   # (n, 2): coordinates of a unit translation

    @property
    def slice(self) -> slice:
        return slice(self.start, self.start + self.n)


def _rot(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def _ncf_body(name, start, m_local, p_i, p_j, length) -> Body:
    idx = np.arange(start, start + 4)
    port = Port(pos=idx[2:], dir_plus=idx[2:], dir_minus=idx[:2])
    root = Port(pos=idx[:2], dir_plus=idx[2:], dir_minus=idx[:2])
    return Body(name, start, 4, m_local, root, port, np.concatenate([p_i, p_j]), length,
                translation=np.tile(np.eye(2), (2, 1)))


class Chain:
    """Hub + N panels, assembled from a validated Config."""

    def __init__(self, cfg: Config):
        self.cfg = cfg
        n_panels = cfg.n_panels
        yaw0 = cfg['hub.yaw']
        rot0 = _rot(yaw0)
        centre = np.array([cfg['hub.x'], cfg['hub.y']])
        half = cfg['hub.size'] / 2.0
        hinge = centre + rot0 @ np.array([half, half])
        arm = np.hypot(half, half)
        self.hub_half_size = half
        hub = _ncf_body('hub', 0, ncf.centred_body_mass(cfg['hub.mass'], cfg['hub.inertia'], arm),
                        centre, hinge, arm)
        self.bodies: list[Body] = [hub]

        length, width, thick = cfg['panels.length'], cfg['panels.width'], cfg['panels.thickness']
        rho_a = cfg['panels.density'] * width * thick
        self.panel_mass = rho_a * length
        flexible = cfg['panels.model'] == 'flexible'
        start, root = 4, hinge
        for k in range(1, n_panels + 1):
            axis = rot0 @ np.array([0.0, -1.0 if k % 2 else 1.0])
            if flexible:
                body = self._ancf_panel(k, start, root, axis, rho_a, length)
            else:
                body = _ncf_body(f'panel_{k}', start, ncf.slender_rod_mass(self.panel_mass),
                                 root, root + length * axis, length)
            self.bodies.append(body)
            start += body.n
            root = root + length * axis
        self.n = start
        self.M = np.zeros((self.n, self.n))
        self.translation = np.zeros((self.n, 2))
        for b in self.bodies:
            self.M[b.slice, b.slice] = b.mass_matrix
            self.translation[b.slice] = b.translation
        self.q0 = np.concatenate([b.q0 for b in self.bodies])
        # M = Ms (x) I2 for every body here (no c2 moment), so int r x v dm = q^T (Ms (x) J) v.
        self.M_cross = np.kron(self.M[0::2, 0::2], np.array([[0.0, 1.0], [-1.0, 0.0]]))
        self.total_mass = float(self.translation[:, 0] @ self.M @ self.translation[:, 0])
        self._build_directions()
        self._build_rigidity()
        self.ideal_joints = [k for k in range(1, n_panels + 1) if cfg.joint(k, 'model') == 'ideal']
        self._build_joint_rows()

    def _ancf_panel(self, k, start, root, axis, rho_a, length) -> Body:
        cfg = self.cfg
        e = cfg['panels.youngs_modulus']
        area = cfg['panels.width'] * cfg['panels.thickness']
        inertia = cfg['panels.width'] * cfg['panels.thickness'] ** 3 / 12.0
        beam = AncfBeam(length, cfg['panels.elements'], rho_a, e * area, e * inertia,
                        damping=cfg['panels.damping'])
        off = start
        p_root, s_root = beam.node_position_index(0) + off, beam.node_slope_index(0) + off
        p_tip, s_tip = beam.node_position_index(-1) + off, beam.node_slope_index(-1) + off
        trans = np.zeros((beam.n, 2))
        trans[0::4, 0] = trans[1::4, 1] = 1.0
        return Body(f'panel_{k}', start, beam.n, beam.M, Port(p_root, s_root, None),
                    Port(p_tip, s_tip, None), beam.initial_coordinates(root, axis), None, beam,
                    translation=trans)

    # --- directions and angles ------------------------------------------------------------
    def _build_directions(self) -> None:
        """Direction 0: the hub; then root and tip directions of each panel."""
        ports = [self.bodies[0].tip]
        for b in self.bodies[1:]:
            ports += [b.root, b.tip]
        D = np.zeros((2 * len(ports), self.n))
        for m, p in enumerate(ports):
            D[2 * m:2 * m + 2][[0, 1], p.dir_plus] += 1.0
            if p.dir_minus is not None:
                D[2 * m:2 * m + 2][[0, 1], p.dir_minus] -= 1.0
        n_j = len(self.bodies) - 1
        a = np.array([1] + [2 * (k - 1) for k in range(2, n_j + 1)])        # tip of panel k-1
        b = np.array([0] + [2 * k - 1 for k in range(2, n_j + 1)])          # root of panel k

        sign = np.array([1.0] + [1.0 if k % 2 == 0 else -1.0 for k in range(2, n_j + 1)])
        offset = np.array([0.75 * np.pi] + [np.pi] * (n_j - 1))
        self.joint_angles = AngleMap(D, a, b, sign, offset)
        self.D_hub = D[0:2]

    def yaw(self, q: np.ndarray, reference: float | None = None) -> float:
        """psi = atan2(r_j - r_i) - pi/4 (hinge 1 sits at 45 degrees in the hub frame)."""
        d = self.D_hub @ q
        psi = direction_angle(float(d[0]), float(d[1])) - np.pi / 4
        if reference is not None:
            psi = unwrap(psi, float(reference))
        return float(psi)

    # --- constraints ----------------------------------------------------------------------
    def _build_rigidity(self) -> None:
        rows = [(b.root.pos, b.tip.pos, b.rigid_length) for b in self.bodies
                if b.rigid_length is not None]
        self.rig_i = np.array([r[0] for r in rows], int).reshape(-1, 2)
        self.rig_j = np.array([r[1] for r in rows], int).reshape(-1, 2)
        self.rig_l2 = np.array([r[2] ** 2 for r in rows])
        pattern = np.zeros((len(rows), self.n, self.n))
        for r, (i, j) in enumerate(zip(self.rig_i, self.rig_j)):
            pattern[r][i, i] = pattern[r][j, j] = 2.0
            pattern[r][i, j] = pattern[r][j, i] = -2.0
        self._rig_pattern = pattern.reshape(len(rows), -1)

    def _build_joint_rows(self) -> None:
        B = np.zeros((2 * len(self.ideal_joints), self.n))
        for r, k in enumerate(self.ideal_joints):
            tip, root = self.bodies[k - 1].tip.pos, self.bodies[k].root.pos
            B[2 * r:2 * r + 2][[0, 1], tip] += 1.0
            B[2 * r:2 * r + 2][[0, 1], root] -= 1.0
        self.B = B
        self.n_constraints = len(self.rig_l2) + B.shape[0]

    def constraints(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Phi (m,) and Phi_q (m, n): rigidity |r_j - r_i|^2 - l^2, then joints r_a - r_b."""
        d = q[self.rig_j] - q[self.rig_i]                     # (r, 2)
        phi_r = np.einsum('ri,ri->r', d, d) - self.rig_l2
        Jr = np.zeros((len(phi_r), self.n))
        rows = np.arange(len(phi_r))[:, None]
        Jr[rows, self.rig_j] = 2.0 * d
        Jr[rows, self.rig_i] = -2.0 * d
        return np.concatenate([phi_r, self.B @ q]), np.vstack([Jr, self.B])

    def constraint_hessian(self, lam: np.ndarray) -> np.ndarray:
        """d (Phi_q^T lambda) / dq = sum_r lambda_r P_r, P_r = 2 [[I, -I], [-I, I]] on row r's
        points (the joint rows are linear and add nothing)."""
        n_r = len(self.rig_l2)
        return (lam[:n_r] @ self._rig_pattern).reshape(self.n, self.n)

    # --- momentum and geometry ------------------------------------------------------------
    def linear_momentum(self, v: np.ndarray) -> np.ndarray:
        return self.translation.T @ (self.M @ v)

    def centre_of_mass(self, q: np.ndarray) -> np.ndarray:
        return self.translation.T @ (self.M @ q) / self.total_mass

    def angular_momentum(self, q: np.ndarray, v: np.ndarray) -> float:
        """About the system centre of mass: int (r - r_c) x v dm."""
        rc, p = self.centre_of_mass(q), self.linear_momentum(v)
        return float(q @ self.M_cross @ v - (rc[0] * p[1] - rc[1] * p[0]))

    def hub_outline(self, q: np.ndarray) -> np.ndarray:
        """The hub's four corners (Eq. 10 points at c = (+-1, 0), (0, +-1))."""
        qi = q[:4]
        corners = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)]
        return np.array([ncf.point_matrix(c1, c2) @ qi for c1, c2 in corners])

    def panel_lines(self, q: np.ndarray, points_per_element: int = 4) -> list[np.ndarray]:
        """Centre-line points of each panel (deformed for ANCF panels)."""
        lines = []
        for b in self.bodies[1:]:
            qb = q[b.slice]
            if b.beam is None:
                lines.append(qb.reshape(2, 2))
            else:
                xi = np.linspace(0.0, 1.0, points_per_element + 1)[:-1]
                inner = b.beam.positions(qb, xi).reshape(-1, 2)
                lines.append(np.vstack([inner, qb[-4:-2]]))
        return lines
