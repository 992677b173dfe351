"""Key numbers of one saved study history (``studies``): spans, windows, peaks, increments.

After latching the undamped flexible panels keep ringing and the latches chatter, so
attitude is measured through the 20-24 s mean and oscillation amplitude (half the
peak-to-peak, ``WINDOW``), not a value at one instant. A history that is missing, or that
does not reach the span a number needs (a run stopped by its wall budget or a solver
error), gives NaN, which ``f`` prints as 'n/a'. Increments are against a reference run over
the common span (``figures.relative``).
"""
from __future__ import annotations

import math

import numpy as np

from spacecraft_sim.studies.figures import dominant_frequency, relative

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

