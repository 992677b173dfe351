"""Independent minimal-coordinate oracle for the ``rigid_ideal`` scenario.

This module is a *test helper*: it deliberately imports nothing from
``spacecraft_sim`` so that it can serve as an independent check of the main
natural-coordinate / Newmark model.  Every number comes from
``/work/shared/model-spec.md``.

Generalized coordinates ``q = (x, y, psi, theta1, theta2)``:

* ``x, y``   hub centre (world), ``psi`` hub yaw;
* ``theta1`` deployment angle of joint 1 (hub - panel 1);
* ``theta2`` deployment angle of joint 2 (panel 1 - panel 2).

The equations of motion are in ``oracle_model.py``, energy and momenta in
``oracle_invariants.py``; both are re-exported here, so ``oracle_minimal`` is the whole
oracle's API.  This module integrates them: latches engage for good the first time
``theta_i >= theta_Li``; this is found with a terminal ``solve_ivp`` event, after which
the integration is restarted with the latch torque switched on.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from oracle_invariants import *  # noqa: F401,F403  (re-exported)
from oracle_model import *  # noqa: F401,F403  (re-exported)
from oracle_invariants import energy_history, momentum_history
from oracle_model import C_MAX, D_BS, E_BS, HUB0, K_BS, NQ, TH_L, rhs, step


def initial_state():
    s = np.zeros(2 * NQ)
    s[0], s[1] = HUB0
    return s


def _switch_functions(i):
    """Scalar functions of the state whose zeros are the points where the
    engaged latch torque of joint ``i`` changes its formula (STEP ramp edges,
    stop contact onset/exit, damping-ramp edges, and the no-pull clip of
    BISTOP).  Restarting the integrator at each of them keeps every segment
    smooth, so the adaptive error control stays honest through the contacts.
    """
    thl = TH_L[i]
    x3, x4 = thl - 0.001, thl + 0.001
    iq, iv = 3 + i, NQ + 3 + i
    fs = [lambda s, c=c: s[iq] - c
          for c in (thl - 0.02, thl - 0.01, x3 - D_BS, x3, x4, x4 + D_BS)]

    def clip_lo(s):
        x, xd = s[iq], s[iv]
        if x >= x3:
            return 1.0
        return K_BS * (x3 - x) ** E_BS - xd * step(x, x3 - D_BS, C_MAX, x3, 0.0)

    def clip_hi(s):
        x, xd = s[iq], s[iv]
        if x <= x4:
            return 1.0
        return K_BS * (x - x4) ** E_BS + xd * step(x, x4, 0.0, x4 + D_BS, C_MAX)

    return fs + [clip_lo, clip_hi]


def simulate(t_end=24.0, control=False, t_eval=None, rtol=1e-10, atol=1e-12,
             method='DOP853', max_step=np.inf, split_contacts=False):
    """Integrate the rigid_ideal spacecraft from the folded state.

    Returns a dict of numpy arrays 't', 'x', 'y', 'yaw', 'x_rate', 'y_rate',
    'yaw_rate', 'theta1', 'theta2', 'theta1_rate', 'theta2_rate', plus
    'latch_times' (tuple of two floats, nan if a latch never engaged),
    'nfev' and 'n_segments'.  With ``t_eval=None`` the samples are the
    solver's own steps (segment-boundary duplicates removed).

    ``split_contacts`` (default False): after a latch engages, restart the
    integration at every switching point of its torque (see
    ``_switch_functions``) instead of letting the step control ride over the
    kinks.  Tried and kept as an option only: over rtol 1e-8..1e-12 it did
    not tighten the spread of the post-latch results (the rattle of the
    panels inside the +-1 mrad latch dead band is very sensitive to
    perturbations), while the default run did (yaw(24) spread ~5e-6 rad).

    Accuracy (default DOP853): pre-latch quantities and the latch times are
    converged to ~1e-8 s or better; after latching, the rattle in the dead
    band makes the theta_i at 24 s reproducible only to ~1e-4 rad, hub x to
    ~1e-8 m, yaw (uncontrolled) to ~5e-6 rad.
    """
    latched = [False, False]
    latch_times = [math.nan, math.nan]
    t0 = 0.0
    s0 = initial_state()
    ts, ys = [], []
    nfev = 0
    nseg = 0
    t_eval_arr = None if t_eval is None else np.asarray(t_eval, float)
    last_fired = None  # (tag, direction to use next segment)

    while True:
        nseg += 1
        if nseg > 200000:
            raise RuntimeError('too many integration segments')
        # engage immediately a latch already past its angle at a restart
        for i in range(2):
            if not latched[i] and s0[3 + i] >= TH_L[i] and t0 > 0.0:
                latched[i] = True
                latch_times[i] = t0
        events, tags, funcs = [], [], []
        for i in range(2):
            if not latched[i]:
                f = (lambda s, i=i: s[3 + i] - TH_L[i])
                tags.append(('latch', i))
                funcs.append(f)
                events.append((f, 1.0))
            elif split_contacts:
                for k, f in enumerate(_switch_functions(i)):
                    tags.append(('switch', i, k))
                    funcs.append(f)
                    events.append((f, 0.0))
        ev_list = []
        for tag, (f, direction) in zip(tags, events):
            bias = 0.0
            if last_fired is not None and last_fired[0] == tag:
                # the segment starts on this function's zero: accept only the
                # opposite crossing, and move the start off the zero by a
                # negligible bias so that it is not re-detected at t0
                direction = last_fired[1]
                bias = -direction * 1e-12

            def ev(t, s, f=f, bias=bias):
                return f(s) + bias
            ev.terminal = True
            ev.direction = direction
            ev_list.append(ev)
        lat = tuple(latched)
        sol = solve_ivp(lambda t, s: rhs(t, s, lat, control), (t0, t_end), s0,
                        method=method, rtol=rtol, atol=atol, events=ev_list or None,
                        dense_output=t_eval_arr is not None, max_step=max_step)
        if sol.status < 0:
            raise RuntimeError(sol.message)
        nfev += sol.nfev
        t1 = sol.t[-1]
        if t_eval_arr is None:
            sl = slice(1, None) if ts else slice(None)
            ts.append(sol.t[sl])
            ys.append(sol.y[:, sl])
        else:
            if ts:
                mask = (t_eval_arr > t0) & (t_eval_arr <= t1)
            else:
                mask = (t_eval_arr >= t0) & (t_eval_arr <= t1)
            if mask.any():
                ts.append(t_eval_arr[mask])
                ys.append(sol.sol(t_eval_arr[mask]))
        if sol.status != 1:
            break
        # a terminal event ended this segment
        fired = [k for k in range(len(tags))
                 if len(sol.t_events[k]) and sol.t_events[k][0] >= t1 - 1e-12 * max(1.0, t1)]
        if not fired:
            raise RuntimeError('terminal event not found')
        s_prev = sol.y[:, -2] if sol.y.shape[1] >= 2 else s0
        last_fired = None
        for k in fired:
            tag = tags[k]
            if tag[0] == 'latch':
                latched[tag[1]] = True
                latch_times[tag[1]] = float(sol.t_events[k][0])
            else:
                # forbid an immediate spurious re-detection of the same crossing
                before = funcs[k](s_prev)
                last_fired = (tag, 1.0 if before > 0 else -1.0)
        t0 = t1
        s0 = sol.y[:, -1].copy()
        if t0 >= t_end:
            break

    t = np.concatenate(ts) if ts else np.zeros(0)
    y = np.concatenate(ys, axis=1) if ys else np.zeros((2 * NQ, 0))
    names = ('x', 'y', 'yaw', 'theta1', 'theta2')
    out = {'t': t}
    for k, n in enumerate(names):
        out[n] = y[k]
        out[n + '_rate'] = y[NQ + k]
    out['latch_times'] = (float(latch_times[0]), float(latch_times[1]))
    out['nfev'] = nfev
    out['n_segments'] = nseg
    return out


if __name__ == '__main__':  # pragma: no cover
    import time
    for ctrl in (False, True):
        t_start = time.time()
        r = simulate(control=ctrl)
        dt = time.time() - t_start
        E = energy_history(r)
        P, H, _ = momentum_history(r)
        print(f'control={ctrl}: latch={r["latch_times"]} x(24)={r["x"][-1]:.6f} '
              f'y(24)={r["y"][-1]:.6f} yaw(24)={r["yaw"][-1]:.6f} '
              f'peak|yaw|={np.abs(r["yaw"]).max():.6f} th=({r["theta1"][-1]:.6f}, '
              f'{r["theta2"][-1]:.6f}) |P|max={np.abs(P).max():.2e} |H|max={np.abs(H).max():.2e} '
              f'nfev={r["nfev"]} steps={len(r["t"])} {dt:.1f}s')
