"""One campaign run's statuses (a solver failure and a timeout become rows with their
message, in the main thread and in a worker-like thread), and the report: statistics
against numpy, Spearman's rho against exact rank relations, the worst runs, the failures,
the figures. No cluster."""
import math
import threading

import numpy as np
import pytest

from spacecraft_sim.campaign.metrics import columns, run_task, yaw_window
from spacecraft_sim.campaign.report import markdown, summary
from spacecraft_sim.campaign.spec import expand, parse_spec
from spacecraft_sim.campaign.table import Table, read_rows
from spacecraft_sim.cli import main


def task_of(duration, timeout=None, **overrides):
    spec = parse_spec({'campaign': {'base': 'rigid_clearance', 'duration': duration,
                                    'timeout': timeout, 'set': overrides}})
    run = expand(spec)[0]
    return {'run_id': 0, 'hash': run.hash, 'base': spec.base, 'overrides': run.overrides,
            'duration': duration, 'timeout': timeout, 'metrics': list(spec.metrics),
            'values': {}}


def in_thread(fn, *args):
    out = []
    t = threading.Thread(target=lambda: out.append(fn(*args)))
    t.start()
    t.join(300)
    return out[0]


def test_solver_failure_is_a_row_with_its_message():
    # a penetration bound below the first impact's penetration stops the run
    row = run_task(task_of(1.0, **{'solver.max_penetration': 1e-9}))
    assert row['status'] == 'solver_failure'
    assert 'penetration' in row['message'] and 'solver.max_penetration' in row['message']
    assert 0 < row['span'] < 1.0 and row['steps'] > 0


@pytest.mark.parametrize('where', ['main thread', 'worker thread'])
def test_timeout_is_a_row_with_the_span_reached(where):
    task = task_of(24.0, timeout=0.5)
    row = run_task(task) if where == 'main thread' else in_thread(run_task, task)
    assert row['status'] == 'timeout' and '0.5' in row['message']
    assert 0 < row['span'] < 24.0
    assert math.isnan(row['mean_yaw'])          # the 20-24 s window was not reached


def test_a_run_within_its_timeout_is_ok_and_leaves_no_pending_exception():
    row = in_thread(run_task, task_of(0.2, timeout=300.0))
    assert row['status'] == 'ok' and row['span'] == pytest.approx(0.2)


def test_yaw_window():
    assert yaw_window(24.0) == (20.0, 24.0)
    assert yaw_window(12.0) == (8.0, 12.0)
    assert yaw_window(2.0) == (0.0, 2.0)


@pytest.fixture
def table_dir(tmp_path):
    """A table of 20 synthetic rows: metrics exact functions of the parameters."""
    spec = parse_spec({'campaign': {'base': 'rigid_clearance', 'samples': 20, 'seed': 3,
                                    'dispersions': {
                                        'joint_1.friction': {'dist': 'uniform', 'low': 0.0, 'high': 0.1},
                                        'control.kp': {'dist': 'uniform', 'low': 500.0, 'high': 900.0},
                                        'joint_1.journal_material': {'dist': 'choice',
                                                                     'values': ['steel', 'brass']}}}})
    t = Table(tmp_path, spec)
    cols = columns(spec.metrics)
    for r in expand(spec):
        f, kp = r.values['joint_1.friction'], r.values['control.kp']
        m = {c: 1.0 for c in cols}
        m.update(peak_abs_yaw=f ** 3, mean_yaw=-kp, latch_t1=float('nan'), steps=100)
        status = 'solver_failure' if r.run_id == 7 else 'ok'
        t.write({'run_id': r.run_id, 'hash': r.hash, 'status': status,
                 'message': 'solver failed at t = 1 s: boom' if status != 'ok' else '',
                 'worker': 'w', **m}, r.values)
    return tmp_path


def test_summary_statistics_and_sensitivity(table_dir):
    from spacecraft_sim.campaign.table import read_meta
    rows, meta = read_rows(table_dir), read_meta(table_dir)
    s = summary(rows, meta)
    assert (s['rows'], s['ok'], [r['run_id'] for r in s['failed']]) == (20, 19, [7])
    ok = [r for r in rows if r['status'] == 'ok']
    y = np.array([r['peak_abs_yaw'] for r in ok])
    st = s['stats']['peak_abs_yaw']
    assert st['mean'] == pytest.approx(y.mean(), rel=1e-12)
    assert st['std'] == pytest.approx(y.std(ddof=1), rel=1e-12)
    assert st['q'][3] == pytest.approx(np.median(y), rel=1e-12)
    assert s['stats']['latch_t1']['n'] == 0 and s['stats']['latch_t1']['nan'] == 19
    # a monotone function has rank correlation exactly +-1 with its argument
    assert s['rho']['peak_abs_yaw']['joint_1.friction'] == pytest.approx(1.0)
    assert s['rho']['mean_yaw']['control.kp'] == pytest.approx(-1.0)
    assert abs(s['rho']['peak_abs_yaw']['control.kp']) < 0.6
    assert 'joint_1.journal_material' not in s['rho']['peak_abs_yaw']     # not numeric
    worst = s['stats']['mean_yaw']['worst'][0]
    assert worst['control.kp'] == max(r['control.kp'] for r in ok)
    text = markdown(meta, s)
    assert 'run 7 (' in text and 'solver_failure: solver failed at t = 1 s: boom' in text
    assert '| peak_abs_yaw | 19 | 0 |' in text


def test_report_command_writes_markdown_and_figures(table_dir):
    assert main(['campaign-report', str(table_dir)]) == 0
    text = (table_dir / 'report.md').read_text()
    pngs = sorted(p.name for p in table_dir.glob('*.png'))
    assert {'histograms.png', 'sensitivity.png', 'scatter_peak_abs_yaw.png'} <= set(pngs)
    for name in pngs:
        assert f'({name})' in text
    assert (table_dir / 'runs.parquet').exists()


def test_report_of_a_directory_without_table(tmp_path, capsys):
    assert main(['campaign-report', str(tmp_path)]) == 2
    assert 'campaign.json' in capsys.readouterr().err
