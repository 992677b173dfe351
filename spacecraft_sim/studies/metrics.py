"""Key numbers of one saved study history (``studies.runner``): spans, windows, peaks, increments.

After latching the undamped flexible panels keep ringing and the latches chatter, so
attitude is measured through the 20-24 s mean and oscillation amplitude (half the
peak-to-peak, ``WINDOW``), not a value at one instant. A history that is missing, or that
does not reach the span a number needs (a run stopped by its wall budget or a solver
error), gives NaN, which ``f`` prints as 'n/a'. Increments are against a reference run over
the common span (:func:`relative`); frequencies from the Hann-windowed amplitude spectrum
(:func:`spectrum`).

A :class:`Figure` is a number with its uncertainty: the same function of the histories
evaluated on the runs and on their companions (``catalog.companion``: step halved, Newton
tolerance / 10), u = |run - companion|, raised to a floor where one is known (the bin width
of a spectrum, the spread of the reference ensemble). :func:`claim` judges a margin
(positive when a conclusion holds): it holds or fails only beyond twice its uncertainty.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

WINDOW = (20.0, 24.0)
NAN = float('nan')


def usable(h):
    """A history with at least two samples (not missing, not failed at once)."""
    return h is not None and len(h.get('t', ())) > 1


def span(h) -> float:
    return float(h['t'][-1]) if usable(h) else 0.0


def window(h, ch, w=WINDOW):
    if not usable(h) or span(h) < w[1] - 1e-6:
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
    if not usable(h):
        return NAN
    m = h['t'] <= (t_to if t_to is not None else np.inf)
    return float(np.max(np.abs(np.asarray(h[ch])[m])))


def rel_end(h, ref, ch='yaw'):
    """(time, increment over the reference) at the end of the common span."""
    if not (usable(h) and usable(ref)):
        return NAN, NAN
    t, d = relative(h, ref, ch)
    return float(t[-1]), float(d[-1])


def rel_at(h, ref, T, ch='yaw'):
    """(time, increment over the reference) at the last sample not after T."""
    if not (usable(h) and usable(ref)):
        return NAN, NAN
    t, d = relative(h, ref, ch)
    k = int(np.searchsorted(t, T + 1e-9)) - 1
    return (float(t[k]), float(d[k])) if k >= 0 else (NAN, NAN)


def rel_window_mean(h, ref, ch='yaw', w=WINDOW):
    if not (usable(h) and usable(ref)) or min(span(h), span(ref)) < w[1] - 1e-6:
        return NAN
    t, d = relative(h, ref, ch)
    return float(d[(t >= w[0]) & (t <= w[1])].mean())


def ccl_freq(h, post_latch=False):
    if not usable(h):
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


# ---------------------------------------------------------------------------------------
# Spectra and increments (also drawn by ``figures``)

def spectrum(t, y, t_from=0.0, t_to=None):
    """One-sided amplitude spectrum of y over [t_from, t_to] (mean removed, Hann window,
    amplitude-corrected). Returns (f, amplitude)."""
    t, y = np.asarray(t), np.asarray(y)
    m = (t >= t_from) & (t <= (t[-1] if t_to is None else t_to))
    t, y = t[m], y[m]
    if len(t) < 8:
        return np.zeros(0), np.zeros(0)
    dt = float(np.median(np.diff(t)))
    y = y - y.mean()
    w = np.hanning(len(y))
    amp = 2.0 * np.abs(np.fft.rfft(y * w)) / w.sum()
    return np.fft.rfftfreq(len(y), dt), amp


def dominant_frequency(t, y, t_from=0.0, t_to=None, f_min=0.05):
    f, a = spectrum(t, y, t_from, t_to)
    m = f >= f_min
    if not m.any() or not np.any(a[m] > 0):
        return float('nan')
    return float(f[m][np.argmax(a[m])])


def spectral_centroid(t, y, t_from=0.0, f_min=0.05, f_max=3.0):
    """Amplitude-weighted mean frequency over [f_min, f_max] Hz (less fragile than the
    arg-max when two modes have similar peaks)."""
    fr, a = spectrum(t, y, t_from)
    m = (fr >= f_min) & (fr <= f_max)
    return float((fr[m] * a[m]).sum() / a[m].sum()) if m.any() and a[m].sum() > 0 else float('nan')


def post_latch_start(h):
    """The later latch time, or None (no history, or a joint never latched)."""
    if h is None:
        return None
    lt = np.asarray(h.get('latch_times', [np.nan]))
    return float(np.max(lt)) if len(lt) and not np.any(np.isnan(lt)) else None


def relative(h, ref, channel):
    """(t, h - ref) on the common span (the studies share one sampling grid)."""
    n = min(len(h['t']), len(ref['t']))
    return h['t'][:n], np.asarray(h[channel])[:n] - np.asarray(ref[channel])[:n]


# ---------------------------------------------------------------------------------------
# Figures with uncertainties, and claims judged on them

@dataclass(frozen=True)
class Figure:
    value: float          # from the runs
    u: float              # uncertainty (NaN: no companion, so none known)
    alt: float = NAN      # from the companions

    def text(self, fmt='{:.3g}', unit='') -> str:
        u = '' if math.isnan(self.u) else f' +- {self.u:.2g}'
        return f(self.value, fmt) + u + (f' {unit}' if unit else '')


def measure(fn, hs, alt=None, floor: float = 0.0) -> Figure:
    """``fn(histories)`` on the runs and on their companions (``alt``, keyed like ``hs``);
    u = max(|difference|, floor)."""
    v = fn(hs)
    a = fn(alt) if alt is not None else NAN
    u = abs(v - a) if not (math.isnan(v) or math.isnan(a)) else NAN
    return Figure(v, max(u, floor) if not math.isnan(u) else NAN, a)


HOLDS, FAILS, UNRESOLVED = 'holds', 'fails', 'not resolved'


def claim(margin: Figure) -> str:
    """HOLDS if the margin exceeds twice its uncertainty, FAILS if it is below minus
    twice it, else UNRESOLVED (also when the margin or its uncertainty is unknown)."""
    v, u = margin.value, margin.u
    if math.isnan(v) or math.isnan(u):
        return UNRESOLVED
    return HOLDS if v > 2 * u else FAILS if v < -2 * u else UNRESOLVED


def claim_text(name: str, margin: Figure, fmt='{:.2e}', unit='') -> str:
    """'name: holds (margin m +- u unit)'."""
    return f'{name}: {claim(margin)} (margin {margin.text(fmt, unit)})'


def combine(results) -> str:
    """One verdict from the claims' results: 'reproduced' if every claim holds, 'not
    resolved' if none is decided, 'partly reproduced' if some hold and some fail, 'not
    reproduced' if some fail and none holds, 'reproduced where resolved' if some hold and
    none fails; with the counts when the claims are not unanimous."""
    results = list(results)
    h, x, n = (results.count(r) for r in (HOLDS, FAILS, UNRESOLVED))
    if not results or n == len(results):
        return 'not resolved'
    if h == len(results):
        return 'reproduced'
    if x == len(results):
        return 'not reproduced'
    v = 'partly reproduced' if h and x else 'not reproduced' if x else 'reproduced where resolved'
    return f'{v} ({h} of {len(results)} claims hold, {x} fail, {n} not resolved)'
