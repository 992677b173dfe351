"""Planar gradient-deficient ANCF Euler-Bernoulli beam (the flexible panels).

Model (paper Sec. 3.2, Eqs. 16-30; numbers in ``model-spec.md``):

* 2-node elements of length ``l = L / n_el``; each node carries 4 absolute
  coordinates ``(r_x, r_y, dr_x/dx, dr_y/dx)``.  A mesh shares nodes, so it has
  ``n = 4 (n_el + 1)`` coordinates ordered node by node (node 0 = root).
  Element ``e`` therefore owns the contiguous slice ``q[4e : 4e + 8]`` (Eq. 18).
* Position of a material point ``r(x) = S(x) q_e`` with the cubic Hermite shape
  functions ``S = [S1 I, S2 I, S3 I, S4 I]`` (Eqs. 16-17), ``x`` the reference
  arc length inside the element.
* Constant consistent mass matrix ``M = rho A int S^T S dx`` (Eq. 19).
* Strain energy ``U = 1/2 EA int eps^2 dx + 1/2 EI q^T (int S''^T S'' dx) q``
  with the Green-Lagrange axial strain ``eps = (r'.r' - 1) / 2`` (Eqs. 22, 25)
  and the simplified bending term of Eq. 30 (``|r''|^2`` in place of the exact
  curvature of Eqs. 23-29; identical for an inextensible centre line).
* Sign convention: ``elastic_force(q) = dU/dq`` so the equations of motion read
  ``M qdd + f(q) = Q_ext`` (the paper's ``Q_fe`` of Eq. 30 is ``-f``).
  ``stiffness(q) = df/dq`` is the analytic, symmetric tangent.
* Optional stiffness-proportional (Kelvin-Voigt) damping of coefficient
  ``damping`` [s]: ``f_d = damping * (EA int S'^T r' (r'.v') dx + K_b v)``, i.e.
  the axial strain *rate* times EA plus the bending term.  Linearised about any
  straight, unstretched state this is exactly ``damping * K_lin v`` with
  ``K_lin`` the tangent stiffness there, and, unlike a fixed matrix, it does not
  damp the rigid rotation of a straight panel during deployment.

Everything is vectorised over elements and Gauss points (5 Gauss points per
element: the axial integrands are polynomials of degree 8 in x, integrated
exactly).  No ROS imports.
"""
from __future__ import annotations

import numpy as np

N_GAUSS = 5
_I2 = np.eye(2)
# r x v = r^T J v (z component) for planar vectors.
_J = np.array([[0.0, 1.0], [-1.0, 0.0]])


def hermite_tables(xi, l):
    """Cubic Hermite shape functions of Eq. 17 and their x-derivatives.

    ``xi = x / l`` in [0, 1].  Returns ``(S, dS, ddS)``, each of shape
    ``(len(xi), 4)``: the scalar factors S1..S4 multiplying the 2x2 identity.
    """
    xi = np.asarray(xi, dtype=float)
    S = np.stack([1 - 3 * xi**2 + 2 * xi**3,
                  l * (xi - 2 * xi**2 + xi**3),
                  3 * xi**2 - 2 * xi**3,
                  l * (-xi**2 + xi**3)], axis=-1)
    dS = np.stack([(-6 * xi + 6 * xi**2) / l,
                   1 - 4 * xi + 3 * xi**2,
                   (6 * xi - 6 * xi**2) / l,
                   -2 * xi + 3 * xi**2], axis=-1)
    ddS = np.stack([(-6 + 12 * xi) / l**2,
                    (-4 + 6 * xi) / l,
                    (6 - 12 * xi) / l**2,
                    (-2 + 6 * xi) / l], axis=-1)
    return S, dS, ddS


class GaussTable:
    """Shape-function tables at the Gauss points of one element of length l.

    ``w`` holds the quadrature weights already scaled by ``l`` (so that
    ``sum_g w[g] h(x_g) = int_0^l h dx``); ``S, dS, ddS`` have shape (n_g, 4).
    """

    def __init__(self, l, n_gauss=N_GAUSS):
        xg, wg = np.polynomial.legendre.leggauss(n_gauss)
        self.xi = 0.5 * (xg + 1.0)
        self.w = 0.5 * wg * l
        self.S, self.dS, self.ddS = hermite_tables(self.xi, l)

    def scalar_matrix(self, A, B, factor=1.0):
        """4x4 matrix ``factor * int A_a B_b dx`` for tables A, B (n_g, 4)."""
        return factor * np.einsum('g,ga,gb->ab', self.w, A, B)


class AncfBeam:
    """Mesh of ``n_elements`` planar ANCF beam elements along a panel.

    Parameters: ``length`` L [m], ``n_elements``, ``rho_A`` [kg/m], ``EA`` [N],
    ``EI`` [N m^2], ``damping`` (stiffness-proportional coefficient [s]).
    Attributes: ``n`` coordinate count, ``M`` (n x n) constant mass matrix,
    ``K_bending`` the constant bending matrix ``EI int S''^T S'' dx``.
    """

    def __init__(self, length, n_elements, rho_A, EA, EI, damping=0.0):
        self.length = float(length)
        self.n_el = int(n_elements)
        self.rho_A, self.EA, self.EI = float(rho_A), float(EA), float(EI)
        self.damping = float(damping)
        self.l = self.length / self.n_el
        self.n_nodes = self.n_el + 1
        self.n = 4 * self.n_nodes
        # element e -> global dofs 4e..4e+7 (nodes share coordinates)
        self.dofs = 4 * np.arange(self.n_el)[:, None] + np.arange(8)[None, :]
        self.gauss = GaussTable(self.l)
        g = self.gauss
        self._m4 = g.scalar_matrix(g.S, g.S, self.rho_A)        # rho A int S_a S_b
        self._kb4 = g.scalar_matrix(g.ddS, g.ddS, self.EI)      # EI int S''_a S''_b
        self._s4 = self.rho_A * np.einsum('g,ga->a', g.w, g.S)  # rho A int S_a
        self.M = self.assemble_constant(np.kron(self._m4, _I2))
        self.K_bending = self.assemble_constant(np.kron(self._kb4, _I2))
        # angular-momentum operator: H = q^T M_J v, M_J = rho A int S^T J S
        self.M_J = self.assemble_constant(np.kron(self._m4, _J))

    # ------------------------------------------------------------ assembly
    def assemble_vector(self, fe):
        """Scatter element vectors (n_el, 8) into a mesh vector (n,)."""
        return np.bincount(self.dofs.ravel(), weights=fe.reshape(-1), minlength=self.n)

    def assemble_matrix(self, Ke):
        """Scatter element matrices (n_el, 8, 8) into a dense mesh matrix."""
        K = np.zeros((self.n, self.n))
        np.add.at(K, (self.dofs[:, :, None], self.dofs[:, None, :]), Ke)
        return K

    def assemble_constant(self, ke):
        """Assemble the same 8x8 element matrix ``ke`` on every element."""
        return self.assemble_matrix(np.broadcast_to(ke, (self.n_el, 8, 8)))

    # ------------------------------------------------------------ geometry
    def node_position_index(self, k):
        """Indices (2,) of node k's position (r_x, r_y); k = 0 root, -1 tip."""
        k = k % self.n_nodes
        return np.array([4 * k, 4 * k + 1])

    def node_slope_index(self, k):
        """Indices (2,) of node k's slope (dr_x/dx, dr_y/dx); k = 0 root, -1 tip."""
        k = k % self.n_nodes
        return np.array([4 * k + 2, 4 * k + 3])

    def initial_coordinates(self, root_xy, direction_unit):
        """Coordinates of the straight, unstretched beam from ``root_xy``
        along ``direction_unit`` (normalised here)."""
        d = np.asarray(direction_unit, float)
        d = d / np.linalg.norm(d)
        x = np.linspace(0.0, self.length, self.n_nodes)[:, None]
        nodes = np.hstack([np.asarray(root_xy, float) + x * d,
                           np.broadcast_to(d, (self.n_nodes, 2))])
        return nodes.ravel()

    def element_coordinates(self, q):
        """Element nodal vectors, shape (n_el, 4, 2): [r_i, r_i', r_j, r_j']."""
        return np.asarray(q)[self.dofs].reshape(self.n_el, 4, 2)

    def slopes_at_gauss(self, q):
        """r'(x_g) for every element and Gauss point, shape (n_el, n_g, 2)."""
        return np.einsum('ga,eak->egk', self.gauss.dS, self.element_coordinates(q))

    def positions(self, q, xi):
        """r at element-local points ``xi`` (array in [0,1]): (n_el, len(xi), 2)."""
        S, _, _ = hermite_tables(np.atleast_1d(xi), self.l)
        return np.einsum('ga,eak->egk', S, self.element_coordinates(q))

    def axial_strain(self, q):
        """Green-Lagrange strain eps = (r'.r' - 1)/2 at the Gauss points."""
        rp = self.slopes_at_gauss(q)
        return 0.5 * (np.einsum('egk,egk->eg', rp, rp) - 1.0)

    # ------------------------------------------------------------ energy/forces
    def strain_energy(self, q):
        """U = 1/2 EA int eps^2 dx + 1/2 q^T K_bending q."""
        eps = self.axial_strain(q)
        U_axial = 0.5 * self.EA * np.einsum('g,eg->', self.gauss.w, eps**2)
        return U_axial + 0.5 * q @ (self.K_bending @ q)

    def elastic_force(self, q):
        """Generalized internal force f = dU/dq (M qdd + f = Q_ext).

        Axial: EA int eps S'^T r' dx; bending: K_bending q (Eq. 30).
        """
        g = self.gauss
        rp = self.slopes_at_gauss(q)
        eps = 0.5 * (np.einsum('egk,egk->eg', rp, rp) - 1.0)
        fe = self.EA * np.einsum('g,eg,ga,egk->eak', g.w, eps, g.dS, rp)
        return self.assemble_vector(fe) + self.K_bending @ q

    def _axial_tangent(self, rp, s, coef):
        """Element matrices coef * int S'^T (s I + r' r'^T) S' dx (n_el,8,8)."""
        g = self.gauss
        n_el = rp.shape[0]
        iso = np.einsum('g,ga,gb,eg->eab', g.w, g.dS, g.dS, s)
        Ke = iso[:, :, None, :, None] * _I2[None, None, :, None, :]
        Ke = Ke + np.einsum('g,ga,gb,egi,egj->eaibj', g.w, g.dS, g.dS, rp, rp)
        return coef * Ke.reshape(n_el, 8, 8)

    def stiffness(self, q):
        """Analytic tangent stiffness df/dq (symmetric, n x n)."""
        rp = self.slopes_at_gauss(q)
        eps = 0.5 * (np.einsum('egk,egk->eg', rp, rp) - 1.0)
        return self.assemble_matrix(self._axial_tangent(rp, eps, self.EA)) + self.K_bending

    def linear_stiffness(self, direction_unit=(1.0, 0.0)):
        """Tangent stiffness of the straight, unstretched beam along a direction."""
        return self.stiffness(self.initial_coordinates((0.0, 0.0), direction_unit))

    # ------------------------------------------------------------ damping
    def damping_force(self, q, v):
        """Kelvin-Voigt damping force damping * (EA int S'^T r' (r'.v') dx + K_b v)."""
        if self.damping == 0.0:
            return np.zeros(self.n)
        g = self.gauss
        rp = self.slopes_at_gauss(q)
        vp = self.slopes_at_gauss(v)
        rate = np.einsum('egk,egk->eg', rp, vp)          # d eps / dt
        fe = self.EA * np.einsum('g,eg,ga,egk->eak', g.w, rate, g.dS, rp)
        return self.damping * (self.assemble_vector(fe) + self.K_bending @ v)

    def damping_jacobians(self, q, v):
        """(d f_d / dq, d f_d / dv) of ``damping_force`` (dense n x n each)."""
        if self.damping == 0.0:
            Z = np.zeros((self.n, self.n))
            return Z, Z.copy()
        rp = self.slopes_at_gauss(q)
        vp = self.slopes_at_gauss(v)
        rate = np.einsum('egk,egk->eg', rp, vp)
        g = self.gauss
        zero = np.zeros_like(rate)
        # d/dv: EA int S'^T r' r'^T S'
        C = self.assemble_matrix(self._axial_tangent(rp, zero, self.EA)) + self.K_bending
        # d/dq: EA int S'^T (rate I + r' v'^T) S'
        iso = np.einsum('g,ga,gb,eg->eab', g.w, g.dS, g.dS, rate)
        Kq = iso[:, :, None, :, None] * _I2[None, None, :, None, :]
        Kq = Kq + np.einsum('g,ga,gb,egi,egj->eaibj', g.w, g.dS, g.dS, rp, vp)
        Kq = self.assemble_matrix(self.EA * Kq.reshape(self.n_el, 8, 8))
        return self.damping * Kq, self.damping * C

    # ------------------------------------------------------------ loads, invariants
    def uniform_load(self, force_per_length):
        """Generalized force of a uniform dead line load b [N/m]: int S^T b dx."""
        b = np.asarray(force_per_length, float)
        fe = np.einsum('a,k->ak', self._s4 / self.rho_A, b)
        return self.assemble_vector(np.broadcast_to(fe, (self.n_el, 4, 2)))

    def kinetic_energy(self, v):
        return 0.5 * v @ (self.M @ v)

    def linear_momentum(self, v):
        """P = rho A int r_dot dx (2,)."""
        ve = self.element_coordinates(v)
        return np.einsum('a,eak->k', self._s4, ve)

    def angular_momentum(self, q, v):
        """H_z = rho A int r x r_dot dx about the world origin."""
        return q @ (self.M_J @ v)
