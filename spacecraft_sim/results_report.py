"""docs/results/results.md: key numbers per study and the paper's conclusions, checked.

Numbers are measured from the saved histories (``studies``). After latching the undamped
flexible panels keep ringing and the latches chatter, so attitude is compared through the
20-24 s mean and oscillation amplitude (half the peak-to-peak), not a value at one instant.
A run stopped early by its wall budget (``truncated``) or by a solver error is reported
with the span it reached; a conclusion whose evidence needs a span a run did not reach is
marked *not evaluated* rather than guessed. Nothing here tunes any model parameter.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .figures import dominant_frequency, post_latch_start, relative, spectral_centroid
from .studies import STUDIES

WINDOW = (20.0, 24.0)
NAN = float('nan')

CONCLUSIONS = (
    ('C1', 'Panel flexibility amplifies the hub oscillation after latch (and the CCL torque).'),
    ('C2', 'Joint clearance increases the yaw and lags the response (more so with flexible panels).'),
    ('C3', 'Two clearance joints differ from one (not a superposition); the two-clearance model yaws most.'),
    ('C4', 'Larger clearance and stiffer contact materials increase the yaw and the impact-force peaks.'),
    ('C5', 'PD attitude control holds the attitude near zero and delays latching.'),
    ('C6', "Control lowers the vibration frequency of the CCL torque (judged on the dominant "
           "frequency after latching; the whole-run spectrum is dominated by the deployment ramp)."),
)


def _ok(h):
    return h is not None and len(h.get('t', ())) > 1


def span(h) -> float:
    return float(h['t'][-1]) if _ok(h) else 0.0


def window(h, ch, w=WINDOW):
    if not _ok(h) or span(h) < w[1] - 1e-6:
        return None
    m = (h['t'] >= w[0]) & (h['t'] <= w[1])
    return np.asarray(h[ch])[m]


def win_mean(h, ch='yaw', w=WINDOW):
    y = window(h, ch, w)
    return float(y.mean()) if y is not None else NAN


def win_amp(h, ch='yaw', w=WINDOW):
    y = window(h, ch, w)
    return float(0.5 * (y.max() - y.min())) if y is not None else NAN


def peak_abs(h, ch='yaw', t_to=None):
    if not _ok(h):
        return NAN
    m = h['t'] <= (t_to if t_to is not None else np.inf)
    return float(np.max(np.abs(np.asarray(h[ch])[m])))


def rel_end(h, ref, ch='yaw'):
    """(time, increment over the reference) at the end of the common span."""
    if not (_ok(h) and _ok(ref)):
        return NAN, NAN
    t, d = relative(h, ref, ch)
    return float(t[-1]), float(d[-1])


def rel_at(h, ref, T, ch='yaw'):
    """(time, increment over the reference) at the last sample not after T."""
    if not (_ok(h) and _ok(ref)):
        return NAN, NAN
    t, d = relative(h, ref, ch)
    k = int(np.searchsorted(t, T + 1e-9)) - 1
    return (float(t[k]), float(d[k])) if k >= 0 else (NAN, NAN)


def rel_window_mean(h, ref, ch='yaw', w=WINDOW):
    if not (_ok(h) and _ok(ref)) or min(span(h), span(ref)) < w[1] - 1e-6:
        return NAN
    t, d = relative(h, ref, ch)
    return float(d[(t >= w[0]) & (t <= w[1])].mean())


def ccl_freq(h, post_latch=False):
    if not _ok(h):
        return NAN
    t0 = 0.0
    if post_latch:
        lt = np.asarray(h['latch_times'])
        if np.any(np.isnan(lt)) or span(h) - np.max(lt) < 2.0:
            return NAN
        t0 = float(np.max(lt))
    return dominant_frequency(h['t'], h['ccl_torque'], t_from=t0)


def f(x, fmt='{:.4g}'):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return 'n/a'
    return fmt.format(x)


def _latch(h):
    return ', '.join('never' if math.isnan(v) else f'{v:.3f}' for v in np.asarray(h['latch_times']))


def _status(h):
    if h is None:
        return 'missing'
    if h.get('error'):
        return 'ERROR: ' + h['error'].splitlines()[0]
    return f"truncated (wall budget) at {span(h):.2f} s" if h.get('truncated') else 'complete'


def study_table(study, hs) -> list:
    lines = ['| run | status | span (s) | wall (s) | latch t1, t2 (s) | final yaw (rad) | peak abs yaw (rad) '
             '| 20-24 s mean yaw (rad) | 20-24 s yaw amplitude (rad) | peak contact force j1, j2 (N) '
             '| rel. yaw increment (rad) at t | dominant CCL freq. (Hz): whole / post-latch |',
             '|' + '---|' * 12]
    ref = hs.get(study.reference.key) if study.reference else None
    for label, r in study.runs + ([('reference: ' + study.reference.key, study.reference)]
                                  if study.reference else []):
        h = hs.get(r.key)
        if not _ok(h):
            lines.append(f'| {label} (`{r.key}`) | {_status(h)} |' + ' n/a |' * 10)
            continue
        pk = np.asarray(h['peak_contact'])
        pk_s = ', '.join(f'{v:.3g}' if v > 0 else '-' for v in pk)
        tr, dr = rel_end(h, ref) if ref is not None and r.key != study.reference.key else (NAN, NAN)
        rel_s = f'{dr:.3e} at {tr:.2f} s' if not math.isnan(dr) else 'n/a'
        lines.append(
            f"| {label} (`{r.key}`) | {_status(h)} | {span(h):.2f} | {h['wall']:.0f} | {_latch(h)} "
            f"| {h['yaw'][-1]:.5f} | {peak_abs(h):.5f} | {f(win_mean(h), '{:.5f}')} "
            f"| {f(win_amp(h), '{:.2e}')} | {pk_s} | {rel_s} "
            f"| {f(ccl_freq(h), '{:.3f}')} / {f(ccl_freq(h, True), '{:.3f}')} |")
    return lines


# ---------------------------------------------------------------------------------------
# Verdicts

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
        if not (_ok(hi) and _ok(hc)):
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
        rows.append((label, w, d, t, float(np.max(np.asarray(h['peak_contact']))) if _ok(h) else NAN,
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
    if not (_ok(a) and _ok(b)):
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


def run_conditions(hs) -> list:
    short = [(k, h) for k, h in sorted(hs.items()) if h.get('truncated') or h.get('error')]
    L = ['## Run conditions', '',
         f'{len(hs)} runs; {len(hs) - len(short)} reached their full span.']
    if short:
        L += ['Runs that stopped early (a wall-clock budget per run, `--budget`, or an error). '
              'Clearance joints are not in the numba fast path yet, so those runs take the numpy '
              'path with error-controlled steps through the impacts; on the shared two-core '
              'machine of these runs that was about 0.007-0.02 s simulated per wall second for rigid '
              'and 0.0025-0.007 s for flexible panels, i.e. 20 min to hours per 24 s run. Their numbers are '
              'what the reached span shows; conclusions that need the post-latch window of such '
              'a run are marked "not evaluated". `make studies` (no budget) runs the full span.', '']
        L += [f"- `{k}`: {_status(h)}, {h['wall']:.0f} s wall, {int(h['steps'])} steps" for k, h in short]
    L.append('')
    return L


def paper_numbers(hs) -> list:
    """The spec's "What the paper reports", against the rigid ideal-joint run."""
    h = hs.get('rigid_ideal')
    if not _ok(h):
        return []
    lt = np.asarray(h['latch_times'])
    return ['## Against what the paper reports (rigid panels, ideal joints, no control)', '',
            '| quantity | paper (read off its figures) | ours |', '|---|---|---|',
            f'| latch times | about 11-12 s (Figs. 8, 22) | {lt[0]:.3f} s, {lt[1]:.3f} s |',
            f'| hub x at 24 s | 0.500 -> about 0.489 m (Fig. 10) | {h["x"][0]:.3f} -> {h["x"][-1]:.4f} m |',
            f'| hub y | within a few mm | {np.min(h["y"]) * 1e3:.2f} to {np.max(h["y"]) * 1e3:.2f} mm |',
            f'| yaw at 24 s | about 0.5 rad | {h["yaw"][-1]:.4f} rad (angular momentum balance of a '
            '250 kg m^2 hub and two 6 kg panels allows about this, an order of magnitude below the '
            'paper; the spec says not to chase it) |', '']


VERDICTS = (verdict_c1, verdict_c2, verdict_c3, verdict_c4, verdict_c5, verdict_c6)


def write_report(names, hs: dict, out: Path, figs: dict, wall: float = 0.0, notes: str = '') -> Path:
    out = Path(out)
    L = ['# Results: the paper\'s studies reproduced', '',
         'Generated by `python -m spacecraft_sim study all --out docs/results` '
         '(spacecraft_sim/studies.py, figures.py, results_report.py). '
         'Model and parameters: shared/model-spec.md; nothing was tuned to agree with the paper. '
         f'Wall time of the invocation that wrote this file: {wall:.0f} s (per-run wall times below).', '']
    if notes:
        L += [notes, '']
    L += run_conditions(hs)
    L += ['Attitude after latch is compared by the 20-24 s mean and oscillation amplitude '
          '(half peak-to-peak): undamped flexible panels keep ringing and the latches chatter. '
          '"rel. yaw increment" is the yaw of a run minus that of the ideal-joint reference, '
          'at the end of the common span. Peak contact force is the largest normal force of '
          'any step (not only the 0.01 s samples); the figures show sampled values.', '']
    for n in names:
        st = STUDIES[n]
        L += [f'## {st.title} ({st.figures}) - `{n}`', '']
        if st.notes:
            L += [st.notes, '']
        L += study_table(st, hs) + ['']
        for p in figs.get(n, []):
            L.append(f'![{Path(p).stem}]({Path(p).name})')
        L.append('')
    L += paper_numbers(hs)
    L += ["## The paper's conclusions (Secs. 7-8), checked", '']
    for (cid, text), fn in zip(CONCLUSIONS, VERDICTS):
        try:
            v, why = fn(hs)
        except Exception as exc:            # missing runs of a partial study: say so
            v, why = 'not evaluated', f'needed runs missing ({exc!r})'
        L += [f'- **{cid}. {text}** Verdict: **{v}**. {why}']
    L.append('')
    path = out / 'results.md'
    path.write_text('\n'.join(L) + '\n')
    return path
