"""Scenario files are found by name from any working directory (the source tree when the
package runs from one, then the installed share directories); a missing one is a
ConfigError saying where it looked."""
import os
import sys
from pathlib import Path

import pytest

from spacecraft_sim.config import ConfigError, load_config, scenario_path
from spacecraft_sim.config.paths import SOURCE_CONFIG, search_dirs

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize('name', ['config/flexible_clearance.yaml', 'flexible_clearance',
                                  'flexible_clearance.yaml'])
def test_scenario_loads_from_any_directory(tmp_path, monkeypatch, name):
    monkeypatch.chdir(tmp_path)
    cfg = load_config(name)
    assert cfg['scenario'] == 'flexible_clearance'
    assert cfg['joint_2.model'] == 'clearance' and cfg['panels.model'] == 'flexible'


def test_existing_path_is_taken_as_given(tmp_path, monkeypatch):
    own = tmp_path / 'config' / 'flexible_clearance.yaml'
    own.parent.mkdir()
    own.write_text('simulator:\n  ros__parameters:\n    scenario: mine\n')
    monkeypatch.chdir(tmp_path)
    assert scenario_path('config/flexible_clearance.yaml') == Path('config/flexible_clearance.yaml')
    assert load_config('config/flexible_clearance.yaml')['scenario'] == 'mine'


def test_search_order_source_then_ament_prefixes_then_sys_prefix(tmp_path, monkeypatch):
    first, second = tmp_path / 'a', tmp_path / 'b'
    for prefix in (first, second):
        d = prefix / 'share' / 'spacecraft_sim' / 'config'
        d.mkdir(parents=True)
        for name in ('rigid_ideal', 'installed_only'):
            (d / f'{name}.yaml').write_text(
                f'simulator:\n  ros__parameters:\n    scenario: {prefix.name}\n')
    monkeypatch.setenv('AMENT_PREFIX_PATH', os.pathsep.join([str(first), str(second)]))
    monkeypatch.chdir(tmp_path)
    dirs = search_dirs()
    assert dirs == [SOURCE_CONFIG, first / 'share/spacecraft_sim/config',
                    second / 'share/spacecraft_sim/config',
                    Path(sys.prefix) / 'share/spacecraft_sim/config']
    assert SOURCE_CONFIG == ROOT / 'config'
    # the checkout's own file wins over an install's; an install fills in what it lacks
    assert load_config('rigid_ideal')['scenario'] == 'rigid_ideal'
    assert load_config('installed_only')['scenario'] == 'a'


def test_missing_scenario_says_where_it_looked(tmp_path, monkeypatch):
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path / 'prefix'))
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError) as err:
        load_config('no_such_scenario')
    msg = str(err.value)
    assert "'no_such_scenario'" in msg and "'no_such_scenario.yaml'" in msg
    for d in search_dirs():
        assert repr(str(d)) in msg
    with pytest.raises(ConfigError, match='cannot read configuration file'):
        scenario_path(tmp_path / 'absent.yaml')


def test_source_tree_is_the_last_resort(tmp_path, monkeypatch):
    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    monkeypatch.setattr(sys, 'prefix', str(tmp_path / 'empty_prefix'))
    monkeypatch.chdir(tmp_path)
    assert scenario_path('flexible_clearance') == ROOT / 'config' / 'flexible_clearance.yaml'
    assert load_config('config/rigid_clearance.yaml')['scenario'] == 'rigid_clearance'
