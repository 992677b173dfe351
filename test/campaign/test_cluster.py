"""A campaign on a 2-worker LocalCluster: every row equals the same configuration run
serially in this process (bit-identical metrics), a rerun runs nothing, and a worker killed
during a second campaign leaves every run exactly once, ok."""
import os
import signal
import time

import numpy as np
import pytest

from spacecraft_sim.campaign.execute import WarmUp, run_campaign, tasks_of
from spacecraft_sim.campaign.metrics import run_task
from spacecraft_sim.campaign.spec import expand, parse_spec
from spacecraft_sim.campaign.table import PARTS, read_rows

distributed = pytest.importorskip('distributed')

WAIT = 120      # s, longest wait for the cluster


def small_spec(duration=2.0, samples=2):
    """8 runs of rigid_clearance: control off/on x two clearances x 2 friction draws."""
    return parse_spec({'campaign': {
        'name': 'small', 'base': 'rigid_clearance', 'duration': duration, 'seed': 5,
        'samples': samples, 'dispersions': {
            'control.mode': {'dist': 'grid', 'values': ['none', 'pd']},
            'clearance': {'dist': 'grid', 'keys': ['joint_1.clearance', 'joint_2.clearance'],
                          'values': [1e-4, 2e-4]},
            'joint_1.friction': {'dist': 'uniform', 'low': 0.005, 'high': 0.02}}}})


@pytest.fixture(scope='module')
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=50)
    c = distributed.Client(cluster, timeout=WAIT)
    c.register_plugin(WarmUp(), name=WarmUp.name)
    c.wait_for_workers(2, timeout=WAIT)
    yield c
    c.close()
    cluster.close()


def metrics_of(row):
    return {k: v for k, v in row.items() if k not in ('wall', 'worker')}


def same(a, b):
    assert a.keys() == b.keys()
    for k in a:
        if isinstance(a[k], float):
            assert np.array_equal(a[k], b[k], equal_nan=True), (k, a[k], b[k])
        else:
            assert a[k] == b[k], (k, a[k], b[k])


def test_rows_equal_serial_runs_and_resume_runs_nothing(client, tmp_path):
    spec = small_spec()
    c = run_campaign(spec, tmp_path, client, progress=False, timeout=WAIT)
    assert (c.planned, c.skipped, c.submitted, c.written) == (8, 0, 8, 8)
    rows = read_rows(tmp_path)
    assert [r['run_id'] for r in rows] == list(range(8))
    assert {r['status'] for r in rows} == {'ok'}
    assert len({r['worker'] for r in rows}) == 2           # both workers took runs
    runs = expand(spec)
    for task, row in zip(tasks_of(spec, runs), rows):
        serial = run_task(task)
        for k, v in task['values'].items():
            assert row[k] == v
        same(metrics_of(row), {**metrics_of(serial), **{k: row[k] for k in task['values']}})
    # the latches do not engage in 2 s; the other metrics are real numbers
    assert all(np.isnan(r['latch_t1']) and r['steps'] > 1000 and r['peak_contact_j1'] > 0
               for r in rows)
    parts = sorted((tmp_path / PARTS).iterdir())
    stamps = [p.stat().st_mtime_ns for p in parts]
    again = run_campaign(spec, tmp_path, client, progress=False, timeout=WAIT)
    assert (again.planned, again.skipped, again.submitted, again.written) == (8, 8, 0, 0)
    for old, new in zip(rows, read_rows(tmp_path)):
        same(old, new)                                       # wall times and workers too
    assert [p.stat().st_mtime_ns for p in sorted((tmp_path / PARTS).iterdir())] == stamps


def test_killed_worker_leaves_every_run_exactly_once(client, tmp_path):
    spec = small_spec(duration=5.0, samples=1)               # 4 runs of ~1-3 s
    before = set(client.run(os.getpid).values())
    killed = []

    def kill_a_busy_worker(row):
        if killed:
            return
        busy = {w for w, keys in client.processing().items() if keys}
        pids = client.run(os.getpid, workers=list(busy)) if busy else {}
        if pids:
            pid = next(iter(pids.values()))
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    c = run_campaign(spec, tmp_path, client, progress=False, on_row=kill_a_busy_worker,
                     timeout=WAIT)
    assert killed and killed[0] in before
    rows = read_rows(tmp_path)
    assert c.written == 4 and len(rows) == 4
    assert sorted(r['hash'] for r in rows) == sorted(r.hash for r in expand(spec))
    assert [r['status'] for r in rows] == ['ok'] * 4, [r['message'] for r in rows]
    assert sorted(p.name for p in (tmp_path / PARTS).iterdir()) == \
        sorted(f"{r['hash']}.parquet" for r in rows)          # no stray temporary file
    # the nanny restarted the killed worker
    deadline = time.monotonic() + WAIT
    while len(client.scheduler_info()['workers']) < 2 and time.monotonic() < deadline:
        time.sleep(0.5)
    now = set(client.run(os.getpid).values())
    assert killed[0] not in now and len(now) == 2
    for task, row in zip(tasks_of(spec, expand(spec)), rows):
        same(metrics_of(row), {**metrics_of(run_task(task)),
                               **{k: row[k] for k in task['values']}})
