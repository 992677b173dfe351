"""ANCF/Newmark flexible_ideal against the independent floating-frame modal reference.

The reference (``flexible_reference.py``) writes the panels as Euler-Bernoulli beams with
cantilever Ritz modes in frames riding on their root tangents, Lagrange's equations in
(x, y, psi, theta1, theta2, modal amplitudes), scipy DOP853 -- no code in common with the
package. Figures compared (the table and its convergence are in
``docs/validation/flexible_reference.md``):

* the joint angles before the first latch, low-passed (4th-order Butterworth, zero phase,
  ``scipy.signal.filtfilt``) at 5 Hz and at 20 Hz. The deploying chain has a bending mode
  at 20.8 Hz, whose phase drifts with each side's discretisation (the package's own 6 and
  12 elements differ by 4.5e-5 rad at 20 Hz, 2e-5 at 5 Hz), so 20 Hz is the weaker check;
* the latch times;
* after latching (20-24 s), the hub yaw's least-squares sinusoid: frequency, amplitude
  and mean.
"""
import numpy as np
import pytest
from scipy.optimize import least_squares
from scipy.signal import butter, filtfilt

import flexible_reference

SAMPLE = 1e-3
FAST_SPAN, FAST_MODES = 1.0, 6
FULL_MODES = 4          # n = 6 takes > 25 min over 24 s; see the table for what n = 4 misses
RTOL = 1e-9
CUTOFFS = (5.0, 20.0)
BOUND_FAST = (1e-5, 4e-5)     # observed 2.8e-6, 1.4e-5 rad
# Full run against the n = 4 reference (observed gaps in the comments). n = 4 is itself
# ~1 ms (latch times) and ~1e-5-7e-4 rad (angles) from n = 6: the bounds are on the gap to
# this reference, not on the package's error (docs/validation/flexible_reference.md)
BOUND_LATCH = 3e-3            # s; observed 0.95 ms (joint 1), 0.79 ms (joint 2)
BOUND_PRE = (3e-4, 3e-3)      # rad at 5 / 20 Hz; observed 1.06e-4, 9.7e-4
BOUND_POST = (1.5e-3, 1.5e-4, 6e-6)   # Hz, rad, rad; observed 2.4e-4, 4.8e-5, 1.9e-6
WINDOW = (20.0, 24.0)


def lowpass(x, fc=20.0, fs=1.0 / SAMPLE):
    b, a = butter(4, fc / (0.5 * fs))
    return filtfilt(b, a, x)


def fit_sinusoid(t, y):
    """(frequency [Hz], amplitude, mean) of the least-squares fit
    y ~ c + A cos(2 pi f t) + B sin(2 pi f t), f started at the peak of a zero-padded FFT."""
    t = np.asarray(t) - t[0]
    yy = y - y.mean()
    n = 1 << 18
    spec = np.abs(np.fft.rfft(yy * np.hanning(len(yy)), n))
    f0 = np.fft.rfftfreq(n, t[1] - t[0])[np.argmax(spec[1:]) + 1]

    def linear(f):
        basis = np.stack([np.ones_like(t), np.cos(2 * np.pi * f * t), np.sin(2 * np.pi * f * t)], 1)
        coef = np.linalg.lstsq(basis, y, rcond=None)[0]
        return coef, basis @ coef - y

    f = least_squares(lambda p: linear(p[0])[1], [f0], x_scale=[0.01]).x[0]
    c = linear(f)[0]
    return float(f), float(np.hypot(c[1], c[2])), float(c[0])


def window_fit(r):
    late = r['t'] >= WINDOW[0] - 1e-9
    return fit_sinusoid(r['t'][late], r['yaw'][late])


def package_run(duration, dt=2e-4):
    from spacecraft_sim.config import load_config
    from spacecraft_sim.simulation import Simulation
    sim = Simulation(load_config('config/flexible_ideal.yaml', {'dt': dt}))
    t = np.round(np.arange(0.0, duration + 1e-9, SAMPLE), 9)
    rows = []
    for ti in t:
        sim.advance(ti)
        theta, yaw = sim.attitude()
        rows.append([theta[0], theta[1], yaw])
    a = np.array(rows)
    return {'t': t, 'theta1': a[:, 0], 'theta2': a[:, 1], 'yaw': a[:, 2],
            'latch_times': sim.latch_times.copy()}


def pre_latch_gap(ours, ref, t_end, fc):
    """Max over joints and [0, t_end) of the |theta difference| low-passed at fc (the
    filter is linear: the difference is filtered)."""
    pre = ours['t'] < t_end
    return max(float(np.abs(lowpass(ours[k][pre] - ref[k][pre], fc)).max())
               for k in ('theta1', 'theta2'))


def reference_run(duration, t_eval, modes):
    return flexible_reference.simulate(duration, modes, t_eval=t_eval, rtol=RTOL,
                                       atol=RTOL * 1e-2)


@pytest.mark.slow      # 18 s: the n = 6 reference
def test_first_second_of_deployment_agrees():
    ours = package_run(FAST_SPAN)
    ref = reference_run(FAST_SPAN, ours['t'], FAST_MODES)
    for fc, bound in zip(CUTOFFS, BOUND_FAST):
        gap = pre_latch_gap(ours, ref, FAST_SPAN + 1.0, fc)
        print(f'0-{FAST_SPAN} s, theta gap low-passed at {fc:g} Hz: {gap:.2e} rad')
        assert gap < bound


@pytest.fixture(scope='module')
def full_pair():
    ours = package_run(WINDOW[1])
    return ours, reference_run(WINDOW[1], ours['t'], FULL_MODES)


@pytest.mark.slow
@pytest.mark.timeout(3600)       # the n = 4 reference over 24 s: ~10 min under load
def test_latch_times_agree(full_pair):
    ours, ref = full_pair
    diff = np.abs(np.array(ours['latch_times']) - np.array(ref['latch_times']))
    print(f'latch times ours {ours["latch_times"]}, reference {ref["latch_times"]}')
    assert np.all(diff < BOUND_LATCH)


@pytest.mark.slow
@pytest.mark.timeout(3600)       # the n = 4 reference over 24 s: ~10 min under load
def test_pre_latch_angles_agree(full_pair):
    ours, ref = full_pair
    for fc, bound in zip(CUTOFFS, BOUND_PRE):
        gap = pre_latch_gap(ours, ref, min(ref['latch_times']), fc)
        print(f'theta gap before the first latch, low-passed at {fc:g} Hz: {gap:.2e} rad')
        assert gap < bound


@pytest.mark.slow
@pytest.mark.timeout(3600)       # the n = 4 reference over 24 s: ~10 min under load
def test_post_latch_yaw_oscillation_agrees(full_pair):
    ours, ref = full_pair
    got, want = window_fit(ours), window_fit(ref)
    print(f'yaw 20-24 s (frequency, amplitude, mean): ours {got}, reference {want}')
    for name, a, b, bound in zip(('frequency', 'amplitude', 'mean'), got, want, BOUND_POST):
        assert abs(a - b) < bound, (name, a, b)
