"""Independent floating-frame modal reference for the ``flexible_ideal`` scenario.

A test helper: it imports nothing from ``spacecraft_sim``. The panels' numbers come from
``/work/shared/model-spec.md``; the hub, torsion springs, cable loop and latches from
``oracle_model.py`` (itself independent of the package).

Formulation (floating frame of reference, linear elastic deformation, e.g. Shabana,
*Dynamics of Multibody Systems*, ch. 5): each panel is an Euler-Bernoulli beam whose
transverse deflection in a frame attached to its root tangent is a sum of ``n`` cantilever
Ritz modes (Rayleigh-Ritz on the polynomial basis (s/L)^2 .. (s/L)^(n+1), which satisfies
w(0) = w'(0) = 0, diagonalised by the generalised eigenproblem of its mass and bending
stiffness matrices, see ``ritz_modes``):

    w(s) = sum_k phi_k(s) eta_k,   int phi_k phi_l ds = L delta_kl,
    elastic energy 0.5 sum_k k_k eta_k^2,   k_k = EI int phi_k''^2 ds.

Clamped-free eigenmodes would converge slowly: having w''(L) = 0 they represent the moment and
force panel 2 puts on panel 1's tip only in the limit, and the tip slope (part of theta2)
converges like 1/n. Axial deformation is neglected (the first axial mode is near 200 Hz).
Generalised coordinates ``q = (x, y, psi, theta1, theta2, eta_1 (n), eta_2 (n))``:

    hinge1 = (x, y) + r0 e(psi + pi/4)
    a1     = psi + theta1 - pi/2                      (panel 1 root tangent)
    r1(s)  = hinge1 + R(a1) (s, w1(s))
    hinge2 = r1(L)
    a2     = a1 + pi - theta2 + w1'(L)                (panel 2 root tangent)
    r2(s)  = hinge2 + R(a2) (s, w2(s))

so theta1 and theta2 are the spec's deployment angles (root / tip slope directions) and the
joint torques are generalised forces on them. The panels' kinetic energy
0.5 rho A int |r_dot|^2 ds is evaluated by Gauss-Legendre quadrature of the exact point
Jacobians, giving M(q) qdd = Q - rho A int J^T (Jdot qdot) ds (Lagrange's equations).
Latches engage for good at a terminal ``solve_ivp`` event theta_i = theta_Li, after which
the integration restarts with the latch torque on (as in ``oracle_minimal``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import eigh

from oracle_model import HUB0, I_HUB, KD, KP, M_HUB, PHI0, R0, TH_L, joint_torques

# panels (model-spec.md): L x w x h = 1.5 x 1.0 x 0.02 m, 200 kg/m^3, E = 280 MPa
L = 1.5
WIDTH, THICK = 1.0, 0.02
RHO = 200.0
E_MOD = 280e6
RHO_A = RHO * WIDTH * THICK                 # 4 kg/m
EI = E_MOD * WIDTH * THICK ** 3 / 12.0      # 186.67 N m^2


def ritz_modes(n, E=E_MOD, n_gauss=32):
    """Cantilever Ritz modes from the polynomial basis (s/L)^j, j = 2 .. n+1 (complete:
    the static deflections under a tip force and moment, s^2 and s^3, are in it from
    n = 2; the highest Ritz mode lies far above the beam's mode of that order but carries
    part of that static flexibility, so it is kept).

    Returns a function ``shapes(s) -> (phi, phi')`` (each (len(s), n)) and the modal
    stiffnesses ``k`` (n,): phi_k = sum_j V_jk (s/L)^j with V from the generalised
    eigenproblem EI int psi'' psi''^T V = rho A int psi psi^T V diag(omega^2), normalised to
    int phi_k^2 ds = L, so the modal mass is rho A L and k = rho A L omega^2."""
    xg, wg = np.polynomial.legendre.leggauss(n_gauss)
    s = 0.5 * L * (xg + 1.0)
    w = 0.5 * L * wg
    j = np.arange(2, n + 2)
    u = s[:, None] / L
    psi = u ** j
    d2 = j * (j - 1) / L ** 2 * u ** (j - 2)
    m = psi.T @ (w[:, None] * psi)
    k = E * WIDTH * THICK ** 3 / 12.0 * d2.T @ (w[:, None] * d2)
    lam, V = eigh(k, m)               # V^T m V = I
    V = V * math.sqrt(L)

    def shapes(x):
        ux = np.asarray(x, float)[:, None] / L
        return (ux ** j) @ V, (j / L * ux ** (j - 1)) @ V

    return shapes, lam * L


class ModalChain:
    """Hub plus two modal panels; ``rhs`` is the first-order form of the equations above.

    ``n_modes`` per panel, ``n_gauss`` quadrature points per panel, ``E`` Young's modulus."""

    def __init__(self, n_modes=6, n_gauss=32, E=E_MOD):
        self.n = n = int(n_modes)
        self.N = 5 + 2 * n
        shapes, self.k_modal = ritz_modes(n, E, n_gauss)
        self.omega = np.sqrt(self.k_modal / (RHO_A * L))
        xg, wg = np.polynomial.legendre.leggauss(n_gauss)
        self.s = 0.5 * L * (xg + 1.0)
        self.w = 0.5 * L * wg * RHO_A                  # mass weights
        self.phi, _ = shapes(self.s)
        pl, dpl = shapes(np.array([L]))
        self.phi_L, self.dphi_L = pl[0], dpl[0]
        # quadrature points plus the tip (weight 0: it only carries hinge 2's kinematics)
        self.s_t = np.append(self.s, L)
        self.phi_t = np.vstack([self.phi, self.phi_L])
        w_t = np.append(self.w, 0.0)
        self.w2 = np.repeat(np.concatenate([w_t, w_t]), 2)   # per (point, component) row
        self.e1 = slice(5, 5 + n)
        self.e2 = slice(5 + n, 5 + 2 * n)
        N = self.N
        c1 = np.zeros(N)
        c1[2] = c1[3] = 1.0
        c2 = c1.copy()
        c2[4] = -1.0
        c2[self.e1] = self.dphi_L
        self.c1, self.c2 = c1, c2

    def angles(self, q):
        a1 = q[2] + q[3] - 0.5 * math.pi
        return a1, a1 + math.pi - q[4] + float(self.dphi_L @ q[self.e1])

    def _panel(self, a, adot, c, cols, eta, etad, Jh, bh):
        """Jacobians (G+1, 2, N) and bias accelerations (G+1, 2) of the panel's quadrature
        points and (last row) its tip, for root tangent angle ``a`` and hinge (Jh, bh)."""
        ca, sa = math.cos(a), math.sin(a)
        phi, s = self.phi_t, self.s_t
        w = phi @ eta
        wd = phi @ etad
        # R p, R perp(p) with p = (s, w), perp(p) = (-w, s)
        Rp = np.empty((len(s), 2))
        Rp[:, 0] = ca * s - sa * w
        Rp[:, 1] = sa * s + ca * w
        J = np.empty((len(s), 2, self.N))
        J[:] = Jh
        J[:, 0, :] -= Rp[:, 1, None] * c
        J[:, 1, :] += Rp[:, 0, None] * c
        J[:, 0, cols] -= sa * phi
        J[:, 1, cols] += ca * phi
        b = bh - adot * adot * Rp
        b[:, 0] -= 2.0 * adot * wd * ca
        b[:, 1] -= 2.0 * adot * wd * sa
        return J, b

    def mass_and_bias(self, q, qd):
        N = self.N
        be = q[2] + PHI0
        Jh1 = np.zeros((2, N))
        Jh1[0, 0] = Jh1[1, 1] = 1.0
        Jh1[:, 2] = R0 * np.array([-math.sin(be), math.cos(be)])
        bh1 = -R0 * qd[2] ** 2 * np.array([math.cos(be), math.sin(be)])
        a1, a2 = self.angles(q)
        a1d, a2d = float(self.c1 @ qd), float(self.c2 @ qd)
        J1, b1 = self._panel(a1, a1d, self.c1, self.e1, q[self.e1], qd[self.e1], Jh1, bh1)
        J2, b2 = self._panel(a2, a2d, self.c2, self.e2, q[self.e2], qd[self.e2], J1[-1], b1[-1])
        J = np.concatenate([J1, J2]).reshape(-1, N)
        b = np.concatenate([b1, b2]).reshape(-1)
        Jw = J * self.w2[:, None]
        M = Jw.T @ J
        M[0, 0] += M_HUB
        M[1, 1] += M_HUB
        M[2, 2] += I_HUB
        return M, Jw.T @ b

    def rhs(self, t, state, latched=(False, False), control=False):
        N = self.N
        q, qd = state[:N], state[N:]
        M, h = self.mass_and_bias(q, qd)
        Q = np.zeros(N)
        Q[3], Q[4] = joint_torques(q, qd, latched)
        Q[self.e1] -= self.k_modal * q[self.e1]
        Q[self.e2] -= self.k_modal * q[self.e2]
        if control:
            Q[2] = KP * (0.0 - q[2]) + KD * (0.0 - qd[2])
        return np.concatenate([qd, np.linalg.solve(M, Q - h)])

    def energy(self, state):
        """Kinetic + elastic energy (the springs' and latches' potentials excluded)."""
        N = self.N
        q, qd = state[:N], state[N:]
        M, _ = self.mass_and_bias(q, qd)
        el = 0.5 * float(self.k_modal @ (q[self.e1] ** 2 + q[self.e2] ** 2))
        return 0.5 * float(qd @ M @ qd) + el

    def initial_state(self):
        s = np.zeros(2 * self.N)
        s[0], s[1] = HUB0
        return s


def simulate(t_end=24.0, n_modes=6, t_eval=None, rtol=1e-10, atol=1e-12, control=False,
             n_gauss=32, E=E_MOD, method='DOP853'):
    """Integrate the flexible spacecraft from the folded state at rest.

    Returns a dict: 't', 'x', 'y', 'yaw', 'theta1', 'theta2' (at ``t_eval``, or the solver's
    steps), 'state' (2N x len(t)), 'latch_times' (nan if a latch never engaged), 'nfev', and
    the ``ModalChain`` as 'chain'."""
    chain = ModalChain(n_modes, n_gauss, E)
    latched = [False, False]
    latch_times = [math.nan, math.nan]
    t0, s0 = 0.0, chain.initial_state()
    te = None if t_eval is None else np.asarray(t_eval, float)
    ts, ys, nfev = [], [], 0
    while True:
        events = []
        for i in range(2):
            if not latched[i]:
                ev = (lambda t, s, i=i: s[3 + i] - TH_L[i])
                ev.terminal, ev.direction = True, 1.0
                events.append((i, ev))
        lat = tuple(latched)
        sol = solve_ivp(lambda t, s: chain.rhs(t, s, lat, control), (t0, t_end), s0,
                        method=method, rtol=rtol, atol=atol,
                        events=[e for _, e in events] or None, dense_output=te is not None)
        if sol.status < 0:
            raise RuntimeError(sol.message)
        nfev += sol.nfev
        t1 = sol.t[-1]
        if te is None:
            sl = slice(1, None) if ts else slice(None)
            ts.append(sol.t[sl])
            ys.append(sol.y[:, sl])
        else:
            mask = (te > t0) & (te <= t1) if ts else (te >= t0) & (te <= t1)
            if mask.any():
                ts.append(te[mask])
                ys.append(sol.sol(te[mask]))
        if sol.status != 1 or t1 >= t_end:
            break
        for k, (i, _) in enumerate(events):
            if len(sol.t_events[k]):
                latched[i] = True
                latch_times[i] = float(sol.t_events[k][0])
        t0, s0 = t1, sol.y[:, -1].copy()
    t = np.concatenate(ts)
    y = np.concatenate(ys, axis=1)
    return {'t': t, 'x': y[0], 'y': y[1], 'yaw': y[2], 'theta1': y[3], 'theta2': y[4],
            'state': y, 'latch_times': tuple(latch_times), 'nfev': nfev, 'chain': chain}
