"""sim_diagnostics.diagnostic_status (pure Python): levels, rates and the publication
interval statistics, from hand-made snapshots."""
import math

from spacecraft_sim.ros.diagnostics import NodeSnapshot, diagnostic_status


def snap(wall, t, steps, **kw):
    stats = {'steps': steps, 'newton_iterations': 2 * steps, 'last_step_wall': 1e-5,
             'wall_time': 1e-5 * steps, 'factorizations': 0, 'failed_steps': 0}
    base = dict(outputs=None, failure=None, paused=False, rtf=1.0, lockstep=False,
                waiting=False, command_state='none', held=0.0, rejected=0, last_rejection='')
    return NodeSnapshot(wall=wall, t=t, stats=stats, **{**base, **kw})


def test_interval_statistics_are_those_of_the_intervals():
    gaps = (0.010, 0.012, 0.008, 0.010)                    # mean 10 ms, std sqrt(2) ms
    level, msg, v = diagnostic_status(snap(1.0, 1.0, 100, publish_intervals=gaps),
                                      snap(0.0, 0.0, 0), ['ideal', 'ideal'])
    assert level == 'OK' and msg == 'running'
    assert float(v['odom_interval_mean_ms']) == 10.0
    assert math.isclose(float(v['odom_interval_std_ms']), math.sqrt(2.0), rel_tol=1e-3)
    assert float(v['odom_interval_max_ms']) == 12.0
    assert float(v['achieved_real_time_factor']) == 1.0


def test_falling_behind_warns_and_no_intervals_no_keys():
    level, msg, v = diagnostic_status(snap(1.0, 0.5, 50), snap(0.0, 0.0, 0), ['ideal'])
    assert level == 'WARN' and 'cannot keep up' in msg and '0.500' in msg
    assert 'odom_interval_std_ms' not in v
