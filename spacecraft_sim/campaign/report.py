"""The campaign report: ``DIR/report.md`` from the table (``table.read_rows``).

Per metric over the ``ok`` rows: count, mean, standard deviation and the 0/5/25/50/75/95/100 %
quantiles (NaN values, e.g. a latch that never engaged within the span, are counted apart);
the worst runs (largest magnitude; for every metric here larger is worse: later latching,
more yaw, larger loads and penetration, more cost) with their dispersed values; the
sensitivity ranking of each metric on each numeric parameter by Spearman's rank correlation
rho (scipy.stats.spearmanr; a parameter dispersed on several keys with one value is counted
once, by its first key; non-numeric parameters are shown in the figures but not ranked); the
runs that are not ``ok``, with their status and message. :func:`summary` is the data the
figures (``figures``) and the markdown share.
"""
from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

QUANTILES = (0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0)
SKIP = ('yaw_from',)          # columns that are settings, not outcomes


def parameters(meta: dict) -> list[tuple[str, str]]:
    """(label, column) of each dispersion: its name and its first key."""
    return [(d['name'], d['keys'][0]) for d in meta['dispersions']]


def metric_names(meta: dict) -> list[str]:
    return [c for c in meta['metric_columns'] if c not in SKIP]


def numeric(values) -> np.ndarray | None:
    """The values as floats, or None if any is not a number."""
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return np.asarray(values, dtype=float)
    return None


def spearman(x: np.ndarray, y: np.ndarray) -> float:
    from scipy.stats import spearmanr
    m = np.isfinite(x) & np.isfinite(y)
    if m.sum() < 3 or np.ptp(x[m]) == 0 or np.ptp(y[m]) == 0:
        return float('nan')
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        return float(spearmanr(x[m], y[m]).statistic)


def summary(rows: list[dict], meta: dict) -> dict:
    ok = [r for r in rows if r['status'] == 'ok']
    params = parameters(meta)
    out = {'rows': len(rows), 'ok': len(ok), 'failed': [r for r in rows if r['status'] != 'ok'],
           'stats': {}, 'rho': {}}
    for m in metric_names(meta):
        y = np.asarray([r[m] for r in ok], dtype=float)
        fin = y[np.isfinite(y)]
        st = {'n': int(fin.size), 'nan': int(y.size - fin.size)}
        if fin.size:
            st.update(mean=float(fin.mean()), std=float(fin.std(ddof=1)) if fin.size > 1 else 0.0,
                      q=[float(v) for v in np.quantile(fin, QUANTILES)])
        order = sorted((r for r in ok if math.isfinite(r[m])), key=lambda r: -abs(r[m]))
        st['worst'] = order
        out['stats'][m] = st
        rho = {}
        for label, col in params:
            x = numeric([r[col] for r in ok])
            if x is not None:
                rho[label] = spearman(x, y)
        out['rho'][m] = rho
    return out


def _g(x) -> str:
    if isinstance(x, float):
        return 'n/a' if math.isnan(x) else f'{x:.6g}'
    return str(x)


def markdown(meta: dict, s: dict, figures=(), worst: int = 5) -> str:
    params = parameters(meta)
    L = [f"# Campaign `{meta['name']}`", '',
         f"Base scenario `{Path(meta['base']).name}`, fixed overrides {meta['set'] or 'none'}, "
         f"{meta['duration']:g} s per run, seed {meta['seed']}, {meta['samples']} random "
         f"sample(s) per grid point. {s['rows']} rows: {s['ok']} ok, {len(s['failed'])} not ok.",
         '', 'Dispersions:', '']
    for d in meta['dispersions']:
        L.append(f"- `{d['name']}` ({d['dist']}: {d['args']}) on " + ', '.join(f'`{k}`' for k in d['keys']))
    L += ['', '## Metrics (ok runs)', '',
          '| metric | n | NaN | mean | std | min | 5 % | 25 % | median | 75 % | 95 % | max |',
          '|' + '---|' * 12]
    for m, st in s['stats'].items():
        if st['n']:
            L.append(f"| {m} | {st['n']} | {st['nan']} | {_g(st['mean'])} | {_g(st['std'])} | "
                     + ' | '.join(_g(v) for v in st['q']) + ' |')
        else:
            L.append(f"| {m} | 0 | {st['nan']} |" + ' n/a |' * 9)
    L += ['', '## Sensitivity (Spearman rank correlation rho, ranked by |rho|)', '']
    if params:
        for m, rho in s['rho'].items():
            ranked = sorted(rho.items(), key=lambda kv: -abs(kv[1]) if math.isfinite(kv[1]) else 0)
            L.append(f"- **{m}**: " + (', '.join(f'{k} {_g(round(v, 3))}' for k, v in ranked)
                                       or 'no numeric parameter'))
    else:
        L.append('No dispersed parameter.')
    L += ['', f'## Worst runs (largest |value|, {worst} per metric)', '']
    head = '| metric | run | value | ' + ' | '.join(lbl for lbl, _ in params) + ' |'
    L += [head, '|' + '---|' * (3 + len(params))]
    for m, st in s['stats'].items():
        for r in st['worst'][:worst]:
            L.append(f"| {m} | {r['run_id']} | {_g(r[m])} | "
                     + ' | '.join(_g(r[c]) for _, c in params) + ' |')
    L += ['', f"## Runs not ok ({len(s['failed'])})", '']
    for r in s['failed']:
        vals = ', '.join(f'{lbl} = {_g(r[c])}' for lbl, c in params)
        msg = (r['message'] or '').splitlines()[0] if r['message'] else ''
        L.append(f"- run {r['run_id']} ({vals}): {r['status']}: {msg}")
    if figures:
        L += ['', '## Figures', ''] + [f'![{Path(f).stem}]({Path(f).name})' for f in figures]
    return '\n'.join(L) + '\n'


def write_markdown(out, meta: dict, s: dict, figures=(), worst: int = 5) -> Path:
    path = Path(out) / 'report.md'
    path.write_text(markdown(meta, s, figures, worst))
    return path
