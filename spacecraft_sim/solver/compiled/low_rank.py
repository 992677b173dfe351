"""The low-rank contact update of modified Newton (``solver.contact_update: low_rank``).

The iteration matrix of a Newmark step (``compiled/loop.py``) splits as

    J = J_s + E C E^T,

where J_s is the structure (mass, panels, springs and cable loop, hub control, constraints)
and C the tangent of the fast terms, -(beta h^2 dQ_f/dq + gamma h dQ_f/dv) with Q_f the
clearance contacts (paper Eqs. 31-43) and the engaged latches' stops (Eq. 5). C lives on the
few coordinates S those terms touch (the journal and bearing points and the port
directions of the clearance joints, the directions of the latched joints: 16 of 61 on
flexible_clearance); E = [e_p] selects their positions p in the band ordering.

J_s is factored (banded LU) and kept as modified Newton keeps a matrix; C is assembled
exactly at the current iterate and step size, and J^{-1} b follows from the Woodbury
identity in the form that needs no inverse of C (C may be singular: no contact):

    w = J_s^{-1} b,   (I + Z_S C) x_S = w_S,   x = w - Z (C x_S),

with Z = J_s^{-1} E (computed once per factorisation of J_s: s solves) and Z_S = E^T Z.
With exact factors of J_s this is J^{-1} b to round-off
(:func:`test/solver/test_low_rank.py` checks it against numpy.linalg.solve); with kept
factors it is the modified-Newton matrix whose fast part is always current, and the
convergence test is unchanged, so the accepted state solves the same equations to the same
tolerance.

Arrays of :class:`LowRank` (``Work.lr``): ``idx`` (s) the coordinates S, ``p`` (s) their
positions in the band ordering, ``Z`` (N, s), ``C`` (s, s), ``K`` (s, s) the factored
capacitance matrix I + Z_S C, ``kpiv`` (s), ``J`` (N, N) the scratch the fast tangent is
assembled into (only its S x S positions are used and cleared), ``xs`` (s), ``y`` (s).
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np

from spacecraft_sim.jit import jit
from spacecraft_sim.solver.compiled.banded import band_lu, band_solve, band_solve_many

LowRank = namedtuple('LowRank', ['idx', 'p', 'Z', 'C', 'K', 'kpiv', 'J', 'xs', 'y',
                                 'A', 'B', 'D', 'z0'])


def fast_coordinates(P) -> np.ndarray:
    """The coordinates S the fast terms touch (sorted): every clearance joint's positions
    and port directions, and the directions of every joint (its latch's stop)."""
    idx = set()
    for c in range(P.cl_pos.shape[0]):
        idx.update(int(i) for i in P.cl_pos[c])
        idx.update(int(i) for i in P.cl_dir[c] if i >= 0)
    for k in range(len(P.ang_a)):
        for mdir in (P.ang_a[k], P.ang_b[k]):
            idx.update(int(i) for i in P.dir_idx[mdir] if i >= 0)
    return np.array(sorted(idx), np.int64)


def make_low_rank(N: int, idx: np.ndarray, pos: np.ndarray, rescale: bool = False) -> LowRank:
    """The workspace for the coordinates idx of an N x N iteration matrix whose band
    ordering is pos (idx empty: no low-rank update); rescale: the structure components of
    :func:`rescaled_matrix` instead (``solver.contact_update: rescale``)."""
    s = len(idx)
    idx = np.asarray(idx, np.int64)
    nc = N if rescale else 0
    return LowRank(idx, np.ascontiguousarray(np.asarray(pos, np.int64)[idx]), np.zeros((N, s)),
                   np.zeros((s, s)), np.zeros((s, s)), np.zeros(s, np.int64),
                   np.zeros((N, N) if s else (0, 0)), np.zeros(s), np.zeros(s),
                   np.zeros((nc, nc)), np.zeros((nc, nc)), np.zeros((nc, nc)), np.zeros(nc))


@jit
def structure_columns(LU, kl, ku, piv, L):
    """Z = J_s^{-1} E from the banded factors of J_s."""
    Z = L.Z
    Z[:, :] = 0.0
    for k in range(len(L.p)):
        Z[L.p[k], k] = 1.0
    band_solve_many(LU, kl, ku, piv, Z)


@jit
def clear_fast(L):
    """Zero the S x S positions of the scratch L.J before the fast tangent is added."""
    for a in range(len(L.p)):
        for b in range(len(L.p)):
            L.J[L.p[a], L.p[b]] = 0.0


@jit
def update_capacitance(L):
    """C from the scratch L.J, then the factors of K = I + Z_S C. False if K is singular."""
    p, C, K, Z = L.p, L.C, L.K, L.Z
    s = len(p)
    for a in range(s):
        for b in range(s):
            C[a, b] = L.J[p[a], p[b]]
            K[a, b] = 0.0
        K[a, a] = 1.0
    for c in range(s):
        for b in range(s):
            cb = C[c, b]
            if cb != 0.0:
                for a in range(s):
                    K[a, b] += Z[p[a], c] * cb
    return band_lu(K, s - 1, s - 1, L.kpiv)


@jit
def low_rank_solve(L, x):
    """x = w = J_s^{-1} b (band order) in place -> (J_s + E C E^T)^{-1} b."""
    p, C, Z, xs, y = L.p, L.C, L.Z, L.xs, L.y
    s = len(p)
    for a in range(s):
        xs[a] = x[p[a]]
    band_solve(L.K, s - 1, s - 1, L.kpiv, xs)
    for a in range(s):
        acc = 0.0
        for b in range(s):
            acc += C[a, b] * xs[b]
        y[a] = acc
    for i in range(x.shape[0]):
        acc = 0.0
        for a in range(s):
            acc += Z[i, a] * y[a]
        x[i] -= acc


@jit
def split_structure(J, kl, ku, bh2, gh, L):
    """Keep the structure J_s = A + bh2 B + gh D of a fresh assembly J at (bh2, gh) as its
    components: L.A (the index-1 matrix [[M, Phi_q^T], [Phi_q, 0]]) and L.D (the velocity
    tangent) given, L.B = (J - A - gh D) / bh2 (the stiffness, the angle and
    constraint Hessians: every term of the assembly scales with bh2 or gh or neither, with
    mu = bh2 lambda at fixed lambda). Band entries only (with the LU's fill region)."""
    N = J.shape[0]
    for i in range(N):
        for j in range(max(0, i - kl), min(N, i + kl + ku + 1)):
            L.B[i, j] = (J[i, j] - L.A[i, j] - gh * L.D[i, j]) / bh2


@jit
def rescaled_matrix(L, kl, ku, bh2, gh, J):
    """J = A + bh2 B + gh D of the kept components (band and fill region; the fast terms
    are added after)."""
    N = J.shape[0]
    for i in range(N):
        for j in range(max(0, i - kl), min(N, i + kl + ku + 1)):
            J[i, j] = L.A[i, j] + bh2 * L.B[i, j] + gh * L.D[i, j]
