"""Compiled outputs of the current state: the consistent (index-1) accelerations and
reactions, the joint and hub quantities, the contact reports and the energy, in one kernel
call (the equations of ``Simulation.outputs`` on the vectorised model, which the tests
compare it with).

The reactions are those of the index-1 solve at (q, v) (``solver/base.py``)

    [[M, Phi_q^T], [Phi_q, 0]] [a; lambda] = [Q; -(Phi_q v)_q v],

with the matrix of :func:`assemble_structure` at beta h^2 = gamma h = 0
(:func:`index1_matrix`, in the band ordering, factored by the banded LU) and the convective
term in closed form: the rigid lengths |q_j - q_i|^2 - l^2 give
-(Phi_q v)_q v = -2 |v_j - v_i|^2, the linear joint rows 0.

``out`` (:data:`N_SCALARS` + 3 joints + 4 contacts): yaw, yaw rate, the cable-loop torque
of joint 2, hub force (x, y), hub torque, energy; then theta, theta_dot, the joint torques
(springs + cable loop + latches); then per clearance joint c the force on the journal
(x, y), its friction moment and its penetration (>= 0).
"""
from __future__ import annotations

import math

import numpy as np

from spacecraft_sim.jit import jit
from spacecraft_sim.model.laws import cable_loop_torque, latch_potential
from spacecraft_sim.solver.compiled.assemble import (_add, _direction, assemble_structure,
                                                     direction_at, hub_yaw)
from spacecraft_sim.solver.compiled.banded import band_lu, band_solve
from spacecraft_sim.solver.compiled.contact import add_contacts, evaluate

N_SCALARS = 7


@jit
def index1_matrix(P, q, J):
    """[[M, Phi_q^T], [Phi_q, 0]] into J (zeroed here, placed by P.pos): the iteration matrix
    of :func:`assemble_structure` at beta h^2 = gamma h = 0."""
    n = P.n
    J[:, :] = 0.0
    for i in range(n):
        for p in range(P.M_ptr[i], P.M_ptr[i + 1]):
            _add(J, P, i, P.M_idx[p], P.M_val[p])
    n_r = len(P.rig_l2)
    for row in range(n_r):
        for c in range(2):
            ii, jj = P.rig_i[row, c], P.rig_j[row, c]
            d = q[jj] - q[ii]
            for i, w in ((jj, 2.0 * d), (ii, -2.0 * d)):
                _add(J, P, n + row, i, w)
                _add(J, P, i, n + row, w)
    for row in range(len(P.B_ptr) - 1):
        for p in range(P.B_ptr[row], P.B_ptr[row + 1]):
            _add(J, P, n + n_r + row, P.B_idx[p], P.B_val[p])
            _add(J, P, P.B_idx[p], n + n_r + row, P.B_val[p])


@jit
def output_values(P, W, q, v, theta_ref, yaw_ref, engaged, command, J, piv, sol, out):
    """The outputs of (q, v) into out (module docstring) and the consistent [a; lambda] into
    sol (natural order). J (N, N) and piv (N) are scratch (not the integrator's factors).
    False if the index-1 matrix is singular."""
    n, m = P.n, P.m
    k_j = len(P.ang_a)
    an, mu, r = W.an, W.mu, W.r
    an[:] = 0.0
    mu[:] = 0.0
    index1_matrix(P, q, J)
    # Q at a = 0, mu = 0 (r = [-Q; Phi])
    assemble_structure(P, W, q, v, an, mu, 1.0, 0.0, theta_ref, yaw_ref, engaged, command, r, J,
                       False, P.coupled)
    hub_s = r[:4].copy()                   # minus the structural Q on the hub coordinates
    if P.cl_pos.shape[0] > 0:
        add_contacts(P, W, q, v, 1.0, 0.0, r, J, False)
    for i in range(n):
        sol[P.pos[i]] = -r[i]
    n_r = len(P.rig_l2)
    for row in range(n_r):
        g = 0.0
        for c in range(2):
            dv = v[P.rig_j[row, c]] - v[P.rig_i[row, c]]
            g += dv * dv
        sol[P.pos[n + row]] = -2.0 * g
    for row in range(n_r, m):
        sol[P.pos[n + row]] = 0.0
    if not band_lu(J, P.kl, P.ku, piv):
        return False
    band_solve(J, P.kl, P.ku, piv, sol)
    for i in range(n):
        an[i] = sol[P.pos[i]]
    for i in range(m):
        mu[i] = sol[P.pos[n + i]]
    sol[:n] = an
    sol[n:] = mu
    # joint quantities (theta, theta_dot, tau of the assembly at this state)
    o = N_SCALARS
    for k in range(k_j):
        out[o + k] = W.theta[k]
        out[o + k_j + k] = W.theta_dot[k]
        out[o + 2 * k_j + k] = W.tau[k]
    # hub: yaw, its rate, the arrays' loads through joint 1 (joint torque, ideal-joint
    # reactions -Phi_q^T lambda, the clearance contact on the hub coordinates)
    dx, dy = _direction(P, q, 0)
    ddx, ddy = direction_at(v, P.dir_idx[0], 0)
    out[0] = hub_yaw(P, q, yaw_ref)
    out[1] = (dx * ddy - dy * ddx) / (dx * dx + dy * dy)
    qh = np.zeros(4)                       # generalized forces on the hub coordinates
    for c in range(8):
        col = W.gcol[0, c]
        if 0 <= col < 4:
            qh[col] += W.gval[0, c] * W.tau[0]
    for row in range(len(P.B_ptr) - 1):
        for p in range(P.B_ptr[row], P.B_ptr[row + 1]):
            col = P.B_idx[p]
            if col < 4:
                qh[col] -= P.B_val[p] * mu[n_r + row]
    # the contacts' part on the hub coordinates: total Q minus the structure's
    for k in range(4):
        qh[k] += -r[k] + hub_s[k]
    out[3] = qh[0] + qh[2]
    out[4] = qh[1] + qh[3]
    out[5] = -dy * qh[2] + dx * qh[3]
    # cable loop torque of joint 2
    ccl = W.theta_new
    ccl[:] = 0.0
    cable_loop_torque(P.C, P.k_ccl, W.theta, ccl)
    out[2] = ccl[1] if k_j > 1 else 0.0
    # energy: kinetic + springs + cable loop + latch stops + strain + contact
    e = 0.0
    for i in range(n):
        s = 0.0
        for p in range(P.M_ptr[i], P.M_ptr[i + 1]):
            s += P.M_val[p] * v[P.M_idx[p]]
        e += 0.5 * v[i] * s
    for k in range(k_j):
        d_th = P.sp_th0[k] - W.theta[k]
        e += 0.5 * P.sp_k[k] * d_th * d_th
    for row in range(P.C.shape[0]):
        c_th = 0.0
        for k in range(k_j):
            c_th += P.C[row, k] * W.theta[k]
        e += 0.5 * P.k_ccl * c_th * c_th
    lp = P.lat_par
    for k in range(k_j):
        if engaged[k]:
            e += latch_potential(W.theta[k], P.lat_angle[k], lp[0], lp[1], lp[4], lp[5], lp[6])
    for bi in range(len(P.beam_start)):
        s0 = P.beam_start[bi]
        for el in range(P.n_el):
            ofs = s0 + 4 * el
            for g in range(len(P.gw)):
                rx, ry = 0.0, 0.0
                for aa in range(4):
                    rx += P.gdS[g, aa] * q[ofs + 2 * aa]
                    ry += P.gdS[g, aa] * q[ofs + 2 * aa + 1]
                eps = 0.5 * (rx * rx + ry * ry - 1.0)
                e += 0.5 * P.EA * P.gw[g] * eps * eps
    for i in range(n):
        s = 0.0
        for p in range(P.Kb_ptr[i], P.Kb_ptr[i + 1]):
            s += P.Kb_val[p] * q[P.Kb_idx[p]]
        e += 0.5 * q[i] * s
    oc = o + 3 * k_j
    for c in range(P.cl_pos.shape[0]):
        res = evaluate(P, c, q, v, W.cJ, False)
        delta = res[4]
        out[oc + 4 * c] = res[0]
        out[oc + 4 * c + 1] = res[1]
        out[oc + 4 * c + 2] = res[2]
        out[oc + 4 * c + 3] = max(delta, 0.0)
        if delta > 0.0:
            e += 0.4 * P.cl_par[c, 2] * delta ** 2.5
    out[6] = e
    return math.isfinite(e)
