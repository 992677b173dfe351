"""Declare the schema (``schema.py``) as ROS 2 parameters and read them into a Config.

Every schema key becomes a parameter with a ParameterDescriptor: the description carries the
unit and the allowed range, numbers get a FloatingPointRange / IntegerRange from the schema's
low/high (rclpy ranges are closed; open bounds such as dt > 0 are enforced by
:func:`config.check_value`), and every key that is not ``runtime`` is read-only.

Typing choice: parameters are declared with ``dynamic_typing=True`` and their values are
checked by the schema (:func:`config.check_value`) instead of by rclpy. So ``-p dt:=1``
(an integer for a double key) is accepted and converted, and a wrong type (``-p pause:=1``,
``-p hub.mass:=heavy``) gives the schema's message naming the key, value and allowed range
rather than an InvalidParameterTypeException.

Which keys a node declares is the schema's ``nodes`` field: the simulator declares its keys,
``pd_controller`` the ``control.*`` gains and its own rate and saturation, from the same
entries (one default, one range, one message).

Joint keys are templates ``joint_{k}.<name>`` in the schema; the simulator declares
``joint_1.*`` .. ``joint_N.*`` for N = panels.count. The group keys ``joint_k.<name>`` (joints
2 .. N at once) are accepted as overrides and folded into the per-joint parameters. Overrides
are validated as a whole by :func:`config.validate` before anything is declared, so the
node's message for a bad value, an unknown key (``-p bogus:=1``, closest known key
suggested) or a joint beyond the chain (``-p joint_3.model:=ideal`` with two panels) is the
offline command's, word for word.
"""
from __future__ import annotations

from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

from spacecraft_sim.config.loader import Config, ConfigError, check_value, validate
from spacecraft_sim.config.schema import BY_NAME, JOINT_PREFIX, PARAMS, Param, joint_key

#: parameters rclpy itself declares on every node
ROS_OWN = ('use_sim_time', 'start_type_description_service')


def descriptor(key: str, p: Param) -> ParameterDescriptor:
    unit = '' if p.unit in ('', '-') else f' [{p.unit}]'
    d = ParameterDescriptor(
        name=key, dynamic_typing=True, read_only=not p.runtime,
        description=f'{p.description}{unit}; allowed {p.range_text()}'
                    f'{"" if p.runtime else "; read-only after start"}')
    if p.choices:
        d.additional_constraints = 'one of: ' + ', '.join(p.choices)
    if p.type is float and p.low is not None and p.high is not None:
        d.floating_point_range = [FloatingPointRange(
            from_value=float(p.low), to_value=float(p.high), step=0.0)]
    elif p.type is int and p.low is not None and p.high is not None:
        d.integer_range = [IntegerRange(from_value=int(p.low), to_value=int(p.high), step=0)]
    return d


def concrete_keys(n_panels: int, node_name: str = 'simulator') -> list[tuple[str, Param]]:
    """(key, schema entry) for every parameter ``node_name`` declares for a chain of n panels
    (panels.count first; joint templates made concrete for joints 1 .. n)."""
    keys = []
    for p in sorted(PARAMS, key=lambda p: p.name != 'panels.count'):
        if node_name not in p.nodes:
            continue
        if p.name.startswith(JOINT_PREFIX):
            tail = p.name[len(JOINT_PREFIX):]
            keys += [(joint_key(k, tail), p.for_joint(joint_key(k, tail), k))
                     for k in range(1, n_panels + 1)]
        else:
            keys.append((p.name, p))
    return keys


def declare_schema(node, node_name: str = 'simulator') -> Config:
    """Validate the node's overrides (command line, parameter files) against the schema,
    declare every key of ``node_name`` on ``node`` with its validated value and return the
    Config.

    Raises ConfigError (message naming parameter, value and allowed range) for a bad value,
    a wrong type or an override naming no parameter."""
    given = getattr(node, '_parameter_overrides', {})
    overrides = {k: o.value for k, o in given.items()
                 if k not in ROS_OWN and not node.has_parameter(k)}
    cfg = validate(overrides)
    for key, p in concrete_keys(cfg.n_panels, node_name):
        given.pop(key, None)              # declare the converted value (-p dt:=1 -> 1.0)
        node.declare_parameter(key, cfg[key], descriptor(key, p))
    return cfg


def runtime_check(key: str, value: Any) -> tuple[bool, str, Any]:
    """(ok, reason, converted value) for a runtime parameter change."""
    p = BY_NAME.get(key)
    if p is None:
        return True, '', value
    if not p.runtime:
        return False, f'parameter {key!r} is read-only while the node runs', value
    try:
        return True, '', check_value(key, value, p)
    except ConfigError as err:
        return False, str(err), value
