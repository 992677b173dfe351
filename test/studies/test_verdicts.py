"""Claims judged against twice their uncertainty, on synthetic histories whose figures are
known in closed form (no simulation)."""
import math

import numpy as np
import pytest

from spacecraft_sim.studies import metrics, verdicts
from spacecraft_sim.studies.metrics import FAILS, HOLDS, UNRESOLVED, Figure, claim, combine, measure
from spacecraft_sim.studies.report import previous_verdicts, verdict_changes

SAMPLE = 0.01
T = np.round(np.arange(0, 2401) * SAMPLE, 10)


def history(yaw_mean=0.0, yaw_amp=0.0, f_ccl=0.5, latch=(10.5, 10.7), peak=(0.0, 0.0)):
    """A 24 s history: yaw = mean + amp sin(2 pi 0.45 t) and a CCL torque ringing at f_ccl
    after the later latch."""
    t0 = max(latch)
    ring = np.where(T >= t0, np.sin(2 * np.pi * f_ccl * (T - t0)), 0.0)
    h = {c: np.zeros_like(T) for c in ('x', 'y', 'yaw_rate', 'theta1', 'theta2', 'hub_torque')}
    h.update(t=T, yaw=yaw_mean + yaw_amp * np.sin(2 * np.pi * 0.45 * T), ccl_torque=ring,
             latch_times=np.array(latch), peak_contact=np.array(peak), wall=1.0, error='',
             truncated=False)
    return h


@pytest.mark.parametrize('value, u, expected', [
    (3.0, 1.0, HOLDS), (2.0, 1.0, UNRESOLVED), (1.5, 1.0, UNRESOLVED), (-1.9, 1.0, UNRESOLVED),
    (-2.1, 1.0, FAILS), (1e-9, 0.0, HOLDS), (5.0, math.nan, UNRESOLVED), (math.nan, 1.0, UNRESOLVED)])
def test_claim_needs_twice_its_uncertainty(value, u, expected):
    assert claim(Figure(value, u)) == expected


def test_measure_is_the_change_to_the_companion_with_a_floor():
    hs, alt = {'a': 2.0}, {'a': 2.5}
    fig = measure(lambda h: h['a'], hs, alt)
    assert (fig.value, fig.u, fig.alt) == (2.0, 0.5, 2.5)
    assert measure(lambda h: h['a'], hs, alt, floor=0.8).u == 0.8
    assert math.isnan(measure(lambda h: h['a'], hs, None).u)


def test_combine():
    assert combine([HOLDS, HOLDS]) == 'reproduced'
    assert combine([FAILS, FAILS]) == 'not reproduced'
    assert combine([UNRESOLVED, UNRESOLVED]) == 'not resolved'
    assert combine([HOLDS, FAILS, UNRESOLVED]).startswith('partly reproduced (1 of 3 claims hold, 1 fail')
    assert combine([HOLDS, UNRESOLVED]).startswith('reproduced where resolved')
    assert combine([FAILS, UNRESOLVED]).startswith('not reproduced (0 of 2')


def test_post_latch_frequency_and_its_bin():
    """A sinusoid at a bin centre is found at that bin; the bin width is 1 / (24 - 10.7) s."""
    df = 1.0 / (24.0 - 10.7)
    f = 6 * df
    fr, width = verdicts.post_latch_frequency(history(f_ccl=f))
    assert width == pytest.approx(df, rel=1e-3)
    assert abs(fr - f) <= 0.5 * width


def _control(f_off, f_on, f_off_alt, f_on_alt):
    hs = {'rigid_clearance': history(f_ccl=f_off), 'rigid_clearance_pd': history(f_ccl=f_on),
          'flexible_clearance': history(f_ccl=f_off), 'flexible_clearance_pd': history(f_ccl=f_on)}
    alt = {'rigid_clearance': history(f_ccl=f_off_alt), 'rigid_clearance_pd': history(f_ccl=f_on_alt),
           'flexible_clearance': history(f_ccl=f_off_alt), 'flexible_clearance_pd': history(f_ccl=f_on_alt)}
    return hs, alt


def test_c6_needs_more_than_the_bin_width():
    df = 1.0 / (24.0 - 10.7)
    v, why = verdicts.verdict_c6(*_control(0.9, 0.3, 0.9, 0.3))       # 0.6 Hz >> 2 bins
    assert v == 'reproduced', why
    v, why = verdicts.verdict_c6(*_control(0.45, 0.45 - 1.5 * df, 0.45, 0.45 - 1.5 * df))
    assert v == 'not resolved', why                                   # 1.5 bins < 2 bins
    v, why = verdicts.verdict_c6(*_control(0.3, 2.5, 0.3, 2.5))
    assert v == 'not reproduced', why
    assert 'bin width' in why and 'whole run' not in why


def test_c2_unresolved_when_the_companion_moves_the_margin(tmp_path, monkeypatch, request):
    """Clearance yaw larger by 3e-5 rad: holds when the companions agree to 1e-6 rad, not
    resolved when they move the margin by 2e-5 rad (no reference ensemble: its spread would
    floor the uncertainty)."""
    monkeypatch.setattr(verdicts, 'REFERENCE_DIR', tmp_path)
    verdicts._ensemble.cache_clear()
    request.addfinalizer(verdicts._ensemble.cache_clear)
    def pair(d_clear):
        return {'rigid_ideal': history(-0.058, latch=(10.50, 10.70)),
                'rigid_clearance': history(-0.058 - d_clear, latch=(10.51, 10.71)),
                'flexible_ideal': history(-0.0576, latch=(10.50, 10.56)),
                'flexible_clearance': history(-0.0576 - d_clear, latch=(10.51, 10.57))}
    hs = pair(3e-5)
    v, why = verdicts.verdict_c2(hs, pair(3.1e-5))
    assert 'rigid: |yaw| larger with clearance: holds' in why
    v, why = verdicts.verdict_c2(hs, pair(1e-5))
    assert 'rigid: |yaw| larger with clearance: not resolved' in why
    assert 'flexible: latching later with clearance (smaller delay of the two joints): holds' in why


def test_verdict_changes_read_from_a_previous_report(tmp_path):
    p = tmp_path / 'results.md'
    p.write_text('x\n- **C1. Some text (with parens).** Verdict: **partly reproduced**. why\n'
                 '- **C2. More.** Verdict: **reproduced**. because\n')
    before = previous_verdicts(p)
    assert before == {'C1': 'partly reproduced', 'C2': 'reproduced'}
    lines = verdict_changes(before, {'C1': 'partly reproduced', 'C2': 'not resolved'})
    assert '- C1: unchanged' in lines
    assert '- C2: **reproduced** -> **not resolved**' in lines
    assert previous_verdicts(tmp_path / 'absent.md') == {}


def test_window_figures_of_a_sinusoid():
    """20-24 s mean of m + A sin(w t): m + A (cos 20 w - cos 24 w) / (4 w) (1.8 periods)."""
    h = history(yaw_mean=-0.05, yaw_amp=2e-4)
    w = 2 * np.pi * 0.45
    mean = -0.05 + 2e-4 * (np.cos(20 * w) - np.cos(24 * w)) / (4 * w)
    assert metrics.win_mean(h) == pytest.approx(mean, abs=1e-6)      # 401 samples: end terms ~A / 401
    assert metrics.win_amp(h) == pytest.approx(2e-4, rel=1e-3)


def test_ensemble_spread_is_a_floor(tmp_path, monkeypatch, request):
    """A committed ensemble whose 20-24 s mean yaw spreads by 2e-5 rad makes a 3e-5 rad
    margin unresolved even when the companions agree."""
    import json
    (tmp_path / 'rigid_clearance.json').write_text(json.dumps({'summary': {
        'yaw_mean_20_24': {'mean': -0.058, 'std': 2e-5, 'min': -0.05803, 'max': -0.05797, 'n': 6},
        'latch_times': [{'std': 1e-4}, {'std': 2e-4}]}}))
    monkeypatch.setattr(verdicts, 'REFERENCE_DIR', tmp_path)
    verdicts._ensemble.cache_clear()
    request.addfinalizer(verdicts._ensemble.cache_clear)
    try:
        assert verdicts.ensemble_std('rigid_clearance', 'yaw_mean_20_24') == 2e-5
        assert verdicts.ensemble_std('rigid_clearance', 'latch_times', 1) == 2e-4
        assert verdicts.ensemble_std('flexible_clearance', 'yaw_mean_20_24') == 0.0
        assert verdicts.ensemble_cases() == ['rigid_clearance']
        hs = {'rigid_ideal': history(-0.058, latch=(10.50, 10.70)),
              'rigid_clearance': history(-0.05803, latch=(10.51, 10.71))}
        v, why = verdicts.verdict_c2(hs, hs)
        assert 'rigid: |yaw| larger with clearance: not resolved' in why
        assert 'rigid: latching later with clearance (smaller delay of the two joints): holds' in why
    finally:
        verdicts._ensemble.cache_clear()
