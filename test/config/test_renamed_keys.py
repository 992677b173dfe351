"""Keys of earlier versions are refused with their new names (rename_keys: keep old keys:
tools/rename_keys.py leaves this file alone)."""
import pytest

from spacecraft_sim.config import ConfigError, validate
from spacecraft_sim.config.schema import RENAMED, param_of

OLD_TO_NEW = [
    ('spring.stiffness_1', 'joint_1.spring_stiffness'),
    ('spring.preload_angle_1', 'joint_1.spring_preload_angle'),
    ('spring.stiffness', 'joint_k.spring_stiffness'),
    ('spring.preload_angle', 'joint_k.spring_preload_angle'),
    ('latch.angle_1', 'joint_1.latch_angle'),
    ('latch.angle', 'joint_k.latch_angle'),
    ('kp', 'control.kp'), ('kd', 'control.kd'), ('yaw_ref', 'control.yaw_ref'),
    ('rate', 'control.rate'), ('max_torque', 'control.max_torque'),
]


def test_every_renamed_key_is_listed_and_its_new_key_exists():
    assert sorted(RENAMED.items()) == sorted(OLD_TO_NEW)
    for new in RENAMED.values():
        assert param_of(new) is not None, new


@pytest.mark.parametrize('old, new', OLD_TO_NEW)
def test_old_key_gives_renamed_to(old, new):
    with pytest.raises(ConfigError) as err:
        validate({old: 1.0})
    msg = str(err.value)
    assert f"parameter {old!r} = 1.0 was renamed to {new!r}" in msg
    assert 'allowed ' + param_of(new).range_text() in msg


def test_group_key_rename_says_which_joints():
    with pytest.raises(ConfigError, match=r"'joint_k.latch_angle' \(joints 2 .. panels.count\)"):
        validate({'latch.angle': 3.0})

