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

from spacecraft_sim.solver.newmark import NewmarkBeta

log = logging.getLogger(__name__)


def numba_available() -> bool:
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def fast_path_unsupported(cfg) -> str | None:
    """Why the numba path cannot run this configuration (None: it can)."""
    if cfg['panels.model'] == 'flexible' and cfg['panels.damping'] != 0.0:
        return 'structural damping of flexible panels is not in the numba path yet'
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


# --- the model as flat arrays -----------------------------------------------------------
def _csr(A: np.ndarray):
    A = np.asarray(A, float)
    ptr, idx, val = [0], [], []
    for row in A:
        nz = np.flatnonzero(row)
        idx += list(nz)
        val += list(row[nz])
        ptr.append(len(idx))
    return (np.array(ptr, np.int64), np.array(idx, np.int64), np.array(val, float))


def _directions(D: np.ndarray) -> np.ndarray:
    n_dir = D.shape[0] // 2
    out = -np.ones((n_dir, 4), np.int64)
    for m in range(n_dir):
        for c in range(2):
            row = D[2 * m + c]
            plus, minus = np.flatnonzero(row == 1.0), np.flatnonzero(row == -1.0)
            if len(plus) != 1 or len(minus) > 1 or np.count_nonzero(row) != len(plus) + len(minus):
                raise ValueError('direction rows must be q[+] or q[+] - q[-]')
            out[m, c] = plus[0]
            if len(minus):
                out[m, 2 + c] = minus[0]
    return out


def _port_indices(port) -> list:
    """(+x, +y, -x, -y) coordinate indices of a port's direction, -1 where absent."""
    minus = [-1, -1] if port.dir_minus is None else [int(i) for i in port.dir_minus]
    return [int(i) for i in port.dir_plus] + minus


def clearance_arrays(model):
    """(cl_pos, cl_dir, cl_par, cl_state, cl_out) of kernel_clearance.py."""
    cs = model.contacts
    pos = np.zeros((len(cs), 4), np.int64)
    dirs = np.zeros((len(cs), 8), np.int64)
    par = np.zeros((len(cs), 8))
    for c, joint in enumerate(cs):
        b, j = joint.ports
        pos[c] = [int(i) for i in b.pos] + [int(i) for i in j.pos]
        dirs[c] = _port_indices(b) + _port_indices(j)
        p = joint.params
        par[c] = (p.R_j, p.R_b, p.K, p.C_e, p.c_f, p.v_0, p.v_1, p.delta_dot_minus_floor)
    return pos, dirs, par, np.zeros((len(cs), 4)), np.zeros((len(cs), 4))


def contacts_to_arrays(model, state, out, peak=None) -> None:
    """Copy the ClearanceJoint objects' onset state and outputs into the kernel arrays."""
    for c, joint in enumerate(model.contacts):
        s = joint.state
        ddm = s.delta_dot_minus
        state[c] = (1.0 if s.in_contact else 0.0, np.nan if ddm is None else ddm,
                    s.prev_delta, s.prev_delta_dot)
        out[c, :3] = (joint.normal_force, joint.penetration, joint.n_impacts)
        if peak is not None:
            out[c, 3] = peak[joint.joint - 1]


def contacts_from_arrays(model, state, out, peak=None) -> None:
    """The inverse of :func:`contacts_to_arrays` after a compiled call."""
    for c, joint in enumerate(model.contacts):
        s = joint.state
        s.in_contact = bool(state[c, 0])
        s.delta_dot_minus = float(state[c, 1]) if s.in_contact else None
        s.prev_delta, s.prev_delta_dot = float(state[c, 2]), float(state[c, 3])
        joint.normal_force, joint.penetration = float(out[c, 0]), float(out[c, 1])
        joint.n_impacts = int(out[c, 2])
        if peak is not None:
            peak[joint.joint - 1] = out[c, 3]


def build_arrays(model, pos=None, kl=None, ku=None, pd_override=None, coupled=True):
    """kernels.FastArrays of a SpacecraftModel."""
    from spacecraft_sim.solver.compiled.loop import FastArrays
    chain = model.chain
    n, m = model.n, model.n_constraints
    N = n + m
    Kb = np.zeros((n, n))
    starts, beams = [], []
    for b in chain.bodies:
        if b.beam is not None:
            Kb[b.slice, b.slice] = b.beam.K_bending
            starts.append(b.start)
            beams.append(b.beam)
    if beams:
        b0 = beams[0]
        if any((b.n_el, b.EA) != (b0.n_el, b0.EA) for b in beams):
            raise ValueError('the fast path assumes identical panels')
        n_el, gw, gdS, EA = b0.n_el, b0.gauss.w.copy(), b0.gauss.dS.copy(), b0.EA
    else:
        n_el, gw, gdS, EA = 0, np.zeros(1), np.zeros((1, 4)), 0.0
    amap = chain.joint_angles
    sp, lt, hub = model.springs, model.latches, model.hub_torque
    pd = hub.pd if pd_override is None else pd_override
    if pos is None:
        pos = np.arange(N, dtype=np.int64)
        kl = ku = N - 1
    return FastArrays(
        n=n, m=m,
        M_ptr=_csr(chain.M)[0], M_idx=_csr(chain.M)[1], M_val=_csr(chain.M)[2],
        Kb_ptr=_csr(Kb)[0], Kb_idx=_csr(Kb)[1], Kb_val=_csr(Kb)[2],
        B_ptr=_csr(chain.B)[0], B_idx=_csr(chain.B)[1], B_val=_csr(chain.B)[2],
        rig_i=np.ascontiguousarray(chain.rig_i, np.int64).reshape(-1, 2),
        rig_j=np.ascontiguousarray(chain.rig_j, np.int64).reshape(-1, 2),
        rig_l2=np.asarray(chain.rig_l2, float),
        dir_idx=_directions(amap.D),
        ang_a=np.asarray(amap.a, np.int64), ang_b=np.asarray(amap.b, np.int64),
        ang_sign=np.asarray(amap.sign, float), ang_off=np.asarray(amap.offset, float),
        sp_k=np.asarray(sp.k, float), sp_th0=np.asarray(sp.theta0, float),
        C=np.ascontiguousarray(sp.C, float), k_ccl=float(sp.k_ccl),
        slope=np.ascontiguousarray(sp.slope, float),
        lat_angle=np.asarray(lt.angle, float),
        lat_par=np.array([lt.k, lt.e, lt.cmax, lt.d, lt.gap, lt.ramp_start, lt.ramp_end], float),
        hub_par=np.array([1.0 if pd else 0.0, hub.kp, hub.kd, hub.yaw_ref], float),
        beam_start=np.array(starts, np.int64), n_el=int(n_el), gw=gw,
        gdS=np.ascontiguousarray(gdS), EA=float(EA),
        pos=np.asarray(pos, np.int64), kl=int(kl), ku=int(ku), coupled=bool(coupled),
        **dict(zip(('cl_pos', 'cl_dir', 'cl_par', 'cl_state', 'cl_out'), clearance_arrays(model))),
        max_pen=float(model.cfg['solver.max_penetration']),
        max_vv=float(model.cfg['solver.max_velocity_violation']))


def matrix_pattern(model, coupling: bool = True) -> np.ndarray:
    """Structural pattern of the iteration matrix (natural order): the union of numerical
    patterns at perturbed states with every latch engaged, PD on and a hub command."""
    from spacecraft_sim.solver.compiled.loop import assemble, make_work
    P = build_arrays(model, pd_override=True, coupled=coupling)
    n, m = model.n, model.n_constraints
    W = make_work(n, m, len(P.ang_a), P.dir_idx.shape[0])
    rng = np.random.default_rng(0)
    pattern = np.zeros((n + m, n + m), bool)
    J = np.zeros((n + m, n + m))
    r = np.zeros(n + m)
    for _ in range(2):
        q = model.chain.q0 + 1e-3 * rng.standard_normal(n)
        v = rng.standard_normal(n)
        a = rng.standard_normal(n)
        mu = rng.standard_normal(m)
        theta_ref = model.chain.joint_angles.angles(q)
        # latch angles at the current angles so that the BISTOP is in its active band
        P2 = P._replace(lat_angle=theta_ref - 0.0015)
        assemble(P2, W, q, v, a, mu, 1e-8, 1e-4, theta_ref, 0.0, np.ones(len(theta_ref), bool),
                 1.0, r, J, True, coupling)
        pattern |= J != 0.0
    for joint in model.contacts:      # a clearance joint couples everything its ports touch
        b, j = joint.ports
        idx = [i for i in (list(b.pos) + list(j.pos) + _port_indices(b) + _port_indices(j))
               if i >= 0]
        pattern[np.ix_(idx, idx)] = True
    return pattern | pattern.T


def band_ordering(pattern: np.ndarray, ordering: str = 'rcm'):
    """(pos, kl, ku): position of each unknown in the ordered matrix and its band widths."""
    N = pattern.shape[0]
    if ordering == 'dense':
        return np.arange(N, dtype=np.int64), N - 1, N - 1
    if ordering == 'rcm':
        from scipy.sparse import csr_matrix
        from scipy.sparse.csgraph import reverse_cuthill_mckee
        perm = np.asarray(reverse_cuthill_mckee(csr_matrix(pattern.astype(np.int8)),
                                                symmetric_mode=True), np.int64)
    elif ordering == 'natural':
        perm = np.arange(N, dtype=np.int64)
    else:
        raise ValueError(ordering)
    pos = np.empty(N, np.int64)
    pos[perm] = np.arange(N)
    i, j = np.nonzero(pattern)
    d = pos[j] - pos[i]
    return pos, int(max(0, -d.min())), int(max(0, d.max()))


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
