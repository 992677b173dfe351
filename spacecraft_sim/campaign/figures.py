"""Matplotlib (Agg) PNG figures of a campaign report, from its table and ``report.summary``:

* ``hist_<metric>.png`` on one page, ``histograms.png``: the distribution of every metric
  over the ok runs;
* ``scatter_<metric>.png``: the metric against each dispersed parameter (categorical
  parameters by level, with a little jitter);
* ``sensitivity.png``: |Spearman rho| of every metric on every numeric parameter.
"""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from spacecraft_sim.campaign.report import metric_names, numeric, parameters  # noqa: E402

DPI = 100


def _grid(n: int) -> tuple[int, int]:
    cols = min(n, 4)
    return max(1, math.ceil(n / cols)), max(cols, 1)


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def _finite(y):
    y = np.asarray(y, dtype=float)
    return y[np.isfinite(y)]


def histograms(ok, metrics, out: Path) -> Path:
    rows, cols = _grid(len(metrics))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.5 * rows), squeeze=False)
    for ax, m in zip(axes.flat, metrics):
        y = _finite([r[m] for r in ok])
        if y.size:
            ax.hist(y, bins=max(5, min(40, int(np.sqrt(y.size)) + 1)))
        ax.set_title(m, fontsize=9)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(metrics):]:
        ax.axis('off')
    return _save(fig, out / 'histograms.png')


def scatter(ok, metric, params, out: Path) -> Path:
    rows, cols = _grid(len(params))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), squeeze=False)
    y = np.asarray([r[metric] for r in ok], dtype=float)
    rng = np.random.default_rng(0)
    for ax, (label, col) in zip(axes.flat, params):
        vals = [r[col] for r in ok]
        x = numeric(vals)
        if x is None:
            levels = sorted(set(map(str, vals)))
            x = np.asarray([levels.index(str(v)) for v in vals], dtype=float)
            x = x + rng.uniform(-0.15, 0.15, x.size)
            ax.set_xticks(range(len(levels)), levels, fontsize=7, rotation=20)
        ax.plot(x, y, '.', ms=4)
        ax.set_xlabel(label, fontsize=8)
        ax.set_ylabel(metric, fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(params):]:
        ax.axis('off')
    return _save(fig, out / f'scatter_{metric}.png')


def sensitivity(s: dict, params, metrics, out: Path) -> Path | None:
    labels = [lbl for lbl, _ in params if any(lbl in s['rho'][m] for m in metrics)]
    if not labels:
        return None
    a = np.array([[abs(s['rho'][m].get(lbl, float('nan'))) for lbl in labels] for m in metrics])
    fig, ax = plt.subplots(figsize=(1.2 + 1.1 * len(labels), 0.9 + 0.32 * len(metrics)))
    im = ax.imshow(np.nan_to_num(a, nan=0.0), vmin=0, vmax=1, cmap='viridis', aspect='auto')
    ax.set_xticks(range(len(labels)), labels, fontsize=8, rotation=20)
    ax.set_yticks(range(len(metrics)), metrics, fontsize=8)
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if math.isfinite(a[i, j]):
                ax.text(j, i, f'{a[i, j]:.2f}', ha='center', va='center', fontsize=7,
                        color='w' if a[i, j] < 0.6 else 'k')
    fig.colorbar(im, ax=ax, label='|Spearman rho|')
    ax.set_title('sensitivity ranking', fontsize=9)
    return _save(fig, out / 'sensitivity.png')


def draw(rows, meta: dict, s: dict, out) -> list[Path]:
    """Every figure of the report in ``out``; returns their paths."""
    out = Path(out)
    ok = [r for r in rows if r['status'] == 'ok']
    metrics = [m for m in metric_names(meta) if s['stats'][m]['n']]
    params = parameters(meta)
    if not ok or not metrics:
        return []
    paths = [histograms(ok, metrics, out)]
    if params:
        paths += [scatter(ok, m, params, out) for m in metrics]
        p = sensitivity(s, params, metrics, out)
        if p is not None:
            paths.append(p)
    return paths
