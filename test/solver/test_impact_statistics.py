"""The step loop's per-step impact statistics (solver/compiled/statistics.py) against the
same figures computed here from the state after every step.

Fixed steps and one advance per step make every accepted state visible: the test re-derives
impacts (episodes of penetration > 0), contact time, int F_n dt, int F_n^2 dt, the
impulse of every impact (trapezoidal over the steps) and the peak; and, for the latch stops,
the first stop contact (|theta - theta_L| > gap after engagement) with the stop torque of
the independent oracle (test/reference/oracle_model.py: ADAMS STEP and BISTOP of
shared/model-spec.md, Eq. 5) from the numpy model's joint angles and rates.
"""
import math

import numpy as np
import pytest
from oracle_model import latch_torque as stop_torque     # the spec's law, written anew

from spacecraft_sim.config import load_config
from spacecraft_sim.simulation import Simulation

LATCH_SOON = {'joint_1.latch_angle': 0.05, 'joint_k.latch_angle': 0.08,
              'joint_1.spring_stiffness': 40.0, 'joint_k.spring_stiffness': 7.5}
DT, T_END = 1e-4, 0.3


@pytest.fixture(scope='module')
def run():
    cfg = load_config('config/rigid_clearance.yaml',
                      {**LATCH_SOON, 'dt': DT, 'solver.step_control': 'fixed'})
    sim = Simulation(cfg)
    rows, drained = [], [[], []]
    for i in range(1, int(round(T_END / DT)) + 1):
        sim.advance(i * DT)
        o = sim.outputs()
        rows.append((sim.t, [c.normal_force for c in sim.model.contacts],
                     [c.penetration for c in sim.model.contacts], o.theta.copy(),
                     o.theta_rate.copy(), o.latched.copy()))
        for j, d in enumerate(sim.solver.drain_impacts()):
            drained[j].append(d)
    return sim, rows, [np.concatenate(d) for d in drained]


def test_contact_statistics_match_the_steps(run):
    sim, rows, drained = run
    tot = sim.solver.impact_totals()
    assert [c.joint for c in sim.model.contacts] == [1, 2]
    for j in range(2):
        F = np.array([0.0] + [r[1][j] for r in rows])
        on = np.array([False] + [r[2][j] > 0 for r in rows])
        onf = on.astype(float)
        t = np.array([0.0] + [r[0] for r in rows])
        h = np.diff(t)
        starts = np.flatnonzero(on[1:] & ~on[:-1]) + 1
        ends = np.flatnonzero(~on[1:] & on[:-1]) + 1
        assert len(starts) >= 5, 'too few impacts to test anything'
        assert tot['impacts'][j] == len(starts)
        assert tot['contact_time'][j] == pytest.approx(np.sum(h * 0.5 * (onf[1:] + onf[:-1])),
                                                       rel=1e-12)
        assert tot['force_integral'][j] == pytest.approx(np.sum(h * 0.5 * (F[1:] + F[:-1])),
                                                         rel=1e-10)
        assert tot['force_sq_integral'][j] == pytest.approx(
            np.sum(h * 0.5 * (F[1:] ** 2 + F[:-1] ** 2)), rel=1e-10)
        assert tot['peak'][j] == pytest.approx(F.max(), rel=1e-12)
        # one logged impulse per finished impact, with its start time
        done = [s for s in starts if any(e > s for e in ends)]
        assert len(drained[j]) == len(done)
        for (t0, imp), s in zip(drained[j], done):
            e = ends[ends > s][0]
            assert t0 == pytest.approx(t[s - 1], abs=1e-12)
            assert imp == pytest.approx(np.sum(h[s - 1:e] * 0.5 * (F[s - 1:e] + F[s:e + 1])),
                                        rel=1e-10)


def test_first_latch_stop_contact_matches_the_stop_law(run):
    sim, rows, _ = run
    stop = sim.solver.latch_stop()
    cfg = sim.cfg
    for j, theta_l in enumerate((cfg['joint_1.latch_angle'], cfg['joint_2.latch_angle'])):
        t = np.array([r[0] for r in rows])
        th = np.array([r[3][j] for r in rows])
        rate = np.array([r[4][j] for r in rows])
        latched = np.array([r[5][j] for r in rows])
        F = np.array([r[1][j] for r in rows])
        tau = np.array([stop_torque(a, b, theta_l) if e else 0.0
                        for a, b, e in zip(th, rate, latched)])
        in_stop = latched & (np.abs(th - theta_l) > 1e-3)
        s = int(np.argmax(in_stop))
        assert in_stop[s], f'joint {j + 1}: no stop contact in {T_END} s'
        e = s + int(np.argmax(~in_stop[s:]))
        assert not in_stop[e], f'joint {j + 1}: the first stop contact did not end'
        seg = slice(s - 1, e + 1)
        imp = np.trapezoid(tau[seg], t[seg])
        assert stop['stop_contacts'][j] >= 1 and stop['over'][j]
        assert stop['start'][j] == pytest.approx(t[s - 1], abs=1e-12)
        assert stop['end'][j] == pytest.approx(t[e], abs=1e-12)
        assert abs(imp) > 1e-3
        assert stop['impulse'][j] == pytest.approx(imp, rel=1e-10)
        assert stop['peak_torque'][j] == pytest.approx(np.abs(tau[seg]).max(), rel=1e-10)
        assert stop['peak_force'][j] == pytest.approx(F[seg].max(), rel=1e-12)
        assert stop['force_impulse'][j] == pytest.approx(np.trapezoid(F[seg], t[seg]), rel=1e-10)
        assert math.isfinite(stop['impulse'][j])
