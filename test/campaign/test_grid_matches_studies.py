"""The example grid campaign (config/campaigns/paper_grid.yaml) reproduces the studies' runs:
each run of the clearance_size, material and control studies that the grid holds (same
physics: ``campaign.compare.study_matches``) is simulated by the study runner from its own
catalog entry, and the grid row's latch times and mean yaw must agree with it at the digits
docs/results/results.md prints (latch times, 20-24 s mean yaw).

The span is ``CAMPAIGN_GRID_DURATION`` (default 12 s: past both latchings; the mean yaw is
then that of the last 4 s). ``bench/campaign_grid_check.py`` compares the full 24 s grid
with the printed results themselves."""
import os

import pytest

from spacecraft_sim.campaign.compare import printed, same_digits, study_matches
from spacecraft_sim.campaign.metrics import yaw_window
from spacecraft_sim.campaign.spec import expand, load_spec
from spacecraft_sim.campaign.table import read_rows

ROOT = __file__.rsplit('/test/', 1)[0]
DURATION = float(os.environ.get('CAMPAIGN_GRID_DURATION', '12'))
STUDIES = ('clearance_size', 'material', 'control')
EXPECTED = {'flexible_clearance', 'flexible_clr_0.05mm', 'flexible_clr_0.5mm',
            'flexible_clr_steel', 'flexible_clr_aluminium', 'flexible_clearance_pd'}


@pytest.mark.slow
@pytest.mark.timeout(3600)
def test_grid_rows_match_the_study_runs(tmp_path):
    from spacecraft_sim.campaign.execute import close_client, open_client, run_campaign
    from spacecraft_sim.studies.metrics import win_mean
    from spacecraft_sim.studies.runner import simulate_run
    spec = load_spec(f'{ROOT}/config/campaigns/paper_grid.yaml').with_duration(DURATION)
    runs = expand(spec)
    matches, _ = study_matches(spec, runs, STUDIES)
    assert {m.study_run.key for m in matches} == EXPECTED
    client = open_client(None, 2)
    try:
        run_campaign(spec, tmp_path, client, progress=False)
    finally:
        close_client(client)
    rows = {r['hash']: r for r in read_rows(tmp_path)}
    assert len(rows) == len(runs) and all(r['status'] == 'ok' for r in rows.values())
    digits = printed(f'{ROOT}/docs/results/results.md')
    for m in matches:
        row = rows[m.run.hash]
        h = simulate_run(m.study_run, DURATION)
        assert not h['error']
        shown = digits[m.study_run.key]
        for j, (ref, text) in enumerate(zip(h['latch_times'], shown['latch'])):
            want = f'{ref:.{len(text.split(".")[1])}f}'
            assert same_digits(row[f'latch_t{j + 1}'], want), (m.study_run.key, j, row, ref)
        ref = win_mean(h, 'yaw', yaw_window(DURATION))
        want = f'{ref:.{len(shown["mean_yaw"].split(".")[1])}f}'
        assert same_digits(row['mean_yaw'], want), (m.study_run.key, row['mean_yaw'], ref,
                                                    m.solver_diff)


def test_the_grid_holds_the_study_runs_and_results_md_is_read():
    """Fast: the pairing and the printed digits the slow test and the bench rely on."""
    spec = load_spec(f'{ROOT}/config/campaigns/paper_grid.yaml')
    matches, missing = study_matches(spec, expand(spec), STUDIES)
    assert {m.study_run.key for m in matches} == EXPECTED
    assert len({m.run.hash for m in matches}) == len(EXPECTED)
    assert all(not m.solver_diff for m in matches), [m.solver_diff for m in matches]
    assert all('flexible' not in r.key or 'ideal' in r.key for r in missing)
    shown = printed(f'{ROOT}/docs/results/results.md')
    for key in EXPECTED:
        lat, yaw = shown[key]['latch'], shown[key]['mean_yaw']
        assert len(lat) == 2 and all(float(t) > 10 for t in lat), shown[key]
        assert float(yaw) <= 0
    assert same_digits(10.5634, '10.563') and not same_digits(10.5636, '10.563')
    assert same_digits(-4e-6, '-0.00000') and same_digits(4e-6, '-0.00000')
    assert same_digits(float('nan'), 'never')
