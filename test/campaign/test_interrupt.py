"""Ctrl-C during ``campaign`` (SIGINT to the command's process group, as a terminal sends
it): exit status 130, a readable table of whole rows; the same command then finishes the
campaign, running only the missing runs."""
import os
import signal
import subprocess
import sys
import time

import yaml

from spacecraft_sim.campaign.table import PARTS, TABLE, read_rows

ROOT = __file__.rsplit('/test/', 1)[0]
SPEC = {'campaign': {'name': 'interrupt', 'base': 'rigid_clearance', 'duration': 3.0,
                     'dispersions': {'joint_1.friction': {
                         'dist': 'grid', 'values': [0.005, 0.01, 0.015, 0.02, 0.025, 0.03]}}}}


def command(spec, out):
    return [sys.executable, '-m', 'spacecraft_sim', 'campaign', str(spec), '--out', str(out),
            '--workers', '2']


def test_ctrl_c_leaves_a_readable_table_and_the_rerun_completes_it(tmp_path):
    spec, out = tmp_path / 'spec.yaml', tmp_path / 'out'
    spec.write_text(yaml.safe_dump(SPEC))
    p = subprocess.Popen(command(spec, out), cwd=ROOT, start_new_session=True,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and p.poll() is None:
        if (out / PARTS).is_dir() and any((out / PARTS).glob('*.parquet')):
            break
        time.sleep(0.05)
    assert p.poll() is None, p.communicate()
    os.killpg(p.pid, signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert 'interrupted' in err
    import pyarrow.parquet as pq
    table = pq.read_table(out / TABLE).to_pylist()
    rows = read_rows(out)
    assert 1 <= len(rows) < 6 and len(table) == len(rows)
    assert all(r['status'] == 'ok' and r['steps'] > 0 for r in rows)
    res = subprocess.run(command(spec, out), cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert f'{len(rows)} already in the table, {6 - len(rows)} run' in res.stdout
    final = read_rows(out)
    assert sorted(r['joint_1.friction'] for r in final) == [0.005, 0.01, 0.015, 0.02, 0.025, 0.03]
    before = {r['hash']: r['wall'] for r in rows}
    assert all(r['wall'] == before[r['hash']] for r in final if r['hash'] in before)
