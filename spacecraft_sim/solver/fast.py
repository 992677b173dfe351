"""The compiled fast path (``solver.backend: numba``): a drop-in NewmarkBeta for Simulation.

:func:`make_solver` is what ``Simulation.reset`` calls. With ``solver.backend = numpy`` (or
when the fast path cannot serve the configuration) it returns the plain
:class:`newmark.NewmarkBeta`; otherwise a :class:`FastNewmark`, a NewmarkBeta subclass
(same state ``t, q, v, a, lam``, same counters, same ``consistent_acceleration``) whose
:meth:`FastNewmark.advance_simulation` runs the whole stepping loop of
``Simulation.advance`` in numba (``kernels.advance``) and writes back what the numpy loop
would have left behind (model.theta_ref, model.yaw_ref, latch engagement, latch times,
wall time).

The fast path serves ideal and clearance joints (``kernel_clearance.py``) with rigid or
flexible panels, springs, cable loop, latches, hub torque command and PD, fixed-dt and
error-controlled stepping (``solver.step_control``, ``stepping.py``). It does not (yet)
serve structural damping of the panels: that runs the numpy path, with a logged notice.
The clearance joints' onset state, impact counts and peak forces live in arrays during a
compiled call and are copied to and from the ``ClearanceJoint`` objects around it.

``solver.jacobian_reuse`` (steps; 0 = full Newton): see ``kernels.py``.

Numba compiles on first use and caches to disk (``cache=True``) in a directory keyed by
the kernel sources (``numba_cache.py``). Call :func:`warm_up` before real-time pacing
starts.
"""
from __future__ import annotations

import logging
import time

import numpy as np

from spacecraft_sim.solver.compiled.arrays import (band_ordering, build_arrays,  # noqa: F401
                                                   clearance_arrays, contacts_from_arrays,
                                                   contacts_to_arrays, matrix_pattern)
from spacecraft_sim.solver.newmark import NewmarkBeta

log = logging.getLogger(__name__)


def numba_available() -> bool:
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def fast_path_unsupported(cfg) -> str | None:
    """Why the numba path cannot run this configuration (None: it serves every one)."""
    return None


def make_solver(cfg, model):
    """The solver Simulation uses: NewmarkBeta (numpy) or FastNewmark (numba)."""
    backend = cfg.get('solver.backend', 'numpy')
    kw = dict(tol=cfg['solver.tolerance'], max_iter=cfg['solver.max_iterations'])
    if backend == 'numba':
        why = fast_path_unsupported(cfg)
        if why is None and not numba_available():
            why = 'numba is not installed'
        if why is None:
            return FastNewmark(model, reuse=cfg.get('solver.jacobian_reuse', 0), **kw)
        log.warning('solver.backend = numba: %s; running the numpy path', why)
    return NewmarkBeta(model, 0.0, model.chain.q0, np.zeros(model.n), **kw)


class FastNewmark(NewmarkBeta):
    """NewmarkBeta whose stepping runs in numba (see module docstring)."""

    def __init__(self, model, *, reuse: int = 0, ordering: str = 'rcm', tol: float = 1e-10,
                 max_iter: int = 25, beta: float = 0.25, gamma: float = 0.5):
        super().__init__(model, 0.0, model.chain.q0, np.zeros(model.n), beta=beta,
                         gamma=gamma, tol=tol, max_iter=max_iter)
        from spacecraft_sim.solver.compiled import loop as kernels
        self._k = kernels
        self.model = model
        self.reuse = int(reuse)
        pos, kl, ku = band_ordering(matrix_pattern(model, self.reuse == 0), ordering)
        self.P = build_arrays(model, pos, kl, ku, coupled=self.reuse == 0)
        self.W = kernels.make_work(self.n, self.m, len(self.P.ang_a), self.P.dir_idx.shape[0])
        N = self.n + self.m
        self._LU = np.zeros((N, N))
        self._piv = np.zeros(N, np.int64)
        self._meta = np.array([0.0, 0.0, 0.0, 0.0, 1.0])
        self._counters = np.zeros(5, np.int64)
        self._t = np.zeros(1)
        self._yaw = np.zeros(1)
        self.n_solves = 0

    # state exchange with the numpy objects --------------------------------------------
    def _arrays(self, peak=None):
        for name in ('q', 'v', 'a', 'lam', 'a_pred'):
            arr = getattr(self, name)
            if not (isinstance(arr, np.ndarray) and arr.dtype == float and arr.flags.c_contiguous):
                setattr(self, name, np.ascontiguousarray(arr, float))
        m = self.model
        m.theta_ref = np.ascontiguousarray(m.theta_ref, float)
        self._t[0] = self.t
        self._yaw[0] = m.yaw_ref
        self._engaged = m.latches.engaged.astype(bool)
        self._counters[0] = self.n_steps       # the Python step control uncounts rejections
        contacts_to_arrays(m, self.P.cl_state, self.P.cl_out, peak)

    def _sync_back(self, peak=None):
        m = self.model
        self.t = float(self._t[0])
        m.yaw_ref = float(self._yaw[0])
        m.latches.engaged[:] = self._engaged
        c = self._counters
        self.n_steps, self.n_iterations, self.n_factorizations, self.n_failed = (
            int(c[0]), int(c[1]), int(c[2]), int(c[3]))
        self.n_solves = int(c[4])
        contacts_from_arrays(m, self.P.cl_state, self.P.cl_out, peak)

    def generalized_force(self) -> np.ndarray:
        """Q(q, v) from the compiled assembly (NewmarkBeta.consistent_acceleration uses it:
        the numpy forces would also build every tangent, ~0.4 ms of each output sample)."""
        if not hasattr(self, 'P'):           # NewmarkBeta.__init__, before the arrays exist
            return super().generalized_force()
        self._arrays()
        m = self.model
        out = np.zeros(self.n)
        self._k.generalized_force(self.P, self.W, self.q, self.v, m.theta_ref, float(m.yaw_ref),
                                  self._engaged, float(m.hub_torque.command), self._LU, out)
        return out

    def step(self, h: float):
        """One step (the NewmarkBeta interface; Simulation's numpy loop may call it)."""
        from spacecraft_sim.solver.newmark import StepResult
        self._arrays()
        m = self.model
        it = self._k.newmark_step(self.P, self.W, float(h), self.beta, self.gamma, self.tol,
                                  self.max_iter, self.reuse, self._t, self.q, self.v, self.a,
                                  self.lam, self.a_pred, m.theta_ref, self._yaw, self._engaged,
                                  float(m.hub_torque.command), self._LU, self._piv,
                                  self._meta, self._counters)
        self._sync_back()
        if it > 0:
            return StepResult(True, 'converged', it)
        return StepResult(False, f'Newton did not converge (or singular / non-finite) at '
                          f't = {self.t + h:.6g} s (h = {h:.3g} s)', -it)

    def advance_simulation(self, sim, t_target: float) -> None:
        """Simulation.advance(t_target) in one compiled call (with sim.stepper's error
        control when it has one)."""
        from spacecraft_sim.simulation import SolverError, penetration_message, velocity_violation_message
        self._arrays(sim.peak_contact_force)
        m, P, k = self.model, self.P, self._k
        steps0 = self._counters[0]
        args = (self.beta, self.gamma, self.tol, self.max_iter, self.reuse, self._t, self.q,
                self.v, self.a, self.lam, self.a_pred, m.theta_ref, self._yaw, self._engaged,
                float(m.hub_torque.command), sim.latch_times, self._LU, self._piv, self._meta,
                self._counters)
        st = sim.stepper
        t0 = time.perf_counter()
        if st is None:
            status = k.advance(P, self.W, float(t_target), float(sim.cfg['dt']), *args)
        else:
            ctl = np.array([st.h_next, float(st.n_rejected), st.h_smallest, st.h_prev, st.e_prev])
            status = k.advance_controlled(P, self.W, float(t_target), st.h_max, st.tol,
                                          st.h_min, *args, ctl)
            st.h_next, st.n_rejected, st.h_smallest = float(ctl[0]), int(ctl[1]), float(ctl[2])
            st.h_prev = float(ctl[3])
            st.e_prev = float(ctl[4])
        wall = time.perf_counter() - t0
        self._sync_back(sim.peak_contact_force)
        n = int(self._counters[0] - steps0)
        sim.wall_time += wall
        if n:
            sim.last_step_wall = wall / n        # mean over this call's steps
        if status == 1:
            raise SolverError(f'solver failed at t = {self.t:.6f} s: Newton did not converge '
                              f'(after {k.MAX_HALVINGS} step halvings)', self.t)
        if status == 2:
            raise SolverError(f'solver failed at t = {self.t:.6f} s: non-finite state', self.t)
        if status == 3:
            c = m.contacts[int(self.W.cJ[0, 0])]
            raise SolverError(penetration_message(self.t, c.joint, c.penetration,
                                                  sim.cfg['solver.max_penetration']), self.t)
        if status == 4:
            raise SolverError(velocity_violation_message(
                self.t, float(self.W.cJ[0, 1]), sim.cfg['solver.max_velocity_violation']), self.t)


def warm_up() -> float:
    """Compile (or load from the cache) every kernel on tiny problems; returns seconds.
    Call before real-time pacing starts."""
    from spacecraft_sim.config.loader import load_config
    from spacecraft_sim.simulation import Simulation
    t0 = time.perf_counter()
    if not numba_available():
        return 0.0
    for over in ({'panels.model': 'rigid'}, {'panels.model': 'flexible', 'panels.elements': 1,
                                               'control.mode': 'pd'},
                 {'panels.model': 'rigid', 'joint_1.model': 'clearance'}):
        for reuse in (0, 5):
            cfg = load_config(None, {**over, 'solver.backend': 'numba',
                                     'solver.jacobian_reuse': reuse})
            sim = Simulation(cfg)
            sim.advance(3 * cfg['dt'])
            if isinstance(sim.solver, FastNewmark):
                sim.solver.step(cfg['dt'])
    return time.perf_counter() - t0
