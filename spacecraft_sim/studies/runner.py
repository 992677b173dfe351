"""The paper's comparison studies (shared/model-spec.md, "Scenarios"), as data, and their runner.

A *study* is a named set of *runs*; a run is a scenario file plus configuration overrides.
Runs are identified by a key, so a run shared by several studies (e.g. ``flexible_clearance``
is the 0.2 mm case of the clearance-size study, the steel-brass case of the material study
and the "off" case of the control study) is simulated once. Every run is sampled every
``SAMPLE`` s into a time history (a dict of arrays, see :data:`CHANNELS`), saved as
``<out>/data/<key>.npz`` so the figures and ``results.md`` can be redrawn without rerunning.

:func:`run_studies` runs the runs of the requested studies in a process pool (2 workers by
default) and shows one progress bar over all of them. A run whose solver fails keeps the
history up to the failure and carries the error message; the other runs go on.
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

SAMPLE = 0.01          # s, output period of the studies' time histories
DURATION = 24.0        # s, the paper's simulated span
ROOT = Path(__file__).resolve().parents[2]
CHANNELS = ('t', 'x', 'y', 'yaw', 'yaw_rate', 'theta1', 'theta2', 'ccl_torque', 'hub_torque',
            'hub_fx', 'hub_fy', 'control_torque', 'contact1', 'contact2', 'pen1', 'pen2')


@dataclass(frozen=True)
class Run:
    key: str                   # unique id of the simulation (file name of its history)
    config: str                # scenario file, relative to the repository root
    overrides: tuple = ()      # ((key, value), ...) on top of the file

    def label(self) -> str:
        return self.key.replace('_', '-')


def _clr(k: int, c: float, jm: str = 'steel', bm: str = 'brass') -> tuple:
    return ((f'joint_{k}.model', 'clearance'), (f'joint_{k}.clearance', c),
            (f'joint_{k}.journal_material', jm), (f'joint_{k}.bearing_material', bm))


RIGID_IDEAL = Run('rigid_ideal', 'config/rigid_ideal.yaml')
RIGID_CLEARANCE = Run('rigid_clearance', 'config/rigid_clearance.yaml')
FLEX_IDEAL = Run('flexible_ideal', 'config/flexible_ideal.yaml')
FLEX_CLEARANCE = Run('flexible_clearance', 'config/flexible_clearance.yaml')
PD = (('control.mode', 'pd'),)


@dataclass
class Study:
    name: str
    title: str
    figures: str                        # the paper's figures it reproduces
    runs: list                          # [(legend label, Run)]
    reference: Run | None = None        # ideal-joint run for relative yaw increments
    notes: str = ''


STUDIES: dict[str, Study] = {s.name: s for s in (
    Study('attitude', 'Effects on spacecraft attitude (rigid/flexible x ideal/clearance)',
          'Figs. 8-13',
          [('rigid-ideal', RIGID_IDEAL), ('rigid-clearance', RIGID_CLEARANCE),
           ('flexible-ideal', FLEX_IDEAL), ('flexible-clearance', FLEX_CLEARANCE)]),
    Study('clearance_number', 'Effects of clearance number (rigid panels)', 'Figs. 14-15',
          [('0.0-0.2 mm', Run('rigid_clr_0.0-0.2', 'config/rigid_ideal.yaml', _clr(2, 2e-4))),
           ('0.2-0.0 mm', Run('rigid_clr_0.2-0.0', 'config/rigid_ideal.yaml', _clr(1, 2e-4))),
           ('0.2-0.2 mm', RIGID_CLEARANCE)],
          reference=RIGID_IDEAL),
    Study('clearance_size', 'Effects of clearance size (flexible panels, both joints)',
          'Figs. 16-17',
          [('0.05 mm', Run('flexible_clr_0.05mm', 'config/flexible_ideal.yaml',
                           _clr(1, 5e-5) + _clr(2, 5e-5))),
           ('0.2 mm', FLEX_CLEARANCE),
           ('0.5 mm', Run('flexible_clr_0.5mm', 'config/flexible_ideal.yaml',
                          _clr(1, 5e-4) + _clr(2, 5e-4)))],
          reference=FLEX_IDEAL,
          notes='R_b changes, R_j = 10 mm fixed; K follows Eq. 41 and so falls as c grows.'),
    Study('material', 'Effects of local material (flexible panels, 0.2 mm at both joints)',
          'Figs. 18-19',
          [('steel-brass', FLEX_CLEARANCE),
           ('steel-steel', Run('flexible_clr_steel', 'config/flexible_ideal.yaml',
                               _clr(1, 2e-4, 'steel', 'steel') + _clr(2, 2e-4, 'steel', 'steel'))),
           ('aluminium-aluminium', Run('flexible_clr_aluminium', 'config/flexible_ideal.yaml',
                                       _clr(1, 2e-4, 'aluminium', 'aluminium')
                                       + _clr(2, 2e-4, 'aluminium', 'aluminium')))],
          reference=FLEX_IDEAL),
    Study('control', 'PD attitude control on/off (clearance joints)', 'Figs. 20-23',
          [('rigid, no control', RIGID_CLEARANCE),
           ('rigid, PD control', Run('rigid_clearance_pd', 'config/rigid_clearance.yaml', PD)),
           ('flexible, no control', FLEX_CLEARANCE),
           ('flexible, PD control', Run('flexible_clearance_pd', 'config/flexible_clearance.yaml',
                                        PD)),
           ('rigid ideal, no control', RIGID_IDEAL),
           ('rigid ideal, PD control', Run('rigid_ideal_pd', 'config/rigid_ideal.yaml', PD)),
           ('flexible ideal, no control', FLEX_IDEAL),
           ('flexible ideal, PD control', Run('flexible_ideal_pd', 'config/flexible_ideal.yaml', PD))],
          notes='The ideal-joint pairs are an addition to the paper (which uses clearance joints); '
                'they are cheap enough to run the full span.'),
)}


def study_runs(names) -> list:
    """The distinct runs of the named studies (references included), in a stable order."""
    seen: dict[str, Run] = {}
    for n in names:
        s = STUDIES[n]
        for _, r in s.runs + ([('ref', s.reference)] if s.reference else []):
            seen.setdefault(r.key, r)
    return list(seen.values())


def resolve(name: str) -> list:
    """'all' or a study name (or comma-separated names) -> study names; KeyError if unknown."""
    if name == 'all':
        return list(STUDIES)
    names = [n.strip() for n in name.split(',') if n.strip()]
    for n in names:
        if n not in STUDIES:
            raise KeyError(f"unknown study {n!r}; known: all, {', '.join(STUDIES)}")
    return names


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
    from spacecraft_sim.config.loader import load_config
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
        cfg = load_config(ROOT / run.config, dict(run.overrides))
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
                budget_rules=()) -> RunnerResult:
    """Simulate every distinct run of the named studies in a pool of ``workers``.

    Histories go to ``out/data/<key>.npz``. With ``reuse``, a saved history of the same
    duration and without error (complete, or truncated by its wall budget: results.md says
    so) is loaded instead of rerun."""
    import multiprocessing as mp

    from spacecraft_sim.progress import Progress
    out = Path(out)
    runs = study_runs(names)
    # ideal-joint runs first (fast), then rigid before flexible, longer budgets first
    runs.sort(key=lambda r: ('clearance' in repr(r.overrides) or 'clearance' in r.config,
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


def load_saved(names, out: Path) -> dict:
    """Histories saved by an earlier run of the named studies (missing runs are skipped)."""
    hs = {}
    for r in study_runs(names):
        p = Path(out) / 'data' / f'{r.key}.npz'
        if p.exists():
            hs[r.key] = load_history(p)
    return hs


# ---------------------------------------------------------------------------------------
# The ``study`` subcommand

def add_arguments(p) -> None:
    p.add_argument('name', help=f"study name, comma-separated names, or 'all' ({', '.join(STUDIES)})")
    p.add_argument('--out', default='docs/results', help='output directory (figures, results.md, data/)')
    p.add_argument('--duration', type=float, default=DURATION, help='simulated seconds of every run')
    p.add_argument('--workers', type=int, default=2, help='process pool size')
    p.add_argument('--budget', type=float, help='wall-clock seconds per run; a run stops there '
                   '(marked truncated in results.md)')
    p.add_argument('--budget-for', action='append', default=[], metavar='PATTERN=S',
                   help='wall budget for runs whose key matches the fnmatch PATTERN (repeatable)')
    p.add_argument('--reuse', action='store_true',
                   help='load saved histories (complete or budget-truncated, no error) instead of rerunning')
    p.add_argument('--note', default='', help='a paragraph for results.md (how this run was made)')
    p.add_argument('--from-saved', action='store_true',
                   help='do not simulate: redraw figures and results.md from out/data/*.npz')


def cmd_study(args) -> int:
    import sys
    try:
        names = resolve(args.name)
    except KeyError as exc:
        print(f'error: {exc.args[0]}', file=sys.stderr)
        return 2
    rules = []
    for text in args.budget_for:
        pat, _, sec = text.rpartition('=')
        rules.append((pat, float(sec)))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.from_saved:
        hs, wall = load_saved(names, out), 0.0
    else:
        res = run_studies(names, out, args.duration, args.workers, args.reuse,
                          budget=args.budget, budget_rules=rules)
        hs, wall = res.histories, res.wall
    from spacecraft_sim.studies.figures import draw_study                     # imported late: simulate first
    from spacecraft_sim.studies.report import write_report
    figs = {}
    for n in names:
        try:
            figs[n] = draw_study(STUDIES[n], hs, out)
        except Exception as exc:                       # a figure bug must not lose the report
            print(f'warning: figures of {n} failed: {exc!r}', file=sys.stderr)
            figs[n] = []
    path = write_report(names, hs, out, figs, wall=wall, notes=args.note)
    print(f'wrote {path} and {sum(len(v) for v in figs.values())} figures in {out}; '
          f'study wall {wall:.1f} s')
    return 0
