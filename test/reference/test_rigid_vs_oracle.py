"""NCF/Newmark rigid_ideal against the independent minimal-coordinate oracle.

The oracle (``oracle_minimal.py``) writes the same spacecraft in (x, y, psi, theta1, theta2)
with Lagrange's equations and integrates it with scipy's DOP853 at rtol 1e-10 -- no code in
common with the model under test.
"""
import numpy as np
import pytest

import oracle_minimal
from conftest import rigid_history

DT = 2e-4
SAMPLE = 0.01


@pytest.fixture(scope='module', params=['none', 'pd'])
def pair(request):
    ours = rigid_history(DT, request.param, 24.0)
    ref = oracle_minimal.simulate(24.0, control=request.param == 'pd', t_eval=ours['t'])
    return request.param, ours, ref


def first_latch(ref):
    return min(ref['latch_times'])


def test_joint_angles_agree_up_to_first_latch(pair):
    control, ours, ref = pair
    pre = ours['t'] < first_latch(ref)
    err = max(np.abs(ours['theta1'][pre] - ref['theta1'][pre]).max(),
              np.abs(ours['theta2'][pre] - ref['theta2'][pre]).max())
    print(f'[{control}] max |theta error| before first latch: {err:.2e} rad')
    assert err < 1e-4


def test_latch_times_agree(pair):
    control, ours, ref = pair
    diff = np.abs(np.array(ours['latch_times']) - np.array(ref['latch_times']))
    print(f'[{control}] latch times ours {ours["latch_times"]}, oracle {ref["latch_times"]}')
    assert np.all(diff < 5e-3)


def test_yaw_agrees_at_24s(pair):
    control, ours, ref = pair
    print(f'[{control}] yaw at 24 s: ours {ours["yaw"][-1]:.6f}, oracle {ref["yaw"][-1]:.6f} rad')
    assert abs(ours['yaw'][-1] - ref['yaw'][-1]) < 1e-3


def test_pd_control_cuts_peak_yaw():
    free, ctrl = rigid_history(DT, 'none', 24.0), rigid_history(DT, 'pd', 24.0)
    ratio = np.abs(free['yaw']).max() / np.abs(ctrl['yaw']).max()
    print(f'peak |yaw| uncontrolled {np.abs(free["yaw"]).max():.4f}, PD '
          f'{np.abs(ctrl["yaw"]).max():.4f} rad (ratio {ratio:.1f})')
    assert ratio > 4.0
    assert np.all(ctrl['latch_times'] > free['latch_times'])   # control delays latching


def test_second_order_convergence_before_latch():
    """Halving dt divides the error against the oracle by about 4 (trapezoidal rule)."""
    span = 10.4
    fine = rigid_history(DT, 'none', span)
    coarse = rigid_history(2 * DT, 'none', span)
    ref = oracle_minimal.simulate(span, t_eval=fine['t'])
    errs = [max(np.abs(r['theta1'] - ref['theta1']).max(), np.abs(r['theta2'] - ref['theta2']).max())
            for r in (coarse, fine)]
    ratio = errs[0] / errs[1]
    print(f'theta error before latch: dt {2 * DT:g}: {errs[0]:.3e}, dt {DT:g}: {errs[1]:.3e}, '
          f'ratio {ratio:.2f}')
    assert 3.5 < ratio < 4.5
