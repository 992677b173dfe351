"""The offline command: ``python -m spacecraft_sim <subcommand>``.

* ``simulate --config NAME|FILE --duration S --csv OUT [--sample S] [--control pd] [--set k=v ...]``
  runs the model (no ROS) and writes the contract CSV (``simulation.CSV_COLUMNS``), then
  prints a one-line summary. Configuration errors exit 2 with a message naming the key;
  a solver failure exits 1 with the time and reason, keeping the CSV rows written so far.
* ``recover BAG_DIR``: rebuild a readable bag after a crash (``bag.recover``).
* ``study NAME|all --out DIR [--duration S]``: the paper's comparison studies (``studies``).
* ``reference [--out DIR] [--case C ...]``: the fine-step reference ensemble of the
  clearance scenarios (``studies.ensemble``).
* ``plot BAG_DIR [--out DIR]``: time-history figures from a recorded bag (``bag_plot``).
* ``campaign SPEC --out DIR [--scheduler ADDR] [--workers N] [--duration S]``: dispersed runs
  on Dask into a Parquet table; ``campaign-report DIR``: its summary (``campaign``).
* ``main``: the three ROS nodes and a bag (``ros.main_job``); ``params``: the parameter table.

A scenario is a name (``flexible_clearance``: the installed ``share/spacecraft_sim/config/``
or the source tree's ``config/``) or a parameter file; outputs go where the arguments say,
relative to the working directory.
"""
from __future__ import annotations

import argparse
import csv
import math
import sys

from spacecraft_sim.config import ConfigError, load_config, parse_override
from spacecraft_sim.progress import Progress
from spacecraft_sim.config import scenario_path


def _fmt_latch(times) -> str:
    return ', '.join('never' if math.isnan(t) else f'{t:.4f} s' for t in times)


def cmd_simulate(args) -> int:
    try:
        overrides = dict(parse_override(s) for s in args.set)
        if args.control:
            overrides['control.mode'] = args.control
        if args.duration is not None:
            overrides['duration'] = args.duration
        if args.sample is not None:
            overrides['output_period'] = args.sample
        cfg = load_config(scenario_path(args.config), overrides)
    except ConfigError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    # the model and the solver (numba) are imported once the configuration is valid
    from spacecraft_sim.simulation import CSV_COLUMNS, SolverError, run
    duration, sample = cfg['duration'], cfg['output_period']
    progress = Progress('simulate', duration) if not args.quiet else None
    with open(args.csv, 'w', newline='') as fh:
        writer = csv.writer(fh)
        writer.writerow(CSV_COLUMNS)

        def on_row(row):
            writer.writerow([f'{x:.10g}' for x in row])
        try:
            summary = run(cfg, duration, sample, on_row=on_row, progress=progress)
        except SolverError as exc:
            fh.flush()
            print(f'error: {exc} (CSV kept up to t = {exc.t:.6f} s in {args.csv})',
                  file=sys.stderr)
            return 1
    s = summary['stats']
    print(f"latch times: {_fmt_latch(summary['latch_times'])}; final x = {summary['x']:.6f} m, "
          f"y = {summary['y']:.6f} m, yaw = {summary['yaw']:.6f} rad; wall {summary['wall']:.2f} s, "
          f"real-time factor {summary['rtf']:.3f} ({s['steps']} steps, "
          f"{s['newton_iterations'] / max(s['steps'], 1):.2f} Newton iterations/step)")
    return 0


def cmd_recover(args) -> int:
    from spacecraft_sim.bag import recover_main
    return recover_main(args.rest)


def cmd_params(args) -> int:
    from spacecraft_sim.config.param_table import markdown
    print(markdown())
    return 0


def cmd_reference(args) -> int:
    from spacecraft_sim.studies import ensemble
    cases = args.case or list(ensemble.CASES)
    bad = [c for c in cases if c not in ensemble.CASES]
    if bad or args.duration <= 0 or args.workers < 1:
        print(f"error: --case {bad[0]!r} is not one of {', '.join(ensemble.CASES)}" if bad else
              f'error: --duration = {args.duration:g} must be > 0 and --workers = '
              f'{args.workers} >= 1', file=sys.stderr)
        return 2
    ensemble.build(args.out, cases, args.duration, args.workers)
    print(f'reference ensemble written to {args.out}/ (reference.md, one JSON per case)')
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='python -m spacecraft_sim',
                                description='Spacecraft solar-array deployment simulator (offline).')
    sub = p.add_subparsers(dest='command', required=True)
    s = sub.add_parser('simulate', help='run a scenario and write a CSV time history')
    s.add_argument('--config', required=True, help='scenario name (e.g. flexible_clearance) or parameter file')
    s.add_argument('--duration', type=float, help='simulated seconds (default: the config, 24)')
    s.add_argument('--csv', required=True, help='output CSV path')
    s.add_argument('--sample', type=float, help='output sampling period in s (default 0.01)')
    s.add_argument('--control', choices=('pd', 'none'), help='close the loop with the PD law')
    s.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                   help='override a configuration key (repeatable)')
    s.add_argument('--quiet', action='store_true', help='no progress output')
    s.set_defaults(func=cmd_simulate)
    r = sub.add_parser('recover', help='rebuild a readable bag after a crash')
    r.add_argument('rest', nargs=argparse.REMAINDER)
    r.set_defaults(func=cmd_recover)
    from spacecraft_sim.ros.main_job import add_parser as add_main
    add_main(sub)
    t = sub.add_parser('params', help='print the parameter table (markdown)')
    t.set_defaults(func=cmd_params)
    from spacecraft_sim.studies import bag_plot, command
    st = sub.add_parser('study', help="run the paper's comparison studies; figures and results.md")
    command.add_arguments(st)
    st.set_defaults(func=command.cmd_study)
    rf = sub.add_parser('reference', help='run the fine-step reference ensemble of the '
                        'clearance scenarios (docs/reference/)')
    rf.add_argument('--out', default='docs/reference', help='output directory')
    rf.add_argument('--case', action='append', default=[], metavar='CASE',
                    help='only this case (repeatable; default: all)')
    rf.add_argument('--duration', type=float, default=24.0, help='simulated seconds')
    rf.add_argument('--workers', type=int, default=2, help='worker processes')
    rf.set_defaults(func=cmd_reference)
    pl = sub.add_parser('plot', help='draw the time-history figures from a recorded bag')
    bag_plot.add_arguments(pl)
    pl.set_defaults(func=bag_plot.cmd_plot)
    from spacecraft_sim.campaign import command as campaign
    ca = sub.add_parser('campaign', help='run a campaign of dispersed runs on Dask (Parquet table)')
    campaign.add_arguments(ca)
    ca.set_defaults(func=campaign.cmd_campaign)
    cr = sub.add_parser('campaign-report', help="a campaign's summary (report.md and figures)")
    campaign.add_report_arguments(cr)
    cr.set_defaults(func=campaign.cmd_report)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)
