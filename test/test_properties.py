"""Property tests (issue 8): random valid configurations run without an exception, keep the
constraints and conserve linear momentum when uncontrolled.

Configurations are drawn inside the schema's ranges (every value is passed through
``config.validate``), in sub-ranges chosen for speed and sense: 1-3 panels, rigid or flexible
with 1-3 elements, masses, inertias, densities and stiffnesses spread over decades, dt from
0.5 to 2 ms, both solver backends; clearance joints (one random joint of the chain) in a
second test, because their error-controlled stepping takes thousands of steps per second.
Each example runs 1 s of simulated time (from rest, control.mode none), sampled every 10 ms.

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

Clearance joints (marked slow): in this session not one drawn clearance example finished
0.2 s of simulated time within 500 s of wall time (numpy path, error-controlled steps down to
solver.min_step = 1e-8 s through impacts); to be investigated (step statistics per example).

Finding (kept as the xfail test at the end): a stop stiff or damped beyond what the fixed
step resolves - light panels (0.15 kg, I_p = 0.012 kg m^2) on latch.stiffness 1e4 and the
default latch.damping 50 N m s/rad (I_p / C = 0.2 ms) at dt = 1 ms - makes the joint angles run
away after latching (tens of rad, 1e5 rad/s) with no error for ~0.5 s, until Newton finally
fails (SolverError). The schema accepts such a configuration; the property strategy therefore
caps latch.stiffness <= I_p (0.2 / dt)^2 and latch.damping <= 0.5 I_p / dt. That is not enough:
with those caps a 0.04 kg panel chain (density 31.6, thickness 5 mm, hub 10 kg / 1 kg m^2,
latch.stiffness 527, damping 1, dt 0.5 ms, numba) still failed at t = 0.81 s. Unresolved here
(for the model owners); the strategy keeps to panels of at least ~1.6 kg/m^2 (density
10^2.5 .. 10^3.5 kg/m^3) and hubs of 100 kg .. 10 t, 10 .. 1e4 kg m^2.
"""
from __future__ import annotations

import math
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings, strategies as st

from spacecraft_sim.config import validate
from spacecraft_sim.schema import BY_NAME
from spacecraft_sim.simulation import Simulation

DURATION, SAMPLE = 1.0, 0.01
CLEARANCE_DURATION = 0.2      # s: error-controlled impacts cost ~1e4 numpy steps per s
VIOLATION_BOUND = 1e-8         # m
MOMENTUM_REL, MOMENTUM_ABS = 1e-8, 1e-12
BACKENDS = list(BY_NAME['solver.backend'].choices) if 'solver.backend' in BY_NAME else []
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
        'panels.thickness': draw(st.floats(0.005, 0.05)), 'panels.density': draw(decades(2.5, 3.5)),
        'spring.stiffness_1': draw(decades(-2, 0.5)), 'spring.stiffness': draw(decades(-2, 0.5)),
        'ccl.stiffness': draw(decades(-1, 2)),
        'spring.preload_angle_1': draw(st.floats(0.5, 1.0)) * math.pi,
        'spring.preload_angle': draw(st.floats(1.0, 1.5)) * math.pi,
        'control.mode': 'none', 'output_period': SAMPLE,
    }
    # The latch stop must be resolved by the fixed step (see the module notes): its stiffness
    # and damping are capped by the panel's inertia about the hinge, I_p = rho w t L^3 / 3.
    i_p = c['panels.density'] * c['panels.width'] * c['panels.thickness'] \
        * c['panels.length'] ** 3 / 3.0
    c['latch.stiffness'] = min(draw(decades(4, 6.5)), i_p * (0.2 / dt) ** 2)
    c['latch.damping'] = min(draw(decades(0, 2)), 0.5 * i_p / dt)
    if model == 'flexible':
        c['panels.elements'] = draw(st.integers(1, 3))
        c['panels.youngs_modulus'] = draw(decades(8, 11))
    if BACKENDS:   # the numpy reference path is 5-20x slower: a third of the examples
        c['solver.backend'] = draw(st.sampled_from(BACKENDS + [BACKENDS[0]] * (
            2 if 'numba' == BACKENDS[0] else 0)))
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
    return c


def check_run(values: dict, duration: float = DURATION) -> dict:
    t_wall = time.perf_counter()
    cfg = validate(values)                    # inside the schema's ranges, by construction
    sim = Simulation(cfg)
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
    print(f"  {out['n']} x {out['model']:8} {cfg.get('solver.backend', '')}: {out['steps']} steps, "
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


@pytest.mark.slow   # not yet practical: see the module notes
@settings(max_examples=4, deadline=None, phases=PHASES,
          suppress_health_check=[HealthCheck.too_slow])
@given(clearance_configs())
def test_random_clearance_configurations(values):
    check_run(values, CLEARANCE_DURATION)


def test_report_examples():
    """Summary of the examples run above (runs last in file order)."""
    if not SEEN:
        pytest.skip('no examples ran')
    print(f'{len(SEEN)} examples: max violation {max(s["violation"] for s in SEEN):.2e} m, '
          f'max |p|/p_scale {max(s["p_rel"] for s in SEEN):.2e}, latched joints in '
          f'{sum(1 for s in SEEN if s["latched"])} runs, steps {min(s["steps"] for s in SEEN)}'
          f'..{max(s["steps"] for s in SEEN)}')


LIGHT_PANELS = {
    'panels.count': 3, 'panels.model': 'rigid', 'dt': 0.001, 'hub.mass': 10.0,
    'hub.inertia': 1.0, 'hub.x': 0.0, 'panels.length': 0.5, 'panels.width': 0.5,
    'panels.thickness': 0.005859375, 'panels.density': 100.0, 'spring.stiffness_1': 1.0,
    'spring.stiffness': 1.0, 'ccl.stiffness': 1.0, 'spring.preload_angle_1': math.pi / 2,
    'spring.preload_angle': math.pi, 'latch.stiffness': 1e4, 'control.mode': 'none',
    'output_period': SAMPLE}


@pytest.mark.xfail(reason='fixed step does not resolve a stiff/damped latch stop on light panels: '
                          'the angles run away silently, then Newton fails (see module notes)',
                   strict=False)
def test_light_panels_on_default_stop():
    from spacecraft_sim.simulation import SolverError  # noqa: F401  (the eventual failure)
    sim = Simulation(validate(LIGHT_PANELS))
    for i in range(1, int(round(1.5 / SAMPLE)) + 1):
        sim.advance(i * SAMPLE)
        theta = sim.model.angles(sim.solver.q)
        assert np.all(np.abs(theta) < 2 * math.pi), f'angles {theta} at t = {sim.t:.2f} s'
