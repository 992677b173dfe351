"""Running the studies' runs: one run in a worker process (:func:`simulate_run`), a pool over
the distinct runs of the requested studies (:func:`run_studies`, 2 workers by default, one
progress bar over all of them), and the saved histories ``<out>/data/<key>.npz`` from which
the figures and ``results.md`` can be redrawn without rerunning.

A run whose solver fails keeps the history up to the failure and carries the error message;
the other runs go on.
"""
from __future__ import annotations

import math
import os
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from spacecraft_sim.studies.catalog import CHANNELS, DURATION, SAMPLE, Run, is_companion, study_runs

# ---------------------------------------------------------------------------------------
# One run (in a worker process)

_PROGRESS = None     # multiprocessing.Array of simulated seconds per run (worker side)


def _init_worker(shared):
    global _PROGRESS
    _PROGRESS = shared


class _BudgetExceeded(Exception):
    pass


def _on_alarm(signum, frame):
    raise _BudgetExceeded()


def history_row(o) -> list:
    f = np.linalg.norm(o.contact_force, axis=1)
    at = (lambda a, k: float(a[k]) if k < len(a) else 0.0)
    return [o.t, o.x, o.y, o.yaw, o.yaw_rate, at(o.theta, 0), at(o.theta, 1), o.ccl_torque,
            o.hub_torque, float(o.hub_force[0]), float(o.hub_force[1]), o.control_torque,
            at(f, 0), at(f, 1), at(o.penetration, 0), at(o.penetration, 1)]


def simulate_run(run: Run, duration: float, slot: int | None = None,
                 sample: float = SAMPLE, budget: float | None = None) -> dict:
    """Simulate one run; returns its history (arrays) plus latch times, peak contact
    force (every step, not just the samples), wall time and an error message or ''.

    ``budget`` (wall seconds): stop early when exceeded; the history then ends at the
    time reached and ``truncated`` is True (an honest partial run, not an error)."""
    from spacecraft_sim.config import load_config
    from spacecraft_sim.studies.catalog import scenario_path
    from spacecraft_sim.simulation import Simulation, SolverError
    t0 = time.perf_counter()
    rows, error = [], ''
    latch = np.full(2, np.nan)
    peak = np.zeros(2)
    steps, truncated = 0, False
    import signal
    # the budget is enforced by a timer signal, so that even a single 0.01 s sample that
    # takes very long (steps collapsing through impacts) cannot overrun it; the samples
    # taken so far are kept, the interrupted one is dropped
    timer = budget is not None and hasattr(signal, 'setitimer')
    sim = None
    if timer:
        old_handler = signal.signal(signal.SIGALRM, _on_alarm)
        signal.setitimer(signal.ITIMER_REAL, max(budget, 1e-3))
    try:
        cfg = load_config(scenario_path(run.config), run.settings())
        sim = Simulation(cfg)
        rows.append(history_row(sim.outputs()))
        n = int(math.floor(duration / sample + 1e-9))
        for i in range(1, n + 1):
            sim.advance(min(i * sample, duration))
            rows.append(history_row(sim.outputs()))
            if _PROGRESS is not None and slot is not None:
                _PROGRESS[slot] = sim.t
        steps = sim.stats()['steps']
    except _BudgetExceeded:
        truncated = True
    except SolverError as exc:
        error = f'SolverError at t = {exc.t:.4f} s: {exc}'
    except Exception as exc:                                   # report, never stop the rest
        error = f'{type(exc).__name__}: {exc}\n' + traceback.format_exc(limit=3)
    finally:
        if timer:
            signal.setitimer(signal.ITIMER_REAL, 0.0)
            signal.signal(signal.SIGALRM, old_handler)
    if sim is not None:
        latch, peak = sim.latch_times.copy(), sim.peak_contact_force.copy()
        steps = sim.stats()['steps']
        if truncated and rows:      # latches/peaks of the dropped partial sample: keep to the rows
            latch = np.where(latch <= rows[-1][0], latch, np.nan)
    a = np.array(rows, dtype=float).reshape(-1, len(CHANNELS))
    h = {c: a[:, i] for i, c in enumerate(CHANNELS)}
    h.update(latch_times=np.resize(latch, 2), peak_contact=np.resize(peak, 2),
             wall=time.perf_counter() - t0, error=error, duration=duration, steps=steps,
             key=run.key, truncated=truncated)
    return h


def save_history(h: dict, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **{k: np.asarray(v) for k, v in h.items()})


def load_history(path: Path) -> dict:
    with np.load(path, allow_pickle=False) as z:
        h = {k: z[k] for k in z.files}
    for k in ('wall', 'duration'):
        h[k] = float(h[k])
    h['steps'] = int(h['steps'])
    h['truncated'] = bool(h.get('truncated', False))
    h['error'], h['key'] = str(h['error']), str(h['key'])
    return h


# ---------------------------------------------------------------------------------------
# The runner

@dataclass
class RunnerResult:
    histories: dict = field(default_factory=dict)       # key -> history
    wall: float = 0.0


def budget_for(key: str, budget: float | None, rules=()) -> float | None:
    """Wall budget of a run: the first (fnmatch pattern, seconds) rule matching its key,
    else ``budget`` (None = unlimited)."""
    import fnmatch
    for pat, sec in rules:
        if fnmatch.fnmatch(key, pat):
            return sec
    return budget


def run_studies(names, out: Path, duration: float = DURATION, workers: int = 2,
                reuse: bool = False, progress=True, stream=None, budget: float | None = None,
                budget_rules=(), companions: bool = True) -> RunnerResult:
    """Simulate every distinct run of the named studies (with ``companions``, each run's
    companion too: ``catalog.companion``) in a pool of ``workers``.

    Histories go to ``out/data/<key>.npz``. With ``reuse``, a saved history of the same
    duration and without error (complete, or truncated by its wall budget: results.md says
    so) is loaded instead of rerun."""
    import multiprocessing as mp

    from spacecraft_sim.progress import Progress
    out = Path(out)
    runs = study_runs(names, companions)
    # the runs before their companions; ideal-joint runs first (fast), then rigid before
    # flexible, longer budgets first
    runs.sort(key=lambda r: (is_companion(r.key),
                             'clearance' in repr(r.overrides) or 'clearance' in r.config,
                             'flexible' in r.config,
                             -(budget_for(r.key, budget, budget_rules) or math.inf)))
    res = RunnerResult()
    t0 = time.perf_counter()
    todo = []
    for r in runs:
        p = out / 'data' / f'{r.key}.npz'
        if reuse and p.exists():
            h = load_history(p)
            if not h['error'] and abs(h['duration'] - duration) < 1e-9:
                res.histories[r.key] = h
                continue
        todo.append(r)
    if todo:
        ctx = mp.get_context('spawn' if os.name == 'nt' else 'fork')
        shared = ctx.Array('d', len(todo), lock=False)
        bar = Progress(f'study ({len(todo)} runs)', duration * len(todo), stream=stream) \
            if progress else None
        with ProcessPoolExecutor(max_workers=max(1, min(workers, len(todo))), mp_context=ctx,
                                 initializer=_init_worker, initargs=(shared,)) as pool:
            futs = {pool.submit(simulate_run, r, duration, i, SAMPLE,
                                 budget_for(r.key, budget, budget_rules)): r for i, r in enumerate(todo)}
            pending = set(futs)
            while pending:
                done, pending = wait(pending, timeout=2.0, return_when=FIRST_COMPLETED)
                for f in done:
                    r = futs[f]
                    try:
                        h = f.result()
                    except Exception as exc:   # worker died: record it, keep going
                        h = {c: np.zeros(0) for c in CHANNELS}
                        h.update(latch_times=np.full(2, np.nan), peak_contact=np.zeros(2),
                                 wall=0.0, error=f'worker failed: {exc!r}', duration=duration,
                                 steps=0, key=r.key, truncated=False)
                    shared[todo.index(r)] = duration
                    save_history(h, out / 'data' / f'{r.key}.npz')
                    res.histories[r.key] = h
                    if stream is not None or progress:
                        import sys
                        s = stream or sys.stderr
                        s.write(f"\n  {r.key}: {'ERROR ' + h['error'].splitlines()[0] if h['error'] else ('truncated at t = %.2f s' % h['t'][-1] if h['truncated'] else 'done')}"
                                f" in {h['wall']:.1f} s wall\n")
                if bar:
                    bar(float(sum(shared)))
    res.wall = time.perf_counter() - t0
    return res


def load_saved(names, out: Path, companions: bool = True) -> dict:
    """Histories saved by an earlier run of the named studies (missing runs are skipped)."""
    hs = {}
    for r in study_runs(names, companions):
        p = Path(out) / 'data' / f'{r.key}.npz'
        if p.exists():
            hs[r.key] = load_history(p)
    return hs
