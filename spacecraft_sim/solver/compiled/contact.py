"""Compiled (numba) clearance joints of the fast path: the contact law of ``clearance.py``
(paper Eqs. 31-43, the onset rule 'interpolate' of Eq. 40) on the chain's ports, as
``clearance_joint.py`` applies it, plus the between-step bookkeeping and the local error
estimate of ``stepping.py``.

Per clearance joint c the arrays of ``FastArrays`` (built by ``fast_model.py``) hold
    cl_pos[c] = (bearing x, y, journal x, y) coordinate indices,
    cl_dir[c] = (bearing +x, +y, -x, -y, journal +x, +y, -x, -y), -1 where absent,
    cl_par[c] = (R_j, R_b, K, C_e, c_f, v_0, v_1, delta_dot_minus floor),
and two mutable rows the kernels update between steps (synchronised with the
``ClearanceJoint`` objects by ``fast_model.FastNewmark``):
    cl_state[c] = (in contact 0/1, frozen onset rate, last accepted delta, its rate),
    cl_out[c]   = (normal force, penetration delta, impacts, peak normal force)
at the last accepted step (peak: over every accepted step).

Generalized forces (virtual work, ``clearance_joint.py``): with f = (F_x, F_y, M_j, M_b),
Q = W f, where F acts on the journal's position, -F on the bearing's, and the moments on
the two directions through the angle gradients g = (-d_y, d_x) / |d|^2.  Newton's matrix
gets -(beta h^2) dQ/dq - (gamma h) dQ/dv with dQ/dq = W J dz/dq + M_j D_j^T H_j D_j +
M_b D_b^T H_b D_b, dQ/dv = W J dz/dv and the law's 4 x 10 Jacobian J = df/dz.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from spacecraft_sim.solver.compiled.assemble import _DCMP, _DSGN, _add, add_hessian_at


@njit(cache=True, error_model='numpy')
def _dir(q, di, o):
    """Direction d = q[+] - q[-] of the 4 indices di[o:o+4] (-1: absent)."""
    dx = q[di[o]]
    dy = q[di[o + 1]]
    if di[o + 2] >= 0:
        dx -= q[di[o + 2]]
    if di[o + 3] >= 0:
        dy -= q[di[o + 3]]
    return dx, dy


@njit(cache=True, error_model='numpy')
def onset_rate(st, floor, delta, rate):
    """(delta_dot_minus, d/d delta, d/d delta_dot): clearance.ContactState.onset_rate with
    the 'interpolate' rule; st = (in contact, frozen rate, last delta, last rate)."""
    if st[0] != 0.0:
        return st[1], 0.0, 0.0
    if np.isfinite(st[2]) and delta > 0.0:
        d0, v0 = st[2], st[3]
        span = delta - d0
        s = -d0 / span
        v = v0 + s * (rate - v0)
        dv_dd, dv_dr = (rate - v0) * d0 / (span * span), s
    else:
        v, dv_dd, dv_dr = rate, 0.0, 1.0
    if v <= floor:
        return floor, 0.0, 0.0
    return v, dv_dd, dv_dr


@njit(cache=True, error_model='numpy')
def contact_law(par, st, dx, dy, wx, wy, wb, wj, Jc, want_jac):
    """clearance._evaluate for d = r_j - r_b, w = v_j - v_b and the two angular rates.

    Returns (F_x, F_y, M_j, M_b, delta, delta_dot, F_n, in contact); with want_jac the
    4 x 10 Jacobian into Jc (columns r_b, r_j, v_b, v_j, omega_b, omega_j)."""
    R_j, R_b, K, C_e, c_f, v_0, v_1, floor = (par[0], par[1], par[2], par[3], par[4],
                                              par[5], par[6], par[7])
    c = R_b - R_j
    e = math.hypot(dx, dy)
    delta = e - c
    if want_jac:
        Jc[:, :] = 0.0
    if e == 0.0:
        return 0.0, 0.0, 0.0, 0.0, delta, 0.0, 0.0, False
    nx, ny = dx / e, dy / e
    tx, ty = -ny, nx
    rate = nx * wx + ny * wy
    v_t = tx * wx + ty * wy + wj * R_j - wb * R_b
    if delta <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, delta, rate, 0.0, False
    ddm, ddm_dd, ddm_dr = onset_rate(st, floor, delta, rate)
    b = 3.0 * (1.0 - C_e * C_e) / 4.0
    k15 = K * delta ** 1.5
    bracket = 1.0 + b * rate / ddm
    F_n = k15 * bracket
    clipped = F_n <= 0.0
    if clipped:
        F_n = 0.0
    speed = abs(v_t)
    sgn = 1.0 if v_t > 0.0 else -1.0
    if speed <= v_0:
        c_d = 0.0
    elif speed >= v_1:
        c_d = 1.0
    else:
        c_d = (speed - v_0) / (v_1 - v_0)
    g = -c_f * c_d * sgn
    F_t = g * F_n
    Fx, Fy = -F_n * nx + F_t * tx, -F_n * ny + F_t * ty
    lam_j, lam_b = 0.5 * (R_b + R_j - e), 0.5 * (R_b + R_j + e)
    M_j, M_b = lam_j * F_t, -lam_b * F_t
    if not want_jac:
        return Fx, Fy, M_j, M_b, delta, rate, F_n, True
    wt = tx * wx + ty * wy
    if clipped:
        alpha = 0.0
        beta = 0.0
    else:
        alpha = 1.5 * K * delta ** 0.5 * bracket - k15 * b * rate / ddm ** 2 * ddm_dd
        beta = k15 * b * (1.0 / ddm - rate / ddm ** 2 * ddm_dr)
    gp = -c_f / (v_1 - v_0) if v_0 < speed < v_1 else 0.0
    Fgp = F_n * gp
    Fn_d0, Fn_d1 = alpha, beta * wt / e
    Ft_d0, Ft_d1 = g * alpha, g * beta * wt / e - Fgp * rate / e
    Ft_w0, Ft_w1 = g * beta, Fgp
    Ft_ob, Ft_oj = -Fgp * R_b, Fgp * R_j
    # rows (x, y) of C_nn n n^T + C_nt n t^T + C_tn t n^T + C_tt t t^T
    F_d = (-Fn_d0, -Fn_d1 - F_t / e, Ft_d0, Ft_d1 - F_n / e)
    F_w = (-beta, 0.0, Ft_w0, Ft_w1)
    for blk in range(2):
        C = F_d if blk == 0 else F_w
        ux, uy = C[0] * nx + C[1] * tx, C[0] * ny + C[1] * ty
        sx, sy = C[2] * nx + C[3] * tx, C[2] * ny + C[3] * ty
        col = 2 if blk == 0 else 6          # journal columns; the bearing's get the minus
        Jc[0, col] = nx * ux + tx * sx
        Jc[0, col + 1] = nx * uy + tx * sy
        Jc[1, col] = ny * ux + ty * sx
        Jc[1, col + 1] = ny * uy + ty * sy
    # moments: rows 2 (M_j, factor lam_j) and 3 (M_b, factor -lam_b)
    for row in range(2, 4):
        lam = lam_j if row == 2 else -lam_b
        cn_d, ct_d = lam * Ft_d0 - 0.5 * F_t, lam * Ft_d1
        cn_w, ct_w = lam * Ft_w0, lam * Ft_w1
        Jc[row, 2] = cn_d * nx + ct_d * tx
        Jc[row, 3] = cn_d * ny + ct_d * ty
        Jc[row, 6] = cn_w * nx + ct_w * tx
        Jc[row, 7] = cn_w * ny + ct_w * ty
        Jc[row, 8] = lam * Ft_ob
        Jc[row, 9] = lam * Ft_oj
    for row in range(2):
        tr = tx if row == 0 else ty
        Jc[row, 8] = tr * Ft_ob
        Jc[row, 9] = tr * Ft_oj
    for row in range(4):
        Jc[row, 0], Jc[row, 1] = -Jc[row, 2], -Jc[row, 3]
        Jc[row, 4], Jc[row, 5] = -Jc[row, 6], -Jc[row, 7]
    return Fx, Fy, M_j, M_b, delta, rate, F_n, True


@njit(cache=True, error_model='numpy')
def _port_rate(q, v, di, o):
    """(d, g = d alpha/d d, omega = g . d_dot) of the port direction di[o:o+4]."""
    dx, dy = _dir(q, di, o)
    ddx, ddy = _dir(v, di, o)
    r2 = dx * dx + dy * dy
    gx, gy = -dy / r2, dx / r2
    return dx, dy, ddx, ddy, gx, gy, gx * ddx + gy * ddy


@njit(cache=True, error_model='numpy')
def evaluate(P, c, q, v, Jc, want_jac):
    """The law of clearance joint c at (q, v) with its current onset state."""
    ps, di = P.cl_pos[c], P.cl_dir[c]
    wb = _port_rate(q, v, di, 0)[6]
    wj = _port_rate(q, v, di, 4)[6]
    return contact_law(P.cl_par[c], P.cl_state[c], q[ps[2]] - q[ps[0]], q[ps[3]] - q[ps[1]],
                       v[ps[2]] - v[ps[0]], v[ps[3]] - v[ps[1]], wb, wj, Jc, want_jac)


@njit(cache=True, error_model='numpy')
def _hess(dx, dy):
    r4 = (dx * dx + dy * dy) ** 2
    return 2.0 * dx * dy / r4, (dy * dy - dx * dx) / r4      # H = [[a, b], [b, -a]]


@njit(cache=True, error_model='numpy')
def add_contacts(P, W, q, v, bh2, gh, r, J, want_jac):
    """Add every clearance joint's force to the residual r (rows: -bh2 Q) and, if want_jac,
    -(bh2 dQ/dq + gh dQ/dv) to the iteration matrix J (placed by P.pos)."""
    Jc = W.cJ
    for c in range(P.cl_pos.shape[0]):
        ps, di, par = P.cl_pos[c], P.cl_dir[c], P.cl_par[c]
        dx, dy = q[ps[2]] - q[ps[0]], q[ps[3]] - q[ps[1]]
        if math.hypot(dx, dy) <= par[1] - par[0]:
            continue
        bdx, bdy, bddx, bddy, bgx, bgy, wb = _port_rate(q, v, di, 0)
        jdx, jdy, jddx, jddy, jgx, jgy, wj = _port_rate(q, v, di, 4)
        Fx, Fy, M_j, M_b, _, _, _, inside = contact_law(
            par, P.cl_state[c], dx, dy, v[ps[2]] - v[ps[0]], v[ps[3]] - v[ps[1]], wb, wj, Jc,
            want_jac)
        if not inside:
            continue
        # W f: positions get +-F, the directions D^T g M
        f = (Fx, Fy, M_j, M_b)
        r[ps[2]] -= bh2 * Fx
        r[ps[3]] -= bh2 * Fy
        r[ps[0]] += bh2 * Fx
        r[ps[1]] += bh2 * Fy
        for k in range(4):
            gj = jgx if _DCMP[k] == 0 else jgy
            gb = bgx if _DCMP[k] == 0 else bgy
            if di[4 + k] >= 0:
                r[di[4 + k]] -= bh2 * _DSGN[k] * gj * M_j
            if di[k] >= 0:
                r[di[k]] -= bh2 * _DSGN[k] * gb * M_b
        if not want_jac:
            continue
        # dz/dq and dz/dv as (index, weight) lists: z = 0..3 positions, 4..7 velocities,
        # 8, 9 the angular rates (dq: (H d_dot)^T D, dv: g^T D)
        bhx, bhy = _hess(bdx, bdy)
        jhx, jhy = _hess(jdx, jdy)
        hb = (bhx * bddx + bhy * bddy, bhy * bddx - bhx * bddy)     # H_b d_dot_b
        hj = (jhx * jddx + jhy * jddy, jhy * jddx - jhx * jddy)
        for o in range(4):
            for z in range(10):
                jz = Jc[o, z]
                if jz == 0.0:
                    continue
                # output o's rows of W: (index, weight) entries
                for wi in range(4):
                    if o < 2:
                        if wi >= 2:
                            break
                        i = ps[2 + o] if wi == 0 else ps[o]
                        wgt = 1.0 if wi == 0 else -1.0
                    else:
                        i = di[(4 if o == 2 else 0) + wi]
                        if i < 0:
                            continue
                        gx_, gy_ = (jgx, jgy) if o == 2 else (bgx, bgy)
                        wgt = _DSGN[wi] * (gx_ if _DCMP[wi] == 0 else gy_)
                    base = wgt * jz
                    if z < 8:
                        j = ps[z % 4]
                        _add(J, P, i, j, -(bh2 if z < 4 else gh) * base)
                    else:
                        o4 = 0 if z == 8 else 4
                        hv = hb if z == 8 else hj
                        gv = (bgx, bgy) if z == 8 else (jgx, jgy)
                        for k in range(4):
                            j = di[o4 + k]
                            if j < 0:
                                continue
                            cmp = _DCMP[k]
                            _add(J, P, i, j, -base * _DSGN[k] * (bh2 * hv[cmp] + gh * gv[cmp]))
        # moment Hessian terms M D^T H D on each direction
        add_hessian_at(P, J, di, 0, bdx, bdy, -bh2 * M_b)
        add_hessian_at(P, J, di, 4, jdx, jdy, -bh2 * M_j)


@njit(cache=True, error_model='numpy')
def accept_contacts(P, W, q, v):
    """ClearanceJoint.accept for every joint: record force and penetration, count impacts,
    freeze/clear the onset rate. Returns the index of the deepest joint and its delta."""
    worst, deepest = -1, -np.inf
    for c in range(P.cl_pos.shape[0]):
        st, out = P.cl_state[c], P.cl_out[c]
        _, _, _, _, delta, rate, F_n, _ = evaluate(P, c, q, v, W.cJ, False)
        if delta > 0.0:
            if st[0] == 0.0:
                st[1] = onset_rate(st, P.cl_par[c, 7], delta, rate)[0]
                st[0] = 1.0
                out[2] += 1.0
        else:
            st[0] = 0.0
            st[1] = np.nan
        st[2], st[3] = delta, rate
        out[0], out[1] = F_n, delta
        out[3] = max(out[3], F_n)
        if delta > deepest:
            worst, deepest = c, delta
    return worst, deepest


@njit(cache=True, error_model='numpy')
def contact_error(P, a_prev, h_prev, a0, a1, h):
    """stepping.ErrorControlledStepper.error: the local error of the step a0 -> a1 of size h
    on every eccentricity, from the step means of a (h_prev > 0: a_prev = a_(n-1))."""
    if h_prev > 0.0:
        ref, scale = a_prev, h ** 3 / (6.0 * (h + h_prev))
    else:
        ref, scale = a0, h * h / 12.0
    err = 0.0
    for c in range(P.cl_pos.shape[0]):
        ps = P.cl_pos[c]
        ex = (a1[ps[2]] - ref[ps[2]]) - (a1[ps[0]] - ref[ps[0]])
        ey = (a1[ps[3]] - ref[ps[3]]) - (a1[ps[1]] - ref[ps[1]])
        err = max(err, math.hypot(ex, ey) * scale)
    return err
