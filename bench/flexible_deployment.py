"""Deployment figures of the flexible model (prints a report, writes
docs/results/flexible_deployment.md and a PNG):

* flexible_ideal 24 s with 2, 4, 6, 12 elements per panel: latch times, theta_1, theta_2 and
  yaw at 24 s and their 20-24 s means (mesh convergence);
* rigid vs flexible (6 elements) before the first latch: largest differences;
* after latching: dominant frequency of the hub yaw (14-24 s) against the elastic modes of
  the deployed, latched spacecraft (``spacecraft_sim/model/modal.py``) and the clamped-free Euler-Bernoulli beam.

Run: .venv/bin/python bench/flexible_deployment.py [--duration 24]
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from spacecraft_sim.model import modal  # noqa: E402
from spacecraft_sim.config import load_config  # noqa: E402
from spacecraft_sim.model.spacecraft import SpacecraftModel  # noqa: E402
from spacecraft_sim.simulation import Simulation  # noqa: E402

SAMPLE = 0.01


def history(job):
    path, overrides, duration = job
    cfg = load_config(path, overrides)
    sim = Simulation(cfg)
    rows = []
    t0 = time.perf_counter()
    for i in range(int(round(duration / SAMPLE)) + 1):
        sim.advance(i * SAMPLE)
        o = sim.outputs()
        rows.append([o.t, o.x, o.y, o.yaw, *o.theta])
    wall = time.perf_counter() - t0
    latched = sim.model.theta_ref.copy()
    return {'rows': np.array(rows), 'latch': sim.latch_times.copy(), 'wall': wall,
            'q': sim.solver.q.copy(), 'theta_ref': latched, 'yaw_ref': sim.model.yaw_ref,
            'engaged': sim.model.latches.engaged.copy(), 'overrides': overrides}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument('--duration', type=float, default=24.0)
    ap.add_argument('--out', default='docs/results')
    args = ap.parse_args(argv)
    meshes = [2, 4, 6, 12]
    jobs = [('config/rigid_ideal.yaml', {}, args.duration)] + \
        [('config/flexible_ideal.yaml', {'panels.elements': n}, args.duration) for n in meshes]
    t0 = time.perf_counter()
    load0 = os.getloadavg()[0]
    with ProcessPoolExecutor(2) as pool:
        res = list(pool.map(history, jobs))
    wall = time.perf_counter() - t0
    load1 = os.getloadavg()[0]
    print(f'{len(jobs)} runs in {wall:.1f} s wall (2 processes)')
    rigid, flex = res[0], dict(zip(meshes, res[1:]))
    lines = ['# Flexible panels: deployment, mesh convergence, vibration after latching', '',
             f'Command: `.venv/bin/python bench/flexible_deployment.py --duration {args.duration:g}` '
             f'({time.strftime("%Y-%m-%d %H:%M")}; {len(jobs)} runs in {wall:.0f} s wall, two '
             f'processes; load average {load0:.1f} at the start, {load1:.1f} at the end on '
             f'{os.cpu_count()} cores, so the wall times are those of a shared machine). Every run '
             'as its scenario file ships it (full Newton, Newton tolerance 1e-10, dt 2e-4 s).', '',
             '| model | latch 1 (s) | latch 2 (s) | theta_1(24) | theta_2(24) | yaw(24) (rad) '
             '| mean yaw 20-24 (rad) | wall (s) |', '|---|---|---|---|---|---|---|---|']
    late = rigid['rows'][:, 0] >= args.duration - 4.0

    def row(name, r):
        a = r['rows']
        lines.append(f"| {name} | {r['latch'][0]:.4f} | {r['latch'][1]:.4f} | {a[-1, 4]:.6f} | "
                     f"{a[-1, 5]:.6f} | {a[-1, 3]:.6f} | {a[late, 3].mean():.6f} | {r['wall']:.1f} |")
    row('rigid', rigid)
    for n in meshes:
        row(f'flexible, {n} el/panel', flex[n])
    f6 = flex[6]
    first = min(np.nanmin(f6['latch']), np.nanmin(rigid['latch']))
    pre = rigid['rows'][:, 0] < first
    d = np.abs(rigid['rows'][pre] - f6['rows'][pre])
    lines += ['', f'Rigid vs flexible (6 el) before the first latch (t < {first:.3f} s): '
              f'max |d theta_1| = {d[:, 4].max():.2e} rad, max |d theta_2| = {d[:, 5].max():.2e} rad, '
              f'max |d yaw| = {d[:, 3].max():.2e} rad, max |d x| = {d[:, 1].max():.2e} m.']
    # vibration after latching vs the modes of the latched spacecraft
    a = f6['rows']
    after = a[:, 0] >= max(np.nanmax(f6['latch']) + 3.0, args.duration - 10.0)
    f_yaw = modal.dominant_frequency(a[after, 0], a[after, 3]) if after.sum() > 100 else float('nan')
    cfg = load_config('config/flexible_ideal.yaml', {'panels.elements': 6})
    m = SpacecraftModel(cfg)
    m.latches.engaged[:] = f6['engaged']
    m.theta_ref, m.yaw_ref = f6['theta_ref'], f6['yaw_ref']
    qs, lam = modal.static_state(m, f6['q'])
    freqs, _ = modal.modes(m, qs, lam)
    ei, rho_a, length = 186.667, 4.0, 3.0
    f_cant = 1.8751 ** 2 / (2 * np.pi) * np.sqrt(ei / (rho_a * length ** 4))
    lines += ['', f'After latching ({a[after, 0][0]:.1f}-{args.duration:g} s) the hub yaw oscillates '
              f'at {f_yaw:.3f} Hz (dominant FFT peak).',
              'Elastic modes of the deployed, latched spacecraft (linearised about its static state, '
              'latch stops at their preloaded tangent stiffness): ' +
              ', '.join(f'{f:.3f}' for f in freqs[:5]) + ' Hz.',
              f'Closed form for comparison: a 3 m clamped-free Euler-Bernoulli beam (both panels in '
              f'line, root fixed) has f1 = {f_cant:.3f} Hz; the free 1500 kg hub raises it slightly.']
    text = '\n'.join(lines) + '\n'
    print(text)
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, 'flexible_deployment.md'), 'w') as fh:
        fh.write(text)
    _figure(rigid, flex, meshes, os.path.join(args.out, 'flexible_mesh_convergence.png'))
    return 0


def _figure(rigid, flex, meshes, path):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    for name, r in [('rigid', rigid)] + [(f'{n} el', flex[n]) for n in meshes]:
        a = r['rows']
        ax[0].plot(a[:, 0], a[:, 4], label=name)
        ax[1].plot(a[:, 0], a[:, 5], label=name)
        ax[2].plot(a[:, 0], a[:, 3], label=name)
    for axis, lab in zip(ax, ['theta_1 (rad)', 'theta_2 (rad)', 'yaw (rad)']):
        axis.set_ylabel(lab)
        axis.grid(True)
    ax[0].legend()
    ax[2].set_xlabel('t (s)')
    fig.suptitle('flexible_ideal: mesh convergence and rigid comparison')
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == '__main__':
    sys.exit(main())
