"""Compiled clearance joints of the fast path: the contact law of ``model/laws.py`` (paper
Eqs. 31-43) on the chain's ports, as ``model/clearance_joint.py`` applies it, the
between-step onset bookkeeping and the local error estimate of the step control.

Per clearance joint c the arrays of ``FastArrays`` (``solver/compiled/arrays.py``) hold
    cl_pos[c] = (bearing x, y, journal x, y) coordinate indices,
    cl_dir[c] = (bearing +x, +y, -x, -y, journal +x, +y, -x, -y), -1 where absent,
    cl_par[c] = the law's parameters (``laws.contact_law``),
and two mutable rows the kernels update between steps (exchanged with the
``ClearanceJoint`` objects by ``arrays.contacts_to_arrays`` / ``contacts_from_arrays``):
    cl_state[c] = the onset state of ``laws.onset_rate``,
    cl_out[c]   = (normal force, penetration delta, impacts, peak normal force)
at the last accepted step (peak: over every accepted step).

Generalized forces (virtual work): with f = (F_x, F_y, M_j, M_b), Q = W f, where F acts
on the journal's position, -F on the bearing's, and the moments on the two directions
through the angle gradients g = d alpha / d d.  Newton's matrix gets
-(beta h^2) dQ/dq - (gamma h) dQ/dv with dQ/dq = W J dz/dq + M_j D_j^T H_j D_j +
M_b D_b^T H_b D_b, dQ/dv = W J dz/dv and the law's 4 x 10 Jacobian J = df/dz.
"""
from __future__ import annotations

import math

import numpy as np

from spacecraft_sim.jit import jit
from spacecraft_sim.model.laws import (angle_gradient, angle_hessian, contact_law, onset_accept,
                                       penetration)
from spacecraft_sim.solver.compiled.assemble import (_DCMP, _DSGN, _add, add_hessian_at,
                                                     direction_at)


@jit
def _port_rate(q, v, di, o):
    """(d, g = d alpha/d d, omega = g . d_dot) of the port direction di[o:o+4]."""
    dx, dy = direction_at(q, di, o)
    ddx, ddy = direction_at(v, di, o)
    gx, gy = angle_gradient(dx, dy)
    return dx, dy, ddx, ddy, gx, gy, gx * ddx + gy * ddy


@jit
def evaluate(P, c, q, v, Jc, want_jac):
    """The law of clearance joint c at (q, v) with its current onset state."""
    ps, di = P.cl_pos[c], P.cl_dir[c]
    wb = _port_rate(q, v, di, 0)[6]
    wj = _port_rate(q, v, di, 4)[6]
    return contact_law(P.cl_par[c], P.cl_state[c], q[ps[2]] - q[ps[0]], q[ps[3]] - q[ps[1]],
                       v[ps[2]] - v[ps[0]], v[ps[3]] - v[ps[1]], wb, wj, Jc, want_jac)


@jit
def add_contacts(P, W, q, v, bh2, gh, r, J, want_jac):
    """Add every clearance joint's force to the residual r (rows: -bh2 Q) and, if want_jac,
    -(bh2 dQ/dq + gh dQ/dv) to the iteration matrix J (placed by P.pos)."""
    Jc = W.cJ
    for c in range(P.cl_pos.shape[0]):
        ps, di, par = P.cl_pos[c], P.cl_dir[c], P.cl_par[c]
        dx, dy = q[ps[2]] - q[ps[0]], q[ps[3]] - q[ps[1]]
        if penetration(dx, dy, par[1] - par[0])[1] <= 0.0:
            continue
        bdx, bdy, bddx, bddy, bgx, bgy, wb = _port_rate(q, v, di, 0)
        jdx, jdy, jddx, jddy, jgx, jgy, wj = _port_rate(q, v, di, 4)
        Fx, Fy, M_j, M_b, _, _, _, _, _, _, inside = contact_law(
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
        bhx, bhy = angle_hessian(bdx, bdy)
        jhx, jhy = angle_hessian(jdx, jdy)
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


@jit
def accept_contacts(P, W, q, v):
    """ClearanceJoint.accept for every joint: record force and penetration, count impacts,
    freeze/clear the onset rate. Returns the index of the deepest joint and its delta."""
    worst, deepest = -1, -np.inf
    for c in range(P.cl_pos.shape[0]):
        st, out, par = P.cl_state[c], P.cl_out[c], P.cl_par[c]
        res = evaluate(P, c, q, v, W.cJ, False)
        delta, rate, F_n = res[4], res[5], res[6]
        if onset_accept(st, par[7], par[8] != 0.0, delta, rate):
            out[2] += 1.0
        out[0], out[1] = F_n, delta
        out[3] = max(out[3], F_n)
        if delta > deepest:
            worst, deepest = c, delta
    return worst, deepest


@jit
def contact_error(P, a_prev, h_prev, a0, a1, h):
    """The step control's local error of the step a0 -> a1 of size h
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
