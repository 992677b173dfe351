"""The study pipeline at a short duration (every study, so it cannot rot) and ``plot`` on a bag.

The full 24 s study is ``make studies`` (14 runs and their 14 half-step companions: 28 minutes
of wall time at load 6-7 on two cores); here every run lasts ``SHORT`` s: enough to check that every
run simulates, every figure and results.md are written, the numbers are finite and every
conclusion of the paper has its verdict line. The solver-block tests only load configs.
"""
import math
from pathlib import Path

import numpy as np
import pytest

from spacecraft_sim.cli import main
from spacecraft_sim.studies import catalog, runner
from spacecraft_sim.studies.catalog import scenario_path
from spacecraft_sim.studies.report import CONCLUSIONS

SHORT = 0.04     # s: a few samples; the flexible clearance runs cost ~1 wall s per 0.01 s


@pytest.fixture(scope='module')
def study_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp('studies')
    assert main(['study', 'all', '--out', str(out), '--duration', str(SHORT)]) == 0
    return out


def test_every_run_simulated_and_finite(study_dir):
    hs = runner.load_saved(list(catalog.STUDIES), study_dir)
    keys = {r.key for r in catalog.study_runs(list(catalog.STUDIES), companions=True)}
    assert len(keys) == 2 * len(catalog.study_runs(list(catalog.STUDIES)))
    assert set(hs) == keys
    for k, h in hs.items():
        assert h['error'] == '', (k, h['error'])
        assert not h['truncated']
        assert h['t'][-1] == pytest.approx(SHORT)
        assert len(h['t']) == round(SHORT / catalog.SAMPLE) + 1
        for c in catalog.CHANNELS:
            assert np.all(np.isfinite(h[c])), (k, c)
        assert np.all(np.isfinite(h['peak_contact'])) and h['wall'] > 0


def cfg(run):
    from spacecraft_sim.config import load_config
    return load_config(scenario_path(run.config), run.settings())


def _solver_block(c) -> dict:
    return {k: v for k, v in c.items() if k == 'dt' or k.startswith('solver.')}


@pytest.mark.parametrize('name', list(catalog.STUDIES))
def test_every_run_of_a_study_has_one_solver_block(name):
    """The runs a study compares (its reference included) differ only in the model: their
    resolved dt and solver.* keys are identical; so are those of their companions, which
    differ from the runs' in dt, the error tolerance and the Newton tolerance only."""
    st = catalog.STUDIES[name]
    runs = [r for _, r in st.runs] + ([st.reference] if st.reference else [])
    blocks = [_solver_block(cfg(r)) for r in runs]
    assert all(b == blocks[0] for b in blocks), [(r.key, b) for r, b in zip(runs, blocks)]
    halves = [_solver_block(cfg(catalog.companion(r))) for r in runs]
    assert all(b == halves[0] for b in halves)
    changed = {k for k in blocks[0] if blocks[0][k] != halves[0][k]}
    assert changed == {'dt', 'solver.error_tolerance', 'solver.tolerance'}
    assert halves[0]['dt'] == blocks[0]['dt'] / 2
    assert halves[0]['solver.error_tolerance'] == pytest.approx(blocks[0]['solver.error_tolerance'] / 8)
    assert halves[0]['solver.tolerance'] == pytest.approx(blocks[0]['solver.tolerance'] / 10)


def test_the_catalog_block_overrides_the_scenario_files():
    """config/flexible_clearance.yaml ships modified Newton: the studies' run of it does not."""
    from spacecraft_sim.config import load_config
    shipped = load_config(scenario_path('flexible_clearance'))
    assert shipped['solver.jacobian_reuse'] != 0
    assert cfg(catalog.FLEX_CLEARANCE)['solver.jacobian_reuse'] == 0


def test_runs_match_the_spec_scenarios():
    """The Scenarios table of shared/model-spec.md, as configured."""
    num = [cfg(r) for _, r in catalog.STUDIES['clearance_number'].runs]
    assert [(c['joint_1.model'], c['joint_2.model']) for c in num] == [
        ('ideal', 'clearance'), ('clearance', 'ideal'), ('clearance', 'clearance')]
    assert all(c['panels.model'] == 'rigid' for c in num)
    size = [cfg(r) for _, r in catalog.STUDIES['clearance_size'].runs]
    assert [(c['joint_1.clearance'], c['joint_2.clearance']) for c in size] == [
        (5e-5, 5e-5), (2e-4, 2e-4), (5e-4, 5e-4)]
    assert all(c['panels.model'] == 'flexible' and c['joint_2.model'] == 'clearance' for c in size)
    mat = [cfg(r) for _, r in catalog.STUDIES['material'].runs]
    assert [(c['joint_1.journal_material'], c['joint_1.bearing_material']) for c in mat] == [
        ('steel', 'brass'), ('steel', 'steel'), ('aluminium', 'aluminium')]
    assert all(c['joint_2.bearing_material'] == c['joint_1.bearing_material'] for c in mat)
    ctl = [cfg(r) for _, r in catalog.STUDIES['control'].runs[:4]]
    assert [(c['panels.model'], c['joint_1.model'], c['control.mode']) for c in ctl] == [
        ('rigid', 'clearance', 'none'), ('rigid', 'clearance', 'pd'),
        ('flexible', 'clearance', 'none'), ('flexible', 'clearance', 'pd')]


def test_figures_and_report_written(study_dir):
    md = (study_dir / 'results.md').read_text()
    pngs = sorted(p.name for p in study_dir.glob('*.png'))
    for fig in ('fig08', 'fig09', 'fig10', 'fig11', 'fig12', 'fig13', 'fig14', 'fig15', 'fig16',
                'fig17', 'fig18', 'fig19', 'fig20', 'fig21', 'fig22', 'fig23'):
        assert any(p.startswith(fig) for p in pngs), fig
    for p in pngs:
        assert (study_dir / p).stat().st_size > 5000
        assert f'({p})' in md                                   # every figure is linked
    for cid, text in CONCLUSIONS:
        line = [ln for ln in md.splitlines() if ln.startswith(f'- **{cid}. ')]
        assert len(line) == 1 and 'Verdict: **' in line[0]
    for name in catalog.STUDIES:
        assert f'`{name}`' in md
    # 0.04 s runs never reach the 20-24 s window: the verdicts must say so, not guess
    assert md.count('not evaluated') >= 3


def test_redraw_from_saved(study_dir, tmp_path):
    md = study_dir / 'results.md'
    before = md.stat().st_mtime_ns
    assert main(['study', 'control', '--out', str(study_dir), '--from-saved']) == 0
    assert md.stat().st_mtime_ns >= before
    assert 'PD attitude control' in md.read_text()


def test_budget_truncates_honestly(tmp_path):
    """The wall budget interrupts even inside a sample (timer signal); what was sampled stays."""
    run = catalog.Run('rigid_ideal_interpreted', 'rigid_ideal',
                      (('solver.backend', 'interpreted'),))
    h = runner.simulate_run(run, 24.0, budget=4.0)
    assert h['truncated'] and h['error'] == ''
    assert 4.0 <= h['wall'] < 8.0
    assert len(h['t']) < 2401 and np.all(np.isfinite(h['yaw']))
    if len(h['t']):
        assert np.allclose(np.diff(h['t']), catalog.SAMPLE)
    runner.save_history(h, tmp_path / 'data' / 'x.npz')
    g = runner.load_history(tmp_path / 'data' / 'x.npz')
    assert g['truncated'] and g['key'] == run.key


def test_unknown_study_is_an_error(tmp_path, capsys):
    assert main(['study', 'nope', '--out', str(tmp_path)]) == 2
    assert 'unknown study' in capsys.readouterr().err


def test_budget_rules():
    rules = [('flexible_cl*', 5.0)]
    assert runner.budget_for('flexible_clr_steel', 100.0, rules) == 5.0
    assert runner.budget_for('flexible_ideal', 100.0, rules) == 100.0
    assert runner.budget_for('rigid_ideal', None, ()) is None


# ---------------------------------------------------------------------------------------
# plot: a small bag of real messages

def _write_bag(path: Path, n: int = 60):
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from spacecraft_sim.bag import BagWriter, qos_profile
    from spacecraft_sim.ros.messages import stamp
    topics = {'/spacecraft/odom': 'nav_msgs/msg/Odometry',
              '/spacecraft/joint_states': 'sensor_msgs/msg/JointState',
              '/spacecraft/hub_wrench': 'geometry_msgs/msg/WrenchStamped',
              '/spacecraft/joint_1/contact': 'geometry_msgs/msg/WrenchStamped',
              '/spacecraft/joint_2/contact': 'geometry_msgs/msg/WrenchStamped'}
    with BagWriter(path) as w:
        for t, ty in topics.items():
            w.add_topic(t, ty, [qos_profile()])
        for i in range(n):
            t = 0.1 * i
            st = stamp(t)
            ns = int(round(t * 1e9))
            yaw = 0.3 * math.sin(t)
            o = Odometry()
            o.header.stamp = st
            o.pose.pose.position.x, o.pose.pose.position.y = 0.5 - 0.001 * t, 0.002 * t
            o.pose.pose.orientation.z, o.pose.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
            o.twist.twist.angular.z = 0.3 * math.cos(t)
            w.write('/spacecraft/odom', ns, serialize_message(o))
            j = JointState()
            j.header.stamp = st
            j.name = ['deploy_joint_1', 'deploy_joint_2']
            j.position, j.velocity, j.effort = [0.1 * t, 0.15 * t], [0.1, 0.15], [0.0, 0.0]
            w.write('/spacecraft/joint_states', ns, serialize_message(j))
            for topic, (fx, fy, tz) in (('/spacecraft/hub_wrench', (1.0, 2.0, -0.5 * t)),
                                        ('/spacecraft/joint_1/contact', (3.0, 4.0, 0.0)),
                                        ('/spacecraft/joint_2/contact', (0.0, 0.0, 0.0))):
                m = WrenchStamped()
                m.header.stamp = st
                m.wrench.force.x, m.wrench.force.y, m.wrench.torque.z = fx, fy, tz
                w.write(topic, ns, serialize_message(m))
    return path


def test_plot_bag(tmp_path):
    from spacecraft_sim.studies.bag_plot import read_bag
    bag = _write_bag(tmp_path / 'demo_run')
    h = read_bag(bag)
    t = 0.1 * np.arange(60)
    assert np.allclose(h['t'], t)
    assert np.allclose(h['yaw'], 0.3 * np.sin(t))
    assert np.allclose(h['theta1'], 0.1 * t) and np.allclose(h['theta2'], 0.15 * t)
    assert np.allclose(h['ccl_torque'], 10.0 * (2 * 0.1 * t - 0.15 * t))
    assert np.allclose(h['hub_torque'], -0.5 * t) and np.allclose(h['contact1'], 5.0)
    out = tmp_path / 'figs'
    assert main(['plot', str(bag), '--out', str(out)]) == 0
    pngs = sorted(p.name for p in out.glob('*.png'))
    assert len(pngs) == 6 and all(p.startswith('demo_run_') for p in pngs)
    assert all((out / p).stat().st_size > 5000 for p in pngs)


def test_plot_bad_bag(tmp_path, capsys):
    (tmp_path / 'empty').mkdir()
    assert main(['plot', str(tmp_path / 'empty')]) == 1
    assert 'error' in capsys.readouterr().err
