"""Convergence of the clearance scenarios when the step is halved.

The clearance runs are error-controlled (``spacecraft_sim/solver/step_control.py``): dt is
the largest step and ``solver.error_tolerance`` bounds the local error of the Newmark update
on every clearance joint's eccentricity, an O(h^3) quantity.  "Halving the step" therefore halves
dt and divides the tolerance by 2^3 = 8, so that the accepted steps halve everywhere
(free flight at dt, impacts at the error-controlled step).  Per scenario and level this
prints, and writes to docs/results/clearance_convergence.md:

* latch times; hub minimum and final x, y (1 ms samples); yaw mean over 20-24 s;
* the peak normal force of joint 2's first latch-stop impact: the largest force over
  every accepted step of the first stop contact after joint 2's latch engages, from the
  first sample with |theta_2 - theta_L2| beyond the stop's free band (latch.gap) to the
  first sample back inside it (at most STOP_WINDOW); the flexible panel presses into the
  stop for over 0.2 s, so a fixed short window would catch only the start of it;
* reported without a bound (they depend on the impact sequence): impact counts, peak contact forces
  over the run (every accepted step), time fraction in contact, maximum penetration;
* steps, rejected steps, wall time and real-time factor.

    .venv/bin/python bench/clearance_convergence.py [--scenario NAME ...] [--tol T]
        [--duration S] [--levels N]

Runs go two at a time (one per core), each in its own process.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
SAMPLE = 1e-3
STOP_WINDOW = 0.5            # s: longest first stop contact considered
BOUNDS = {'latch_times': 1e-3, 'hub_xy': 1e-5, 'yaw_mean_20_24': 1e-4}


def run(args: tuple) -> dict:
    """One run: (scenario, dt, tolerance, duration) -> figures (see module docstring)."""
    scenario, dt, tol, T = args
    from spacecraft_sim.config import load_config
    from spacecraft_sim.simulation import Simulation
    cfg = load_config(os.path.join(ROOT, 'config', scenario + '.yaml'),
                      {'dt': dt, 'solver.error_tolerance': tol})
    from spacecraft_sim.solver import warm_up
    warm_up()                          # compile / load the kernels before the clock starts
    sim = Simulation(cfg)
    q = sim.solver.q
    t, x, y, yaw = ([v] for v in (0.0, float(q[0]), float(q[1]), sim.model.yaw(q)))
    dth = [np.nan]                      # theta_2 - theta_L2
    n = int(round(T / SAMPLE))
    nj = cfg.n_panels
    peak = [np.zeros(nj)]                # peak normal force per sample interval
    contact = np.zeros(nj)
    pen = np.zeros(nj)
    w0 = time.perf_counter()
    for i in range(1, n + 1):
        sim.solver.reset_peak_contact_force()
        sim.advance(i * SAMPLE)
        q = sim.solver.q
        t.append(sim.t)
        x.append(float(q[0]))
        y.append(float(q[1]))
        yaw.append(sim.model.yaw(q))
        dth.append(sim.model.theta_ref[1] - sim.model.latches.angle[1])
        peak.append(sim.peak_contact_force.copy())
        for c in sim.model.contacts:
            contact[c.joint - 1] += SAMPLE * (c.penetration > 0.0)
            pen[c.joint - 1] = max(pen[c.joint - 1], c.penetration)
    wall = time.perf_counter() - w0
    t, x, y, yaw, peak, dth = map(np.array, (t, x, y, yaw, peak, dth))
    lt = sim.latch_times.copy()
    win = np.zeros(len(t), bool)
    if np.isfinite(lt[1]):
        out = (t > lt[1]) & (np.abs(dth) > cfg['latch.gap'])
        if out.any():
            i0 = int(np.argmax(out))
            back = np.flatnonzero((np.arange(len(t)) > i0) & ~out & (t < t[i0] + STOP_WINDOW))
            i1 = int(back[0]) if len(back) else int(np.searchsorted(t, t[i0] + STOP_WINDOW))
            win[i0:i1 + 1] = True
    late = t >= 20.0
    st = sim.stats()
    return {
        'scenario': scenario, 'dt': dt, 'tol': tol, 'T': T, 'latch_times': lt,
        'hub_min_x': x.min(), 'hub_min_y': y.min(), 'hub_final_x': x[-1], 'hub_final_y': y[-1],
        'yaw_mean_20_24': yaw[late].mean() if late.any() else np.nan, 'yaw_final': yaw[-1],
        'latch_stop_peak': peak[win, 1].max() if win.any() else np.nan,
        'peak_force': peak.max(axis=0), 'impacts': [c.n_impacts for c in sim.model.contacts],
        'contact_fraction': contact / T, 'max_penetration': pen,
        'steps': st['steps'], 'rejected': st['rejected_steps'],
        'smallest_step': st['smallest_step'],
        'wall': wall, 'rtf': T / wall}


def compare(a: dict, b: dict) -> dict:
    """Changes from level a to the halved level b: (change, within its bound or None when
    the figure is reported without a bound)."""
    d = {'latch_times': np.max(np.abs(a['latch_times'] - b['latch_times'])),
         'hub_xy': max(abs(a[k] - b[k]) for k in ('hub_min_x', 'hub_min_y', 'hub_final_x',
                                                 'hub_final_y')),
         'yaw_mean_20_24': abs(a['yaw_mean_20_24'] - b['yaw_mean_20_24']),
         'latch_stop_peak_rel': abs(a['latch_stop_peak'] - b['latch_stop_peak'])
         / b['latch_stop_peak']}
    return {k: (v, v < BOUNDS[k] if k in BOUNDS else None) for k, v in d.items()}


def table(results: list[dict]) -> list[str]:
    fmt = lambda a: ' / '.join(f'{v:.4g}' for v in a)        # noqa: E731
    lines = ['| scenario | dt (s) | tol (m) | latch times (s) | hub min x, y; final x, y (m) '
             '| yaw mean 20-24 s (rad) | joint 2 latch-stop peak (N) | peak forces (N) '
             '| impacts | in contact | max penetration (um) | steps (rejected) | wall (s) | RTF |',
             '|' + '---|' * 14]
    for r in results:
        lines.append(
            f"| {r['scenario']} | {r['dt']:g} | {r['tol']:g} | "
            f"{' / '.join(f'{v:.5f}' for v in r['latch_times'])} | "
            f"{r['hub_min_x']:.6f}, {r['hub_min_y']:.6f}; {r['hub_final_x']:.6f}, "
            f"{r['hub_final_y']:.6f} | {r['yaw_mean_20_24']:.6f} | {r['latch_stop_peak']:.1f} | "
            f"{fmt(r['peak_force'])} | {fmt(r['impacts'])} | "
            f"{fmt(np.round(100 * r['contact_fraction'], 1))} % | "
            f"{fmt(1e6 * r['max_penetration'])} | {r['steps']} ({r['rejected']}) | "
            f"{r['wall']:.1f} | {r['rtf']:.2f} |")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--scenario', nargs='+', default=['rigid_clearance', 'flexible_clearance'])
    ap.add_argument('--dt', type=float, default=2e-4)
    ap.add_argument('--tol', type=float, default=None,
                    help='error tolerance of the first level (default: the config value)')
    ap.add_argument('--duration', type=float, default=24.0)
    ap.add_argument('--levels', type=int, default=2)
    ap.add_argument('--out', default=os.path.join(ROOT, 'docs', 'results',
                                                  'clearance_convergence.md'))
    a = ap.parse_args(argv)
    from spacecraft_sim.config import load_config
    jobs = []
    for s in a.scenario:
        tol = a.tol or load_config(os.path.join(ROOT, 'config', s + '.yaml'))['solver.error_tolerance']
        jobs += [(s, a.dt / 2 ** k, tol / 8 ** k, a.duration) for k in range(a.levels)]
    t0 = time.perf_counter()
    load0 = os.getloadavg()[0]
    with ProcessPoolExecutor(max_workers=2) as pool:
        results = []
        for i, r in enumerate(pool.map(run, jobs), 1):
            print(f'[{i}/{len(jobs)}] {r["scenario"]} dt={r["dt"]:g} tol={r["tol"]:g}: '
                  f'{r["wall"]:.1f} s wall, RTF {r["rtf"]:.2f} ({time.perf_counter() - t0:.0f} s)',
                  file=sys.stderr, flush=True)
            results.append(r)
    wall, load1 = time.perf_counter() - t0, os.getloadavg()[0]
    cmd = ' '.join(['.venv/bin/python bench/clearance_convergence.py'] + list(argv or sys.argv[1:]))
    lines = ['# Clearance scenarios: convergence under step halving', '',
             f'Generated by `{cmd}` ({time.strftime("%Y-%m-%d %H:%M")}; {len(jobs)} runs in '
             f'{wall:.0f} s wall, two processes; load average {load0:.1f} at the start, '
             f'{load1:.1f} at the end on {os.cpu_count()} cores: the wall times and real-time '
             'factors are those of a shared machine). Every run takes its solver settings from '
             'its scenario file (config/*.yaml) except dt and the error tolerance.', '',
             __doc__.split('\n\n')[1].replace('\n', ' '), '']
    lines += table(results) + ['', '| scenario | from -> to | latch times | hub x, y | '
                               'yaw mean 20-24 s | joint 2 latch-stop peak |', '|---|---|---|---|---|---|']
    for s in a.scenario:
        rs = [r for r in results if r['scenario'] == s]
        for r0, r1 in zip(rs, rs[1:]):
            c = compare(r0, r1)
            cell = lambda k, f: f"{f(c[k][0])}" + {True: ' ok', False: ' FAIL', None: ''}[c[k][1]]  # noqa: E731
            lines.append(f"| {s} | ({r0['dt']:g}, {r0['tol']:g}) -> ({r1['dt']:g}, {r1['tol']:g}) | "
                         f"{cell('latch_times', lambda v: f'{v * 1e3:.3f} ms')} | "
                         f"{cell('hub_xy', lambda v: f'{v:.2e} m')} | "
                         f"{cell('yaw_mean_20_24', lambda v: f'{v:.2e} rad')} | "
                         f"{cell('latch_stop_peak_rel', lambda v: f'{100 * v:.2f} %')} |")
    lines += ['', 'Bounds: latch times < 1 ms, hub x, y < 1e-5 m, yaw mean < 1e-4 rad. The '
              'latch-stop peak, the impact counts and the other peaks are reported, not bounded: '
              'they depend on the sequence of individual impacts (with flexible panels the '
              'journal rattles in its clearance while the panel presses into its stop), and '
              'their spread over runs that differ only at the round-off level is the measure of '
              'them (docs/reference/, `make reference`).', '']
    print('\n'.join(lines))
    os.makedirs(os.path.dirname(a.out), exist_ok=True)
    with open(a.out, 'w') as f:
        f.write('\n'.join(lines))
    return 0


if __name__ == '__main__':
    sys.exit(main())
