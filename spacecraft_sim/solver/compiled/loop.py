"""The step loop: Newmark-beta steps with Newton's method and the between-step bookkeeping
(paper Sec. 5); :mod:`spacecraft_sim.solver.compiled.stepping` advances them to a target
time, fixed-step or error-controlled.

This and ``stepping`` are the only stepping code of the package. Every function is a
:func:`spacecraft_sim.jit.jit` kernel: compiled by numba when it is installed, and runnable
uncompiled, with all its callees, through :func:`spacecraft_sim.jit.interpreted`
(``solver.backend: interpreted``).
The integrator object that drives it is :class:`spacecraft_sim.solver.newmark.Newmark`.

Per step (:func:`newmark_step`), with the increment dq = q_(n+1) - q_n and
mu = beta h^2 lambda as unknowns (q_(n+1) as primary unknown, paper Sec. 5 and Fig. 6;
beta = 1/4, gamma = 1/2):

    a_(n+1) = (dq - h v_n - h^2 (1/2 - beta) a_n) / (beta h^2)
    v_(n+1) = v_n + h ((1 - gamma) a_n + gamma a_(n+1))
    r = [beta h^2 (M a - Q) + Phi_q^T mu; Phi] = 0,
    J = [[M + beta h^2 (H_lambda - Q_q) - gamma h Q_v, Phi_q^T], [Phi_q, 0]],

Newton stopping when |dx| <= tol (1 + |q_n|)_inf. The first iterate is the predictor
a_(n+1) ~ a_(n-1) + a_n - a_(n-2) (``ap`` = [a_(n-1), a_(n-2)]): it follows the trapezoidal
rule's undamped alternating mode a_(n+1) = -a_n of the constraint-reaction directions, which
leaves q and v untouched and which the plain predictor a_n would miss by twice its
amplitude at every step.

The iteration matrix is assembled in the fixed band ordering of ``P.pos`` and factored by
:func:`banded.band_lu`. Modified Newton (``reuse > 0``) keeps the factors across iterations
and steps and refreshes them when they are ``reuse`` steps old, when h changes by more than
``H_CHANGE``, when the latch/contact signature changes (a latch engages, an engaged latch's
stop closes or opens, a clearance joint enters or leaves contact), or when an iteration
contracts the update by less than ``RHO_REFRESH`` (then at the current iterate); a step that
needed more than ``ITER_STALE`` iterations has the next one start with fresh factors. The
convergence test is that of full Newton, so the accepted state solves the same equations to
the same tolerance. A step that fails with kept factors is retried at the same h with full
Newton before it is halved (at most ``MAX_HALVINGS`` times).

Two modes keep the structure's tangent across step changes (``W.lr``,
:mod:`spacecraft_sim.solver.compiled.low_rank`); the structure is then refreshed only when
its factors are missing, ``reuse`` steps old or stale, or on slow contraction, and the fast
terms (clearance contacts, latch stops) are assembled at the first iterate of every step:
``low_rank`` adds them as an exact Woodbury correction to the kept factors (the structure is
also refreshed when h changes by more than ``H_CHANGE_LOW_RANK``); ``rescale`` recombines the
kept parts of the structure at the current h, adds the fast terms and refactors (a matrix
with a contact in it serves up to ``FAST_REUSE`` steps at an unchanged h and signature). On
slow contraction the fast terms are updated first, then the structure.

After each accepted step :func:`_accept` unwraps the joint angles and the hub yaw onto the
references ``theta_ref``, ``yaw_ref``, records the clearance joints' onset state, engages
latches whose angle reached the latch angle (latch time interpolated linearly in the step),
accumulates the impact statistics (:func:`statistics.record_step`), and checks the state:
status ``OK`` (0), ``NEWTON_FAILED`` (1), ``NON_FINITE`` (2),
``PENETRATION`` (3: ``detail`` = [contact index, penetration]) or ``VELOCITY_VIOLATION``
(4: ``detail`` = [-1, max |Phi_q v|]); ``t[0]`` is then the time reached.

Arrays shared with the integrator (updated in place): ``t`` (1), ``q, v, a`` (n), ``lam``
(m), ``ap`` (2, n), ``theta_ref`` (joints), ``yaw_ref`` (1), ``engaged`` (joints, bool),
``latch_times`` (joints), ``LU`` (N, N), ``piv`` (N), ``meta`` = [have factors, their age in
steps, their h, their latch signature, stale (refresh at the next step), the h, the
signature and the age in steps of the last factored matrix], ``counters`` =
[steps, Newton iterations, factorisations, failed tries, linear solves, rejected steps,
then the factorisations by cause ``R_*``], ``ctl`` = [next step,
smallest accepted step, previous accepted step (0: none), previous error estimate],
``detail`` (2).
"""
from __future__ import annotations

import math

import numpy as np

from spacecraft_sim.jit import jit
from spacecraft_sim.model.laws import latch_engages
from spacecraft_sim.solver.compiled.assemble import (  # noqa: F401
    FastArrays, Work, add_latch_tangent, assemble, assemble_structure, hub_yaw, joint_angles,
    make_work)
from spacecraft_sim.solver.compiled.banded import band_lu, band_solve
from spacecraft_sim.solver.compiled.contact import accept_contacts, add_contacts
from spacecraft_sim.solver.compiled.low_rank import (clear_fast, low_rank_solve, rescaled_matrix,
                                                     split_structure, structure_columns,
                                                     update_capacitance)
from spacecraft_sim.solver.compiled.outputs import index1_matrix
from spacecraft_sim.solver.compiled.statistics import record_step

OK, NEWTON_FAILED, NON_FINITE, PENETRATION, VELOCITY_VIOLATION = 0, 1, 2, 3, 4
STEPS, ITERATIONS, FACTORIZATIONS, FAILED, SOLVES, REJECTED = range(6)
# factorisations by cause (each counted once, under the first cause that applies in this
# order): no factors kept, stale, age >= reuse, latch/contact signature, step change, slow
# contraction within a step, full Newton (reuse = 0, or the retry of a failed try)
(R_NO_FACTORS, R_STALE, R_AGE, R_SIGNATURE, R_STEP_CHANGE, R_CONTRACTION,
 R_FULL_NEWTON) = range(6, 13)
CONTACT_UPDATES = 13    # low-rank updates of the fast tangent (capacitance factorisations)
N_COUNTERS = 14
RHO_REFRESH = 0.25      # modified Newton: refresh the matrix if |dx_k| > RHO_REFRESH |dx_(k-1)|
MAX_HALVINGS = 6        # a step that fails is halved at most this many times
MAX_ITER_MODIFIED = 10  # modified Newton gives up after this many, then full Newton
ITER_STALE = 3         # modified Newton: a step needing more iterations refreshes the matrix
H_CHANGE = 1e-3         # relative step change that forces a refactorisation
H_CHANGE_LOW_RANK = 0.3  # the same with the low-rank contact update (the structure only)
FAST_REUSE = 2          # rescale: steps a matrix with a contact in it is kept at the same h


@jit
def _failed(meta, counters, it):
    """A failed Newton try after ``it`` iterations: drop the kept factors, count it, and
    return the failure code -it of :func:`newmark_step`."""
    meta[0] = 0.0
    counters[FAILED] += 1
    counters[ITERATIONS] += it
    return -it


@jit
def newmark_step(P, W, h, beta, gamma, tol, max_iter, reuse, t, q, v, a, lam, ap, theta_ref,
                 yaw_ref, engaged, command, LU, piv, meta, counters):
    """One Newmark-beta step of size h from the state (t, q, v, a, lam, ap); the state is
    updated in place on success only. Returns the Newton iterations (> 0) on success,
    -iterations on failure (no convergence, singular matrix or non-finite update)."""
    n, m = P.n, P.m
    N = n + m
    bh2 = beta * h * h
    gh = gamma * h
    # unknown: the increment dq = q_(n+1) - q_n (no digits lost to |q| ~ 1 m)
    base, v_base, dq, mu = W.base, W.v_base, W.dq, W.mu
    for i in range(n):
        base[i] = h * v[i] + h * h * (0.5 - beta) * a[i]
        v_base[i] = v[i] + h * (1.0 - gamma) * a[i]
        dq[i] = base[i] + bh2 * (ap[0, i] + a[i] - ap[1, i])     # predictor
    for i in range(m):
        mu[i] = bh2 * lam[i]
    qscale = 0.0
    for i in range(n):
        qscale = max(qscale, abs(q[i]))
    # latch signature: engaged latches, and engaged latches outside the free band of their
    # stop (in contact) at the last accepted state; a change forces a fresh matrix
    sig = 0.0
    active = False                       # a stop or a clearance joint in contact
    k_j = len(engaged)
    for k in range(k_j):
        if engaged[k]:
            sig += 2.0 ** k
            if abs(theta_ref[k] - P.lat_angle[k]) > P.lat_par[4]:
                sig += 2.0 ** (k + k_j)
                active = True
    n_c = P.cl_pos.shape[0]
    for c in range(n_c):                 # clearance joints in contact
        if P.cl_state[c, 0] != 0.0:
            sig += 2.0 ** (2 * k_j + c)
            active = True
    L = W.lr
    low_rank = reuse > 0 and L.p.shape[0] > 0
    rescale = reuse > 0 and L.A.shape[0] > 0
    cause = R_FULL_NEWTON
    if reuse > 0:
        if meta[0] == 0.0:
            cause = R_NO_FACTORS
        elif meta[4] != 0.0:
            cause = R_STALE
        elif meta[1] >= reuse:
            cause = R_AGE
        elif meta[3] != sig and not (low_rank or rescale):
            cause = R_SIGNATURE
        elif abs(h - meta[2]) > (H_CHANGE_LOW_RANK if low_rank else H_CHANGE) * h and \
                not rescale:
            cause = R_STEP_CHANGE
        else:
            cause = -1
    refactor = cause >= 0
    fast = low_rank or rescale       # the fast tangent is assembled at the first iterate
    if rescale and meta[6] == sig and abs(h - meta[5]) <= H_CHANGE * h and \
            (meta[7] < FAST_REUSE or not active):
        fast = False                     # same step and contacts: the kept matrix serves
    r, rp, qn, an, vn = W.r, W.rp, W.qn, W.an, W.vn
    prev = np.inf
    for it in range(1, max_iter + 1):
        if reuse == 0:
            refactor = True
            cause = R_FULL_NEWTON
        for i in range(n):
            qn[i] = q[i] + dq[i]
            an[i] = (dq[i] - base[i]) / bh2
            vn[i] = v_base[i] + gh * an[i]
        if low_rank:         # structure into LU, contacts and latch stops into L.J
            fast = fast or refactor
            assemble_structure(P, W, qn, vn, an, mu, bh2, gh, theta_ref, yaw_ref[0], engaged,
                               command, r, LU, refactor, P.coupled)
            if fast:
                clear_fast(L)
                add_latch_tangent(P, W, qn, bh2, gh, L.J)
            if n_c > 0:
                add_contacts(P, W, qn, vn, bh2, gh, r, L.J, fast)
        elif rescale:        # structure kept as components, recombined at this h
            fast = fast or refactor
            assemble_structure(P, W, qn, vn, an, mu, bh2, gh, theta_ref, yaw_ref[0], engaged,
                               command, r, LU, refactor, P.coupled)
            if refactor:
                _split(P, W, qn, vn, an, bh2, gh, theta_ref, yaw_ref[0], engaged, command, LU,
                       L)
            elif fast:
                rescaled_matrix(L, P.kl, P.ku, bh2, gh, LU)
            if fast:
                add_latch_tangent(P, W, qn, bh2, gh, LU)
            if n_c > 0:
                add_contacts(P, W, qn, vn, bh2, gh, r, LU, fast)
        else:
            assemble(P, W, qn, vn, an, mu, bh2, gh, theta_ref, yaw_ref[0], engaged, command, r,
                     LU, refactor, P.coupled)
            if n_c > 0:
                add_contacts(P, W, qn, vn, bh2, gh, r, LU, refactor)
        fresh = refactor
        fast_now = fast
        ok = True
        if refactor or (rescale and fast):
            ok = band_lu(LU, P.kl, P.ku, piv)
            counters[FACTORIZATIONS] += 1
            if refactor:
                counters[cause] += 1
                meta[0], meta[1], meta[2], meta[3], meta[4] = 1.0, 0.0, h, sig, 0.0
            else:
                counters[CONTACT_UPDATES] += 1
            meta[5], meta[6], meta[7] = h, sig, 0.0
            if ok and low_rank:
                structure_columns(LU, P.kl, P.ku, piv, L)
            refactor = False
        if rescale:
            fast = False
        if ok and fast:
            ok = update_capacitance(L)
            counters[CONTACT_UPDATES] += 1
            fast = False
        if not ok:
            return _failed(meta, counters, it)
        for i in range(N):
            rp[P.pos[i]] = -r[i]
        band_solve(LU, P.kl, P.ku, piv, rp)
        if low_rank:
            low_rank_solve(L, rp)
        counters[SOLVES] += 1
        nrm = 0.0
        finite = True
        for i in range(n):
            dxi = rp[P.pos[i]]
            dq[i] += dxi
            if not np.isfinite(dxi):
                finite = False
            nrm = max(nrm, abs(dxi))
        for i in range(m):
            mu[i] += rp[P.pos[n + i]]
            if not np.isfinite(rp[P.pos[n + i]]):
                finite = False
        if not finite:
            return _failed(meta, counters, it)
        converged = nrm <= tol * (1.0 + qscale)
        if converged:
            t[0] = t[0] + h
            for i in range(n):
                an[i] = (dq[i] - base[i]) / bh2
                q[i] = q[i] + dq[i]
                ap[1, i] = ap[0, i]
                ap[0, i] = a[i]
                a[i] = an[i]
                v[i] = v_base[i] + gh * an[i]
            for i in range(m):
                lam[i] = mu[i] / bh2
            meta[1] += 1.0
            meta[7] += 1.0
            if it > ITER_STALE:
                meta[4] = 1.0                            # stale: refactor at the next step
            counters[STEPS] += 1
            counters[ITERATIONS] += it
            return it
        if reuse > 0 and not fresh and nrm > RHO_REFRESH * prev:
            if (low_rank or rescale) and not fast_now:
                fast = True      # first the fast tangent at this iterate, then the structure
            else:
                refactor = True
                cause = R_CONTRACTION
        prev = nrm
    return _failed(meta, counters, max_iter)


@jit
def _split(P, W, q, v, a, bh2, gh, theta_ref, yaw_ref, engaged, command, J, L):
    """The components of the structure J assembled at (bh2, gh) (``low_rank.split_structure``):
    the index-1 matrix, the velocity tangent (zero without panel damping and PD control:
    then no assembly) and the rest."""
    index1_matrix(P, q, L.A)
    if P.damp != 0.0 or P.hub_par[0] != 0.0:
        zero = L.z0[:P.m]
        assemble_structure(P, W, q, v, a, zero, 0.0, 1.0, theta_ref, yaw_ref, engaged, command,
                           W.rp, L.D, True, P.coupled)
        N = J.shape[0]
        for i in range(N):
            for j in range(N):
                L.D[i, j] -= L.A[i, j]
    split_structure(J, P.kl, P.ku, bh2, gh, L)


@jit
def _try_step(P, W, h, beta, gamma, tol, max_iter, reuse, t, q, v, a, lam, ap, theta_ref,
              yaw_ref, engaged, command, LU, piv, meta, counters):
    """:func:`newmark_step`; with kept factors (reuse > 0) a failure is retried with full
    Newton. True on success."""
    if newmark_step(P, W, h, beta, gamma, tol, min(max_iter, MAX_ITER_MODIFIED) if reuse > 0
                    else max_iter, reuse, t, q, v, a, lam, ap, theta_ref, yaw_ref, engaged,
                    command, LU, piv, meta, counters) > 0:
        return True
    return reuse > 0 and newmark_step(P, W, h, beta, gamma, tol, max_iter, 0, t, q, v, a, lam,
                                      ap, theta_ref, yaw_ref, engaged, command, LU, piv, meta,
                                      counters) > 0


@jit
def generalized_force(P, W, q, v, theta_ref, yaw_ref, engaged, command, J, out):
    """Q(q, v) into out (n): the residual of :func:`assemble` at a = 0, mu = 0, bh2 = 1 is
    [-Q; Phi], plus the clearance contacts (their onset state as of the last accepted
    step). J (the iteration-matrix buffer) is not touched: no tangents are assembled."""
    n = P.n
    W.an[:] = 0.0
    W.mu[:] = 0.0
    assemble(P, W, q, v, W.an, W.mu, 1.0, 0.0, theta_ref, yaw_ref, engaged, command, W.r, J, False,
             P.coupled)
    if P.cl_pos.shape[0] > 0:
        add_contacts(P, W, q, v, 1.0, 0.0, W.r, J, False)
    for i in range(n):
        out[i] = -W.r[i]


@jit
def velocity_violation(P, q, v):
    """max |Phi_q v| [m/s]: the rigid-length rows |q_j - q_i|^2 - l^2 divided by 2 l, the
    linear ideal-joint rows as they are."""
    worst = 0.0
    for row in range(len(P.rig_l2)):
        w = 0.0
        for c in range(2):
            ii, jj = P.rig_i[row, c], P.rig_j[row, c]
            w += 2.0 * (q[jj] - q[ii]) * (v[jj] - v[ii])
        worst = max(worst, abs(w) / (2.0 * math.sqrt(P.rig_l2[row])))
    for row in range(len(P.B_ptr) - 1):
        w = 0.0
        for p in range(P.B_ptr[row], P.B_ptr[row + 1]):
            w += P.B_val[p] * v[P.B_idx[p]]
        worst = max(worst, abs(w))
    return worst


@jit
def _accept(P, W, h, t, q, v, theta_ref, yaw_ref, engaged, latch_times, detail):
    """The bookkeeping and checks after an accepted step of h (see the module docstring);
    returns the status."""
    for i in range(len(q)):
        if not np.isfinite(q[i]):
            return NON_FINITE
    vv = velocity_violation(P, q, v)
    if vv > P.max_vv:
        detail[0], detail[1] = -1.0, vv
        return VELOCITY_VIOLATION
    theta_new = W.theta_new
    joint_angles(P, q, theta_ref, theta_new)
    yaw_ref[0] = hub_yaw(P, q, yaw_ref[0])
    if P.cl_pos.shape[0] > 0:
        worst, deepest = accept_contacts(P, W, q, v)
        if deepest > P.max_pen:
            detail[0], detail[1] = float(worst), deepest
            return PENETRATION
    for k in range(len(theta_ref)):
        if latch_engages(engaged[k], theta_new[k], P.lat_angle[k]):
            engaged[k] = True
            th0, th1 = theta_ref[k], theta_new[k]
            frac = (P.lat_angle[k] - th0) / (th1 - th0) if th1 != th0 else 1.0
            latch_times[k] = t[0] - h + h * min(max(frac, 0.0), 1.0)
        theta_ref[k] = theta_new[k]
    record_step(P, W, h, t[0], q, v, theta_ref, engaged)
    return OK
