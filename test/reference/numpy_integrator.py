"""A reference implementation of the package's integrator in vectorised numpy, for tests.

The same method as :mod:`spacecraft_sim.solver.compiled.loop` (paper Sec. 5, Eq. 44 and
Fig. 6: Newmark-beta, beta = 1/4, gamma = 1/2, Newton on the increment dq and
mu = beta h^2 lambda, predictor a_(n-1) + a_n - a_(n-2); fixed steps <= dt landing on each
target, halved on a Newton failure; or the local-error control of
:mod:`spacecraft_sim.solver.step_control`), written independently of it on the model's
vectorised forces and constraints
(``SpacecraftModel.forces``, ``constraints``, ``constraint_hessian``, ``accept``) with dense
``numpy.linalg.solve``. Full Newton only (no Jacobian reuse).

:class:`ReferenceIntegrator` implements the :class:`spacecraft_sim.solver.base.Integrator`
contract, so it can be given to ``Simulation(cfg, integrator=...)``; use
:func:`reference_simulation`.
"""
from __future__ import annotations

import math

import numpy as np

from spacecraft_sim.simulation import Simulation
from spacecraft_sim.model.spacecraft import SpacecraftModel
from spacecraft_sim.solver.base import MAX_HALVINGS, Integrator, Options, Status
from spacecraft_sim.solver.step_control import ERR_FLOOR, GROW, K_I, K_P, SAFETY, SHRINK


def velocity_violation(chain, q: np.ndarray, v: np.ndarray) -> float:
    """max |Phi_q v| in m/s: rigid-length rows |d|^2 - l^2 divided by 2 l, joint rows as is."""
    phi, Phi_q = chain.constraints(q)
    if not len(phi):
        return 0.0
    w = Phi_q @ v
    n_r = len(chain.rig_l2)
    w[:n_r] /= 2.0 * np.sqrt(chain.rig_l2)
    return float(np.max(np.abs(w)))


class _Failed(Exception):
    def __init__(self, status: Status, joint=None, value=None):
        super().__init__(status)
        self.status, self.joint, self.value = status, joint, value


class ErrorControlledStepper:
    """Local-error step control (step_control.py): the error estimate of Zienkiewicz & Xie
    on the clearance eccentricities and the PI controller (Hairer & Wanner II, IV.2)."""

    def __init__(self, model, h_max: float, tol: float, h_min: float):
        self.h_max, self.tol, self.h_min = float(h_max), float(tol), float(min(h_min, h_max))
        self.h_next = self.h_max
        self.n_rejected = 0
        self.h_smallest = self.h_max
        rows = []
        for c in model.contacts:
            S = np.zeros((2, model.n))
            S[:, c.idx] = c.S_rel
            rows.append(S)
        self.S = np.vstack(rows) if rows else np.zeros((0, model.n))
        self.h_prev = 0.0                   # the last accepted step (0: no history yet)
        self.e_prev = self.tol              # its error estimate (the PI controller's memory)

    def error(self, a_prev, a0, a1, h: float) -> float:
        if self.h_prev > 0.0:
            da, scale = a1 - a_prev, h ** 3 / (6.0 * (h + self.h_prev))
        else:
            da, scale = a1 - a0, h * h / 12.0
        e = (self.S @ da).reshape(-1, 2) * scale
        return float(np.max(np.hypot(e[:, 0], e[:, 1]))) if len(e) else 0.0

    def pi_factor(self, err: float) -> float:
        e = max(err, ERR_FLOOR * self.tol)
        ratio = SAFETY * (self.tol / e) ** K_I * (self.e_prev / e) ** K_P
        self.e_prev = e
        return min(GROW, max(SHRINK, ratio))

    def step(self, solver, h: float):
        """Try h, shrinking on a too large error estimate: (success, h taken)."""
        while True:
            snap = (solver.t, solver.q.copy(), solver.v.copy(), solver.a.copy(),
                    solver.lam.copy(), solver.a_pred.copy())
            if not solver.step(h):
                return False, h
            err = self.error(snap[5][0], snap[3], solver.a, h)
            ratio = SAFETY * (self.tol / err) ** (1.0 / 3.0) if err > 0.0 else GROW
            if err <= self.tol or h <= self.h_min * (1.0 + 1e-9):
                self._propose = min(self.h_max, max(self.h_min, h * self.pi_factor(err)))
                self.h_smallest = min(self.h_smallest, h)
                self.h_prev = h
                return True, h
            solver.t, solver.q, solver.v, solver.a, solver.lam, solver.a_pred = snap
            solver.counters[0] -= 1
            solver.counters[5] += 1
            self.n_rejected += 1
            h = max(self.h_min, h * max(SHRINK, min(ratio, 0.9)))

    def advance(self, solver, t_target: float) -> None:
        eps = 1e-6 * self.h_max
        while t_target - solver.t > eps:
            rem = t_target - solver.t
            h = min(self.h_next, self.h_max)
            truncated = rem < h * (1.0 + 1e-9) or rem < 2.0 * h
            if rem < h * (1.0 + 1e-9):
                h = rem
            elif rem < 2.0 * h:
                h = 0.5 * rem
            self._propose = None
            solver.accepted_step(h)
            if self._propose is not None:
                self.h_next = max(self._propose, self.h_next) if truncated else self._propose
        solver.t = t_target


class ReferenceIntegrator(Integrator):
    """Newmark-beta in numpy on the model's vectorised equations (module docstring)."""

    def __init__(self, model, options: Options):
        super().__init__(model, options)
        self._J = np.zeros((self.n + self.m, self.n + self.m))
        self._peak = np.zeros(len(self.latch_times))
        self.stepper = None
        if options.step_control == 'error':
            self.stepper = ErrorControlledStepper(model, options.dt, options.error_tolerance,
                                                  options.min_step)
        self._start(self.generalized_force())

    @property
    def peak_contact_force(self) -> np.ndarray:
        return self._peak.copy()

    def generalized_force(self) -> np.ndarray:
        return self.model.forces(self.t, self.q, self.v)[0]

    def step(self, h: float) -> bool:
        """One step of size h; on success the state moves to t + h (state untouched and
        False on failure)."""
        p, n, beta, gamma = self.model, self.n, self.options.beta, self.options.gamma
        t1 = self.t + h
        bh2 = beta * h * h
        base = h * self.v + h * h * (0.5 - beta) * self.a
        v_base = self.v + h * (1.0 - gamma) * self.a
        dq = base + bh2 * (self.a_pred[0] + self.a - self.a_pred[1])            # predictor
        mu = bh2 * self.lam
        J = self._J
        for it in range(1, self.options.max_iterations + 1):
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
                return self._fail(it)
            self.counters[2] += 1
            self.counters[4] += 1
            if not np.all(np.isfinite(dx)):
                return self._fail(it)
            dq = dq + dx[:n]
            mu = mu + dx[n:]
            if np.max(np.abs(dx[:n])) <= self.options.tolerance * (1.0 + np.max(np.abs(self.q))):
                a = (dq - base) / bh2
                self.a_pred = np.array([self.a, self.a_pred[0]])
                self.t, self.q, self.v, self.a = t1, self.q + dq, v_base + gamma * h * a, a
                self.lam = mu / bh2
                self.counters[0] += 1
                self.counters[1] += it
                return True
        return self._fail(self.options.max_iterations)

    def _fail(self, iterations: int) -> bool:
        self.counters[3] += 1
        self.counters[1] += iterations
        return False

    def accepted_step(self, h: float) -> None:
        """One step (halved on Newton failure, through the step control when there is one)
        and the between-step bookkeeping and checks; raises _Failed."""
        m, o = self.model, self.options
        theta_before = m.theta_ref.copy()
        for _ in range(MAX_HALVINGS + 1):
            if self.stepper is None:
                ok = self.step(h)
            else:
                ok, h = self.stepper.step(self, h)
            if ok:
                break
            h /= 2.0
        else:
            raise _Failed(Status.NEWTON_FAILED)
        if not np.all(np.isfinite(self.q)):
            raise _Failed(Status.NON_FINITE)
        vv = velocity_violation(m.chain, self.q, self.v)
        if vv > o.max_velocity_violation:
            raise _Failed(Status.VELOCITY_VIOLATION, None, vv)
        new = m.accept(self.t, self.q, self.v)
        for c in m.contacts:
            if c.penetration > o.max_penetration:
                raise _Failed(Status.PENETRATION, c.joint, c.penetration)
        for k in np.flatnonzero(new):
            th0, th1, thl = theta_before[k], m.theta_ref[k], m.latches.angle[k]
            frac = (thl - th0) / (th1 - th0) if th1 != th0 else 1.0
            self.latch_times[k] = self.t - h + h * min(max(frac, 0.0), 1.0)
        for c in m.contacts:
            self._peak[c.joint - 1] = max(self._peak[c.joint - 1], c.normal_force)
        self.smallest_step = min(self.smallest_step, h)

    def _advance(self, t_target: float):
        try:
            if self.stepper is not None:
                self.stepper.advance(self, t_target)
                self.smallest_step = self.stepper.h_smallest
                return Status.OK.value, None, None
            dt = self.options.dt
            remaining = t_target - self.t
            if remaining <= 1e-6 * dt:
                if remaining > 0.0:
                    self.t = t_target
                return Status.OK.value, None, None
            while remaining > 1e-6 * dt:
                n = max(1, math.ceil(remaining / dt - 1e-6))
                self.accepted_step(remaining / n)
                remaining = t_target - self.t
            self.t = t_target
        except _Failed as f:
            return f.status.value, f.joint, f.value
        return Status.OK.value, None, None


def reference_simulation(cfg) -> Simulation:
    """A Simulation of cfg whose integrator is the numpy reference."""
    model = SpacecraftModel(cfg)
    opts = Options.from_config(cfg, bool(model.contacts))
    return Simulation(cfg, integrator=ReferenceIntegrator(model, opts))
