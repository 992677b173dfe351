"""Compiled assembly of the fast path: joint angles, latch torques, springs and cable loop,
hub torque, ANCF elastic and damping forces, constraints, and the Newton residual and
iteration matrix of one Newmark iterate (the equations of ``model/spacecraft.py`` and
``model/chain.py``; the laws are those of ``model/laws.py``). ``solver/compiled/arrays.py``
builds the :class:`FastArrays`; ``solver/compiled/loop.py`` uses the assembly.
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np

from spacecraft_sim.jit import jit
from spacecraft_sim.model.laws import (angle_between, angle_gradient, angle_hessian,
                                       cable_loop_torque, direction_angle, latch_torque,
                                       pd_torque, spring_torque, unwrap)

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
    'damp',                                     # their Kelvin-Voigt damping coefficient [s]
    'pos',                                      # coordinate/constraint -> matrix row/column
    'kl', 'ku',                                 # band widths of the ordered matrix
    'coupled',                                  # matrix keeps the off-diagonal joint terms
    'cl_pos', 'cl_dir', 'cl_par',               # clearance joints (compiled/contact.py)
    'cl_state', 'cl_out',                       # their mutable onset state and outputs
    'max_pen',                                  # solver.max_penetration [m]
    'max_vv',                                   # solver.max_velocity_violation [m/s]
    'cl_joint',                                 # joint (0-based) of each clearance joint
    'st_cl', 'st_imp', 'st_lat',                # per-step statistics (compiled/statistics.py)
])

Work = namedtuple('Work', ['Q', 'theta', 'gcol', 'gval', 'theta_dot', 'tau',
                           'wm', 'Ke', 'base', 'v_base', 'dq', 'mu', 'qn', 'an', 'vn', 'r', 'rp',
                           'theta_new', 'cJ', 's_q', 's_v', 's_a', 's_lam', 's_ap',
                           'lat',        # (k, 3): engaged latches' (T, dT/dtheta, dT/dtheta_dot)
                           'lr'])        # the low-rank contact update (compiled/low_rank.py)


def make_work(n, m, k, n_dir, lr=None):
    """Preallocated scratch arrays of the kernels (no allocation inside a step); ``lr``: the
    :func:`~spacecraft_sim.solver.compiled.low_rank.make_low_rank` workspace (default: none,
    the matrix is refactored whole)."""
    from spacecraft_sim.solver.compiled.low_rank import make_low_rank
    f = np.zeros
    if lr is None:
        lr = make_low_rank(n + m, np.zeros(0, np.int64), np.zeros(n + m, np.int64))
    return Work(f(n), f(k), np.zeros((k, 8), np.int64), f((k, 8)), f(k), f(k),
                f(n_dir), f((8, 8)), f(n), f(n), f(n), f(m), f(n), f(n), f(n), f(n + m),
                f(n + m), f(k), f((4, 10)), f(n), f(n), f(n), f(m), f((2, n)), f((k, 3)), lr)


_DSGN = np.array([1.0, 1.0, -1.0, -1.0])
_DCMP = np.array([0, 1, 0, 1])


@jit
def direction_at(q, di, o):
    """Direction d = q[+] - q[-] of the 4 coordinate indices di[o:o+4] = (+x, +y, -x, -y)
    (-1: absent)."""
    dx = q[di[o]]
    dy = q[di[o + 1]]
    if di[o + 2] >= 0:
        dx -= q[di[o + 2]]
    if di[o + 3] >= 0:
        dy -= q[di[o + 3]]
    return dx, dy


@jit
def _direction(P, q, m):
    """Direction m of the model (P.dir_idx)."""
    return direction_at(q, P.dir_idx[m], 0)


@jit
def joint_angles(P, q, theta_ref, theta):
    """theta_k, unwrapped against theta_ref (AngleMap.angles)."""
    for k in range(len(P.ang_a)):
        ax, ay = _direction(P, q, P.ang_a[k])
        bx, by = _direction(P, q, P.ang_b[k])
        th = P.ang_off[k] + P.ang_sign[k] * angle_between(ax, ay, bx, by)
        theta[k] = unwrap(th, theta_ref[k])


@jit
def hub_yaw(P, q, yaw_ref):
    """Hub yaw psi = alpha_hub - pi/4 (``Chain.yaw``), unwrapped against yaw_ref."""
    dx, dy = _direction(P, q, 0)
    return unwrap(direction_angle(dx, dy) - np.pi / 4, yaw_ref)


@jit
def _add(J, P, i, j, x):
    J[P.pos[i], P.pos[j]] += x


@jit
def joint_kinematics(P, W, q, v, theta_ref):
    """Joint angles theta (unwrapped against theta_ref), their gradients d theta / d q
    (W.gcol, W.gval: <= 8 coordinates each) and rates theta_dot = G v into W."""
    k_j = len(P.ang_a)
    theta, gcol, gval = W.theta, W.gcol, W.gval
    gval[:, :] = 0.0
    for k in range(k_j):
        for side in range(2):
            mdir = P.ang_a[k] if side == 0 else P.ang_b[k]
            dx, dy = _direction(P, q, mdir)
            gx, gy = angle_gradient(dx, dy)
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


@jit
def assemble(P, W, q, v, a, mu, bh2, gh, theta_ref, yaw_ref, engaged, command, r, J, want_jac,
             coupling):
    """Residual r = [bh2 (M a - Q) + Phi_q^T mu; Phi] (natural order) and, if want_jac, the
    iteration matrix [[M + bh2 (H_mu/bh2 - Q_q) - gh Q_v, Phi_q^T], [Phi_q, 0]] into J
    (zeroed here, rows/columns placed by P.pos): :func:`assemble_structure` and
    :func:`add_latch_tangent`."""
    assemble_structure(P, W, q, v, a, mu, bh2, gh, theta_ref, yaw_ref, engaged, command, r, J,
                       want_jac, coupling)
    if want_jac:
        add_latch_tangent(P, W, q, bh2, gh, J)


@jit
def add_latch_tangent(P, W, q, bh2, gh, J):
    """Add the engaged latches' tangent -(bh2 dQ_L/dq + gh dQ_L/dv) into J (placed by P.pos):
    -(bh2 dT/dtheta + gh dT/dtheta_dot) g g^T per latch, and the torque's direction
    Hessians -bh2 T (+-) D^T H D. Uses the joint gradients and the latch torques (W.lat) of
    the preceding :func:`assemble_structure` at the same q, v."""
    for k in range(len(P.ang_a)):
        t_l, dt_l, dt_lv = W.lat[k, 0], W.lat[k, 1], W.lat[k, 2]
        coef = -bh2 * dt_l - gh * dt_lv
        if coef != 0.0:
            _add_joint_outer(P, W, J, k, k, coef)
        if t_l != 0.0:
            _add_dir_hessian(P, J, q, P.ang_a[k], -bh2 * P.ang_sign[k] * t_l)
            _add_dir_hessian(P, J, q, P.ang_b[k], bh2 * P.ang_sign[k] * t_l)


@jit
def _add_joint_outer(P, W, J, k1, k2, coef):
    """J += coef g_k1^T g_k2 (the joint angles' gradients W.gcol, W.gval)."""
    gcol, gval = W.gcol, W.gval
    for c1 in range(8):
        i = gcol[k1, c1]
        if i < 0:
            continue
        gi = coef * gval[k1, c1]
        for c2 in range(8):
            j = gcol[k2, c2]
            if j >= 0:
                _add(J, P, i, j, gi * gval[k2, c2])


@jit
def assemble_structure(P, W, q, v, a, mu, bh2, gh, theta_ref, yaw_ref, engaged, command, r, J,
                       want_jac, coupling):
    """:func:`assemble` without the latches' tangent (their torques are in r, and in W.lat
    for :func:`add_latch_tangent`).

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
    joint_kinematics(P, W, q, v, theta_ref)
    theta, theta_dot, gcol, gval = W.theta, W.theta_dot, W.gcol, W.gval
    # --- springs + cable loop + latches ----------------------------------------------
    tau = W.tau
    for k in range(k_j):
        tau[k] = spring_torque(P.sp_k[k], P.sp_th0[k], theta[k])
    cable_loop_torque(P.C, P.k_ccl, theta, tau)
    if want_jac:
        # -bh2 (G^T dtau G) for the springs and the cable loop
        for k1 in range(k_j):
            for k2 in range(k_j):
                if k1 != k2 and not coupling:
                    continue
                coef = -bh2 * P.slope[k1, k2]
                if coef != 0.0:
                    _add_joint_outer(P, W, J, k1, k2, coef)
        # -bh2 sum_m w_m D_m^T H_m D_m, w = S^T tau (the latches' part: add_latch_tangent)
        n_dir = P.dir_idx.shape[0]
        wm = W.wm
        wm[:] = 0.0
        for k in range(k_j):
            wm[P.ang_a[k]] += P.ang_sign[k] * tau[k]
            wm[P.ang_b[k]] -= P.ang_sign[k] * tau[k]
        for mdir in range(n_dir):
            if wm[mdir] != 0.0:
                _add_dir_hessian(P, J, q, mdir, -bh2 * wm[mdir])
    lat = W.lat
    lat[:, :] = 0.0
    lp = P.lat_par
    for k in range(k_j):
        if engaged[k]:
            t_l, dt_l, dt_lv = latch_torque(theta[k], theta_dot[k], P.lat_angle[k], lp[0],
                                            lp[1], lp[2], lp[3], lp[4], lp[5], lp[6])
            tau[k] += t_l
            lat[k, 0], lat[k, 1], lat[k, 2] = t_l, dt_l, dt_lv
    for k in range(k_j):
        for c in range(8):
            if gcol[k, c] >= 0:
                Q[gcol[k, c]] += gval[k, c] * tau[k]
    # --- hub torque (command, PD) through the hub direction -------------------------
    hx, hy = _direction(P, q, 0)
    hgx, hgy = angle_gradient(hx, hy)
    psi_dot = 0.0
    for c in range(4):
        col = P.dir_idx[0, c]
        if col >= 0:
            psi_dot += _DSGN[c] * (hgx if _DCMP[c] == 0 else hgy) * v[col]
    if P.hub_par[0] != 0.0:
        psi = hub_yaw(P, q, yaw_ref)
        tau_h = pd_torque(psi, psi_dot, P.hub_par[1], P.hub_par[2], P.hub_par[3], command)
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
                rx, ry = _slope(P, q, o, g)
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
                if P.damp != 0.0:
                    _axial_damping_at(P, Ke, v, o, g, rx, ry, bh2, gh, Q, want_jac)
            if want_jac:
                for i in range(8):
                    for j in range(8):
                        _add(J, P, o + i, o + j, Ke[i, j])
    if P.damp != 0.0:
        _bending_damping(P, v, gh, Q, J, want_jac)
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


@jit
def _add_dir_hessian(P, J, q, mdir, w):
    """J += w D_m^T (d^2 alpha / d d^2) D_m."""
    dx, dy = _direction(P, q, mdir)
    add_hessian_at(P, J, P.dir_idx[mdir], 0, dx, dy, w)


@jit
def add_hessian_at(P, J, di, o, dx, dy, w):
    """J += w D^T (d^2 alpha / d d^2) D for the direction d = (dx, dy) whose (+x, +y, -x, -y)
    coordinate indices are di[o:o+4] (-1: absent)."""
    hxx, hxy = angle_hessian(dx, dy)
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


@jit
def _slope(P, x, o, g):
    """r' = S'(xi_g) e of the ANCF element whose 8 coordinates start at x[o], at
    Gauss point g (Eqs. 16-17, 22); with x = v, its rate v'."""
    rx = 0.0
    ry = 0.0
    for aa in range(4):
        rx += P.gdS[g, aa] * x[o + 2 * aa]
        ry += P.gdS[g, aa] * x[o + 2 * aa + 1]
    return rx, ry


@jit
def _axial_damping_at(P, Ke, v, o, g, rx, ry, bh2, gh, Q, want_jac):
    """Kelvin-Voigt damping of an ANCF element (``AncfBeam.damping_force``) at Gauss point g,
    axial part: f_d = c EA int S'^T r' (r' . v') dx, Q -= f_d, and, if want_jac,
    bh2 d f_d / dq + gh d f_d / dv into the element's Ke, with
    d f_d / dq = c EA int S'^T (r'.v' I + r' v'^T) S' dx, d f_d / dv = c EA int S'^T r' r'^T S'
    dx (c = P.damp; r' = (rx, ry) at g)."""
    vx, vy = _slope(P, v, o, g)
    rate = rx * vx + ry * vy
    cw = P.damp * P.EA * P.gw[g]
    for aa in range(4):
        f = cw * rate * P.gdS[g, aa]
        Q[o + 2 * aa] -= f * rx
        Q[o + 2 * aa + 1] -= f * ry
    if want_jac:
        for aa in range(4):
            for bb in range(4):
                base = cw * P.gdS[g, aa] * P.gdS[g, bb]
                Ke[2 * aa, 2 * bb] += base * (bh2 * (rate + rx * vx) + gh * rx * rx)
                Ke[2 * aa, 2 * bb + 1] += base * (bh2 * rx * vy + gh * rx * ry)
                Ke[2 * aa + 1, 2 * bb] += base * (bh2 * ry * vx + gh * ry * rx)
                Ke[2 * aa + 1, 2 * bb + 1] += base * (bh2 * (rate + ry * vy) + gh * ry * ry)


@jit
def _bending_damping(P, v, gh, Q, J, want_jac):
    """Bending part of the panels' Kelvin-Voigt damping: f_d = c K_b v, Q -= f_d, and
    gh c K_b into J."""
    for i in range(P.n):
        s = 0.0
        for p in range(P.Kb_ptr[i], P.Kb_ptr[i + 1]):
            s += P.Kb_val[p] * v[P.Kb_idx[p]]
            if want_jac:
                _add(J, P, i, P.Kb_idx[p], gh * P.damp * P.Kb_val[p])
        Q[i] -= P.damp * s
