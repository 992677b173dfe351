"""The example grid campaign against the studies' printed results.

Runs (or resumes) ``config/campaigns/paper_grid.yaml`` at its full 24 s span, pairs every
run of the clearance_size, material and control studies with the grid run of the same
physics (``campaign.compare.study_matches``) and compares the row's latch times and 20-24 s
mean yaw with what ``docs/results/results.md`` prints for that study run, at the digits it
prints. Prints one line per study run; exit status 1 if any differs or is missing.

    .venv/bin/python bench/campaign_grid_check.py [--out build/paper_grid] [--workers 2]
        [--scheduler tcp://host:8786] [--no-run] [--rerun-differing] [--md PATH]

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


def agrees(lat, yaw, p) -> bool:
    return (all(same_digits(v, t) for v, t in zip(lat, p['latch']))
            and same_digits(yaw, p['mean_yaw']))


def now_printed(study_run, p) -> dict:
    """The study runner's values of ``study_run`` today, printed with results.md's digits."""
    from spacecraft_sim.studies.metrics import win_mean
    from spacecraft_sim.studies.runner import simulate_run
    h = simulate_run(study_run, 24.0)
    d = lambda t: len(t.split('.')[1])              # noqa: E731
    return {'latch': [f'{v:.{d(t)}f}' for v, t in zip(h['latch_times'], p['latch'])],
            'mean_yaw': f"{win_mean(h):.{d(p['mean_yaw'])}f}"}


def check(spec, out, results_md, rerun=False) -> tuple[int, list]:
    from spacecraft_sim.campaign.spec import expand
    rows = {r['hash']: r for r in read_rows(out)}
    shown = printed(results_md)
    matches, missing = study_matches(spec, expand(spec), STUDIES)
    bad = 0
    lines = ['| study run | grid run | latch t1, t2: printed / grid | mean yaw: printed / grid | '
             'same digits as printed | study runner now | solver keys that differ |',
             '|---|---|---|---|---|---|---|']
    for m in matches:
        key, row, p = m.study_run.key, rows.get(m.run.hash), shown.get(m.study_run.key)
        if row is None or p is None:
            lines.append(f'| {key} | {m.run.run_id} | missing '
                         f'({"no row" if row is None else "not printed"}) | | no | | |')
            bad += 1
            continue
        lat = [row['latch_t1'], row['latch_t2']]
        ok = row['status'] == 'ok' and agrees(lat, row['mean_yaw'], p)
        bad += not ok
        now = ''
        if rerun and not ok:
            q = now_printed(m.study_run, p)
            now = (f"{', '.join(q['latch'])}; {q['mean_yaw']}: "
                   f"{'yes' if agrees(lat, row['mean_yaw'], q) else 'NO'}")
        lines.append(f"| {key} | {m.run.run_id} | {', '.join(p['latch'])} / {lat[0]:.6f}, "
                     f"{lat[1]:.6f} | {p['mean_yaw']} / {row['mean_yaw']:.7f} | "
                     f"{'yes' if ok else 'NO'} | {now} | {m.solver_diff or 'none'} |")
    lines += ['', f'{len(matches)} study runs have a grid run; {len(missing)} have none '
              f"({', '.join(r.key for r in missing)}: rigid or ideal-joint runs, outside the "
              'grid).']
    print('\n'.join(lines))
    return (1 if bad else 0), lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--spec', default=str(ROOT / 'config/campaigns/paper_grid.yaml'))
    ap.add_argument('--out', default=str(ROOT / 'build/paper_grid'))
    ap.add_argument('--results', default=str(ROOT / 'docs/results/results.md'))
    ap.add_argument('--workers', type=int)
    ap.add_argument('--scheduler')
    ap.add_argument('--no-run', action='store_true', help='compare the existing table only')
    ap.add_argument('--rerun-differing', action='store_true',
                    help='simulate each differing study run again with the study runner')
    ap.add_argument('--md', help='also write the table to this markdown file')
    a = ap.parse_args(argv)
    spec = load_spec(a.spec)
    if not a.no_run:
        from spacecraft_sim.campaign.execute import close_client, open_client, run_campaign
        client = open_client(a.scheduler, a.workers)
        try:
            run_campaign(spec, a.out, client)
        finally:
            close_client(client, own_cluster=not a.scheduler)
    rc, lines = check(spec, a.out, a.results, a.rerun_differing)
    if a.md:
        import subprocess
        load = subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip()
        head = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], cwd=ROOT,
                              capture_output=True, text=True).stdout.strip()
        Path(a.md).write_text('\n'.join([
            '# The paper grid against the studies', '',
            f'Generated by `.venv/bin/python bench/campaign_grid_check.py'
            f"{' --rerun-differing' if a.rerun_differing else ''}` at commit {head} "
            f'(load: `{load}`): the 24 s rows of config/campaigns/paper_grid.yaml against '
            'the latch times and 20-24 s mean yaws docs/results/results.md prints for the same '
            'study runs, at its digits. "study runner now": the study run simulated again '
            'from its catalog entry, printed with the same digits, and whether the grid row '
            'agrees with that.', '', *lines, '']))
    return rc


if __name__ == '__main__':
    sys.exit(main())
