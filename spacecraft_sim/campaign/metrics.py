"""One campaign run and its row of metrics.

A run is simulated by the studies' runner (:func:`spacecraft_sim.studies.runner.simulate_run`:
the same step loop, the same 0.01 s sampling grid, so a campaign run and a study run of one
configuration are the same computation) and measured with the studies' functions
(:mod:`spacecraft_sim.studies.metrics`). The metric groups and their columns:

* ``latch``: ``latch_t1``, ``latch_t2`` (s; interpolated at the step of engagement; NaN if
  the latch never engaged);
* ``yaw``: ``peak_abs_yaw`` (rad, over the samples), ``mean_yaw`` (rad, mean of the samples
  in the window ``yaw_from`` .. span: 20-24 s for a 24 s run as in the studies; for any
  other span the last 4 s, or the whole span if shorter);
* ``contact``: ``peak_contact_j1/j2`` (N, largest normal force of any step),
  ``impulse_j1/j2`` (N s, trapezoidal integral of the sampled contact force magnitude: the
  sustained contact load; impacts shorter than a sample show in the peak, not here);
* ``penetration``: ``max_pen_j1/j2`` (m, largest sampled penetration);
* ``cost``: ``steps``, ``wall`` (s), ``span`` (simulated seconds reached).

The status of a row is ``ok``, ``solver_failure`` (with the SolverError message), ``timeout``
(the run passed the spec's wall ``timeout``; its metrics are those of the span reached) or
``error`` (any other exception, with its message). A run never raises.
"""
from __future__ import annotations

import ctypes
import os
import socket
import threading

import numpy as np

NAN = float('nan')
YAW_WINDOW = 4.0       # s, length of the mean-yaw window
COLUMNS = {
    'latch': ('latch_t1', 'latch_t2'),
    'yaw': ('peak_abs_yaw', 'mean_yaw', 'yaw_from'),
    'contact': ('peak_contact_j1', 'peak_contact_j2', 'impulse_j1', 'impulse_j2'),
    'penetration': ('max_pen_j1', 'max_pen_j2'),
    'cost': ('steps', 'wall', 'span'),
}
INT_COLUMNS = ('steps',)


class RunTimeout(Exception):
    """Raised inside a run that passed its wall budget (between two samples)."""


def columns(groups) -> list[str]:
    return [c for g in groups for c in COLUMNS[g]]


def yaw_window(duration: float) -> tuple[float, float]:
    """The mean-yaw window of a span: the studies' 20-24 s for 24 s, else the last 4 s."""
    from spacecraft_sim.studies.metrics import WINDOW
    if abs(duration - WINDOW[1]) < 1e-9:
        return WINDOW
    return (max(0.0, duration - YAW_WINDOW), duration)


def measure(h: dict, duration: float) -> dict:
    """Every metric column of a run's history (``simulate_run``'s dict)."""
    from spacecraft_sim.studies.metrics import peak_abs, span, usable, win_mean
    w = yaw_window(duration)
    lt = np.resize(np.asarray(h['latch_times'], dtype=float), 2)
    pk = np.resize(np.asarray(h['peak_contact'], dtype=float), 2)
    ok = usable(h)
    m = {'latch_t1': float(lt[0]), 'latch_t2': float(lt[1]),
         'peak_abs_yaw': peak_abs(h) if ok else NAN,
         'mean_yaw': win_mean(h, 'yaw', w), 'yaw_from': w[0],
         'peak_contact_j1': float(pk[0]), 'peak_contact_j2': float(pk[1]),
         'steps': int(h['steps']), 'wall': float(h['wall']), 'span': span(h)}
    for j in (1, 2):
        f, p = np.asarray(h[f'contact{j}']), np.asarray(h[f'pen{j}'])
        m[f'impulse_j{j}'] = float(np.trapezoid(f, h['t'])) if ok else NAN
        m[f'max_pen_j{j}'] = float(max(p.max(), 0.0)) if len(p) else NAN
    return m


class _Deadline:
    """Raises RunTimeout in the calling thread once ``seconds`` of wall time have passed
    (asynchronously, at the next Python bytecode: between two samples of the run). Works
    in any thread, unlike a timer signal, so also in a Dask worker's task thread."""

    def __init__(self, seconds: float | None):
        self.seconds, self.lock, self.done = seconds, threading.Lock(), False
        self.tid = threading.get_ident()
        self.timer = None

    def _fire(self):
        with self.lock:
            if not self.done:
                ctypes.pythonapi.PyThreadState_SetAsyncExc(ctypes.c_ulong(self.tid),
                                                           ctypes.py_object(RunTimeout))

    def __enter__(self):
        if self.seconds is not None:
            self.timer = threading.Timer(self.seconds, self._fire)
            self.timer.daemon = True
            self.timer.start()
        return self

    def __exit__(self, *exc):
        with self.lock:
            self.done = True
            if self.timer is not None:
                self.timer.cancel()
                # clear an exception set but not yet raised
                ctypes.pythonapi.PyThreadState_SetAsyncExc(ctypes.c_ulong(self.tid), None)
        return False


def run_task(task: dict) -> dict:
    """Simulate one run (``task``: run_id, hash, base, overrides, duration, timeout,
    metrics, values) and return its row (the dispersed values are added by the table)."""
    from spacecraft_sim.studies.catalog import Run
    from spacecraft_sim.studies.runner import simulate_run
    run = Run(task['hash'][:16], task['base'], tuple(task['overrides'].items()))
    status, message = 'ok', ''
    try:
        with _Deadline(task.get('timeout')):
            h = simulate_run(run, task['duration'])
    except RunTimeout:          # raised outside simulate_run's own handler
        h = None
    if h is None or h['error'].startswith(RunTimeout.__name__):
        status, message = 'timeout', f"wall time above timeout = {task.get('timeout')} s"
    elif h['error']:
        status = 'solver_failure' if h['error'].startswith('SolverError') else 'error'
        message = h['error']
    m = measure(h, task['duration']) if h is not None else {
        c: (0 if c in INT_COLUMNS else NAN) for g in COLUMNS for c in COLUMNS[g]}
    row = {'run_id': task['run_id'], 'hash': task['hash'], 'status': status,
           'message': message, 'worker': f'{socket.gethostname()}:{os.getpid()}'}
    row.update({c: m[c] for c in columns(task['metrics'])})
    return row
