"""Step-size control through clearance-joint impacts (issue 4).

Contact at K ~ 1e11 N/m^1.5 lasts a fraction of a millisecond, about one paper step
(2e-4 s), and the journal chatters in its 0.2 mm clearance; a fixed step resolves neither
the impacts nor the instants of contact onset.  Strategy: adaptive Newmark with a local
error estimate, measured where the stiffness is.

* Estimate (Zienkiewicz & Xie 1991): the Newmark displacement update with beta = 1/4 has
  the local truncation error  e = (beta - 1/6) h^2 (a_(n+1) - a_n) = h^3 a''' / 12.
  The trapezoidal rule (beta = 1/4, gamma = 1/2, pinned by the spec) does not damp the
  spurious alternating mode of the accelerations, a_(n+1) = -a_n + (smooth), which every
  impact excites and which leaves q and v untouched (they depend on a_n + a_(n+1) only).
  Measured on a_(n+1) - a_n, that mode made the error estimate stay near the tolerance
  after the first latch-stop impacts, and the step shrank to ~1e-6 s and below for good
  (the rigid_clearance run stalled at t = 10.59 s).  So the jerk is taken from the step
  means of a, which the mode does not enter:  a''' ~ 2 (a_(n+1) - a_(n-1)) / (h_n + h_(n-1)),
      e = h_n^3 (a_(n+1) - a_(n-1)) / (6 (h_n + h_(n-1)))
  (the first step, without history, uses h^2 (a_(n+1) - a_n) / 12).  It is measured on the
  eccentricity d = r_journal - r_bearing of every clearance joint (the contact's only
  geometric input): err = max_k |S_k e|_2.  Smooth phases (free flight in the clearance,
  light sustained contact) give tiny estimates and run at dt; impacts and onsets give
  large ones and the step shrinks.
* Control: accept if err <= tol (``solver.error_tolerance``, metres); otherwise restore the
  solver state and retry with h * clip(0.9 (tol/err)^(1/3), 0.2, 0.9).  After an accepted
  step the next one is proposed by the PI controller of Gustafsson (Hairer & Wanner II,
  Sec. IV.2, with k = 3 for an error of order h^3):
      h_(n+1) = h_n * clip(0.9 (tol/err_n)^(0.3/k) (err_(n-1)/err_n)^(0.4/k), 0.2, 2),
  never above ``dt`` nor below ``solver.min_step`` (a step at the minimum is accepted
  regardless); err_(n-1) starts at tol and err is floored at 1e-6 tol.  Through the
  journal's chatter (80 % of the post-latch time in oscillating contact) the plain rule
  (tol/err_n)^(1/k) over-reacts to every swing of the estimate: 36 % of the tries were
  rejected on flexible_clearance, 6 % with the PI term, and the run is ~15 % faster.
  Nothing of the model changes on a rejected try (``model.accept`` runs after acceptance
  only), so a retry is exact.
* A Newton failure still halves the step (``Simulation._step``); an output time is landed
  on exactly by shortening the last step (split in two if the remainder is below 2 h).

``solver.step_control``: 'auto' (error control when any joint is a clearance joint, the
fixed-dt stepping of ``Simulation.advance`` otherwise), 'error', or 'fixed'.
"""
from __future__ import annotations

import numpy as np

GROW, SHRINK, SAFETY = 2.0, 0.2, 0.9
K_I, K_P = 0.3 / 3.0, 0.4 / 3.0      # PI step control (see above)
ERR_FLOOR = 1e-6                    # err floored at ERR_FLOOR * tol in the PI factor


class ErrorControlledStepper:
    """Local-error step control; plugged into Simulation.advance/_step."""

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

    def error(self, a_prev: np.ndarray, a0: np.ndarray, a1: np.ndarray, h: float) -> float:
        """Local error estimate of the step a0 = a_n -> a1 = a_(n+1) of size h (see above);
        a_prev = a_(n-1), the solver's predictor history (used once h_prev > 0)."""
        if self.h_prev > 0.0:
            da, scale = a1 - a_prev, h ** 3 / (6.0 * (h + self.h_prev))
        else:
            da, scale = a1 - a0, h * h / 12.0
        e = (self.S @ da).reshape(-1, 2) * scale
        return float(np.max(np.hypot(e[:, 0], e[:, 1]))) if len(e) else 0.0

    def pi_factor(self, err: float) -> float:
        """Growth factor of the next step after an accepted one (PI control); updates
        the memory err_(n-1)."""
        e = max(err, ERR_FLOOR * self.tol)
        ratio = SAFETY * (self.tol / e) ** K_I * (self.e_prev / e) ** K_P
        self.e_prev = e
        return min(GROW, max(SHRINK, ratio))

    def step(self, solver, h: float):
        """Try h, shrinking on a too large error estimate; the result carries the h taken."""
        while True:
            # copies: the numba solver's single step updates its arrays in place
            snap = (solver.t, solver.q.copy(), solver.v.copy(), solver.a.copy(),
                    solver.lam.copy(), solver.a_pred.copy())
            result = solver.step(h)
            if not result.success:
                return result
            err = self.error(snap[5][0], snap[3], solver.a, h)
            ratio = SAFETY * (self.tol / err) ** (1.0 / 3.0) if err > 0.0 else GROW
            if err <= self.tol or h <= self.h_min * (1.0 + 1e-9):
                self._propose = min(self.h_max, max(self.h_min, h * self.pi_factor(err)))
                self.h_smallest = min(self.h_smallest, h)
                self.h_prev = h
                result.h = h
                return result
            solver.t, solver.q, solver.v, solver.a, solver.lam, solver.a_pred = snap
            solver.n_steps -= 1
            self.n_rejected += 1
            h = max(self.h_min, h * max(SHRINK, min(ratio, 0.9)))

    def advance(self, sim, t_target: float) -> None:
        """Step sim until t_target with controlled steps; lands on t_target exactly."""
        eps = 1e-6 * self.h_max
        while t_target - sim.t > eps:
            rem = t_target - sim.t
            h = min(self.h_next, self.h_max)
            truncated = rem < h * (1.0 + 1e-9) or rem < 2.0 * h
            if rem < h * (1.0 + 1e-9):
                h = rem
            elif rem < 2.0 * h:
                h = 0.5 * rem
            self._propose = None
            sim._step(h)
            if self._propose is not None:
                # a step shortened to land on t_target does not shrink the proposal
                self.h_next = max(self._propose, self.h_next) if truncated else self._propose
        sim.solver.t = t_target

    def stats(self) -> dict:
        return {'rejected_steps': self.n_rejected, 'smallest_step': self.h_smallest,
                'next_step': self.h_next}


def make_stepper(cfg, model):
    """The configured stepper, or None for the plain fixed-dt stepping."""
    mode = cfg['solver.step_control']
    if mode == 'fixed' or (mode == 'auto' and not model.contacts):
        return None
    return ErrorControlledStepper(model, cfg['dt'], cfg['solver.error_tolerance'],
                                  cfg['solver.min_step'])
