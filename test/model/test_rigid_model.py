"""The NCF/Newmark rigid model against conservation laws and its convergence order.

Free floating without control: linear momentum stays zero, angular momentum about the
centre of mass stays zero up to the integrator's O(dt^2) error, energy is conserved before
the first latch (springs and cable loop are conservative), constraints hold.
"""
import numpy as np
import pytest

from conftest import rigid_history

DT = 2e-4
PRE_LATCH = 10.4          # s; both latches engage after 10.5 s


@pytest.fixture(scope='module')
def run():
    return rigid_history(DT, 'none', 24.0)


def test_both_joints_latch_and_hub_drifts_as_the_spec_expects(run):
    # model-spec: latching near 11-12 s in the paper's Fig. 8; x drifts 0.500 -> ~0.488 m
    assert np.all(run['latch_times'] > 9.0) and np.all(run['latch_times'] < 12.5)
    assert run['x'][-1] == pytest.approx(0.488, abs=0.002)
    assert abs(run['theta1'][-1] - np.pi / 2) < 0.02 and abs(run['theta2'][-1] - np.pi) < 0.02


def test_linear_momentum_stays_zero(run):
    p = np.hypot(run['px'], run['py'])
    assert p.max() < 1e-9          # kg m/s; the hub alone at 1 mm/s carries 1.5


def test_constraints_hold(run):
    assert run['violation'].max() < 1e-9


def test_energy_conserved_before_first_latch(run):
    pre = run['t'] <= PRE_LATCH
    e = run['E'][pre]
    from spacecraft_sim.config import load_config
    from spacecraft_sim.model.spacecraft import SpacecraftModel
    springs = SpacecraftModel(load_config('config/rigid_ideal.yaml')).springs
    work = springs.potential(np.zeros(2)) - springs.potential(
        np.array([run['theta1'][pre][-1], run['theta2'][pre][-1]]))
    assert work > 0.1
    assert np.abs(e - e[0]).max() < 1e-5 * work


def test_angular_momentum_drift_shrinks_as_dt_squared(run):
    """Trapezoidal Newmark conserves angular momentum only to O(dt^2). Down to dt ~ 4e-4 the
    truncation error dominates and falls 4x per halving; at the paper's 2e-4 it has reached
    a floor of a few 1e-9 kg m^2/s (printed), below what this test can resolve."""
    span = 8.0
    drift = [np.abs(rigid_history(dt, 'none', span, 0.05)['L']).max() for dt in (3.2e-3, 1.6e-3, 8e-4)]
    floor = np.abs(run['L'][run['t'] <= span]).max()
    print('angular momentum drift before latch (kg m^2/s): ' +
          ', '.join(f'dt {dt:g}: {d:.3e}' for dt, d in zip((3.2e-3, 1.6e-3, 8e-4), drift)) +
          f', dt {DT:g}: {floor:.3e}')
    for coarse, fine in zip(drift, drift[1:]):
        assert 3.0 < coarse / fine < 5.0
