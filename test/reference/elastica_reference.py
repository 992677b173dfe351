"""Independent reference solutions for the ANCF beam tests (no project code).

* ``cantilever_elastica``: inextensible Euler elastica of a cantilever under a
  dead transverse tip load, solved as a boundary-value problem in the rotation
  angle theta(s):  EI theta'' = P cos(theta), theta(0) = 0, theta'(L) = 0,
  x' = cos(theta), y' = sin(theta)  (load P pointing -y, beam along +x).
* ``ChainPendulum``: a pinned flexible pendulum as a chain of lumped masses
  (absolute positions) joined by axial springs with the Green-Lagrange law
  U = 1/2 EA ds eps^2, eps = ((l/ds)^2 - 1)/2, and rotational bending springs
  EI/ds on the turning angle between consecutive segments.  Integrated with
  scipy's solve_ivp.  It discretises the same continuum (extensible rod, axial
  energy 1/2 EA int eps^2 dx) with a different method (finite differences,
  lumped masses, exact turning angles) from the ANCF element.
"""
import numpy as np
from scipy.integrate import solve_bvp, solve_ivp


def cantilever_elastica(P, EI, L, tol=1e-10):
    """Tip (x, y) of the inextensible cantilever elastica, root at the origin."""
    k = P / EI

    def rhs(s, y):
        th, dth, x, yy = y
        return np.vstack([dth, k * np.cos(th), np.cos(th), np.sin(th)])

    def bc(ya, yb):
        return np.array([ya[0], yb[1], ya[2], ya[3]])

    s = np.linspace(0.0, L, 201)
    # small-deflection guess: theta' = -k (L - s)
    guess = np.vstack([-k * (L * s - s**2 / 2), -k * (L - s), s, -k * (L * s**2 / 2 - s**3 / 6)])
    sol = solve_bvp(rhs, bc, s, guess, tol=tol, max_nodes=100000)
    assert sol.success, sol.message
    return sol.sol(L)[2], sol.sol(L)[3]


class ChainPendulum:
    """Lumped-mass chain pendulum pinned at the origin, initially along +x."""

    def __init__(self, L, rho_A, EA, EI, n_seg, g=9.81):
        self.n = n_seg
        self.ds = L / n_seg
        self.EA, self.EI, self.g = EA, EI, g
        m = np.full(n_seg, rho_A * self.ds)   # free nodes 1..n
        m[-1] *= 0.5
        self.m = m

    def forces(self, r):
        """Force on free nodes 1..n; r (n, 2) positions, root fixed at 0."""
        pts = np.vstack([np.zeros(2), r])
        seg = np.diff(pts, axis=0)                      # (n, 2)
        l2 = np.einsum('ij,ij->i', seg, seg)
        eps = 0.5 * (l2 / self.ds**2 - 1.0)
        # dU/dseg = EA ds eps * d eps/dseg = EA ds eps seg / ds^2
        dU_dseg = (self.EA * eps / self.ds)[:, None] * seg
        # bending: phi_i = angle(seg_i) - angle(seg_{i-1}) at interior nodes
        a, b = seg[:-1], seg[1:]
        phi = np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.einsum('ij,ij->i', a, b))
        kb = self.EI / self.ds
        perp = np.stack([-seg[:, 1], seg[:, 0]], axis=1) / l2[:, None]  # d angle / d seg
        dU_dseg[1:] += (kb * phi)[:, None] * perp[1:]
        dU_dseg[:-1] -= (kb * phi)[:, None] * perp[:-1]
        # seg_i = p_{i+1} - p_i: node force = -(dU/dseg_{i-1} - dU/dseg_i)
        F = -dU_dseg.copy()
        F[:-1] += dU_dseg[1:]
        F[:, 1] -= self.m * self.g
        return F

    def simulate(self, t_eval, rtol=1e-10, atol=1e-12, nodes=False):
        """Tip (x, y) history, or with ``nodes`` every node's: (n_t, n, 2)."""
        n = self.n
        r0 = np.stack([self.ds * np.arange(1, n + 1), np.zeros(n)], axis=1)

        def rhs(t, y):
            r = y[:2 * n].reshape(n, 2)
            a = self.forces(r) / self.m[:, None]
            return np.concatenate([y[2 * n:], a.ravel()])

        sol = solve_ivp(rhs, (t_eval[0], t_eval[-1]), np.concatenate([r0.ravel(), np.zeros(2 * n)]),
                        method='DOP853', t_eval=t_eval, rtol=rtol, atol=atol)
        assert sol.success, sol.message
        if nodes:
            return sol.y[:2 * n].T.reshape(len(t_eval), n, 2)
        return sol.y[2 * n - 2:2 * n].T                 # tip (x, y) history

    def elongation(self, node_history):
        """Stretch of the centre line, sum |segment| - L, per time: (n_t,)."""
        pts = np.concatenate([np.zeros((len(node_history), 1, 2)), node_history], axis=1)
        return np.linalg.norm(np.diff(pts, axis=1), axis=2).sum(axis=1) - self.n * self.ds
