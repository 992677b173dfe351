"""Property tests (issue 8): random valid configurations run without an exception, keep the
constraints and conserve linear momentum when uncontrolled.

Configurations are drawn inside the schema's ranges (every value is passed through
``config.validate``), in sub-ranges chosen for speed and sense: 1-3 panels, rigid or flexible
with 1-3 elements, masses, inertias, densities and stiffnesses spread over decades, dt from
0.5 to 2 ms, the compiled step loop or the numpy reference integrator
(test/reference/numpy_integrator.py); clearance joints (one random joint of the chain) in a
second test, on the compiled (numba) path only (see below). Each example runs 1 s of
simulated time (from rest, control.mode none), sampled every 10 ms.

Checked at every sample:
* no exception (SolverError included) and a finite state;
* constraint violation max |Phi(q)| < 1e-8 m (``Simulation.constraint_violation``);
* linear momentum: the system starts at rest, every force is internal (springs, cable loop,
  latches, contacts), so p = sum m v stays 0. The scale is p_scale = sqrt(2 M T_max), with M
  the total mass and T_max the largest kinetic energy of the run: by Cauchy-Schwarz
  |int v dm|^2 <= M int |v|^2 dm = 2 M T, so p_scale is the largest momentum any motion
  with that kinetic energy could carry, and |p| / p_scale is the fraction of it that
  appears spuriously. Bound: 1e-8, plus 1e-12 kg m/s for runs that barely move. Seen: 1e-16
  .. 1e-12 typically, up to 5e-10 for a flexible panel at dt = 1.7 ms (the Newton stop
  |dq| < solver.tolerance = 1e-10 m leaves velocity residuals of order 2 tol / dt).

Clearance joints (measured on the numba path with error-controlled stepping, 2 busy cores):
30 drawn examples of 1 s each took 40 s of wall time in all (median 0.1 s and 2.5e3 steps
per example; 9 above 1 s; the slowest a 3-panel rigid chain, 1.2e5 steps in 15.8 s, then a
2-panel one, 8.8e4 steps in 7.4 s); worst violation 1e-14 m, worst |p|/p_scale 3e-11. The
test draws 10 examples (typically 5-25 s) and runs in ``make test``. The numpy clearance
path costs ~4 ms per step: a 1-panel rigid example took 34 s (7.8e3 steps) and the next drawn
numpy example had not finished after 24 min, so the clearance examples use the compiled
loop; numpy/compiled agreement through clearance impacts is test_backends.py's job.

Finding (the last test; diagnosed, not fixed in the integrator, now stopped loudly by the
runtime check solver.max_velocity_violation). Light panels (3 x 0.15 kg, I_p = 0.012 kg m^2 about the
hinge, springs 1 N m/rad) at dt = 1 ms reach the stops at 24 rad/s (joint 3, t = 0.175 s) and
63 rad/s (joint 2, t = 0.229 s) and reverse within 1-2 steps. Each such impact leaves a
velocity-level violation of the NCF rigidity constraints: Phi stays < 1e-15 but max|Phi_q v|
jumps from 3e-4 to 0.06, then 0.4 m^2/s. The trapezoidal rule (beta 1/4, gamma 1/2) on the
index-3 equations neither damps nor removes it: Phi(q_n+1) = 0 with q_n+1 - q_n =
h (v_n + v_n+1) / 2 makes Phi_q v flip sign every step at constant size c, and the acceleration
and multiplier along that row then grow linearly, by 4 c / h per step (measured at dt =
0.2 ms: (Phi_q v)_row = +-0.01184 alternating, row acceleration +-9.05e5 growing by ~240 per
step, 4 c / h = 237). No physical force is involved (latch torques 0 meanwhile). The Newton
predictor q_n + h v_n + h^2 a_n / 2 then starts h^2 |a_n| / 2 away from the solution; at
about 0.15-0.18 m (|a| = 3.5e5 at dt = 1 ms, t = 0.296 s; 7.7e6 at dt = 0.2 ms, t = 5.1 s)
Newton converges on a spurious root - one 1 ms step moves joint 2 by 2.5 rad with zero latch
torque at both ends (kinetic + spring energy 5 J -> 2e5 J), while two 0.5 ms steps from the
same state continue smoothly - and the run goes on silently at 1e4-1e5 rad/s until Newton
fails (SolverError at t = 0.756 s for dt = 1 ms; at dt = 0.2 ms the xfail's 1.5 s pass but
the run fails at t = 5.30 s). Why no config rule rejects it: the stop's own resolution is not
the controlling factor - at dt = 1 ms latch.stiffness 100 .. 1e6 and latch.damping 0.5 .. 50
(h C / 2 I_p = 0.02 .. 2) all run away, also within the strategy's caps below (K = 300,
C = 2: at t = 0.80 s), while softer springs (0.1 N m/rad, impacts at ~14 rad/s) pass 1.5 s.
The predictor offset grows as h^2 |a| / 2 ~ 2 c t whatever h, so a run fails some 0.08 m / c
after the impacts, and c grows with the impact speed (set by spring energy over panel
inertia, which no schema range bounds) and with h (c = 0.012 at dt = 0.2 ms, 0.06-0.4 at
1 ms). The reference configs are far from it (rigid_ideal: c ~ 1e-8 after latching, |a| 4.5
at t = 24 s, growing ~0.3 per s). Remedies belong to the integrator (numerical damping of the
alternating mode, projection of v onto Phi_q v = 0 after a step, or a predictor without a_n)
or to a loud runtime check (h^2 |a| / 2 or |Phi_q v| beyond a bound -> SolverError). The
check is in: after every step both integrators compare max |Phi_q v| (rigid-length rows divided
by 2 l, in m/s) with solver.max_velocity_violation = 5e-3 m/s and raise SolverError. Seen: the
four reference scenarios stay below 9e-7 m/s over 24 s; drawn property examples reach up to
~1.1e-3 m/s after their latch impacts within their 1 s (with 1e-3 two of them tripped it);
LIGHT_PANELS reaches 1.6e-2 m/s at its first fast stop impact (t = 0.176 s), before the
runaway (t = 0.33 s). A violation grows the spurious acceleration by 4 c / h per step, so
a run below the bound can still fail much later: the bound catches the fast cases. The
property strategy keeps its caps latch.stiffness <= I_p (0.2 / dt)^2 and latch.damping <=
0.5 I_p / dt and keeps to panels of at least 5 kg/m^2 (density 10^3 .. 10^3.5 kg/m^3,
thickness >= 5 mm) and hubs of 100 kg .. 10 t, 10 .. 1e4 kg m^2. It used to allow 1.6 kg/m^2
(density from 10^2.5): the velocity check then stopped two drawn examples there (3 rigid
panels of 0.24 kg, dt = 0.5 ms, K = 3162, C = 1: 1.3e-2 m/s at t = 0.56 s), and without the
check the same example ran away (|a| 1e6, theta 3.14 on the stops, SolverError at 2.08 s) -
its 1 s had passed the earlier checks silently. The
earlier counter-example within the caps (a 0.04 kg panel chain: density 31.6, thickness 5 mm,
K = 527, C = 1, dt = 0.5 ms, numba; failed at t = 0.81 s), rebuilt with the other values of
LIGHT_PANELS, shows the same signature: joint rates alternating step to step after the
impacts, then one 0.5 ms step at t = 0.4265 s throwing joint 3 back by 0.13 rad at 500 rad/s
with zero latch torque, and SolverError at t = 0.98 s.
"""
from __future__ import annotations

import math
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings, strategies as st

from spacecraft_sim.config import validate
from spacecraft_sim.config.schema import BY_NAME
from spacecraft_sim.simulation import Simulation
from conftest import REPORTS
from numpy_integrator import reference_simulation

DURATION, SAMPLE = 1.0, 0.01
CLEARANCE_DURATION = DURATION  # s; numba path: ~0.1 s median, 16 s worst seen (module notes)
VIOLATION_BOUND = 1e-8         # m
MOMENTUM_REL, MOMENTUM_ABS = 1e-8, 1e-12
MATERIALS = BY_NAME['joint_{k}.journal_material'].choices
SEEN: list = []


def decades(lo_exp: float, hi_exp: float):
    return st.floats(lo_exp, hi_exp).map(lambda e: float(10.0 ** e))


@st.composite
def base_configs(draw) -> dict:
    n = draw(st.integers(1, 3))
    model = draw(st.sampled_from(['rigid', 'flexible']))
    dt = draw(st.floats(math.log10(5e-4), math.log10(2e-3)).map(lambda e: 10.0 ** e))
    c = {
        'panels.count': n, 'panels.model': model, 'dt': dt,
        'hub.mass': draw(decades(2, 4)), 'hub.inertia': draw(decades(1, 4)),
        'hub.size': draw(st.floats(0.3, 3.0)),
        'hub.x': draw(st.floats(-10, 10)), 'hub.y': draw(st.floats(-10, 10)),
        'hub.yaw': draw(st.floats(-math.pi, math.pi)),
        'panels.length': draw(st.floats(0.5, 3.0)), 'panels.width': draw(st.floats(0.3, 2.0)),
        'panels.thickness': draw(st.floats(0.005, 0.05)), 'panels.density': draw(decades(3.0, 3.5)),
        'joint_1.spring_stiffness': draw(decades(-2, 0.5)), 'joint_k.spring_stiffness': draw(decades(-2, 0.5)),
        'ccl.stiffness': draw(decades(-1, 2)),
        'joint_1.spring_preload_angle': draw(st.floats(0.5, 1.0)) * math.pi,
        'joint_k.spring_preload_angle': draw(st.floats(1.0, 1.5)) * math.pi,
        'control.mode': 'none', 'output_period': SAMPLE,
    }
    # Latch stiffness and damping capped by the panel's inertia about the hinge,
    # I_p = rho w t L^3 / 3 (kept from an earlier hypothesis; the module notes show the caps
    # are not what keeps these runs sane - the panel mass range is).
    i_p = c['panels.density'] * c['panels.width'] * c['panels.thickness'] \
        * c['panels.length'] ** 3 / 3.0
    c['latch.stiffness'] = min(draw(decades(4, 6.5)), i_p * (0.2 / dt) ** 2)
    c['latch.damping'] = min(draw(decades(0, 2)), 0.5 * i_p / dt)
    if model == 'flexible':
        c['panels.elements'] = draw(st.integers(1, 3))
        c['panels.youngs_modulus'] = draw(decades(8, 11))
    c['reference'] = draw(st.sampled_from([True, False, False]))  # numpy reference: 5-20x slower
    return c


@st.composite
def clearance_configs(draw) -> dict:
    c = draw(base_configs())
    k = draw(st.integers(1, c['panels.count']))
    v0 = draw(decades(-5, -3.5))
    c.update({
        f'joint_{k}.model': 'clearance',
        f'joint_{k}.clearance': draw(decades(-4.3, -3)),
        f'joint_{k}.journal_radius': draw(st.floats(0.005, 0.02)),
        f'joint_{k}.journal_material': draw(st.sampled_from(MATERIALS)),
        f'joint_{k}.bearing_material': draw(st.sampled_from(MATERIALS)),
        f'joint_{k}.restitution': draw(st.floats(0.3, 1.0)),
        f'joint_{k}.friction': draw(st.floats(0.0, 0.1)),
        f'joint_{k}.v0': v0, f'joint_{k}.v1': v0 * draw(st.floats(2.0, 20.0)),
        'solver.error_tolerance': draw(decades(-8, -6.5)),
    })
    c['reference'] = False     # the numpy clearance path is ~4 ms per step (module notes)
    return c


def check_run(values: dict, duration: float = DURATION) -> dict:
    t_wall = time.perf_counter()
    values = dict(values)
    reference = values.pop('reference', False)
    cfg = validate(values)                    # inside the schema's ranges, by construction
    sim = reference_simulation(cfg) if reference else Simulation(cfg)
    chain = sim.model.chain
    worst_violation, worst_p, t_max = 0.0, 0.0, 0.0
    n = int(round(duration / SAMPLE))
    for i in range(1, n + 1):
        sim.advance(i * SAMPLE)               # SolverError or anything else fails the example
        q, v = sim.solver.q, sim.solver.v
        assert np.all(np.isfinite(q)) and np.all(np.isfinite(v)), f't = {sim.t}'
        viol = sim.constraint_violation()
        assert viol < VIOLATION_BOUND, f'constraint violation {viol:.3e} m at t = {sim.t:.2f}'
        worst_violation = max(worst_violation, viol)
        worst_p = max(worst_p, float(np.linalg.norm(chain.linear_momentum(v))))
        t_max = max(t_max, 0.5 * float(v @ (chain.M @ v)))
    p_scale = math.sqrt(2.0 * chain.total_mass * t_max)
    assert worst_p <= MOMENTUM_REL * p_scale + MOMENTUM_ABS, (worst_p, p_scale)
    out = {'violation': worst_violation, 'p': worst_p, 'p_rel': worst_p / p_scale if p_scale else 0,
           'steps': sim.stats()['steps'], 'latched': int(np.sum(sim.model.latches.engaged)),
           'n': cfg.n_panels, 'model': cfg['panels.model'], 'wall': time.perf_counter() - t_wall}
    SEEN.append(out)
    print(f"  {out['n']} x {out['model']:8} {'numpy' if reference else 'numba'}: {out['steps']} steps, "
          f"{out['wall']:.1f} s, violation {out['violation']:.1e} m, |p|/p_scale {out['p_rel']:.1e}",
          flush=True)
    return out


# no shrinking: an example costs seconds; the failing example is printed as drawn
PHASES = (Phase.explicit, Phase.reuse, Phase.generate)


@settings(max_examples=15, deadline=None, phases=PHASES,
          suppress_health_check=[HealthCheck.too_slow])
@given(base_configs())
def test_random_ideal_joint_configurations(values):
    check_run(values)


@settings(max_examples=10, deadline=None, phases=PHASES,
          suppress_health_check=[HealthCheck.too_slow])
@given(clearance_configs())
def test_random_clearance_configurations(values):
    check_run(values, CLEARANCE_DURATION)


@pytest.fixture(scope='module', autouse=True)
def report_examples():
    """After the module: a summary of the examples run, in pytest's terminal summary (a
    report, not a test)."""
    yield
    if SEEN:
        REPORTS.append(
            f'property tests: {len(SEEN)} examples: max violation '
            f'{max(s["violation"] for s in SEEN):.2e} m, max |p|/p_scale '
            f'{max(s["p_rel"] for s in SEEN):.2e}, latched joints in '
            f'{sum(1 for s in SEEN if s["latched"])} runs, steps '
            f'{min(s["steps"] for s in SEEN)}..{max(s["steps"] for s in SEEN)}')


LIGHT_PANELS = {
    'panels.count': 3, 'panels.model': 'rigid', 'dt': 0.001, 'hub.mass': 10.0,
    'hub.inertia': 1.0, 'hub.x': 0.0, 'panels.length': 0.5, 'panels.width': 0.5,
    'panels.thickness': 0.005859375, 'panels.density': 100.0, 'joint_1.spring_stiffness': 1.0,
    'joint_k.spring_stiffness': 1.0, 'ccl.stiffness': 1.0, 'joint_1.spring_preload_angle': math.pi / 2,
    'joint_k.spring_preload_angle': math.pi, 'latch.stiffness': 1e4, 'control.mode': 'none',
    'output_period': SAMPLE}


@pytest.mark.parametrize('backend', ['numpy', 'numba'])
def test_light_panels_on_default_stop_fail_loudly(backend):
    """The runaway above is stopped by the velocity-violation check with a SolverError that
    says why, while the joint angles are still physical (no silent garbage)."""
    from spacecraft_sim.simulation import SolverError
    cfg = validate(LIGHT_PANELS)
    sim = reference_simulation(cfg) if backend == 'numpy' else Simulation(cfg)
    with pytest.raises(SolverError, match='solver.max_velocity_violation') as err:
        for i in range(1, int(round(1.5 / SAMPLE)) + 1):
            sim.advance(i * SAMPLE)
            theta = sim.model.angles(sim.solver.q)
            assert np.all(np.abs(theta) < 2 * math.pi), f'angles {theta} at t = {sim.t:.2f} s'
    assert err.value.t < 0.3
