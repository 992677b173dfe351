"""Per-step statistics of the impacts, accumulated over the accepted steps of the step loop
(:func:`record_step`, called by ``loop._accept``): what the sampled outputs cannot see
between samples.

A clearance joint is in contact while its penetration delta > 0 (paper Eq. 33); an impact
is an episode of contact, from the first accepted state with delta > 0 to the first with
delta <= 0 again. Integrals over time are trapezoidal over the accepted steps (the normal
force is 0 at the separated states around an episode). Per clearance joint c, ``st_cl[c]``
holds, cumulative since t = 0 unless said otherwise:

    [0] impacts started            [1] time in contact (s)
    [2] int F_n dt (N s)           [3] int F_n^2 dt (N^2 s)
    [4] impulse of the current impact so far (N s)
    [5] largest F_n since :func:`reset_peaks` (N)
    [6] in contact at the last accepted state (0/1)     [7] F_n there (N)
    [8] impacts not logged (log full)   [9] start time of the current impact (s)
    [10] entries in the impact log ``st_imp[c]`` = (start time, impulse) of finished impacts

A latch stop (paper Eq. 5) is in contact while its latch is engaged and the joint angle is
beyond the stop's free band, |theta - theta_L| > gap. Per joint k, ``st_lat[k]``:

    [0] stop contacts started      [1] in stop contact at the last accepted state (0/1)
    [2] int T_lock dt over the first stop contact (N m s)    [3] its largest |T_lock| (N m)
    [4] the joint's largest clearance F_n during it (N)     [5] int F_n dt during it (N s)
    [6] T_lock at the last accepted state (N m)   [7] first stop contact over (0/1)
    [8], [9] start and end time of the first stop contact (s)
"""
from __future__ import annotations

import numpy as np

from spacecraft_sim.jit import jit
from spacecraft_sim.model.laws import latch_torque
from spacecraft_sim.solver.compiled.assemble import joint_kinematics

N_CL, N_LAT = 11, 10
LOG_SIZE = 4096          # impacts logged per clearance joint between two drains


def statistics_arrays(n_contacts: int, n_joints: int):
    """Zeroed (st_cl, st_imp, st_lat)."""
    return (np.zeros((n_contacts, N_CL)), np.zeros((n_contacts, LOG_SIZE, 2)),
            np.zeros((n_joints, N_LAT)))


@jit
def _contact_of_joint(P, k):
    for c in range(P.cl_joint.shape[0]):
        if P.cl_joint[c] == k:
            return c
    return -1


@jit
def record_step(P, W, h, t, q, v, theta_ref, engaged):
    """Accumulate the accepted step of size h ending at time t at state (q, v); the
    clearance joints' outputs ``P.cl_out`` are those of this state (``accept_contacts``)
    and theta_ref its unwrapped joint angles."""
    lp = P.lat_par
    any_engaged = False
    for k in range(len(engaged)):
        if engaged[k]:
            any_engaged = True
    if any_engaged:
        joint_kinematics(P, W, q, v, theta_ref)
    for k in range(len(engaged)):
        L = P.st_lat[k]
        tau = 0.0
        in_stop = False
        if engaged[k]:
            tau = latch_torque(W.theta[k], W.theta_dot[k], P.lat_angle[k], lp[0], lp[1], lp[2],
                               lp[3], lp[4], lp[5], lp[6])[0]
            in_stop = abs(theta_ref[k] - P.lat_angle[k]) > lp[4]
        was = L[1] != 0.0
        if in_stop and not was:
            L[0] += 1.0
            if L[7] == 0.0 and L[0] == 1.0:
                L[8] = t - h
        if L[0] >= 1.0 and L[7] == 0.0 and (in_stop or was):
            L[2] += 0.5 * h * (L[6] + tau)
            L[3] = max(L[3], abs(tau))
            c = _contact_of_joint(P, k)
            if c >= 0:
                F = P.cl_out[c, 0]
                L[4] = max(L[4], F)
                L[5] += 0.5 * h * (P.st_cl[c, 7] + F)
            if was and not in_stop:
                L[7] = 1.0
                L[9] = t
        L[1] = 1.0 if in_stop else 0.0
        L[6] = tau
    for c in range(P.cl_pos.shape[0]):
        S = P.st_cl[c]
        F, delta = P.cl_out[c, 0], P.cl_out[c, 1]
        now = delta > 0.0
        was = S[6] != 0.0
        area = 0.5 * h * (S[7] + F)
        S[2] += area
        S[3] += 0.5 * h * (S[7] * S[7] + F * F)
        S[1] += 0.5 * h * ((1.0 if was else 0.0) + (1.0 if now else 0.0))
        if now and not was:
            S[0] += 1.0
            S[4] = 0.0
            S[9] = t - h
        if now or was:
            S[4] += area
        if was and not now:
            i = int(S[10])
            if i < P.st_imp.shape[1]:
                P.st_imp[c, i, 0] = S[9]
                P.st_imp[c, i, 1] = S[4]
                S[10] += 1.0
            else:
                S[8] += 1.0
            S[4] = 0.0
        S[5] = max(S[5], F)
        S[6] = 1.0 if now else 0.0
        S[7] = F
