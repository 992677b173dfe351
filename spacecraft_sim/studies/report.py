"""docs/results/results.md: key numbers per study and the paper's conclusions, checked.

One table per study of the numbers ``metrics`` measures from the saved histories
(``runner``), the run conditions, the comparison with what the paper reports, and the
verdicts of ``verdicts``; every figure +- its change to the run's companion
(``catalog.companion``). A run stopped early by its wall budget (``truncated``) or by
a solver error is reported with the span it reached.
"""
from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np

from spacecraft_sim.studies.catalog import COMPANION, SOLVER, STUDIES
from spacecraft_sim.studies.metrics import (NAN, peak_abs, rel_window_mean, span, usable, win_amp,
                                            win_mean)
from spacecraft_sim.studies.verdicts import (CONCLUSIONS, EVIDENCE, VERDICTS, ensemble_cases,
                                             post_latch_frequency)

__all__ = ['CONCLUSIONS', 'VERDICTS', 'paper_numbers', 'run_conditions', 'study_table',
           'write_report']


def _latch(h):
    return ', '.join('never' if math.isnan(v) else f'{v:.3f}' for v in np.asarray(h['latch_times']))


def _status(h):
    if h is None:
        return 'missing'
    if h.get('error'):
        return 'ERROR: ' + h['error'].splitlines()[0]
    return f"truncated (wall budget) at {span(h):.2f} s" if h.get('truncated') else 'complete'


def _pm(v, a, fmt) -> str:
    """'v +- |v - a|' (the change to the companion), or 'v' without a companion."""
    if math.isnan(v):
        return 'n/a'
    return fmt.format(v) + ('' if math.isnan(a) else f' +- {abs(v - a):.2g}')


def _latch_pm(h, g) -> str:
    la = np.asarray(h['latch_times'])
    lb = np.asarray(g['latch_times']) if usable(g) else np.full(len(la), NAN)
    return ', '.join('never' if math.isnan(v) else _pm(v, w, '{:.4f}') for v, w in zip(la, lb))


def _peak_pm(h, g) -> str:
    pa = np.asarray(h['peak_contact'])
    pb = np.asarray(g['peak_contact']) if usable(g) else np.full(len(pa), NAN)
    return ', '.join(_pm(v, w, '{:.3g}') if v > 0 else '-' for v, w in zip(pa, pb))


def _freq(h) -> str:
    fr, df = post_latch_frequency(h)
    return 'n/a' if math.isnan(fr) else f'{fr:.3f} ({df:.3f})'


TABLE_HEAD = ('| run | status | span (s) | wall (s) | latch t1, t2 (s) | peak abs yaw (rad) '
              '| 20-24 s mean yaw (rad) | 20-24 s yaw amplitude (rad) | peak contact force j1, j2 (N) '
              '| 20-24 s mean yaw increment (rad) | dominant CCL freq. after latching (bin width) (Hz) |')


def study_table(study, hs, alt=None) -> list:
    """One row per run: its figures +- the change to its companion (``alt``, same keys)."""
    alt = alt or {}
    lines = [TABLE_HEAD, '|' + '---|' * TABLE_HEAD[1:-1].count('|') + '---|']
    ref = study.reference.key if study.reference else None
    for label, r in study.runs + ([('reference: ' + ref, study.reference)] if ref else []):
        h, g = hs.get(r.key), alt.get(r.key)
        if not usable(h):
            lines.append(f'| {label} (`{r.key}`) | {_status(h)} |' + ' n/a |' * 9)
            continue
        if ref and r.key != ref:
            inc = _pm(rel_window_mean(h, hs.get(ref)), rel_window_mean(g, alt.get(ref)), '{:+.3e}')
        else:
            inc = 'n/a'
        lines.append(
            f"| {label} (`{r.key}`) | {_status(h)} | {span(h):.2f} | {h['wall']:.0f} | {_latch_pm(h, g)} "
            f"| {_pm(peak_abs(h), peak_abs(g), '{:.5f}')} | {_pm(win_mean(h), win_mean(g), '{:.6f}')} "
            f"| {_pm(win_amp(h), win_amp(g), '{:.3e}')} | {_peak_pm(h, g)} | {inc} | {_freq(h)} |")
    return lines


def run_conditions(hs) -> list:
    short = [(k, h) for k, h in sorted(hs.items()) if h.get('truncated') or h.get('error')]
    L = ['## Run conditions', '',
         f'{len(hs)} runs; {len(hs) - len(short)} reached their full span.']
    if short:
        L += ['Runs that stopped early (a wall-clock budget per run, `--budget`, or an error). '
              'Their numbers are what the reached span shows; conclusions that need the '
              'post-latch window of such a run are marked "not evaluated". `make studies` (no '
              'budget) runs the full span.', '']
        L += [f"- `{k}`: {_status(h)}, {h['wall']:.0f} s wall, {int(h['steps'])} steps" for k, h in short]
    L.append('')
    return L


def paper_numbers(hs) -> list:
    """The spec's "What the paper reports", against the rigid ideal-joint run."""
    h = hs.get('rigid_ideal')
    if not usable(h):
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


VERDICT_LINE = re.compile(r'^- \*\*(C\d)\. .*?\*\* Verdict: \*\*(.*?)\*\*\.', re.M)


def previous_verdicts(path: Path) -> dict:
    """{'C1': verdict, ...} of an earlier results.md ({} if there is none)."""
    return dict(VERDICT_LINE.findall(path.read_text())) if path.exists() else {}


def verdict_changes(before: dict, after: dict) -> list:
    """Lines saying which verdicts changed from ``before`` to ``after``."""
    if not before:
        return []
    L = ['## Verdicts against the previous results.md', '']
    for cid, v in after.items():
        old = before.get(cid, 'absent')
        L.append(f'- {cid}: ' + ('unchanged' if old == v else f'**{old}** -> **{v}**'))
    return L + ['']


def _block(pairs) -> str:
    return ', '.join(f'{k} = {v:g}' for k, v in pairs)


def write_report(names, hs: dict, out: Path, figs: dict, wall: float = 0.0, notes: str = '',
                 alt: dict | None = None, command: str = '', load: tuple = ()) -> Path:
    """Write ``out/results.md``: the tables, the figures, the verdicts (with ``alt``, the
    companions' histories under the runs' keys, the uncertainties) and, when ``out`` held an
    earlier results.md, which verdicts changed."""
    out = Path(out)
    path = out / 'results.md'
    before = previous_verdicts(path)
    cmd = command or 'python -m spacecraft_sim study all --out docs/results'
    ld = (f' Load average (1 min, {os.cpu_count()} cores) {load[0]:.2f} at the start, {load[1]:.2f} '
          'at the end.' if len(load) == 2 else '')
    L = ['# Results: the paper\'s studies reproduced', '',
         f'Generated by `{cmd}` (spacecraft_sim/studies/: catalog, runner, metrics, verdicts, '
         'report, figures). Model and parameters: shared/model-spec.md; nothing was tuned to agree '
         f'with the paper. Wall time of the simulating invocation: {wall:.0f} s in a pool of '
         f'worker processes (per-run wall times below).{ld}', '',
         f'Every run uses one solver block, whatever its scenario file says ({_block(SOLVER)}), '
         f'and has a companion that differs only in resolution ({_block(COMPANION)}; the same '
         '0.01 s samples). Every "+-" below is the change of a figure from a run to its '
         'companion: an uncertainty from one pair of runs, so an estimate of its order, not a '
         'bound.', '']
    if notes:
        L += [notes, '']
    L += run_conditions({**hs, **{k + ' (companion)': h for k, h in (alt or {}).items()}})
    L += ['Attitude after latch is compared by the 20-24 s mean and oscillation amplitude '
          '(half peak-to-peak): undamped flexible panels keep ringing and the latches chatter. '
          'The "20-24 s mean yaw increment" is that of a run minus that of the ideal-joint '
          'reference of its study. Peak contact force is the largest normal force of any step '
          '(not only the 0.01 s samples); the figures show sampled values. With clearance joints '
          'the peak forces depend on the sequence of individual impacts and move by tens of '
          'per cent with the resolution (their +-): no verdict rests on their order unless the '
          'margin is there. The dominant CCL-torque frequency is the arg-max of the Hann-windowed '
          'spectrum from the later latch time to the end; its bin width (1 / that span) is '
          'given with it.', '']
    for n in names:
        st = STUDIES[n]
        L += [f'## {st.title} ({st.figures}) - `{n}`', '']
        if st.notes:
            L += [st.notes, '']
        L += study_table(st, hs, alt) + ['']
        for p in figs.get(n, []):
            L.append(f'![{Path(p).stem}]({Path(p).name})')
        L.append('')
    L += paper_numbers(hs)
    ens = ensemble_cases()
    L += ["## The paper's conclusions (Secs. 7-8), checked", '', EVIDENCE + (
        f" Reference ensemble used for: {', '.join(ens)}." if ens else
        ' No reference ensemble was committed when this file was written.'), '']
    after = {}
    for (cid, text), fn in zip(CONCLUSIONS, VERDICTS):
        try:
            v, why = fn(hs, alt)
        except Exception as exc:            # missing runs of a partial study: say so
            v, why = 'not evaluated', f'needed runs missing ({exc!r})'
        after[cid] = v
        L += [f'- **{cid}. {text}** Verdict: **{v}**. {why}']
    L.append('')
    L += verdict_changes(before, after)
    path.write_text('\n'.join(L) + '\n')
    return path
