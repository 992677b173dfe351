"""rigid_clearance against the independent free-body reference, both sides refined.

Ours (config/rigid_clearance.yaml) at the shipped settings (dt 2e-4, solver.error_tolerance
1e-7) and refined (tolerance 1e-8 ... 1e-11; dt 1e-4, 5e-5); the reference
(test/reference/clearance_oracle.py, DOP853 with located contact events) at rtol 1e-10,
1e-11, 1e-12 (atol = rtol * 1e-3). 10 ms samples over 24 s, uncontrolled. Every run's
figures are compared with the reference at its tightest rtol (REF):

* max |theta_i - theta_i,REF| over the samples before REF's first latch, split into the
  bouncing phase (t < 1 s, the first ~100 impacts) and the rest (1 s to the first latch),
  and over the first 0.3 s alone (~15 impacts, before the bouncing amplifies differences);
* the latch times;
* the hub centre (x, y) at 24 s, and the 20-24 s mean yaw.

Writes docs/validation/clearance_oracle.md (with the machine's load and each run's wall
time). ``--duration`` shortens the span (the 20-24 s figures then read nan).

    .venv/bin/python bench/clearance_oracle.py [--duration S]
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, 'test', 'reference'))

import clearance_oracle  # noqa: E402

SAMPLE = 0.01
BOUNCE_END = 1.0
WINDOW = (20.0, 24.0)
OURS = ((2e-4, 1e-7), (2e-4, 1e-8), (2e-4, 1e-9), (1e-4, 1e-9), (5e-5, 1e-9), (2e-4, 1e-10),
        (2e-4, 1e-11), (5e-5, 1e-11))
RTOLS = (1e-10, 1e-11, 1e-12)
EARLY_END = 0.3
OUT = os.path.join(ROOT, 'docs', 'validation', 'clearance_oracle.md')


def samples(duration: float, sample: float = SAMPLE) -> np.ndarray:
    return np.round(np.arange(int(round(duration / sample)) + 1) * sample, 10)


def ours(dt: float, tol: float, duration: float, sample: float = SAMPLE) -> dict:
    """The package's rigid_clearance at (dt, solver.error_tolerance), sampled."""
    from spacecraft_sim.config import load_config
    from spacecraft_sim.simulation import Simulation
    cfg = load_config(os.path.join(ROOT, 'config', 'rigid_clearance.yaml'),
                      {'dt': dt, 'solver.error_tolerance': tol})
    sim = Simulation(cfg)
    t = samples(duration, sample)
    rows = []
    for tk in t:
        if tk > 0.0:
            sim.advance(float(tk))
        o = sim.outputs()
        rows.append((o.theta[0], o.theta[1], o.x, o.y, o.yaw))
    a = np.array(rows)
    return {'t': t, 'theta': a[:, :2], 'x': a[:, 2], 'y': a[:, 3], 'yaw': a[:, 4],
            'latch_times': np.array(sim.latch_times, float)}


def reference(rtol: float, duration: float, sample: float = SAMPLE) -> dict:
    """The free-body reference at rtol (atol = rtol * 1e-3), sampled."""
    t = samples(duration, sample)
    r = clearance_oracle.simulate(duration, t, rtol=rtol, atol=rtol * 1e-3)
    return {'t': t, 'theta': r['theta'], 'x': r['x'], 'y': r['y_hub'], 'yaw': r['yaw'],
            'latch_times': r['latch_times'], 'impacts': r['impacts']}


def figures(run: dict, ref: dict) -> dict:
    """The compared figures of ``run`` (see module docstring); gaps are run - ref."""
    t = run['t']
    lt = np.asarray(ref['latch_times'], float)
    pre = t < (np.nanmin(lt) if np.isfinite(lt).any() else np.inf)
    gap = np.abs(run['theta'] - ref['theta'])
    bounce = pre & (t < BOUNCE_END)
    early = pre & (t < EARLY_END)
    smooth = pre & (t >= BOUNCE_END)
    win = (t >= WINDOW[0] - 1e-9) & (t <= WINDOW[1] + 1e-9)
    mean_yaw = float(np.mean(run['yaw'][win])) if win.any() and t[-1] >= WINDOW[1] else np.nan
    return {'pre_latch_gap': float(gap[pre].max()),
            'bounce_gap': float(gap[bounce].max()),
            'early_gap': float(gap[early].max()),
            'smooth_gap': float(gap[smooth].max()) if smooth.any() else np.nan,
            'latch_times': np.asarray(run['latch_times'], float),
            'x_end': float(run['x'][-1]), 'y_end': float(run['y'][-1]),
            'mean_yaw': mean_yaw}


def conditioning(span: float = 1.5, rtol: float = 1e-11) -> list[tuple[float, float, float]]:
    """(perturbation, max |dtheta|, time of the max): the reference with panel 1's initial
    angle moved by 1e-12 and 1e-10 rad, against the unperturbed reference, over ``span``."""
    t = samples(span)
    base = clearance_oracle.simulate(span, t, rtol=rtol, atol=rtol * 1e-3)['theta']
    out = []
    for eps in (1e-12, 1e-10):
        y0 = clearance_oracle.initial_state()
        y0[5] += eps
        th = clearance_oracle.simulate(span, t, rtol=rtol, atol=rtol * 1e-3, y0=y0)['theta']
        g = np.abs(th - base).max(axis=1)
        out.append((eps, float(g.max()), float(t[int(np.argmax(g))])))
    return out


def first_impact(tols, before: float = 0.025, after: float = 0.035) -> tuple:
    """theta-rate change across the first impact (joint 2 near 0.027 s) in the reference
    (rtol 1e-11) and the error of ours' post-impact rates at each tolerance (dt 2e-4)."""
    from spacecraft_sim.config import load_config
    from spacecraft_sim.simulation import Simulation
    r = clearance_oracle.simulate(after, np.array([before, after]), rtol=1e-11, atol=1e-14)
    rates = np.array([clearance_oracle.angles(y)[2:] for y in r['y']])
    errs = []
    for tol in tols:
        sim = Simulation(load_config(os.path.join(ROOT, 'config', 'rigid_clearance.yaml'),
                                     {'solver.error_tolerance': tol}))
        sim.advance(before)
        sim.advance(after)
        errs.append(np.asarray(sim.outputs().theta_rate) - rates[1])
    return rates[1] - rates[0], errs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--duration', type=float, default=24.0)
    args = ap.parse_args()
    T = args.duration
    load0 = os.getloadavg()
    runs = []
    for rtol in RTOLS:
        w = time.time()
        r = reference(rtol, T)
        runs.append((f'reference rtol {rtol:g}', r, time.time() - w))
        print(runs[-1][0], f'{runs[-1][2]:.1f} s', r['latch_times'], flush=True)
    from spacecraft_sim.solver import warm_up
    warm_up()
    for dt, tol in OURS:
        w = time.time()
        r = ours(dt, tol, T)
        runs.append((f'ours dt {dt:g}, tol {tol:g}', r, time.time() - w))
        print(runs[-1][0], f'{runs[-1][2]:.1f} s', r['latch_times'], flush=True)
    ref = runs[len(RTOLS) - 1][1]
    fig = {name: figures(r, ref) for name, r, _ in runs}
    f_ref = fig[runs[len(RTOLS) - 1][0]]
    lines = [
        '# rigid_clearance against the independent free-body reference',
        '',
        f'Generated by `bench/clearance_oracle.py` (span {T:g} s, {SAMPLE * 1e3:g} ms samples, '
        f'uncontrolled); load average at start {load0[0]:.2f}, at end {os.getloadavg()[0]:.2f} '
        '(2 cores).',
        '',
        'Reference: `test/reference/clearance_oracle.py` (three free rigid bodies, contact and '
        'friction of Eqs. 31-43, DOP853, contact onsets/exits and latches located as events). '
        f'REF = the reference at rtol {RTOLS[-1]:g}. Gaps are |run - REF|; "pre-latch" = the '
        f'samples before REF\'s first latch ({np.nanmin(ref["latch_times"]):.5f} s), '
        f'"bouncing" = t < {BOUNCE_END:g} s, "smooth" = {BOUNCE_END:g} s to the first latch.',
        '',
        f'REF: latch times {f_ref["latch_times"][0]:.6f} / {f_ref["latch_times"][1]:.6f} s, '
        f'hub ({f_ref["x_end"]:.7f}, {f_ref["y_end"]:.7f}) m at {T:g} s, 20-24 s mean yaw '
        f'{f_ref["mean_yaw"]:.6f} rad, impacts (onsets) {ref["impacts"][0]} / '
        f'{ref["impacts"][1]}.',
        '',
        '| run | wall (s) | pre-latch max dtheta (rad) | first 0.3 s | bouncing | smooth | latch 1 (s) | '
        'd latch 1 (ms) | latch 2 (s) | d latch 2 (ms) | d x end (m) | d y end (m) | '
        'mean yaw 20-24 s (rad) | d mean yaw (rad) |',
        '| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |',
    ]
    for name, _r, wall in runs:
        f = fig[name]
        dl = (f['latch_times'] - f_ref['latch_times']) * 1e3
        lines.append(
            f'| {name} | {wall:.1f} | {f["pre_latch_gap"]:.2e} | {f["early_gap"]:.1e} | '
            f'{f["bounce_gap"]:.2e} | '
            f'{f["smooth_gap"]:.2e} | {f["latch_times"][0]:.6f} | {dl[0]:+.3f} | '
            f'{f["latch_times"][1]:.6f} | {dl[1]:+.3f} | {f["x_end"] - f_ref["x_end"]:+.2e} | '
            f'{f["y_end"] - f_ref["y_end"]:+.2e} | {f["mean_yaw"]:.6f} | '
            f'{f["mean_yaw"] - f_ref["mean_yaw"]:+.2e} |')
    # each side's own movement between its two tightest settings
    lines += ['', 'Own convergence (differences between a side\'s own settings):', '']
    named = {name: (name, r, w) for name, r, w in runs}
    pairs = [(runs[k], runs[len(RTOLS) - 1]) for k in range(len(RTOLS) - 1)]
    pairs += [(named[f'ours dt {a:g}, tol {b:g}'], named[f'ours dt {c:g}, tol {d:g}'])
              for (a, b), (c, d) in (((2e-4, 1e-7), (2e-4, 1e-11)), ((1e-4, 1e-9), (5e-5, 1e-9)),
                                     ((2e-4, 1e-11), (5e-5, 1e-11)))]
    for (na, ra, _), (nb, rb, _) in pairs:
        fa = figures(ra, rb)
        dl = (fa['latch_times'] - np.asarray(rb['latch_times'])) * 1e3
        fb = figures(rb, rb)
        lines.append(
            f'- {na} vs {nb}: pre-latch max dtheta {fa["pre_latch_gap"]:.2e} rad '
            f'(bouncing {fa["bounce_gap"]:.2e}, smooth {fa["smooth_gap"]:.2e}), latch times '
            f'{dl[0]:+.3f} / {dl[1]:+.3f} ms, hub end ({fa["x_end"] - fb["x_end"]:+.2e}, '
            f'{fa["y_end"] - fb["y_end"]:+.2e}) m, mean yaw '
            f'{fa["mean_yaw"] - fb["mean_yaw"]:+.2e} rad.')
    tols = (1e-7, 1e-8, 1e-9, 1e-10, 1e-11)
    jump, errs = first_impact(tols)
    lines += ['', 'The first impact (joint 2, 0.027 s): the reference\'s theta-rate change across '
              f'it is ({jump[0]:+.3e}, {jump[1]:+.3e}) rad/s; the error of ours\' rates after '
              'it (dt 2e-4), by solver.error_tolerance:', '',
              '| tolerance (m) | error theta_1 rate (rad/s) | error theta_2 rate (rad/s) | '
              'relative to the jump of theta_2 rate |', '| --- | --- | --- | --- |']
    for tol, e in zip(tols, errs):
        lines.append(f'| {tol:g} | {e[0]:+.2e} | {e[1]:+.2e} | {abs(e[1] / jump[1]):.1e} |')
    lines += ['', 'Conditioning of the pre-latch figure (the reference at rtol 1e-11, panel 1\'s '
              'initial angle perturbed, 0-1.5 s):', '']
    for eps, g, tg in conditioning():
        lines.append(f'- perturbation {eps:g} rad: max |dtheta| {g:.2e} rad at {tg:.2f} s.')
    ship, tight = fig[f'ours dt {OURS[0][0]:g}, tol {OURS[0][1]:g}'], fig['ours dt 0.0002, tol 1e-11']
    spread = max(fig[name]['pre_latch_gap'] for name, _, _ in runs[:len(RTOLS)])
    lines += ['', '## Reading', '',
              f'- Pre-latch angles: {ship["pre_latch_gap"]:.2e} rad at the shipped settings '
              f'against the target 3e-5 and the reference\'s own spread {spread:.2e}; the gap '
              f'forms in the bouncing phase (t < {BOUNCE_END:g} s) and shrinks with the error '
              f'tolerance, to {tight["pre_latch_gap"]:.2e} at 1e-11 (dt 2e-4). After the '
              'bouncing, the gap decays (the "smooth" column).',
              f'- Over the first {EARLY_END:g} s (~15 impacts) ours at tolerance 1e-11 agrees '
              f'with the reference to {tight["early_gap"]:.1e} rad, and the first impact\'s '
              f'rebound error falls from {abs(errs[0][1] / jump[1]):.1e} (1e-7) to '
              f'{abs(errs[-1][1] / jump[1]):.1e} (1e-11) of the jump: the two formulations '
              '(contact law, onset rule, friction at the material points, contact point, inertia) '
              'agree; the shipped tolerance under-resolves the impacts.',
              '- The pre-latch maximum is ill-conditioned: a 1e-12 rad perturbation of the '
              'reference\'s initial state moves it by the amount in the section above, so neither '
              'side resolves it much below 1e-5 rad; the ordering between our refined settings '
              'is not monotonic for that reason.',
              '- Joint 1\'s latch time moves by ~2 ms over the reference\'s own tolerances; every '
              'run of ours lies within about that spread. Joint 2 latches within a microsecond '
              'over the reference\'s tolerances, and ours converges to it as the tolerance falls.']
    text = '\n'.join(lines) + '\n'
    os.makedirs(os.path.dirname(OUT), exist_ok=True)
    with open(OUT, 'w') as fh:
        fh.write(text)
    print(text)


if __name__ == '__main__':
    main()
