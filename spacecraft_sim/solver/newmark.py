"""Newmark-beta integration of index-3 constrained equations of motion (paper Sec. 5, Fig. 6).

    M a + Phi_q^T lambda = Q(t, q, v),   Phi(q) = 0

Per step, with q_(n+1) as the primary unknown (the paper's reduction of Eq. 43),

    a = (q - q_n - h v_n) / (beta h^2) - (1 / (2 beta) - 1) a_n
    v = v_n + h ((1 - gamma) a_n + gamma a)

and Newton's method solves the residual [beta h^2 (M a + Phi_q^T lambda - Q); Phi] = 0 for
(q, mu = beta h^2 lambda), with the iteration matrix

    [[M + beta h^2 (H_lambda - Q_q) - gamma h Q_v, Phi_q^T], [Phi_q, 0]].

beta = 1/4, gamma = 1/2 (trapezoidal rule: second order, no numerical damping).

Newton starts from the predictor a_(n+1) ~ a_(n-1) + a_n - a_(n-2), not a_n. The
trapezoidal rule leaves an alternating mode a_(n+1) = -a_n (+ smooth) in the accelerations
and multipliers undamped: it lives in the constraint-reaction directions, q and v see only
a_n + a_(n+1), and every impact kicks it. After minutes of clearance-joint chatter its
amplitude was 6e3 m/s^2 against a consistent acceleration of 4e-5 m/s^2 (rigid_clearance,
200 s, PD): the predictor a_n then missed by 2e-4 m (the whole clearance), full Newton
needed 13-23 iterations per step instead of 2-3, and the run slowed down as it went
(real-time factor 13 at 40 s, 1.2 at 340 s, offline). The predictor above continues the
mode exactly and extrapolates the smooth part linearly; at the first steps the missing
history is a_0. (stepping.py's error estimate reads a_(n-1) from the same history.)

Like scipy's ``integrate._ivp`` solvers, a step reports success and a message, leaves the state
untouched on failure, and counters are kept for free.

A ``problem`` provides: ``M`` (n, n), ``n_constraints``, ``forces(t, q, v) -> (Q, Q_q, Q_v)``,
``constraints(q) -> (Phi, Phi_q)`` and ``constraint_hessian(q, lam) -> d(Phi_q^T lam)/dq``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class StepResult:
    success: bool
    message: str
    iterations: int


class NewmarkBeta:
    """State (t, q, v, a, lam, and a_pred = [a_(n-1), a_(n-2)]) advanced one step at a time
    by :meth:`step`."""

    def __init__(self, problem, t0: float, q0: np.ndarray, v0: np.ndarray, *,
                 beta: float = 0.25, gamma: float = 0.5, tol: float = 1e-10,
                 max_iter: int = 25):
        self.problem = problem
        self.beta, self.gamma, self.tol, self.max_iter = beta, gamma, tol, max_iter
        self.t = float(t0)
        self.q = np.array(q0, float)
        self.v = np.array(v0, float)
        self.n, self.m = problem.M.shape[0], problem.n_constraints
        self.n_steps = self.n_iterations = self.n_factorizations = self.n_failed = 0
        self.a, self.lam = self.consistent_acceleration()
        self.a_pred = np.array([self.a, self.a])      # [a_(n-1), a_(n-2)]: the predictor's history
        self._J = np.zeros((self.n + self.m, self.n + self.m))     # iteration matrix buffer

    def consistent_acceleration(self) -> tuple[np.ndarray, np.ndarray]:
        """Solve [[M, Phi_q^T], [Phi_q, 0]] [a; lambda] = [Q; -(Phi_q v)_q v] at the current state."""
        p, n, h = self.problem, self.n, 1e-7
        Q = self.generalized_force()
        _, Phi_q = p.constraints(self.q)
        _, Phi_q_ahead = p.constraints(self.q + h * self.v)
        gamma_c = -((Phi_q_ahead - Phi_q) / h) @ self.v
        A = np.block([[p.M, Phi_q.T], [Phi_q, np.zeros((self.m, self.m))]])
        sol = np.linalg.solve(A, np.concatenate([Q, gamma_c]))
        return sol[:n], sol[n:]

    def generalized_force(self) -> np.ndarray:
        """Q(q, v) at the current state (the tangents are not needed here)."""
        return self.problem.forces(self.t, self.q, self.v)[0]

    def step(self, h: float) -> StepResult:
        """One step of size h; on success the state moves to t + h."""
        p, n, beta, gamma = self.problem, self.n, self.beta, self.gamma
        t1 = self.t + h
        bh2 = beta * h * h
        # Unknown: the increment dq = q_(n+1) - q_n (small), so that the acceleration
        # (dq - h v_n - h^2 (1/2 - beta) a_n) / (beta h^2) loses no digits to |q| ~ 1 m.
        base = h * self.v + h * h * (0.5 - beta) * self.a
        v_base = self.v + h * (1.0 - gamma) * self.a
        dq = base + bh2 * (self.a_pred[0] + self.a - self.a_pred[1])            # predictor
        mu = bh2 * self.lam
        J = self._J
        for it in range(1, self.max_iter + 1):
            q = self.q + dq
            a = (dq - base) / bh2
            v = v_base + gamma * h * a
            Q, Q_q, Q_v = p.forces(t1, q, v)
            Phi, Phi_q = p.constraints(q)
            r = np.concatenate([bh2 * (p.M @ a - Q) + Phi_q.T @ mu, Phi])
            J[:n, :n] = p.M + bh2 * (p.constraint_hessian(q, mu / bh2) - Q_q) - gamma * h * Q_v
            J[:n, n:] = Phi_q.T
            J[n:, :n] = Phi_q
            try:
                dx = np.linalg.solve(J, -r)
            except np.linalg.LinAlgError:
                return self._fail(it, f'singular iteration matrix at t = {t1:.6g} s')
            self.n_factorizations += 1
            if not np.all(np.isfinite(dx)):
                return self._fail(it, f'non-finite Newton update at t = {t1:.6g} s')
            dq = dq + dx[:n]
            mu = mu + dx[n:]
            if np.max(np.abs(dx[:n])) <= self.tol * (1.0 + np.max(np.abs(self.q))):
                a = (dq - base) / bh2
                self.a_pred = np.array([self.a, self.a_pred[0]])
                self.t, self.q, self.v, self.a = t1, self.q + dq, v_base + gamma * h * a, a
                self.lam = mu / bh2
                self.n_steps += 1
                self.n_iterations += it
                return StepResult(True, 'converged', it)
        return self._fail(self.max_iter, f'Newton did not converge in {self.max_iter} '
                          f'iterations at t = {t1:.6g} s (h = {h:.3g} s)')

    def _fail(self, iterations: int, message: str) -> StepResult:
        self.n_failed += 1
        self.n_iterations += iterations
        return StepResult(False, message, iterations)
