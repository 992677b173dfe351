"""Campaign throughput on this machine; writes docs/performance/campaign.md.

One small campaign (``--runs`` runs of rigid_clearance, ``--duration`` s each, friction on
a grid) is run three ways in one session:

* serially in this process (``metrics.run_task`` in a loop: the baseline, no Dask);
* on an embedded LocalCluster of 1 worker process;
* on an embedded LocalCluster of 2 worker processes;

each into a fresh table. Printed and written: runs per minute (and the ratio to the serial
baseline), the per-run cost (mean wall seconds and steps of a run, from the rows, and the
CPU seconds per run of the executing processes, which a loaded machine changes less than
the wall time), the data
volume (bytes per row of the part files and of the consolidated runs.parquet), the cluster
start-up (LocalCluster plus the workers' kernel warm-up) and the scheduler's overhead per
task (the wall time per no-op task of 400, submitted at once to the 2-worker cluster).
The machine load (``uptime``) is quoted before and after.

    .venv/bin/python bench/campaign.py [--runs 8] [--duration 24] [--out docs/performance/campaign.md]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from spacecraft_sim.campaign.execute import close_client, open_client, run_campaign, tasks_of  # noqa: E402
from spacecraft_sim.campaign.metrics import run_task  # noqa: E402
from spacecraft_sim.campaign.spec import expand, parse_spec  # noqa: E402
from spacecraft_sim.campaign.table import PARTS, TABLE, read_rows  # noqa: E402


def spec_of(runs: int, duration: float):
    values = [round(0.005 + 0.015 * k / max(runs - 1, 1), 6) for k in range(runs)]
    return parse_spec({'campaign': {'name': 'bench', 'base': 'rigid_clearance',
                                    'duration': duration, 'dispersions': {
                                        'joint_1.friction': {'dist': 'grid', 'values': values}}}})


def uptime() -> str:
    return subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip()


def noop(i):
    return i


def cpu_seconds() -> float:
    """User + system CPU seconds of this process so far."""
    t = os.times()
    return t.user + t.system


def cluster_cpu(client) -> float:
    return sum(client.run(cpu_seconds).values())


def overhead(client, n=400) -> float:
    t0 = time.perf_counter()
    futs = client.map(noop, range(n), pure=False)
    client.gather(futs)
    return (time.perf_counter() - t0) / n


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--runs', type=int, default=8)
    ap.add_argument('--duration', type=float, default=24.0)
    ap.add_argument('--out', default=str(ROOT / 'docs/performance/campaign.md'))
    a = ap.parse_args(argv)
    spec = spec_of(a.runs, a.duration)
    load0 = uptime()
    res = {}
    with tempfile.TemporaryDirectory() as tmp:
        from spacecraft_sim.solver import warm_up
        warm_up()
        t0, c0 = time.perf_counter(), cpu_seconds()
        rows = [run_task(t) for t in tasks_of(spec, expand(spec))]
        res['serial'] = {'wall': time.perf_counter() - t0, 'rows': rows, 'startup': 0.0,
                         'cpu': cpu_seconds() - c0, 'workers': 1}
        for n in (1, 2):
            out = Path(tmp) / f'w{n}'
            t0 = time.perf_counter()
            client = open_client(None, n)
            client.wait_for_workers(n, timeout=300)     # and warmed up: register_plugin waits
            startup = time.perf_counter() - t0
            try:
                c0 = cluster_cpu(client)
                c = run_campaign(spec, out, client, progress=False)
                cpu = cluster_cpu(client) - c0
                per_task = overhead(client) if n == 2 else float('nan')
            finally:
                close_client(client)
            parts = list((out / PARTS).glob('*.parquet'))
            res[f'{n} worker' + ('s' if n > 1 else '')] = {
                'wall': c.wall, 'rows': read_rows(out), 'startup': startup, 'cpu': cpu,
                'workers': n,
                'part_bytes': sum(p.stat().st_size for p in parts) / len(parts),
                'table_bytes': (out / TABLE).stat().st_size / len(parts), 'overhead': per_task}
    load1 = uptime()
    base = a.runs / res['serial']['wall'] * 60
    lines = ['| execution | runs | wall (s) | runs/min | vs serial | start-up (s) | '
             'mean run wall (s) | CPU s per run | cores obtained | mean steps/run |',
             '|' + '---|' * 10]
    for name, r in res.items():
        rate = a.runs / r['wall'] * 60
        walls = [x['wall'] for x in r['rows']]
        steps = [x['steps'] for x in r['rows']]
        lines.append(f"| {name} | {a.runs} | {r['wall']:.1f} | {rate:.2f} | {rate / base:.2f} | "
                     f"{r['startup']:.1f} | {sum(walls) / len(walls):.2f} | "
                     f"{r['cpu'] / a.runs:.2f} | {r['cpu'] / r['wall']:.2f} of {r['workers']} | "
                     f"{sum(steps) / len(steps):.0f} |")
    two = res['2 workers']
    ok = all(x['status'] == 'ok' for r in res.values() for x in r['rows'])
    text = '\n'.join([
        '# Campaign throughput', '',
        f'Generated by `.venv/bin/python bench/campaign.py --runs {a.runs} --duration {a.duration:g}`: '
        f'{a.runs} runs of rigid_clearance, {a.duration:g} s each (joint 1 friction on a grid), '
        'run serially in one process (the baseline), then on an embedded LocalCluster of 1 and '
        f"of 2 worker processes. All rows ok: {ok}.", '',
        f'Machine: {os.cpu_count()} cores, shared with other work. Load before: `{load0}`; '
        f'after: `{load1}`.', '', *lines, '',
        f"- data volume: {two['part_bytes']:.0f} bytes per row as a part file (one Parquet file "
        f"per run, schema and footer included), {two['table_bytes']:.0f} bytes per row in the "
        'consolidated runs.parquet;',
        f"- scheduler overhead: {two['overhead'] * 1e3:.2f} ms of wall per no-op task (400 at once, "
        '2 workers), against a run of seconds;',
        '- start-up: the LocalCluster and every worker\'s kernel warm-up (the numba cache loaded '
        'from disk), once per campaign;',
        '- "CPU s per run": CPU seconds the executing processes spent per run (user + system, '
        'the workers\' summed for the clusters, scheduler and client excluded); "cores '
        'obtained": those CPU seconds over the wall time, i.e. how much of the machine the '
        'campaign got while other processes shared it. On W free cores the rate is about '
        '60 W / (CPU s per run) runs per minute.', '',
        'Runs are independent (no data passes between tasks; a row is a few hundred bytes), so '
        'on a cluster the throughput is the per-core rate times the number of worker cores, '
        'until the scheduler overhead per task approaches the run time divided by the number '
        'of workers: docs/campaign.md works the numbers out.', ''])
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(text)
    print(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
