"""The ``campaign`` and ``campaign-report`` subcommands.

* ``campaign SPEC.yaml --out DIR [--scheduler ADDRESS] [--workers N] [--duration S]``: runs
  the spec's runs not yet in DIR's table (``execute``); exit 0 when every run has a row
  (whatever its status), 2 on a bad spec (before any run or cluster starts), 130 on Ctrl-C
  (the rows written so far stay, consolidated in ``DIR/runs.parquet``).
* ``campaign-report DIR``: ``DIR/report.md`` and its figures (``report``).
"""
from __future__ import annotations

import sys

from spacecraft_sim.errors import ConfigError, SpacecraftSimError


def add_arguments(p) -> None:
    p.add_argument('spec', help='campaign spec (YAML; see docs/campaign.md)')
    p.add_argument('--out', required=True, help='campaign directory (table, parts, report)')
    p.add_argument('--scheduler', help='address of a running Dask scheduler, e.g. '
                   'tcp://host:8786 (default: an embedded LocalCluster)')
    p.add_argument('--workers', type=int, help='worker processes of the embedded cluster '
                   '(default: one per core)')
    p.add_argument('--duration', type=float, help="simulated seconds of every run (overrides "
                   "the spec's duration)")
    p.add_argument('--quiet', action='store_true', help='no progress output')


def add_report_arguments(p) -> None:
    p.add_argument('dir', help='campaign directory (written by the campaign command)')
    p.add_argument('--worst', type=int, default=5, help='worst runs listed per metric')


def cmd_campaign(args) -> int:
    from spacecraft_sim.campaign.spec import expand, load_spec
    try:
        spec = load_spec(args.spec)
        if args.duration is not None:
            spec = spec.with_duration(args.duration)
            expand(spec)
        if args.workers is not None and args.workers < 1:
            raise ConfigError(f'--workers = {args.workers}: allowed 1, 2, ...')
    except ConfigError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    from spacecraft_sim.campaign.execute import close_client, open_client, run_campaign
    from spacecraft_sim.campaign.table import TABLE, read_rows
    client = open_client(args.scheduler, args.workers)
    try:
        c = run_campaign(spec, args.out, client, progress=not args.quiet)
    except KeyboardInterrupt:
        n = len(read_rows(args.out))
        print(f'\ninterrupted: {n} rows kept in {args.out}/{TABLE}; rerun the same command '
              'to finish', file=sys.stderr)
        return 130
    except SpacecraftSimError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    finally:
        close_client(client, own_cluster=not args.scheduler)
    rows = read_rows(args.out)
    bad = sum(r['status'] != 'ok' for r in rows)
    print(f'campaign {spec.name}: {c.planned} runs, {c.skipped} already in the table, '
          f'{c.written} run in {c.wall:.1f} s; {len(rows)} rows ({bad} not ok) in '
          f'{args.out}/{TABLE}')
    return 0


def cmd_report(args) -> int:
    from spacecraft_sim.campaign.report import summary, write_markdown
    from spacecraft_sim.campaign.table import consolidate, read_meta, read_rows
    try:
        meta, rows = read_meta(args.dir), read_rows(args.dir)
    except ConfigError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    consolidate(args.dir)
    s = summary(rows, meta)
    from spacecraft_sim.campaign.figures import draw     # matplotlib: only now
    figs = draw(rows, meta, s, args.dir)
    path = write_markdown(args.dir, meta, s, figs, args.worst)
    print(f'wrote {path} and {len(figs)} figures ({len(rows)} rows, {s["ok"]} ok)')
    return 0
