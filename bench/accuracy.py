"""Accuracy of solver settings against the fine-step reference ensemble
(``spacecraft_sim.studies.ensemble``, ``docs/reference/*.json``), with the real-time factor
of each run; writes docs/performance/accuracy.md.

For every case of the ensemble (the clearance scenarios, control off and PD) and every
variant (the scenario file as shipped, then each ``--variant`` of overrides), one 24 s run
of ``studies.impact_windows.collect`` (samples every 0.01 s) is judged by
``ensemble.judge``: latch times within 1 ms of the ensemble mean, the end hub position
within 1e-5 m, the 20-24 s mean yaw within 1e-4 rad (each widened to the members' half
range if larger), and the fraction of the per-joint, per-window contact statistics
inside the members' range (passes at half the fraction an exchangeable run has on
average). Runs go two at a time (the machine's two cores); the factor is simulated over
wall time of the run and depends on the load (recorded).

    .venv/bin/python bench/accuracy.py [--cases flexible_clearance,...]
        [--variant 'solver.contact_update=rescale,solver.jacobian_reuse=20' ...]
        [--reference docs/reference] [--out PATH]
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
OUT = os.path.join(ROOT, 'docs', 'performance', 'accuracy.md')


def _variant(text: str) -> dict:
    from spacecraft_sim.config.loader import parse_override
    return dict(parse_override(s) for s in text.split(',') if s) if text else {}


def run_case(case: str, variant: str, duration: float, reference: str) -> dict:
    from spacecraft_sim.config import load_config, scenario_path
    from spacecraft_sim.solver import warm_up
    from spacecraft_sim.studies import ensemble
    from spacecraft_sim.studies.impact_windows import collect
    warm_up()
    scenario, over = ensemble.CASES[case]
    cfg = load_config(scenario_path(scenario), {**over, **_variant(variant)})
    t0 = time.perf_counter()
    fig = collect(cfg, duration, 0.01)
    wall = time.perf_counter() - t0
    checks = ensemble.judge(fig, ensemble.load(case, reference)['summary'])
    return {'case': case, 'variant': variant or 'as shipped', 'wall': wall,
            'rtf': duration / wall, 'checks': checks, 'steps': fig['stats']['steps']}


def main(argv=None) -> None:
    from spacecraft_sim.studies import ensemble
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--cases', default=','.join(ensemble.CASES))
    ap.add_argument('--variant', action='append', default=[])
    ap.add_argument('--duration', type=float, default=24.0)
    ap.add_argument('--out', default=OUT)
    ap.add_argument('--reference', default=os.path.join(ROOT, 'docs', 'reference'),
                    help='directory of the ensemble JSON files')
    args = ap.parse_args(argv)
    jobs = [(c, v) for c in args.cases.split(',') for v in [''] + args.variant]
    load0 = os.getloadavg()
    with ProcessPoolExecutor(2) as pool:
        res = list(pool.map(run_case, [c for c, _ in jobs], [v for _, v in jobs],
                            [args.duration] * len(jobs), [args.reference] * len(jobs)))
    load1 = os.getloadavg()
    lines = ['## Accuracy against the reference ensemble', '',
             f'`bench/accuracy.py --cases {args.cases}'
             + ''.join(f" --variant '{v}'" for v in args.variant)
             + f' --reference {args.reference}`, {time.strftime("%Y-%m-%d %H:%M")} UTC, '
             'two runs at a time on 2 cores, '
             f'load average {load0[0]:.2f} at the start, {load1[0]:.2f} at the end.', '',
             '| case | variant | real-time factor | steps | latch times | end position | '
             '20-24 s mean yaw | window statistics inside | verdict |',
             '|---|---|---|---|---|---|---|---|---|']
    for r in res:
        ch = r['checks']

        def cell(*prefixes):
            sel = [c for c in ch if c['figure'].startswith(prefixes)]
            worst = max(abs((c['value'] or 0.0) - (c['reference'] or 0.0)) for c in sel)
            return (f'{"ok" if all(c["ok"] for c in sel) else "FAIL"} ({worst:.1e} of '
                    f'{min(c["allowed"] for c in sel):.0e})')
        win = ch[-1]
        lines.append(f'| {r["case"]} | {r["variant"]} | {r["rtf"]:.2f} | {r["steps"]} | '
                     f'{cell("latch time")} | {cell("x_end", "y_end")} | '
                     f'{cell("20-24 s mean yaw")} | '
                     f'{"ok" if win["ok"] else "FAIL"} ({win["value"]:.2f}, needs '
                     f'{win["allowed"]:.2f}) | '
                     f'{"holds" if all(c["ok"] for c in ch) else "fails"} |')
    text = '\n'.join(lines) + '\n'
    print(text)
    if args.out and args.out != '-':
        with open(args.out, 'a') as f:
            f.write('\n' + text)


if __name__ == '__main__':
    main()
