"""The configuration schema: files load, defaults are the spec's, bad values are named."""
import math

import pytest

from spacecraft_sim.config import ConfigError, load_config, parse_override, validate
from spacecraft_sim.config.schema import PARAMS

CONFIGS = ['config/rigid_ideal.yaml', 'config/flexible_ideal.yaml']


@pytest.mark.parametrize('path', CONFIGS)
def test_scenario_files_load(path):
    cfg = load_config(path)
    assert cfg['panels.count'] == 2
    assert cfg['dt'] == pytest.approx(2e-4)


def test_defaults_are_the_reference_scenario():
    cfg = validate({})
    # model-spec: hub 1500 kg / 250 kg m^2, panels 1.5 m x 1 m x 0.02 m at 200 kg/m^3, E 280 MPa
    assert (cfg['hub.mass'], cfg['hub.inertia']) == (1500.0, 250.0)
    assert cfg['panels.density'] * cfg['panels.width'] * cfg['panels.thickness'] * \
        cfg['panels.length'] == pytest.approx(6.0)
    ei = cfg['panels.youngs_modulus'] * cfg['panels.width'] * cfg['panels.thickness'] ** 3 / 12
    assert ei == pytest.approx(186.67, rel=1e-4)
    assert cfg['spring.preload_angle_1'] == pytest.approx(0.75 * math.pi)
    assert cfg['latch.angle'] == pytest.approx(math.pi)
    assert cfg['joint_2.bearing_material'] == 'brass'


@pytest.mark.parametrize('key, value, words', [
    ('hub.mass', -1.0, ['hub.mass', '-1.0', '(0, 1e+07]']),
    ('panels.density', 0.0, ['panels.density', '0.0', '(0, 100000]']),
    ('panels.model', 'soft', ['panels.model', "'soft'", "'rigid'", "'flexible'"]),
    ('panels.elements', 0, ['panels.elements', '0', '[1, 200]']),
    ('panels.count', 0, ['panels.count', '0']),
    ('dt', float('nan'), ['dt', 'nan', 'not finite']),
    ('dt', 0.05, ['dt', '0.05']),
    ('hub.inertia', 'heavy', ['hub.inertia', "'heavy'", 'not a number']),
    ('panels.count', 2.5, ['panels.count', '2.5', 'whole']),
    ('joint_1.restitution', 0.0, ['joint_1.restitution', '(0, 1]']),
    ('joint_3.model', 'ideal', ['joint_3.model', 'joint_1 .. joint_2']),
    ('hub.mas', 1.0, ['hub.mas', "Did you mean 'hub.mass'"]),
    ('lockstep', 1, ['lockstep', 'true or false']),
])
def test_bad_values_are_named_with_their_range(key, value, words):
    with pytest.raises(ConfigError) as err:
        validate({key: value})
    for w in words:
        assert w in str(err.value)


def test_relations_between_keys():
    with pytest.raises(ConfigError, match="joint_1.v0.*below"):
        validate({'joint_1.v0': 2e-3})
    with pytest.raises(ConfigError, match="'dt'.*output_period"):
        validate({'dt': 0.005, 'output_period': 0.001})


def test_override_values_are_yaml_typed():
    assert parse_override('panels.count=3') == ('panels.count', 3)
    assert parse_override('panels.model=flexible') == ('panels.model', 'flexible')
    assert parse_override('dt=1e-4') == ('dt', 1e-4)
    with pytest.raises(ConfigError):
        parse_override('novalue')


def test_longer_chains_get_their_joint_keys():
    cfg = validate({'panels.count': 4, 'joint_4.model': 'ideal'})
    assert cfg['joint_4.friction'] == 0.01


def test_every_parameter_documents_unit_and_range():
    for p in PARAMS:
        assert p.description and p.unit
        assert p.range_text()


def test_readme_parameter_table_is_the_schema():
    from spacecraft_sim.config.param_table import markdown
    with open('README.md') as fh:
        assert markdown() in fh.read(), 'README out of date: paste `python -m spacecraft_sim params`'
