"""The paper's conclusions C1-C6 (Secs. 7-8), each checked against the study histories.

Every ``verdict_cN(hs)`` returns (verdict, evidence text) from the histories by run key:
'reproduced', 'partly reproduced', 'not reproduced', or 'not evaluated' where the evidence
needs a span a run did not reach (a wall budget or a solver error) rather than a guess.
Nothing here tunes any model parameter.
"""
from __future__ import annotations

import math

import numpy as np

from spacecraft_sim.studies.catalog import STUDIES
from spacecraft_sim.studies.metrics import (NAN, WINDOW, ccl_freq, f, peak_abs, post_latch_start, rel_at,
                                            rel_end, rel_window_mean, span, spectral_centroid, usable,
                                            win_amp, win_mean)

CONCLUSIONS = (
    ('C1', 'Panel flexibility amplifies the hub oscillation after latch (and the CCL torque).'),
    ('C2', 'Joint clearance increases the yaw and lags the response (more so with flexible panels).'),
    ('C3', 'Two clearance joints differ from one (not a superposition); the two-clearance model yaws most.'),
    ('C4', 'Larger clearance and stiffer contact materials increase the yaw and the impact-force peaks.'),
    ('C5', 'PD attitude control holds the attitude near zero and delays latching.'),
    ('C6', "Control lowers the vibration frequency of the CCL torque (judged on the dominant "
           "frequency after latching; the whole-run spectrum is dominated by the deployment ramp)."),
)


def _need(hs, keys, t_min):
    """None if every run reached t_min, else the text saying which did not."""
    short = [f'`{k}` ({span(hs.get(k)):.2f} s)' for k in keys if span(hs.get(k)) < t_min - 1e-6]
    return None if not short else 'runs ' + ', '.join(short) + f' did not reach {t_min:g} s'


def _common(hs, keys):
    return min(span(hs.get(k)) for k in keys)


def verdict_c1(hs):
    ri, fi, rc, fc = (hs.get(k) for k in ('rigid_ideal', 'flexible_ideal', 'rigid_clearance',
                                          'flexible_clearance'))
    miss = _need(hs, ['rigid_ideal', 'flexible_ideal'], WINDOW[1])
    if miss:
        return 'not evaluated', miss
    ar, af = win_amp(ri), win_amp(fi)
    cr, cf = peak_abs(ri, 'ccl_torque'), peak_abs(fi, 'ccl_torque')
    wr, wf = win_amp(ri, 'ccl_torque'), win_amp(fi, 'ccl_torque')
    hr, hf = win_amp(ri, 'hub_torque'), win_amp(fi, 'hub_torque')
    hub_ok, ccl_ok = af > ar, wf > wr and cf > cr
    text = (f'ideal joints, 20-24 s yaw oscillation amplitude: rigid {ar:.2e} rad, flexible {af:.2e} rad '
            f'(ratio {af / ar if ar > 0 else math.inf:.3g}); hub-torque amplitude 20-24 s: rigid {hr:.3g}, '
            f'flexible {hf:.3g} N m; CCL torque: peak abs rigid {cr:.3g}, flexible {cf:.3g} N m, '
            f'20-24 s amplitude rigid {wr:.3g}, flexible {wf:.3g} N m.')
    ok = hub_ok and ccl_ok
    if not _need(hs, ['rigid_clearance', 'flexible_clearance'], WINDOW[1]):
        text += f' Clearance joints: rigid {win_amp(rc):.2e}, flexible {win_amp(fc):.2e} rad.'
    else:
        text += ' (Clearance-joint pair not compared: ' + _need(
            hs, ['rigid_clearance', 'flexible_clearance'], WINDOW[1]) + '.)'
    v = ('reproduced' if ok else 'partly reproduced: the hub oscillation is amplified, the CCL '
         'torque peak is not' if hub_ok else 'not reproduced')
    return v, text


def verdict_c2(hs):
    parts, verdicts = [], []
    for model in ('rigid', 'flexible'):
        i, c = f'{model}_ideal', f'{model}_clearance'
        hi, hc = hs.get(i), hs.get(c)
        if not (usable(hi) and usable(hc)):
            parts.append(f'{model}: run missing')
            continue
        T = _common(hs, [i, c])
        if T >= WINDOW[1] - 1e-6:
            mi, mc = win_mean(hi), win_mean(hc)
            dl = np.asarray(hc['latch_times']) - np.asarray(hi['latch_times'])
            more, lag = abs(mc) > abs(mi), bool(np.all(dl > 0))
            verdicts.append(more and lag)
            parts.append(f'{model}: 20-24 s mean yaw ideal {mi:.5f}, clearance {mc:.5f} rad '
                         f'(|clearance| {"larger" if more else "not larger"}); latch delay of the '
                         f'clearance model {", ".join(f"{v:+.3f}" for v in dl)} s')
        else:
            pi, pc = peak_abs(hi, t_to=T), peak_abs(hc, t_to=T)
            _, d = rel_end(hc, hi)
            latched = not np.any(np.isnan(np.asarray(hc['latch_times'])))
            parts.append(f'{model}: clearance run reached only {T:.2f} s (wall budget){"" if latched else ", before latching"}; '
                         f'over 0-{T:.2f} s peak abs yaw ideal {pi:.3e}, clearance {pc:.3e} rad, '
                         f'yaw increment at {T:.2f} s {d:+.3e} rad')
    if len(verdicts) == 2:
        v = 'reproduced' if all(verdicts) else ('partly reproduced' if any(verdicts) else 'not reproduced')
    elif verdicts:
        v = ('reproduced for rigid panels only; flexible not evaluated' if verdicts[0]
             else 'not reproduced (rigid); flexible not evaluated')
    else:
        v = 'not evaluated'
    return v, '; '.join(parts) + '.'


def _increments(hs, study):
    ref = hs.get(study.reference.key)
    keys = [r.key for _, r in study.runs]
    T = _common(hs, keys + [study.reference.key])
    rows = []
    for label, r in study.runs:
        h = hs.get(r.key)
        w = rel_window_mean(h, ref) if T >= WINDOW[1] - 1e-6 else NAN
        t, d = rel_at(h, ref, T)
        rows.append((label, w, d, t, float(np.max(np.asarray(h['peak_contact']))) if usable(h) else NAN,
                     span(h)))
    return T, rows


def verdict_c3(hs):
    T, rows = _increments(hs, STUDIES['clearance_number'])
    (l1, w1, d1, *_), (l2, w2, d2, *_), (l3, w3, d3, *_) = rows
    use_w = not any(math.isnan(x) for x in (w1, w2, w3))
    a, b, c = (w1, w2, w3) if use_w else (d1, d2, d3)
    what = '20-24 s mean yaw increment over the ideal model' if use_w else f'yaw increment at {T:.2f} s (common span; runs truncated)'
    text = (f'{what}: {l1} {a:+.3e}, {l2} {b:+.3e}, {l3} {c:+.3e} rad; '
            f'sum of the single-clearance increments {a + b:+.3e} rad')
    if any(math.isnan(x) for x in (a, b, c)):
        return 'not evaluated', text + '.'
    differs = abs(c - (a + b)) > 0.1 * max(abs(c), 1e-12)
    largest = abs(c) >= max(abs(a), abs(b))
    v = ('reproduced' if differs and largest else 'partly reproduced' if differs or largest
         else 'not reproduced')
    if not use_w:
        v += (f' - but only at {T:.2f} s, before latching, where the increments are ~1e-5 rad; '
              'the paper\'s comparison is over the whole response, not reached')
    return v, text + (f'; two clearances {"differ from" if differs else "match"} the superposition, '
                      f'and {"yaw most" if largest else "do not yaw most"}.')


def verdict_c4(hs):
    out, vs, spans = [], [], []
    for name, order in (('clearance_size', 'growing clearance'),
                        ('material', 'growing contact stiffness K (aluminium < steel-brass < steel-steel)')):
        st = STUDIES[name]
        T, rows = _increments(hs, st)
        if name == 'material':   # order by stiffness: Al-Al 3.85e10, St-Br 7.43e10, St-St 1.08e11
            rows = [rows[2], rows[0], rows[1]]
        use_w = not any(math.isnan(r[1]) for r in rows)
        if not use_w:
            spans.append(T)
        inc = [abs(r[1] if use_w else r[2]) for r in rows]
        pk = [r[4] for r in rows]
        what = '|20-24 s mean yaw increment|' if use_w else f'|yaw increment at {T:.2f} s| (runs truncated)'
        yaw_up = all(np.diff(inc) > 0) if not any(map(math.isnan, inc)) else None
        pk_up = all(np.diff(pk) > 0) if not any(map(math.isnan, pk)) else None
        vs.append((yaw_up, pk_up))
        out.append(f'{name} ({order}): {what} ' + ', '.join(f'{r[0]} {v:.3e}' for r, v in zip(rows, inc))
                   + ' rad; peak contact force (every step, each over its own span) '
                   + ', '.join(f'{r[0]} {p:.4g} N (0-{r[5]:.2f} s)' for r, p in zip(rows, pk)))
    yaw = [v[0] for v in vs]
    pk = [v[1] for v in vs]
    if all(y is None for y in yaw) and all(p is None for p in pk):
        v = 'not evaluated'
    elif all(y is True for y in yaw):
        v = 'reproduced'
    elif all(p is True for p in pk):
        v = 'partly reproduced: impact-force peaks follow the trend; yaw increments do not (or are not measurable)'
    elif any(p is True for p in pk) or any(y is True for y in yaw):
        v = 'partly reproduced'
    else:
        v = 'not reproduced'
    if spans and v != 'not evaluated':
        v += (f' - but only over the first {min(spans):.2f} s of deployment, where the effects are '
              'tiny and impact peaks compare unequal spans; the paper\'s effect is after latching, not reached')
    return v, '; '.join(out) + '.'


def _control_pair(hs, off, on):
    a, b = hs.get(off), hs.get(on)
    if not (usable(a) and usable(b)):
        return None
    T = _common(hs, [off, on])
    full = T >= WINDOW[1] - 1e-6
    ya, yb = peak_abs(a, t_to=T), peak_abs(b, t_to=T)
    la, lb = np.asarray(a['latch_times']), np.asarray(b['latch_times'])
    return dict(T=T, full=full, ya=ya, yb=yb, la=la, lb=lb, fa=ccl_freq(a), fb=ccl_freq(b),
                ma=win_mean(a), mb=win_mean(b))


def verdict_c5(hs):
    parts, ok = [], []
    for name, off, on in (('rigid, clearance', 'rigid_clearance', 'rigid_clearance_pd'),
                          ('flexible, clearance', 'flexible_clearance', 'flexible_clearance_pd'),
                          ('rigid, ideal', 'rigid_ideal', 'rigid_ideal_pd'),
                          ('flexible, ideal', 'flexible_ideal', 'flexible_ideal_pd')):
        p = _control_pair(hs, off, on)
        if p is None:
            parts.append(f'{name}: missing')
            continue
        held = p['yb'] < 0.5 * p['ya']
        latched = not (np.any(np.isnan(p['la'])) or np.any(np.isnan(p['lb'])))
        delay = p['lb'] - p['la'] if latched else None
        if latched:
            ok.append(held and bool(np.all(delay > 0)))
        d = ', '.join(f'{v:+.4f}' for v in delay) + ' s' if latched else 'not evaluated (not latched within the span)'
        parts.append(f"{name} (0-{p['T']:.2f} s): peak abs yaw without {p['ya']:.3e}, with PD {p['yb']:.3e} rad; "
                     f"latch delay due to PD {d}")
    v = ('reproduced' if ok and all(ok) else 'partly reproduced' if any(ok)
         else 'not reproduced' if ok else 'not evaluated')
    if ok:
        v += f' ({len(ok)} of 4 pairs latched within their span)'
    return v, '; '.join(parts) + '.'


def verdict_c6(hs):
    parts, ok = [], []
    for name, off, on in (('flexible, clearance', 'flexible_clearance', 'flexible_clearance_pd'),
                          ('flexible, ideal', 'flexible_ideal', 'flexible_ideal_pd'),
                          ('rigid, ideal', 'rigid_ideal', 'rigid_ideal_pd')):
        p = _control_pair(hs, off, on)
        if p is None:
            continue
        a, b = hs.get(off), hs.get(on)
        if p['full']:
            pa, pb = ccl_freq(a, True), ccl_freq(b, True)
            ta, tb = post_latch_start(a), post_latch_start(b)
            ca = spectral_centroid(a['t'], a['ccl_torque'], ta) if ta is not None else NAN
            cb = spectral_centroid(b['t'], b['ccl_torque'], tb) if tb is not None else NAN
            if not (math.isnan(pa) or math.isnan(pb)):
                ok.append(pb < pa)
            parts.append(f"{name}: dominant CCL frequency whole run without {p['fa']:.3f}, with PD "
                         f"{p['fb']:.3f} Hz; post-latch without {f(pa, '{:.3f}')}, with PD {f(pb, '{:.3f}')} Hz "
                         f"(spectral centroid 0.05-3 Hz post-latch: without {f(ca, '{:.3f}')}, with PD {f(cb, '{:.3f}')} Hz)"
                         + ('' if math.isnan(pa) or math.isnan(pb) else
                            f" - lowered by PD: {'yes' if pb < pa else 'no'}"))
        else:
            parts.append(f"{name}: not evaluated (span {p['T']:.2f} s; over it without "
                         f"{p['fa']:.3f}, with PD {p['fb']:.3f} Hz, resolution ~{1 / max(p['T'], 1e-9):.2f} Hz)")
    v = ('reproduced' if ok and all(ok) else 'partly reproduced' if any(ok)
         else 'not reproduced' if ok else 'not evaluated')
    return v, '; '.join(parts) + '.'


VERDICTS = (verdict_c1, verdict_c2, verdict_c3, verdict_c4, verdict_c5, verdict_c6)
