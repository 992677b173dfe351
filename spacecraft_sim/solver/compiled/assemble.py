"""Compiled (numba) assembly of the fast path: joint angles, latch torques, springs and cable
loop, hub torque, ANCF elastic forces, constraints, and the Newton residual and iteration
matrix of one Newmark iterate (the same equations as ``model.py``, ``chain.py``; see
``kernels.py`` for how they are used and ``fast_model.py`` for the arrays).
"""
from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from spacecraft_sim.jit.cache import configure

configure()      # before the first @njit(cache=True): see numba_cache.py

FastArrays = namedtuple('FastArrays', [
    'n', 'm',                                   # coordinates, constraints
    'M_ptr', 'M_idx', 'M_val',                  # mass matrix, CSR
    'Kb_ptr', 'Kb_idx', 'Kb_val',               # ANCF bending matrix (all beams), CSR
    'B_ptr', 'B_idx', 'B_val',                  # ideal-joint constraint rows, CSR
    'rig_i', 'rig_j', 'rig_l2',                 # NCF rigidity rows |q[j] - q[i]|^2 - l^2
    'dir_idx',                                  # (n_dir, 4): [+x, +y, -x, -y] coordinate or -1
    'ang_a', 'ang_b', 'ang_sign', 'ang_off',    # theta_k = off + sign (alpha_a - alpha_b)
    'sp_k', 'sp_th0', 'C', 'k_ccl', 'slope',    # springs and cable loop; d tau / d theta
    'lat_angle', 'lat_par',                     # latch angles; (K, e, Cmax, d, gap, r0, r1)
    'hub_par',                                  # (pd, kp, kd, yaw_ref_control)
    'beam_start', 'n_el', 'gw', 'gdS', 'EA',    # ANCF panels
    'pos',                                      # coordinate/constraint -> matrix row/column
    'kl', 'ku',                                 # band widths of the ordered matrix
    'coupled',                                  # matrix keeps the off-diagonal joint terms
    'cl_pos', 'cl_dir', 'cl_par',               # clearance joints (kernel_clearance.py)
    'cl_state', 'cl_out',                       # their mutable onset state and outputs
    'max_pen',                                  # solver.max_penetration [m]
    'max_vv',                                   # solver.max_velocity_violation [m/s]
])

Work = namedtuple('Work', ['Q', 'theta', 'gcol', 'gval', 'theta_dot', 'tau', 'dtau', 'dtau_v',
                           'wm', 'Ke', 'base', 'v_base', 'dq', 'mu', 'qn', 'an', 'vn', 'r', 'rp',
                           'theta_new', 'cJ', 's_q', 's_v', 's_a', 's_lam', 's_ap'])


def make_work(n, m, k, n_dir):
    """Preallocated scratch arrays of the kernels (no allocation inside a step)."""
    f = np.zeros
    return Work(f(n), f(k), np.zeros((k, 8), np.int64), f((k, 8)), f(k), f(k), f((k, k)),
                f(k), f(n_dir), f((8, 8)), f(n), f(n), f(n), f(m), f(n), f(n), f(n), f(n + m),
                f(n + m), f(k), f((4, 10)), f(n), f(n), f(n), f(m), f((2, n)))


_DSGN = np.array([1.0, 1.0, -1.0, -1.0])
_DCMP = np.array([0, 1, 0, 1])


@njit(cache=True, error_model='numpy')
def _wrap(x):
    return np.pi - np.mod(np.pi - x, 2.0 * np.pi)


@njit(cache=True, error_model='numpy')
def _direction(P, q, m):
    di = P.dir_idx[m]
    dx = q[di[0]]
    dy = q[di[1]]
    if di[2] >= 0:
        dx -= q[di[2]]
    if di[3] >= 0:
        dy -= q[di[3]]
    return dx, dy


@njit(cache=True, error_model='numpy')
def joint_angles(P, q, theta_ref, theta):
    """theta_k, unwrapped against theta_ref (AngleMap.angles)."""
    for k in range(len(P.ang_a)):
        ax, ay = _direction(P, q, P.ang_a[k])
        bx, by = _direction(P, q, P.ang_b[k])
        rel = math.atan2(ay * bx - ax * by, ax * bx + ay * by)
        th = P.ang_off[k] + P.ang_sign[k] * rel
        theta[k] = theta_ref[k] + _wrap(th - theta_ref[k])


@njit(cache=True, error_model='numpy')
def hub_yaw(P, q, yaw_ref):
    dx, dy = _direction(P, q, 0)
    psi = math.atan2(dy, dx) - np.pi / 4
    return yaw_ref + _wrap(psi - yaw_ref)


@njit(cache=True, error_model='numpy')
def _step_fn(x, x0, h0, x1, h1):
    s = (x - x0) / (x1 - x0)
    s = min(max(s, 0.0), 1.0)
    value = h0 + (h1 - h0) * s * s * (3.0 - 2.0 * s)
    slope = (h1 - h0) * 6.0 * s * (1.0 - s) / (x1 - x0) if 0.0 < s < 1.0 else 0.0
    return value, slope


@njit(cache=True, error_model='numpy')
def _bistop(x, xdot, x3, x4, k, e, cmax, d):
    below = x < x3
    above = x > x4
    if not (below or above):
        return 0.0, 0.0, 0.0
    if below:
        pen = x3 - x
        c, dc = _step_fn(x, x3 - d, cmax, x3, 0.0)
        spring = k * pen ** e
    else:
        pen = x - x4
        c, dc = _step_fn(x, x4, 0.0, x4 + d, cmax)
        spring = -k * pen ** e
    dspring = -k * e * pen ** (e - 1.0)
    raw = spring - xdot * c
    if (below and raw > 0.0) or (above and raw < 0.0):
        return raw, dspring - xdot * dc, -c
    return 0.0, 0.0, 0.0


@njit(cache=True, error_model='numpy')
def _add(J, P, i, j, x):
    J[P.pos[i], P.pos[j]] += x


@njit(cache=True, error_model='numpy')
def assemble(P, W, q, v, a, mu, bh2, gh, theta_ref, yaw_ref, engaged, command, r, J, want_jac,
             coupling):
    """Residual r = [bh2 (M a - Q) + Phi_q^T mu; Phi] (natural order) and, if want_jac, the
    iteration matrix [[M + bh2 (H_mu/bh2 - Q_q) - gh Q_v, Phi_q^T], [Phi_q, 0]] into J
    (zeroed here, rows/columns placed by P.pos).

    coupling=False leaves out the off-diagonal joint-torque terms G_k1^T (dtau_k1/dtheta_k2)
    G_k2, k1 != k2 (the cable loop's coupling of neighbouring joints: they link a panel's
    root and tip, the long-range entries of the band). They are ~bh2 K_c / |d|^2 ~ 2e-7,
    against ~6e-4 for the smallest (ANCF slope) mass entries, so modified Newton loses
    nothing measurable and the band narrows. The diagonal terms (springs, latch stiffness
    and damping: local to a joint's two directions) stay; the latch damping gamma h C_max
    exceeds the slope masses, and Newton does not converge without it. Full Newton
    (reuse = 0) keeps everything.
    """
    n = P.n
    k_j = len(P.ang_a)
    Q = W.Q
    Q[:] = 0.0
    if want_jac:
        J[:, :] = 0.0
    # --- joint angles, gradients (<= 8 coordinates each) ----------------------------
    theta, gcol, gval = W.theta, W.gcol, W.gval
    gval[:, :] = 0.0
    for k in range(k_j):
        for side in range(2):
            mdir = P.ang_a[k] if side == 0 else P.ang_b[k]
            dx, dy = _direction(P, q, mdir)
            r2 = dx * dx + dy * dy
            gx, gy = -dy / r2, dx / r2
            s = P.ang_sign[k] * (1.0 if side == 0 else -1.0)
            for c in range(4):
                col = P.dir_idx[mdir, c]
                gcol[k, 4 * side + c] = col
                if col >= 0:
                    gval[k, 4 * side + c] = s * _DSGN[c] * (gx if _DCMP[c] == 0 else gy)
    joint_angles(P, q, theta_ref, theta)
    theta_dot = W.theta_dot
    theta_dot[:] = 0.0
    for k in range(k_j):
        for c in range(8):
            if gcol[k, c] >= 0:
                theta_dot[k] += gval[k, c] * v[gcol[k, c]]
    # --- springs + cable loop + latches ----------------------------------------------
    tau = W.tau
    for k in range(k_j):
        tau[k] = P.sp_k[k] * (P.sp_th0[k] - theta[k])
    for row in range(P.C.shape[0]):
        ct = 0.0
        for k in range(k_j):
            ct += P.C[row, k] * theta[k]
        for k in range(k_j):
            tau[k] -= P.k_ccl * P.C[row, k] * ct
    dtau, dtau_v = W.dtau, W.dtau_v
    dtau[:, :] = P.slope
    dtau_v[:] = 0.0
    any_engaged = False
    for k in range(k_j):
        if engaged[k]:
            any_engaged = True
    if any_engaged:
        lp = P.lat_par
        for k in range(k_j):
            if engaged[k]:
                tl = P.lat_angle[k]
                w, dw = _step_fn(theta[k], tl - lp[5], 0.0, tl - lp[6], 1.0)
                b, db, dbv = _bistop(theta[k], theta_dot[k], tl - lp[4], tl + lp[4],
                                     lp[0], lp[1], lp[2], lp[3])
                tau[k] += w * b
                dtau[k, k] += dw * b + w * db
                dtau_v[k] = w * dbv
    for k in range(k_j):
        for c in range(8):
            if gcol[k, c] >= 0:
                Q[gcol[k, c]] += gval[k, c] * tau[k]
    if want_jac:
        # -bh2 (G^T dtau G) - gh (G^T dtau_v G)
        for k1 in range(k_j):
            for k2 in range(k_j):
                if k1 != k2 and not coupling:
                    continue
                coef = -bh2 * dtau[k1, k2]
                if k1 == k2:
                    coef -= gh * dtau_v[k1]
                if coef == 0.0:
                    continue
                for c1 in range(8):
                    i = gcol[k1, c1]
                    if i < 0:
                        continue
                    gi = coef * gval[k1, c1]
                    for c2 in range(8):
                        j = gcol[k2, c2]
                        if j >= 0:
                            _add(J, P, i, j, gi * gval[k2, c2])
        # -bh2 sum_m w_m D_m^T H_m D_m, w = S^T tau
    if want_jac:
        n_dir = P.dir_idx.shape[0]
        wm = W.wm
        wm[:] = 0.0
        for k in range(k_j):
            wm[P.ang_a[k]] += P.ang_sign[k] * tau[k]
            wm[P.ang_b[k]] -= P.ang_sign[k] * tau[k]
        for mdir in range(n_dir):
            if wm[mdir] != 0.0:
                _add_dir_hessian(P, J, q, mdir, -bh2 * wm[mdir])
    # --- hub torque (command, PD) through the hub direction -------------------------
    hx, hy = _direction(P, q, 0)
    hr2 = hx * hx + hy * hy
    hgx, hgy = -hy / hr2, hx / hr2
    psi_dot = 0.0
    for c in range(4):
        col = P.dir_idx[0, c]
        if col >= 0:
            psi_dot += _DSGN[c] * (hgx if _DCMP[c] == 0 else hgy) * v[col]
    if P.hub_par[0] != 0.0:
        psi = hub_yaw(P, q, yaw_ref)
        tau_h = command + P.hub_par[1] * (P.hub_par[3] - psi) - P.hub_par[2] * psi_dot
        dpsi, dpsidot = -P.hub_par[1], -P.hub_par[2]
    else:
        tau_h, dpsi, dpsidot = command, 0.0, 0.0
    if tau_h != 0.0 or dpsi != 0.0 or dpsidot != 0.0:
        for c in range(4):
            col = P.dir_idx[0, c]
            if col >= 0:
                Q[col] += tau_h * _DSGN[c] * (hgx if _DCMP[c] == 0 else hgy)
        if want_jac:
            coef = -bh2 * dpsi - gh * dpsidot
            for c1 in range(4):
                i = P.dir_idx[0, c1]
                if i < 0:
                    continue
                gi = _DSGN[c1] * (hgx if _DCMP[c1] == 0 else hgy)
                for c2 in range(4):
                    j = P.dir_idx[0, c2]
                    if j >= 0:
                        _add(J, P, i, j, coef * gi * _DSGN[c2] * (hgx if _DCMP[c2] == 0 else hgy))
            if tau_h != 0.0:
                _add_dir_hessian(P, J, q, 0, -bh2 * tau_h)
    # --- ANCF elastic forces and tangents -------------------------------------------
    ng = len(P.gw)
    Ke = W.Ke
    for bi in range(len(P.beam_start)):
        s0 = P.beam_start[bi]
        for e in range(P.n_el):
            o = s0 + 4 * e
            if want_jac:
                Ke[:, :] = 0.0
            for g in range(ng):
                rx = 0.0
                ry = 0.0
                for aa in range(4):
                    rx += P.gdS[g, aa] * q[o + 2 * aa]
                    ry += P.gdS[g, aa] * q[o + 2 * aa + 1]
                eps = 0.5 * (rx * rx + ry * ry - 1.0)
                cw = P.EA * P.gw[g]
                for aa in range(4):
                    f = cw * eps * P.gdS[g, aa]
                    Q[o + 2 * aa] -= f * rx
                    Q[o + 2 * aa + 1] -= f * ry
                if want_jac:
                    # bh2 EA int S'^T (eps I + r' r'^T) S' dx
                    cxx = rx * rx + eps
                    cxy = rx * ry
                    cyy = ry * ry + eps
                    for aa in range(4):
                        for bb in range(4):
                            base = bh2 * cw * P.gdS[g, aa] * P.gdS[g, bb]
                            Ke[2 * aa, 2 * bb] += base * cxx
                            Ke[2 * aa, 2 * bb + 1] += base * cxy
                            Ke[2 * aa + 1, 2 * bb] += base * cxy
                            Ke[2 * aa + 1, 2 * bb + 1] += base * cyy
            if want_jac:
                for i in range(8):
                    for j in range(8):
                        _add(J, P, o + i, o + j, Ke[i, j])
    for i in range(n):
        s = 0.0
        for p in range(P.Kb_ptr[i], P.Kb_ptr[i + 1]):
            s += P.Kb_val[p] * q[P.Kb_idx[p]]
            if want_jac:
                _add(J, P, i, P.Kb_idx[p], bh2 * P.Kb_val[p])
        Q[i] -= s
    # --- residual: bh2 (M a - Q) + Phi_q^T mu ----------------------------------------
    for i in range(n):
        s = 0.0
        for p in range(P.M_ptr[i], P.M_ptr[i + 1]):
            s += P.M_val[p] * a[P.M_idx[p]]
            if want_jac:
                _add(J, P, i, P.M_idx[p], P.M_val[p])
        r[i] = bh2 * (s - Q[i])
    n_r = len(P.rig_l2)
    for row in range(n_r):
        phi = -P.rig_l2[row]
        for c in range(2):
            ii, jj = P.rig_i[row, c], P.rig_j[row, c]
            d = q[jj] - q[ii]
            phi += d * d
            r[ii] -= 2.0 * d * mu[row]
            r[jj] += 2.0 * d * mu[row]
            if want_jac:
                _add(J, P, n + row, jj, 2.0 * d)
                _add(J, P, n + row, ii, -2.0 * d)
                _add(J, P, jj, n + row, 2.0 * d)
                _add(J, P, ii, n + row, -2.0 * d)
                # constraint Hessian bh2 * lambda_r P_r = mu_r P_r
                _add(J, P, ii, ii, 2.0 * mu[row])
                _add(J, P, jj, jj, 2.0 * mu[row])
                _add(J, P, ii, jj, -2.0 * mu[row])
                _add(J, P, jj, ii, -2.0 * mu[row])
        r[n + row] = phi
    for row in range(len(P.B_ptr) - 1):
        phi = 0.0
        for p in range(P.B_ptr[row], P.B_ptr[row + 1]):
            col = P.B_idx[p]
            phi += P.B_val[p] * q[col]
            r[col] += P.B_val[p] * mu[n_r + row]
            if want_jac:
                _add(J, P, n + n_r + row, col, P.B_val[p])
                _add(J, P, col, n + n_r + row, P.B_val[p])
        r[n + n_r + row] = phi


@njit(cache=True, error_model='numpy')
def _add_dir_hessian(P, J, q, mdir, w):
    """J += w D_m^T (d^2 alpha / d d^2) D_m."""
    dx, dy = _direction(P, q, mdir)
    add_hessian_at(P, J, P.dir_idx[mdir], 0, dx, dy, w)


@njit(cache=True, error_model='numpy')
def add_hessian_at(P, J, di, o, dx, dy, w):
    """J += w D^T (d^2 alpha / d d^2) D for the direction d = (dx, dy) whose (+x, +y, -x, -y)
    coordinate indices are di[o:o+4] (-1: absent)."""
    r4 = (dx * dx + dy * dy) ** 2
    hxx = 2.0 * dx * dy / r4
    hxy = (dy * dy - dx * dx) / r4
    for c1 in range(4):
        i = di[o + c1]
        if i < 0:
            continue
        for c2 in range(4):
            j = di[o + c2]
            if j < 0:
                continue
            if _DCMP[c1] == 0:
                h = hxx if _DCMP[c2] == 0 else hxy
            else:
                h = hxy if _DCMP[c2] == 0 else -hxx
            _add(J, P, i, j, w * _DSGN[c1] * _DSGN[c2] * h)
