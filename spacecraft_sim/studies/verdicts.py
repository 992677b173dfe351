"""The paper's conclusions C1-C6 (Secs. 7-8), each checked against the study histories.

Every ``verdict_cN(hs, alt)`` returns (verdict, evidence text) from the histories by run key
(``hs``) and those of their companions under the same keys (``alt``, ``catalog.companion``).
A conclusion is split into claims; each claim is a margin (positive when the claim holds)
with its uncertainty (``metrics.measure``), and holds or fails only beyond twice that
uncertainty, else it is 'not resolved' (``metrics.claim``). The verdict combines the claims
(``metrics.combine``): 'reproduced', 'partly reproduced', 'not reproduced', 'not resolved',
or 'not evaluated' where a run did not reach the span a claim needs (a wall budget or a
solver error). The claims are judged on the paper's configurations: the clearance-joint
runs wherever the paper used clearance joints. Nothing here tunes any model parameter.

Where the reference ensemble of a clearance-joint case is committed
(``docs/reference/<case>.json``, ``make reference``: runs at the companion's resolution that
differ only at the round-off level), the standard deviation of its members is a floor of
the uncertainty of the figures it covers (:func:`ensemble_std`): the latch times, the 20-24 s
mean yaw and yaw amplitude.
"""
from __future__ import annotations

import functools
import json
import math
from pathlib import Path

import numpy as np

from spacecraft_sim.studies.catalog import STUDIES
from spacecraft_sim.studies.metrics import (NAN, WINDOW, claim, claim_text, combine, measure,
                                            peak_abs, post_latch_start, rel_window_mean, span,
                                            spectral_centroid, win_amp, win_mean, ccl_freq)

CONCLUSIONS = (
    ('C1', 'Panel flexibility amplifies the hub oscillation after latch (and the CCL torque).'),
    ('C2', 'Joint clearance increases the yaw and lags the response (more so with flexible panels).'),
    ('C3', 'Two clearance joints differ from one (not a superposition); the two-clearance model yaws most.'),
    ('C4', 'Larger clearance and stiffer contact materials increase the yaw and the impact-force peaks.'),
    ('C5', 'PD attitude control holds the attitude near zero and delays latching.'),
    ('C6', "Control lowers the vibration frequency of the CCL torque (judged on the dominant "
           "frequency after latching, on the paper's clearance-joint runs)."),
)

EVIDENCE = ('Each claim below is a margin, positive when the claim holds, +- its uncertainty: the '
            'change of the margin when every run is replaced by its companion (step halved, Newton '
            'tolerance / 10), at least the bin width for a spectral peak and, for the figures of '
            'the clearance-joint cases that the reference ensemble covers (docs/reference/, when '
            'committed), at least its members\' standard deviation. A claim holds (fails) '
            'when the margin is above (below) twice its uncertainty; otherwise it is not resolved.')


REFERENCE_DIR = Path(__file__).resolve().parents[2] / 'docs' / 'reference'


@functools.lru_cache(maxsize=None)
def _ensemble(case: str):
    p = REFERENCE_DIR / f'{case}.json'
    return json.loads(p.read_text())['summary'] if p.exists() else None


def ensemble_std(case: str, figure: str, joint: int | None = None) -> float:
    """Standard deviation over the reference ensemble of ``case`` of a summary figure
    ('latch_times' per joint, 'yaw_mean_20_24', 'yaw_amp_20_24'); 0 if not committed."""
    s = _ensemble(case)
    if s is None or figure not in s:
        return 0.0
    v = s[figure][joint] if joint is not None else s[figure]
    return float(v.get('std') or 0.0)


def ensemble_cases() -> list:
    """The cases whose reference ensemble is committed."""
    return sorted(p.stem for p in REFERENCE_DIR.glob('*.json')) if REFERENCE_DIR.is_dir() else []


def _floor(*stds) -> float:
    return math.sqrt(sum(x * x for x in stds))


def _latch_std(case: str) -> float:
    return max(ensemble_std(case, 'latch_times', j) for j in (0, 1))


def _missing(hs, keys, t_min=WINDOW[1]):
    """None if every run reached t_min, else the text saying which did not."""
    short = [f'`{k}` ({span(hs.get(k)):.2f} s)' for k in keys if span(hs.get(k)) < t_min - 1e-6]
    return None if not short else 'runs ' + ', '.join(short) + f' did not reach {t_min:g} s'


def _latch(h):
    return np.asarray(h['latch_times'], float) if h is not None else np.full(2, NAN)


def _judge(parts, results, name, margin, fmt='{:.2e}', unit='rad'):
    results.append(claim(margin))
    parts.append(claim_text(name, margin, fmt, unit))


def verdict_c1(hs, alt=None):
    parts, res = [], []
    for joints in ('ideal', 'clearance'):
        r, fl = f'rigid_{joints}', f'flexible_{joints}'
        miss = _missing(hs, [r, fl])
        if miss:
            parts.append(f'{joints} joints: not evaluated ({miss})')
            continue
        amp = {k: measure(lambda h, k=k: win_amp(h.get(k)), hs, alt) for k in (r, fl)}
        parts.append(f'{joints} joints, 20-24 s yaw amplitude rigid {amp[r].text("{:.3g}")}, '
                     f'flexible {amp[fl].text("{:.3g}")} rad')
        _judge(parts, res, f'{joints}: flexible yaw amplitude larger',
               measure(lambda h: win_amp(h.get(fl)) - win_amp(h.get(r)), hs, alt,
                       _floor(ensemble_std(r, 'yaw_amp_20_24'), ensemble_std(fl, 'yaw_amp_20_24'))))
        _judge(parts, res, f'{joints}: flexible 20-24 s CCL-torque amplitude larger',
               measure(lambda h: win_amp(h.get(fl), 'ccl_torque') - win_amp(h.get(r), 'ccl_torque'),
                       hs, alt), '{:.3g}', 'N m')
        _judge(parts, res, f'{joints}: flexible peak |CCL torque| larger',
               measure(lambda h: peak_abs(h.get(fl), 'ccl_torque') - peak_abs(h.get(r), 'ccl_torque'),
                       hs, alt), '{:.3g}', 'N m')
    return (combine(res) if res else 'not evaluated'), '; '.join(parts) + '.'


def _yaw_excess(h, model):
    """|20-24 s mean yaw| of the clearance model minus that of the ideal model."""
    return abs(win_mean(h.get(f'{model}_clearance'))) - abs(win_mean(h.get(f'{model}_ideal')))


def verdict_c2(hs, alt=None):
    parts, res = [], []
    for model in ('rigid', 'flexible'):
        i, c = f'{model}_ideal', f'{model}_clearance'
        miss = _missing(hs, [i, c])
        if miss:
            parts.append(f'{model}: not evaluated ({miss})')
            continue
        mi, mc = (measure(lambda h, k=k: win_mean(h.get(k)), hs, alt) for k in (i, c))
        parts.append(f'{model}: 20-24 s mean yaw ideal {mi.text("{:.6f}")}, clearance '
                     f'{mc.text("{:.6f}")} rad')
        _judge(parts, res, f'{model}: |yaw| larger with clearance',
               measure(lambda h, m=model: _yaw_excess(h, m), hs, alt, ensemble_std(c, 'yaw_mean_20_24')))
        _judge(parts, res, f'{model}: latching later with clearance (smaller delay of the two joints)',
               measure(lambda h: float(np.min(_latch(h.get(c)) - _latch(h.get(i)))), hs, alt,
                       _latch_std(c)), '{:.2e}', 's')
    if len(res) == 4:
        _judge(parts, res, 'the yaw excess larger with flexible panels than with rigid',
               measure(lambda h: _yaw_excess(h, 'flexible') - _yaw_excess(h, 'rigid'), hs, alt,
                       _floor(*(ensemble_std(f'{m}_clearance', 'yaw_mean_20_24')
                                for m in ('rigid', 'flexible')))))
    return (combine(res) if res else 'not evaluated'), '; '.join(parts) + '.'


def _increment(key, ref):
    """The 20-24 s mean yaw increment of run ``key`` over run ``ref`` (a function of ``hs``)."""
    return lambda h: rel_window_mean(h.get(key), h.get(ref))


def _study_increments(hs, alt, name):
    st = STUDIES[name]
    keys = [r.key for _, r in st.runs]
    miss = _missing(hs, keys + [st.reference.key])
    inc = [(label, measure(_increment(r.key, st.reference.key), hs, alt)) for label, r in st.runs]
    return st, miss, inc


def verdict_c3(hs, alt=None):
    st, miss, inc = _study_increments(hs, alt, 'clearance_number')
    if miss:
        return 'not evaluated', f'{miss}.'
    (k1, k2, k3) = [_increment(r.key, st.reference.key) for _, r in st.runs]
    parts = ['20-24 s mean yaw increment over the ideal model: '
             + ', '.join(f'{label} {x.text("{:+.3e}")}' for label, x in inc) + ' rad']
    res = []
    _judge(parts, res, 'two clearances differ from the sum of the single ones, |c - (a + b)|',
           measure(lambda h: abs(k3(h) - k1(h) - k2(h)), hs, alt))
    _judge(parts, res, 'two clearances yaw most, |c| - max(|a|, |b|)',
           measure(lambda h: abs(k3(h)) - max(abs(k1(h)), abs(k2(h))), hs, alt))
    return combine(res), '; '.join(parts) + '.'


def _peak(key):
    """Largest contact force of run ``key`` over every step and both joints."""
    return lambda h: float(np.max(h[key]['peak_contact'])) if h.get(key) is not None else NAN


def verdict_c4(hs, alt=None):
    parts, res = [], []
    for name, order in (('clearance_size', 'growing clearance'),
                        ('material', 'growing contact stiffness K: aluminium < steel-brass < steel-steel')):
        st, miss, inc = _study_increments(hs, alt, name)
        if miss:
            parts.append(f'{name}: not evaluated ({miss})')
            continue
        runs = list(st.runs)
        if name == 'material':   # order by stiffness: Al-Al 3.85e10, St-Br 7.43e10, St-St 1.08e11
            runs, inc = [runs[i] for i in (2, 0, 1)], [inc[i] for i in (2, 0, 1)]
        ks = [_increment(r.key, st.reference.key) for _, r in runs]
        pk = [(label, measure(_peak(r.key), hs, alt)) for label, r in runs]
        parts.append(f'{name} ({order}): |20-24 s mean yaw increment| '
                     + ', '.join(f'{label} {abs(x.value):.3e} +- {x.u:.2g}' for label, x in inc)
                     + ' rad; peak contact force (every step) '
                     + ', '.join(f'{label} {x.text("{:.4g}")}' for label, x in pk) + ' N')
        for j in (0, 1):
            a, b = runs[j][0], runs[j + 1][0]
            _judge(parts, res, f'{name}: |yaw increment| {b} > {a}',
                   measure(lambda h, j=j: abs(ks[j + 1](h)) - abs(ks[j](h)), hs, alt))
        for j in (0, 1):
            a, b = runs[j][0], runs[j + 1][0]
            _judge(parts, res, f'{name}: peak force {b} > {a}',
                   measure(lambda h, j=j: _peak(runs[j + 1][1].key)(h) - _peak(runs[j][1].key)(h),
                           hs, alt), '{:.3g}', 'N')
    return (combine(res) if res else 'not evaluated'), '; '.join(parts) + '.'


CONTROL_PAIRS = (('rigid, clearance', 'rigid_clearance', 'rigid_clearance_pd'),
                 ('flexible, clearance', 'flexible_clearance', 'flexible_clearance_pd'))
IDEAL_PAIRS = (('rigid, ideal', 'rigid_ideal', 'rigid_ideal_pd'),
               ('flexible, ideal', 'flexible_ideal', 'flexible_ideal_pd'))


def verdict_c5(hs, alt=None):
    parts, res = [], []
    for name, off, on in CONTROL_PAIRS + IDEAL_PAIRS:
        judged = (name, off, on) in CONTROL_PAIRS
        miss = _missing(hs, [off, on])
        if miss:
            parts.append(f'{name}: not evaluated ({miss})')
            continue
        ya, yb = (measure(lambda h, k=k: peak_abs(h.get(k)), hs, alt) for k in (off, on))
        held = measure(lambda h: 0.5 * peak_abs(h.get(off)) - peak_abs(h.get(on)), hs, alt)
        delay = measure(lambda h: float(np.min(_latch(h.get(on)) - _latch(h.get(off)))), hs, alt,
                        _floor(_latch_std(off), _latch_std(on)))
        parts.append(f"{name}{'' if judged else ' (an addition to the paper, not judged)'}: "
                     f"peak |yaw| without {ya.text('{:.4e}')}, with PD {yb.text('{:.4e}')} rad")
        if judged:
            _judge(parts, res, f'{name}: PD halves the peak |yaw| at least', held)
            _judge(parts, res, f'{name}: PD delays both latches (smaller delay)', delay, '{:.3g}', 's')
        else:
            parts.append(f'latch delay due to PD {delay.text("{:.3g}")} s')
    return (combine(res) if res else 'not evaluated'), '; '.join(parts) + '.'


def post_latch_frequency(h) -> tuple:
    """(dominant CCL-torque frequency after both latches, bin width 1 / span) in Hz."""
    t0 = post_latch_start(h) if h is not None else None
    if t0 is None or span(h) - t0 < 2.0:
        return NAN, NAN
    return ccl_freq(h, True), 1.0 / (span(h) - t0)


def verdict_c6(hs, alt=None):
    parts, res = [], []
    for name, off, on in CONTROL_PAIRS:
        miss = _missing(hs, [off, on])
        if miss:
            parts.append(f'{name}: not evaluated ({miss})')
            continue
        (fa, da), (fb, db) = post_latch_frequency(hs[off]), post_latch_frequency(hs[on])
        df = max(da, db)
        pf = {k: measure(lambda h, k=k: post_latch_frequency(h.get(k))[0], hs, alt, floor=df)
              for k in (off, on)}
        cen = {k: measure(lambda h, k=k: spectral_centroid(h[k]['t'], h[k]['ccl_torque'],
                                                        post_latch_start(h[k]))
                          if post_latch_start(h.get(k)) is not None else NAN, hs, alt)
               for k in (off, on)}
        parts.append(f"{name}: dominant CCL-torque frequency after latching (bin width {df:.3f} Hz) "
                     f"without {pf[off].text('{:.3f}')}, with PD {pf[on].text('{:.3f}')} Hz; "
                     f"spectral centroid 0.05-3 Hz after latching without {cen[off].text('{:.3f}')}, "
                     f"with PD {cen[on].text('{:.3f}')} Hz")
        margin = measure(lambda h: post_latch_frequency(h.get(off))[0] - post_latch_frequency(h.get(on))[0],
                         hs, alt, floor=df)
        _judge(parts, res, f'{name}: PD lowers the dominant frequency', margin, '{:.3f}', 'Hz')
    return (combine(res) if res else 'not evaluated'), '; '.join(parts) + '.'


VERDICTS = (verdict_c1, verdict_c2, verdict_c3, verdict_c4, verdict_c5, verdict_c6)
