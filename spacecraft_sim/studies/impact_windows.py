"""The post-latch figures of one run, per joint and per 1 s window of simulated time, from
the step loop's per-step impact statistics (``solver/compiled/statistics.py``): what the
reference ensemble (``studies/ensemble.py``) summarises and what a run is judged by.

Per joint and window [i, i + 1) s (an impact belongs to the window it starts in):
impacts per second, contact fraction, mean and rms normal force (int F_n dt / T,
sqrt(int F_n^2 dt / T)), impulse quantiles (50/90/99 % of the impacts' int F_n dt; NaN
without impacts) and the peak normal force (over every accepted step). Per run: the latch
times, the hub position and the angular momentum about the centre of mass at the end, the mean and amplitude (half peak-to-peak) of the
sampled yaw over 20-24 s (``studies.metrics``), the first latch-stop contact of each joint
(impulse of T_lock, its peak, the joint's peak clearance force and impulse during it) and
the integrator's counters.
"""
from __future__ import annotations

import math
import time

import numpy as np

from spacecraft_sim.simulation import Simulation
from spacecraft_sim.studies import metrics

WINDOW_STATS = ('impacts_per_s', 'contact_fraction', 'mean_force', 'rms_force', 'impulse_q50',
                'impulse_q90', 'impulse_q99', 'peak_force')
QUANTILES = (0.5, 0.9, 0.99)


def _nan_list(x) -> list:
    return [None if (isinstance(v, float) and math.isnan(v)) else float(v) for v in x]


def collect(cfg, duration: float = 24.0, sample: float = 0.01, window: float = 1.0,
            progress=None) -> dict:
    """Run ``cfg`` for ``duration`` s, sampling the yaw every ``sample`` s (which must divide
    ``window``), and return the figures of the module docstring (plain lists and floats,
    JSON-ready; ``None`` where a figure does not exist)."""
    per = round(window / sample)
    if per < 1 or abs(per * sample - window) > 1e-9 * window:
        raise ValueError(f'sample = {sample} s must divide window = {window} s')
    sim = Simulation(cfg)
    s = sim.solver
    n_j = len(sim.latch_times)
    n_w = int(math.ceil(duration / window - 1e-9))
    impulses = [[[] for _ in range(n_w)] for _ in range(n_j)]
    win = {k: np.full((n_j, n_w), np.nan) for k in WINDOW_STATS}
    ts, yaws = [0.0], [sim.attitude()[1]]
    prev = s.impact_totals()
    s.reset_window_peaks()
    n = int(round(duration / sample))
    wall0 = time.perf_counter()
    for i in range(1, n + 1):
        t_i = min(i * sample, duration)
        sim.advance(t_i)
        ts.append(t_i)
        yaws.append(sim.attitude()[1])
        for j, d in enumerate(s.drain_impacts()):
            for t0, imp in d:
                impulses[j][min(int(t0 // window), n_w - 1)].append(imp)
        if i % per == 0 or i == n:
            w = (i - 1) // per
            T = t_i - w * window
            tot = s.impact_totals()
            d = {k: tot[k] - prev[k] for k in ('impacts', 'contact_time', 'force_integral',
                                              'force_sq_integral')}
            win['impacts_per_s'][:, w] = d['impacts'] / T
            win['contact_fraction'][:, w] = d['contact_time'] / T
            win['mean_force'][:, w] = d['force_integral'] / T
            win['rms_force'][:, w] = np.sqrt(np.maximum(d['force_sq_integral'], 0.0) / T)
            win['peak_force'][:, w] = tot['peak']
            prev = tot
            s.reset_window_peaks()
            if progress:
                progress(t_i, duration)
    for j in range(n_j):
        for w in range(n_w):
            if impulses[j][w]:
                q = np.quantile(impulses[j][w], QUANTILES)
                for k, v in zip(('impulse_q50', 'impulse_q90', 'impulse_q99'), q):
                    win[k][j, w] = v
    clearance = [c.joint - 1 for c in sim.model.contacts]
    for k in WINDOW_STATS:                      # ideal joints have no contact statistics
        for j in range(n_j):
            if j not in clearance:
                win[k][j, :] = np.nan
    h = {'t': np.array(ts), 'yaw': np.array(yaws)}
    stop = s.latch_stop()
    for k in ('impulse', 'peak_torque', 'peak_force', 'force_impulse'):
        stop[k] = np.where(stop['stop_contacts'] > 0, stop[k], np.nan)
    o = sim.outputs()
    return {
        'duration': float(duration), 'sample': float(sample), 'window': float(window),
        'latch_times': _nan_list(sim.latch_times),
        'x_end': float(o.x), 'y_end': float(o.y),
        'angular_momentum_end': float(sim.model.chain.angular_momentum(s.q, s.v)),
        'yaw_mean_20_24': metrics.win_mean(h), 'yaw_amp_20_24': metrics.win_amp(h),
        'first_stop': {k: _nan_list(np.asarray(stop[k], float))
                       for k in ('impulse', 'peak_torque', 'peak_force', 'force_impulse',
                                 'start', 'end')},
        'windows': {k: [_nan_list(row) for row in win[k]] for k in WINDOW_STATS},
        'unlogged_impacts': float(np.sum(s.impact_totals()['unlogged'])),
        'stats': {k: (float(v) if isinstance(v, float) else int(v))
                  for k, v in sim.stats().items()},
        'wall': time.perf_counter() - wall0,
    }
