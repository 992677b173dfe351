"""The spacecraft model as the flat arrays of the compiled kernels (:class:`FastArrays`),
the clearance joints' onset state exchanged with their objects, and the fixed band ordering
of the iteration matrix (reverse Cuthill-McKee of its structural pattern).
"""
from __future__ import annotations

import numpy as np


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
    """(cl_pos, cl_dir, cl_par, cl_state, cl_out) of ``compiled/contact.py``."""
    cs = model.contacts
    pos = np.zeros((len(cs), 4), np.int64)
    dirs = np.zeros((len(cs), 8), np.int64)
    par = np.zeros((len(cs), 9))
    for c, joint in enumerate(cs):
        b, j = joint.ports
        pos[c] = [int(i) for i in b.pos] + [int(i) for i in j.pos]
        dirs[c] = _port_indices(b) + _port_indices(j)
        par[c] = joint.state.law_parameters(joint.params)
    return pos, dirs, par, np.zeros((len(cs), 4)), np.zeros((len(cs), 4))


def contacts_to_arrays(model, state, out, peak=None) -> None:
    """Copy the ClearanceJoint objects' onset state and outputs into the kernel arrays."""
    for c, joint in enumerate(model.contacts):
        state[c] = joint.state.st
        out[c, :3] = (joint.normal_force, joint.penetration, joint.n_impacts)
        if peak is not None:
            out[c, 3] = peak[joint.joint - 1]


def contacts_from_arrays(model, state, out, peak=None) -> None:
    """The inverse of :func:`contacts_to_arrays` after a compiled call."""
    for c, joint in enumerate(model.contacts):
        joint.state.st[:] = state[c]
        joint.normal_force, joint.penetration = float(out[c, 0]), float(out[c, 1])
        joint.n_impacts = int(out[c, 2])
        if peak is not None:
            peak[joint.joint - 1] = out[c, 3]


def build_arrays(model, pos=None, kl=None, ku=None, pd_override=None, coupled=True):
    """The :class:`~spacecraft_sim.solver.compiled.assemble.FastArrays` of a SpacecraftModel."""
    from spacecraft_sim.solver.compiled.assemble import FastArrays
    from spacecraft_sim.solver.compiled.statistics import statistics_arrays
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
        if any((b.n_el, b.EA, b.damping) != (b0.n_el, b0.EA, b0.damping) for b in beams):
            raise ValueError('the fast path assumes identical panels')
        n_el, gw, gdS, EA, damp = (b0.n_el, b0.gauss.w.copy(), b0.gauss.dS.copy(), b0.EA,
                                   b0.damping)
    else:
        n_el, gw, gdS, EA, damp = 0, np.zeros(1), np.zeros((1, 4)), 0.0, 0.0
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
        gdS=np.ascontiguousarray(gdS), EA=float(EA), damp=float(damp),
        pos=np.asarray(pos, np.int64), kl=int(kl), ku=int(ku), coupled=bool(coupled),
        **dict(zip(('cl_pos', 'cl_dir', 'cl_par', 'cl_state', 'cl_out'), clearance_arrays(model))),
        max_pen=float(model.cfg['solver.max_penetration']),
        max_vv=float(model.cfg['solver.max_velocity_violation']),
        cl_joint=np.array([joint.joint - 1 for joint in model.contacts], np.int64),
        **dict(zip(('st_cl', 'st_imp', 'st_lat'),
                   statistics_arrays(len(model.contacts), len(amap.a)))))


def matrix_pattern(model, coupling: bool = True) -> np.ndarray:
    """Structural pattern of the iteration matrix (natural order): the union of numerical
    patterns at perturbed states with every latch engaged, PD on and a hub command."""
    from spacecraft_sim.solver.compiled.assemble import assemble, make_work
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
