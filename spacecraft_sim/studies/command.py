"""The ``study`` subcommand: ``python -m spacecraft_sim study NAME|all --out DIR``.

Simulates the runs (:mod:`~spacecraft_sim.studies.runner`), then draws the figures
(:mod:`~spacecraft_sim.studies.figures`) and writes ``results.md``
(:mod:`~spacecraft_sim.studies.report`) in ``--out`` (relative to the working directory).
A simulating invocation records its command line, wall time and machine load in
``<out>/data/invocation.json``; ``--from-saved`` redraws from the histories and states them.
"""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

from spacecraft_sim.errors import ConfigError
from spacecraft_sim.studies.catalog import DURATION, STUDIES, base_key, is_companion, resolve
from spacecraft_sim.studies.runner import load_saved, run_studies


def add_arguments(p) -> None:
    p.add_argument('name', help=f"study name, comma-separated names, or 'all' ({', '.join(STUDIES)})")
    p.add_argument('--out', default='docs/results', help='output directory (figures, results.md, data/)')
    p.add_argument('--duration', type=float, default=DURATION, help='simulated seconds of every run')
    p.add_argument('--workers', type=int, default=2, help='process pool size')
    p.add_argument('--budget', type=float, help='wall-clock seconds per run; a run stops there '
                   '(marked truncated in results.md)')
    p.add_argument('--budget-for', action='append', default=[], metavar='PATTERN=S',
                   help='wall budget for runs whose key matches the fnmatch PATTERN (repeatable)')
    p.add_argument('--reuse', action='store_true',
                   help='load saved histories (complete or budget-truncated, no error) instead of rerunning')
    p.add_argument('--note', default='', help='a paragraph for results.md (how this run was made)')
    p.add_argument('--from-saved', action='store_true',
                   help='do not simulate: redraw figures and results.md from out/data/*.npz')
    p.add_argument('--no-companions', action='store_true',
                   help='do not run the half-step companions (the verdicts then have no '
                   'uncertainty and read "not resolved")')


def command_line(args) -> str:
    """The invocation that reproduces ``args`` (the options that differ from their defaults)."""
    words = ['python -m spacecraft_sim study', args.name, '--out', str(args.out)]
    if args.duration != DURATION:
        words += ['--duration', f'{args.duration:g}']
    if args.workers != 2:
        words += ['--workers', str(args.workers)]
    if args.budget is not None:
        words += ['--budget', f'{args.budget:g}']
    words += [w for rule in args.budget_for for w in ('--budget-for', rule)]
    words += [flag for flag, on in (('--reuse', args.reuse), ('--from-saved', args.from_saved),
                                    ('--no-companions', args.no_companions)) if on]
    return ' '.join(words)


def cmd_study(args) -> int:
    try:
        names = resolve(args.name)
    except ConfigError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    rules = []
    for text in args.budget_for:
        pat, _, sec = text.rpartition('=')
        rules.append((pat, float(sec)))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    companions = not args.no_companions
    manifest = out / 'data' / 'invocation.json'
    if args.from_saved:
        both = load_saved(names, out, companions)
        run = json.loads(manifest.read_text()) if manifest.exists() else {}
        command, wall, load = run.get('command', ''), run.get('wall', 0.0), tuple(run.get('load', ()))
        note = (f'Figures and this file redrawn from the saved histories by `{command_line(args)}`'
                f"{' (' + run['date'] + ' simulation)' if 'date' in run else ''}.")
        args.note = note + (' ' + args.note if args.note else '')
    else:
        load0 = os.getloadavg()[0]
        res = run_studies(names, out, args.duration, args.workers, args.reuse,
                          budget=args.budget, budget_rules=rules, companions=companions)
        both, wall = res.histories, res.wall
        command, load = command_line(args), (load0, os.getloadavg()[0])
        manifest.parent.mkdir(parents=True, exist_ok=True)
        manifest.write_text(json.dumps({'command': command, 'wall': wall, 'load': load,
                                        'date': time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}))
    hs = {k: h for k, h in both.items() if not is_companion(k)}
    alt = {base_key(k): h for k, h in both.items() if is_companion(k)} if companions else None
    from spacecraft_sim.studies.figures import draw_study     # matplotlib: only once there is something to draw
    from spacecraft_sim.studies.report import write_report
    figs = {}
    for n in names:
        try:
            figs[n] = draw_study(STUDIES[n], hs, out)
        except Exception as exc:                       # a figure bug must not lose the report
            print(f'warning: figures of {n} failed: {exc!r}', file=sys.stderr)
            figs[n] = []
    path = write_report(names, hs, out, figs, wall=wall, notes=args.note, alt=alt,
                        command=command, load=load)
    print(f'wrote {path} and {sum(len(v) for v in figs.values())} figures in {out}; '
          f'study wall {wall:.1f} s')
    return 0
