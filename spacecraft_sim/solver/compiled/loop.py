"""Compiled (numba) kernels of the fast path: the whole Newmark-beta step loop in one call.

Same equations, same Newton iteration and same stepping rule as ``model.py``, ``newmark.py``
and ``Simulation.advance`` (ideal joints; rigid NCF or flexible ANCF panels; springs, cable
loop, latches, hub torque command / PD): with ``reuse = 0`` (full Newton) the results agree
with the numpy path to round-off (``test/test_backends.py`` checks 1e-12). The model is
passed as a :class:`FastArrays` namedtuple of flat arrays, built by ``fast_model.py``.

Differences from the numpy path are in *how*, not *what*:

* no Python per step: :func:`advance` runs the stepping loop (equal steps <= dt landing on
  the target, step halving on a failed Newton solve, the between-step ``accept`` work:
  angle unwrapping, latch engagement and latch-time interpolation) inside numba;
* sparse assembly: the angle gradients touch <= 8 coordinates each, M and the bending
  matrix are CSR, the ANCF element loop writes its 8 x 8 tangents directly;
* the iteration matrix, assembled in a fixed symmetric ordering (reverse Cuthill-McKee of
  its structural pattern, ``fast_model.py``), is factored by a banded LU with partial
  pivoting (``kl``/``ku`` from the pattern; ``kl = ku = N - 1`` is a dense LU);
* optional modified Newton (``reuse > 0``): the factorisation is kept across iterations and
  steps and refreshed when it is ``reuse`` steps old, when h changes by more than 0.1 %,
  when a latch engages or an engaged latch's stop closes or opens, or when an iteration contracts the update by less than
  ``RHO_REFRESH`` (then the matrix is rebuilt at the current iterate); a step that needed
  more than ``ITER_STALE`` iterations has the next step start with a fresh matrix. The
  convergence test is the numpy one (|dx| <= tol (1 + |q|)), so the accepted state solves
  the same nonlinear equations to the same tolerance; only the path differs. A step that
  fails with a kept matrix is retried at the same h with full Newton before it is halved.
  (Accepting
  earlier on the simplified-Newton error estimate eta |dx| of Hairer & Wanner was tried and
  dropped: a position error e becomes an acceleration error e / (beta h^2) ~ 1e8 e that the
  next steps integrate, and the rigid model drifted by 1e-5 rad in 3 s.)

Numba caches compiled code (``cache=True``) in the directory ``numba_cache.py`` keys by the
content of all kernel sources (numba itself would only notice edits of this file).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from spacecraft_sim.solver.compiled.banded import band_lu, band_solve
from spacecraft_sim.solver.compiled.contact import accept_contacts, add_contacts, contact_error
from spacecraft_sim.solver.step_control import ERR_FLOOR, GROW, K_I, K_P, SAFETY, SHRINK
from spacecraft_sim.solver.compiled.assemble import (FastArrays, Work, assemble, hub_yaw, joint_angles,  # noqa: F401
                            make_work)

RHO_REFRESH = 0.25      # modified Newton: refresh the matrix if |dx_k| > RHO_REFRESH |dx_(k-1)|
MAX_HALVINGS = 6        # as Simulation._step
MAX_ITER_MODIFIED = 10  # modified Newton gives up after this many, then full Newton
ITER_STALE = 3         # modified Newton: a step needing more iterations refreshes the matrix
H_CHANGE = 1e-3         # relative step change that forces a refactorisation


@njit(cache=True, error_model='numpy')
def newmark_step(P, W, h, beta, gamma, tol, max_iter, reuse, t, q, v, a, lam, ap, theta_ref,
                 yaw_ref, engaged, command, LU, piv, meta, counters):
    """One Newmark-beta step of size h (newmark.NewmarkBeta.step); state arrays updated in
    place on success. t, yaw_ref, command: 1-element arrays / float.
    meta = [have factors, age in steps, h of the factors, latch signature, eta of the
    modified-Newton error estimate (start 1)]; counters =
    [steps, iterations, factorisations, failed steps, linear solves]. Returns iterations
    (> 0) on success, -iterations on failure."""
    n, m = P.n, P.m
    N = n + m
    bh2 = beta * h * h
    gh = gamma * h
    # unknown: the increment dq = q_(n+1) - q_n (as newmark.py: no digits lost to |q|)
    base, v_base, dq, mu = W.base, W.v_base, W.dq, W.mu
    for i in range(n):
        base[i] = h * v[i] + h * h * (0.5 - beta) * a[i]
        v_base[i] = v[i] + h * (1.0 - gamma) * a[i]
        dq[i] = base[i] + bh2 * (ap[0, i] + a[i] - ap[1, i])     # predictor (newmark.py)
    for i in range(m):
        mu[i] = bh2 * lam[i]
    qscale = 0.0
    for i in range(n):
        qscale = max(qscale, abs(q[i]))
    # latch signature: engaged latches, and engaged latches outside the free band of their
    # stop (in contact) at the last accepted state; a change forces a fresh matrix
    sig = 0.0
    k_j = len(engaged)
    for k in range(k_j):
        if engaged[k]:
            sig += 2.0 ** k
            if abs(theta_ref[k] - P.lat_angle[k]) > P.lat_par[4]:
                sig += 2.0 ** (k + k_j)
    n_c = P.cl_pos.shape[0]
    for c in range(n_c):                 # clearance joints in contact
        if P.cl_state[c, 0] != 0.0:
            sig += 2.0 ** (2 * k_j + c)
    refactor = True
    if reuse > 0 and meta[0] != 0.0 and meta[1] < reuse and \
            abs(h - meta[2]) <= H_CHANGE * h and meta[3] == sig:
        refactor = False
    r, rp, qn, an, vn = W.r, W.rp, W.qn, W.an, W.vn
    prev = np.inf
    for it in range(1, max_iter + 1):
        if reuse == 0:
            refactor = True
        for i in range(n):
            qn[i] = q[i] + dq[i]
            an[i] = (dq[i] - base[i]) / bh2
            vn[i] = v_base[i] + gh * an[i]
        assemble(P, W, qn, vn, an, mu, bh2, gh, theta_ref, yaw_ref[0], engaged, command, r, LU,
                 refactor, P.coupled)
        if n_c > 0:
            add_contacts(P, W, qn, vn, bh2, gh, r, LU, refactor)
        fresh = refactor
        if refactor:
            ok = band_lu(LU, P.kl, P.ku, piv)
            counters[2] += 1
            if not ok:
                meta[0] = 0.0
                counters[3] += 1
                counters[1] += it
                return -it
            meta[0], meta[1], meta[2], meta[3] = 1.0, 0.0, h, sig
            refactor = False
        for i in range(N):
            rp[P.pos[i]] = -r[i]
        band_solve(LU, P.kl, P.ku, piv, rp)
        counters[4] += 1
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
            meta[0] = 0.0
            counters[3] += 1
            counters[1] += it
            return -it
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
            if it > ITER_STALE:
                meta[1] = max(meta[1], float(reuse))     # stale: refactor at the next step
            counters[0] += 1
            counters[1] += it
            return it
        if reuse > 0 and not fresh and nrm > RHO_REFRESH * prev:
            refactor = True
        prev = nrm
    meta[0] = 0.0
    counters[3] += 1
    counters[1] += max_iter
    return -max_iter


@njit(cache=True, error_model='numpy')
def _try_step(P, W, h, beta, gamma, tol, max_iter, reuse, t, q, v, a, lam, ap, theta_ref,
              yaw_ref, engaged, command, LU, piv, meta, counters):
    """newmark_step; with a kept matrix (reuse > 0) a failure is retried with full Newton."""
    if newmark_step(P, W, h, beta, gamma, tol, min(max_iter, MAX_ITER_MODIFIED) if reuse > 0
                    else max_iter, reuse, t, q, v, a, lam, ap, theta_ref, yaw_ref, engaged,
                    command, LU, piv, meta, counters) > 0:
        return True
    return reuse > 0 and newmark_step(P, W, h, beta, gamma, tol, max_iter, 0, t, q, v, a, lam,
                                      ap, theta_ref, yaw_ref, engaged, command, LU, piv, meta,
                                      counters) > 0


@njit(cache=True, error_model='numpy')
def generalized_force(P, W, q, v, theta_ref, yaw_ref, engaged, command, J, out):
    """Q(q, v) into out (n): the residual of :func:`assemble` at a = 0, mu = 0, bh2 = 1 is
    [-Q; Phi], plus the clearance contacts (their state as of the last accepted step).
    J (the iteration-matrix buffer) is not touched: no tangents are assembled."""
    n = P.n
    W.an[:] = 0.0
    W.mu[:] = 0.0
    assemble(P, W, q, v, W.an, W.mu, 1.0, 0.0, theta_ref, yaw_ref, engaged, command, W.r, J, False,
             P.coupled)
    if P.cl_pos.shape[0] > 0:
        add_contacts(P, W, q, v, 1.0, 0.0, W.r, J, False)
    for i in range(n):
        out[i] = -W.r[i]


@njit(cache=True, error_model='numpy')
def velocity_violation(P, q, v):
    """simulation.velocity_violation: max |Phi_q v| [m/s] over the rigid-length rows (divided
    by 2 l) and the linear joint rows."""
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


@njit(cache=True, error_model='numpy')
def _accept(P, W, h, t, q, v, theta_ref, yaw_ref, engaged, latch_times):
    """SpacecraftModel.accept + the checks of Simulation._step after an accepted step of h:
    0 ok, 2 non-finite state, 3 penetration beyond P.max_pen (W.cJ[0, 0] = joint index),
    4 velocity constraint violation beyond P.max_vv (W.cJ[0, 1] = its value)."""
    for i in range(len(q)):
        if not np.isfinite(q[i]):
            return 2
    vv = velocity_violation(P, q, v)
    if vv > P.max_vv:
        W.cJ[0, 1] = vv
        return 4
    theta_new = W.theta_new
    joint_angles(P, q, theta_ref, theta_new)
    yaw_ref[0] = hub_yaw(P, q, yaw_ref[0])
    if P.cl_pos.shape[0] > 0:
        worst, deepest = accept_contacts(P, W, q, v)
        if deepest > P.max_pen:
            W.cJ[0, 0] = worst
            return 3
    for k in range(len(theta_ref)):
        if not engaged[k] and theta_new[k] >= P.lat_angle[k]:
            engaged[k] = True
            th0, th1 = theta_ref[k], theta_new[k]
            frac = (P.lat_angle[k] - th0) / (th1 - th0) if th1 != th0 else 1.0
            latch_times[k] = t[0] - h + h * min(max(frac, 0.0), 1.0)
        theta_ref[k] = theta_new[k]
    return 0


@njit(cache=True, error_model='numpy')
def advance(P, W, t_target, dt, beta, gamma, tol, max_iter, reuse, t, q, v, a, lam, ap,
            theta_ref, yaw_ref, engaged, command, latch_times, LU, piv, meta, counters):
    """Simulation.advance + Simulation._step + SpacecraftModel.accept in one loop.
    Returns 0 on success, 1 if a step failed after MAX_HALVINGS halvings, 2 if the state
    went non-finite, 3 if a penetration exceeded P.max_pen, 4 if the velocity constraint
    violation exceeded P.max_vv; t[0] is then the time reached."""
    remaining = t_target - t[0]
    if remaining <= 1e-6 * dt:
        if remaining > 0.0:
            t[0] = t_target
        return 0
    while remaining > 1e-6 * dt:
        n_steps = max(1, math.ceil(remaining / dt - 1e-6))
        h = remaining / n_steps
        ok = False
        for _ in range(MAX_HALVINGS + 1):
            if _try_step(P, W, h, beta, gamma, tol, max_iter, reuse, t, q, v, a, lam, ap,
                         theta_ref, yaw_ref, engaged, command, LU, piv, meta, counters):
                ok = True
                break
            h /= 2.0
        if not ok:
            return 1
        status = _accept(P, W, h, t, q, v, theta_ref, yaw_ref, engaged, latch_times)
        if status != 0:
            return status
        remaining = t_target - t[0]
    t[0] = t_target
    return 0




@njit(cache=True, error_model='numpy')
def advance_controlled(P, W, t_target, h_max, err_tol, h_min, beta, gamma, tol, max_iter, reuse,
                       t, q, v, a, lam, ap, theta_ref, yaw_ref, engaged, command, latch_times,
                       LU, piv, meta, counters, ctl):
    """stepping.ErrorControlledStepper.advance + Simulation._step in one loop: local-error
    control on the clearance joints' eccentricities (see stepping.py).
    ctl = [next step, rejected steps, smallest step, previous step (0: none), previous
    error estimate]; a_(n-1) of the error estimate is ap[0] (the predictor history) as it
    was before the try; returns as :func:`advance`."""
    h_min = min(h_min, h_max)
    eps = 1e-6 * h_max
    while t_target - t[0] > eps:
        rem = t_target - t[0]
        h = min(ctl[0], h_max)
        truncated = rem < h * (1.0 + 1e-9) or rem < 2.0 * h
        if rem < h * (1.0 + 1e-9):
            h = rem
        elif rem < 2.0 * h:
            h = 0.5 * rem
        propose = -1.0
        for _ in range(MAX_HALVINGS + 1):
            hh = h                           # a Newton failure halves h, not hh
            while True:                      # ErrorControlledStepper.step
                W.s_q[:] = q
                W.s_v[:] = v
                W.s_a[:] = a
                W.s_lam[:] = lam
                W.s_ap[:] = ap
                t0 = t[0]
                if not _try_step(P, W, hh, beta, gamma, tol, max_iter, reuse, t, q, v, a, lam,
                                 ap, theta_ref, yaw_ref, engaged, command, LU, piv, meta,
                                 counters):
                    break
                err = contact_error(P, W.s_ap[0], ctl[3], W.s_a, a, hh)
                ratio = SAFETY * (err_tol / err) ** (1.0 / 3.0) if err > 0.0 else GROW
                if err <= err_tol or hh <= h_min * (1.0 + 1e-9):
                    e_n = max(err, ERR_FLOOR * err_tol)          # ErrorControlledStepper.pi_factor
                    pi = SAFETY * (err_tol / e_n) ** K_I * (ctl[4] / e_n) ** K_P
                    ctl[4] = e_n
                    propose = min(h_max, max(h_min, hh * min(GROW, max(SHRINK, pi))))
                    ctl[2] = min(ctl[2], hh)
                    ctl[3] = hh
                    break
                t[0] = t0
                q[:] = W.s_q
                v[:] = W.s_v
                a[:] = W.s_a
                lam[:] = W.s_lam
                ap[:] = W.s_ap
                counters[0] -= 1
                ctl[1] += 1.0
                hh = max(h_min, hh * max(SHRINK, min(ratio, 0.9)))
            if propose > 0.0:
                h = hh
                break
            h /= 2.0
        if propose <= 0.0:
            return 1
        status = _accept(P, W, h, t, q, v, theta_ref, yaw_ref, engaged, latch_times)
        if status != 0:
            return status
        ctl[0] = max(propose, ctl[0]) if truncated else propose
    t[0] = t_target
    return 0
