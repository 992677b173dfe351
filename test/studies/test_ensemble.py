"""The committed reference ensemble (docs/reference/, ``studies/ensemble.py``): it matches
the scenario files, agrees with the independent free-body reference of rigid_clearance,
and judges runs (the shipped settings pass; a run off by more than the tolerances fails).
"""
import copy
import math
import os

import pytest

from spacecraft_sim.config import load_config, scenario_path
from spacecraft_sim.studies import ensemble
from spacecraft_sim.studies.impact_windows import collect

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
REF_DIR = os.path.join(ROOT, 'docs', 'reference')

# test/reference/clearance_oracle.py (three free bodies, DOP853, events) at rtol 1e-12,
# docs/validation/clearance_oracle.md, with its own spread over rtol 1e-10 .. 1e-12
ORACLE = {'latch_times': (10.712608, 10.507157), 'x_end': 0.4878903, 'y_end': -0.0050313,
          'yaw_mean_20_24': -0.058192}
ORACLE_SPREAD = {'latch_times': (1.8e-3, 1e-6), 'position': 3.1e-6, 'yaw_mean_20_24': 8.9e-6}


@pytest.fixture(scope='module')
def docs():
    return {c: ensemble.load(c, REF_DIR) for c in ensemble.CASES}


def test_the_committed_ensemble_is_that_of_the_scenario_files(docs):
    for case, doc in docs.items():
        scenario, over = ensemble.CASES[case]
        assert doc['reference'] == ensemble.reference_overrides(scenario), \
            f'{case}: the scenario file changed since the ensemble was made: make reference'
        assert doc['overrides'] == over
        assert [m['member'] for m in doc['members']] == list(ensemble.members(case))
        assert doc['duration'] == ensemble.DURATION
        for m in doc['members']:
            assert all(math.isfinite(t) and t < 12.0 for t in m['latch_times'])
            assert m['unlogged_impacts'] == 0


def test_rigid_clearance_ensemble_agrees_with_the_free_body_reference(docs):
    s = docs['rigid_clearance']['summary']
    for j in range(2):
        spread = 0.5 * (s['latch_times'][j]['max'] - s['latch_times'][j]['min'])
        gap = abs(s['latch_times'][j]['mean'] - ORACLE['latch_times'][j])
        assert gap < 3 * (ORACLE_SPREAD['latch_times'][j] + spread), (j, gap)
    for k in ('x_end', 'y_end'):
        assert abs(s[k]['mean'] - ORACLE[k]) < 3 * (ORACLE_SPREAD['position'] + s[k]['std'])
    assert abs(s['yaw_mean_20_24']['mean'] - ORACLE['yaw_mean_20_24']) < \
        3 * (ORACLE_SPREAD['yaw_mean_20_24'] + s['yaw_mean_20_24']['std']) + 1e-5


def test_judge_accepts_members_and_rejects_a_shifted_run(docs):
    doc = docs['flexible_clearance']
    for m in doc['members']:
        assert all(c['ok'] for c in ensemble.judge(m, doc['summary'])), m['member']
    bad = copy.deepcopy(doc['members'][0])
    bad['latch_times'][1] += 5e-3
    bad['yaw_mean_20_24'] += 5e-4
    for k in bad['windows']:
        bad['windows'][k] = [[None if x is None else 3 * x + 1 for x in row]
                             for row in bad['windows'][k]]
    failed = {c['figure'] for c in ensemble.judge(bad, doc['summary']) if not c['ok']}
    assert failed == {'latch time 2 (s)', '20-24 s mean yaw (rad)',
                      'window contact statistics inside the ensemble range'}


@pytest.mark.slow
@pytest.mark.parametrize('case', list(ensemble.CASES))
def test_shipped_settings_hold_the_ensemble(docs, case):
    scenario, over = ensemble.CASES[case]
    run = collect(load_config(scenario_path(scenario), over), ensemble.DURATION, 0.01)
    checks = ensemble.judge(run, docs[case]['summary'])
    for c in checks:
        print(case, c)
    assert all(c['ok'] for c in checks)
