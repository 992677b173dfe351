"""Capture numerical results of the current (pre-refactor) code for later comparison.

Run from the repository root (the worktree at the commit to capture):

    cd <repo> && python capture_pre_change.py --out pre_change_values.json

Uses only the public API expected to survive the refactor: load_config, Simulation,
sim.advance, sim.solver.q, sim.latch_times, sim.attitude(), sim.t, sim.stats().
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time

REPO_ROOT = os.path.abspath(os.getcwd())
sys.path.insert(0, REPO_ROOT)

import numba  # noqa: E402
import numpy as np  # noqa: E402

import spacecraft_sim  # noqa: E402
from spacecraft_sim.config import load_config  # noqa: E402
from spacecraft_sim.simulation import Simulation  # noqa: E402

SCENARIOS = ('rigid_ideal', 'flexible_ideal', 'rigid_clearance', 'flexible_clearance')
SAMPLE = 0.01            # s; sample i is sim.advance(i * SAMPLE)
N_SAMPLES = 2400         # 24 s
MEAN_FIRST = 2000        # mean yaw over samples i = 2000..2400 (t = 20.00..24.00 s, 401 samples)
IDEAL_Q_SAMPLES = (100,)             # q at t = 1.0 s
CLEARANCE_Q_SAMPLES = (1, 2, 3, 4, 5)  # q at t = 0.01 .. 0.05 s

RECIPE = (
    "Each case: cfg = load_config('config/<scenario>.yaml', overrides) with the shipped files "
    "(default backend numba, their own solver settings); overrides = {} for '<scenario>' and "
    "{'control.mode': 'pd'} for '<scenario>_pd'. One Simulation(cfg) per case, advanced with "
    "sim.advance(i * 0.01) for i = 1..2400 (t = 24 s; i * 0.01 computed as a Python float "
    "product). q_samples: sim.solver.q.tolist() right after sim.advance(i * 0.01), keyed by "
    "the repr of i * 0.01: i = 100 (t = 1.0 s) for ideal scenarios, i = 1..5 "
    "(t = 0.01..0.05 s) for clearance scenarios. At the end (i = 2400): latch_times = "
    "sim.latch_times.tolist() (NaN -> null), theta_24 = sim.attitude()[0].tolist(), q_24 = "
    "sim.solver.q.tolist(), stats = sim.stats(), t_end = sim.t. mean_yaw_20_24 = "
    "float(np.mean(yaws)) over yaw = sim.attitude()[1] taken after each sim.advance(i * 0.01) "
    "for i = 2000..2400 inclusive (401 samples, t = 20.00..24.00 s). wall = perf_counter time "
    "of the whole 24 s loop (the first numba case includes compilation/cache load).")


def case_list():
    out = []
    for sc in SCENARIOS:
        out.append((sc, sc, {}))
        out.append((sc + '_pd', sc, {'control.mode': 'pd'}))
    return out


def _nan_to_none(xs):
    return [None if (isinstance(x, float) and math.isnan(x)) else x for x in xs]


def run_case(scenario: str, overrides: dict) -> dict:
    cfg = load_config(os.path.join(REPO_ROOT, 'config', f'{scenario}.yaml'), dict(overrides))
    q_at = IDEAL_Q_SAMPLES if 'ideal' in scenario else CLEARANCE_Q_SAMPLES
    t0 = time.perf_counter()
    sim = Simulation(cfg)
    q_samples = {}
    yaws = []
    for i in range(1, N_SAMPLES + 1):
        t = i * SAMPLE
        sim.advance(t)
        if i in q_at:
            q_samples[repr(t)] = np.asarray(sim.solver.q, dtype=float).tolist()
        if i >= MEAN_FIRST:
            yaws.append(float(sim.attitude()[1]))
    wall = time.perf_counter() - t0
    theta, yaw = sim.attitude()
    assert len(yaws) == N_SAMPLES - MEAN_FIRST + 1
    stats = {k: (float(v) if isinstance(v, (float, np.floating)) else int(v))
             for k, v in sim.stats().items()}
    return {
        'scenario': scenario,
        'overrides': dict(overrides),
        'q_samples': q_samples,
        'latch_times': _nan_to_none([float(x) for x in np.asarray(sim.latch_times)]),
        'mean_yaw_20_24': float(np.mean(np.array(yaws))),
        'n_mean_samples': len(yaws),
        'yaw_24': float(yaw),
        'theta_24': np.asarray(theta, dtype=float).tolist(),
        'q_24': np.asarray(sim.solver.q, dtype=float).tolist(),
        't_end': float(sim.t),
        'stats': stats,
        'wall': wall,
    }


def _strip_wall(r: dict) -> dict:
    r = dict(r)
    r.pop('wall')
    r['stats'] = {k: v for k, v in r['stats'].items() if 'wall' not in k}
    return r


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument('--out', required=True)
    args = ap.parse_args(argv)
    pkg = os.path.abspath(spacecraft_sim.__file__)
    if not pkg.startswith(REPO_ROOT + os.sep):
        sys.exit(f'spacecraft_sim imported from {pkg}, not from {REPO_ROOT}')
    print(f'spacecraft_sim from {pkg}', flush=True)
    commit = subprocess.check_output(['git', 'rev-parse', 'HEAD'], cwd=REPO_ROOT,
                                     text=True).strip()
    cases = {}
    for name, scenario, overrides in case_list():
        r = run_case(scenario, overrides)
        cases[name] = r
        print(f'{name:24s} wall {r["wall"]:7.2f} s  latch {r["latch_times"]}  '
              f'mean yaw {r["mean_yaw_20_24"]!r}  steps {r["stats"].get("steps")}', flush=True)
    # repeatability: rigid_ideal once more in the same process, compared bit for bit
    r2 = run_case('rigid_ideal', {})
    same = json.dumps(_strip_wall(r2)) == json.dumps(_strip_wall(cases['rigid_ideal']))
    print(f'rigid_ideal repeat: wall {r2["wall"]:.2f} s, bit-identical: {same}', flush=True)
    doc = {
        'commit': commit,
        'numba': numba.__version__,
        'numpy': np.__version__,
        'python': sys.version.split()[0],
        'recipe': RECIPE,
        'repeatability': {'case': 'rigid_ideal', 'second_run_wall': r2['wall'],
                          'bit_identical': same},
        'cases': cases,
    }
    with open(args.out, 'w') as f:
        json.dump(doc, f, indent=1, allow_nan=False)
    # round-trip check
    with open(args.out) as f:
        back = json.load(f)
    assert back['cases'] == json.loads(json.dumps(cases)), 'JSON round-trip mismatch'
    print(f'wrote {args.out}', flush=True)
    return 0 if same else 1


if __name__ == '__main__':
    sys.exit(main())
