"""The example grid campaign against the studies' printed results.

Runs (or resumes) ``config/campaigns/paper_grid.yaml`` at its full 24 s span, pairs every
run of the clearance_size, material and control studies with the grid run of the same
physics (``campaign.compare.study_matches``) and compares the row's latch times and 20-24 s
mean yaw with what ``docs/results/results.md`` prints for that study run, at the digits it
prints. Prints one line per study run; exit status 1 if any differs or is missing.

    .venv/bin/python bench/campaign_grid_check.py [--out build/paper_grid] [--workers 2]
        [--scheduler tcp://host:8786] [--no-run]

The full grid is 18 flexible clearance-joint runs of 24 s (~10-20 CPU minutes).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from spacecraft_sim.campaign.compare import printed, same_digits, study_matches  # noqa: E402
from spacecraft_sim.campaign.spec import load_spec  # noqa: E402
from spacecraft_sim.campaign.table import read_rows  # noqa: E402

STUDIES = ('clearance_size', 'material', 'control')


def check(spec, out, results_md) -> int:
    from spacecraft_sim.campaign.spec import expand
    rows = {r['hash']: r for r in read_rows(out)}
    shown = printed(results_md)
    matches, missing = study_matches(spec, expand(spec), STUDIES)
    bad = 0
    print('| study run | grid run | latch t1, t2: printed / grid | mean yaw: printed / grid | '
          'same digits | solver keys that differ |')
    print('|---|---|---|---|---|---|')
    for m in matches:
        key, row, p = m.study_run.key, rows.get(m.run.hash), shown.get(m.study_run.key)
        if row is None or p is None:
            print(f'| {key} | {m.run.run_id} | missing ({"no row" if row is None else "not printed"}) | | no | |')
            bad += 1
            continue
        lat = [row['latch_t1'], row['latch_t2']]
        ok = (row['status'] == 'ok' and all(same_digits(v, t) for v, t in zip(lat, p['latch']))
              and same_digits(row['mean_yaw'], p['mean_yaw']))
        bad += not ok
        print(f"| {key} | {m.run.run_id} | {', '.join(p['latch'])} / {lat[0]:.6f}, {lat[1]:.6f} "
              f"| {p['mean_yaw']} / {row['mean_yaw']:.7f} | {'yes' if ok else 'NO'} "
              f"| {m.solver_diff or 'none'} |")
    print(f'\n{len(matches)} study runs have a grid run; {len(missing)} have none '
          f"({', '.join(r.key for r in missing)}: rigid or ideal-joint runs, outside the grid)")
    return 1 if bad else 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--spec', default=str(ROOT / 'config/campaigns/paper_grid.yaml'))
    ap.add_argument('--out', default=str(ROOT / 'build/paper_grid'))
    ap.add_argument('--results', default=str(ROOT / 'docs/results/results.md'))
    ap.add_argument('--workers', type=int)
    ap.add_argument('--scheduler')
    ap.add_argument('--no-run', action='store_true', help='compare the existing table only')
    a = ap.parse_args(argv)
    spec = load_spec(a.spec)
    if not a.no_run:
        from spacecraft_sim.campaign.execute import close_client, open_client, run_campaign
        client = open_client(a.scheduler, a.workers)
        try:
            run_campaign(spec, a.out, client)
        finally:
            close_client(client, own_cluster=not a.scheduler)
    return check(spec, a.out, a.results)


if __name__ == '__main__':
    sys.exit(main())
