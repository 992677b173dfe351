"""Load, override and validate scenario configurations against the schema (``schema.py``).

A scenario file is a ROS 2 parameter file::

    simulator:            # or /** , or /simulator
      ros__parameters:
        panels:
          model: flexible

Nested keys flatten to dotted names. Every value is checked for type, finiteness and range,
unknown keys are refused (with the closest known key suggested; a renamed key with its new
name), and the rules between keys are applied here and nowhere else
(:func:`_check_relations`: v_0 < v_1 of each clearance joint's friction ramp, Eq. 43; dt not
above the output period; joint keys only for existing joints). Each problem raises
:class:`ConfigError` whose message names the key, the value and the allowed range.
A scenario is named by a path or by its name (:func:`paths.scenario_path`).
"""
from __future__ import annotations

import difflib
import math
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from spacecraft_sim.config.paths import scenario_path
from spacecraft_sim.config.schema import (BY_NAME, JOINT_GROUP, JOINT_PREFIX, PARAMS, RENAMED,
                                          Param, joint_key, param_of, split_joint_key)
from spacecraft_sim.errors import ConfigError

NODE_NAMES = ('simulator', '/simulator', '/**')


class _Loader(yaml.SafeLoader):
    """YAML 1.1 reads '1e-4' as a string; ROS 2's parameter parser reads it as a double."""


_Loader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$'),
    list('-+0123456789'))


def _yaml(text: str):
    return yaml.load(text, Loader=_Loader)


class Config(dict):
    """A validated, complete configuration: flat dotted keys -> values (joint keys expanded)."""

    @property
    def n_panels(self) -> int:
        return self['panels.count']

    def joint(self, k: int, name: str) -> Any:
        return self[joint_key(k, name)]

    def replace(self, **changes: Any) -> 'Config':
        """A new validated Config with some keys changed (dotted keys via ``**{'a.b': v}``);
        a group key ``joint_k.<name>`` changes joints 2 .. n unless a change names the joint."""
        values = dict(self)
        for key, value in changes.items():
            joint = split_joint_key(key)
            if joint is not None and joint[0] is None:
                for k in range(2, self.n_panels + 1):
                    values.pop(joint_key(k, joint[1]), None)
            values[key] = value
        return validate(values)


def flatten(tree: Mapping, prefix: str = '') -> dict[str, Any]:
    """{'a': {'b': 1}} -> {'a.b': 1}."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            flat.update(flatten(value, name + '.'))
        else:
            flat[name] = value
    return flat


def read_parameter_file(path: str | Path) -> dict[str, Any]:
    """The flat parameters of the simulator node in a ROS 2 parameter YAML file."""
    path = Path(path)
    try:
        doc = _yaml(path.read_text())
    except OSError as exc:
        raise ConfigError(f'cannot read configuration file {str(path)!r}: {exc.strerror}') from None
    except yaml.YAMLError as exc:       # one line: problem and position, no source excerpt
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
        what = getattr(exc, 'problem', None) or type(exc).__name__
        raise ConfigError(f'configuration file {str(path)!r} is not valid YAML{where}: '
                          f'{what}') from None
    if not isinstance(doc, Mapping):
        raise ConfigError(f'configuration file {str(path)!r} must hold a mapping '
                          f"'simulator: {{ros__parameters: {{...}}}}'")
    flat: dict[str, Any] = {}
    for node in NODE_NAMES:
        block = doc.get(node)
        if isinstance(block, Mapping) and isinstance(block.get('ros__parameters'), Mapping):
            flat.update(flatten(block['ros__parameters']))
    if not flat and doc:
        raise ConfigError(f"configuration file {str(path)!r} has no 'simulator: ros__parameters:' "
                          f'block (found top-level keys {sorted(map(str, doc))})')
    return flat


def parse_override(text: str) -> tuple[str, Any]:
    """'joint_1.model=clearance' -> ('joint_1.model', 'clearance'); the value is YAML-typed."""
    key, eq, raw = text.partition('=')
    if not eq or not key.strip():
        raise ConfigError(f'override {text!r} must have the form key=value')
    try:
        value = _yaml(raw) if raw.strip() else raw
    except yaml.YAMLError:
        value = raw
    return key.strip(), value


def load_config(path: str | Path | None = None, overrides: Mapping[str, Any] | None = None,
                ) -> Config:
    """Defaults, then the scenario's parameters, then ``overrides``; validated as a whole.

    ``path`` is a parameter file or a scenario name, found by :func:`paths.scenario_path`."""
    values: dict[str, Any] = read_parameter_file(scenario_path(path)) if path is not None else {}
    values.update(overrides or {})
    return validate(values)


def _allowed(param: Param) -> str:
    unit = f' {param.unit}' if param.unit not in ('-', '') else ''
    return f'allowed {param.range_text()}{unit} ({param.description})'


def _fail(key: str, value: Any, param: Param, why: str) -> ConfigError:
    return ConfigError(f'parameter {key!r} = {value!r} {why}: {_allowed(param)}.')


def check_value(key: str, value: Any, param: Param) -> Any:
    """The value converted to the parameter's type, or ConfigError naming key, value, range."""
    if param.type is bool:
        if not isinstance(value, bool):
            raise _fail(key, value, param, 'is not a boolean')
        return value
    if param.type is str:
        if not isinstance(value, str):
            raise _fail(key, value, param, 'is not a string')
        if param.choices and value not in param.choices:
            raise _fail(key, value, param, 'is not a known choice')
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(key, value, param, f'is not a {"whole " if param.type is int else ""}number')
    if param.type is int:
        if isinstance(value, float) and not value.is_integer():
            raise _fail(key, value, param, 'is not a whole number')
        value = int(value)
    else:
        value = float(value)
        if not math.isfinite(value):
            raise _fail(key, value, param, 'is not finite')
    lo, hi = param.low, param.high
    if lo is not None and (value < lo or (param.low_open and value == lo)):
        raise _fail(key, value, param, 'is out of range')
    if hi is not None and (value > hi or (param.high_open and value == hi)):
        raise _fail(key, value, param, 'is out of range')
    return value


def _unknown(key: str, value: Any) -> ConfigError:
    if key in RENAMED:
        new = RENAMED[key]
        scope = ' (joints 2 .. panels.count)' if new.startswith(JOINT_GROUP) else ''
        return ConfigError(f'parameter {key!r} = {value!r} was renamed to {new!r}{scope}: '
                           f'{_allowed(param_of(new))}.')
    known = [p.name for p in PARAMS]
    names = [n.replace('{k}', i) for n in known for i in ('1', 'k')]
    close = difflib.get_close_matches(key, known + names, n=1)
    hint = f' Did you mean {close[0]!r}?' if close else ''
    return ConfigError(f'parameter {key!r} = {value!r} is not a known parameter.{hint} '
                       f'Known parameters are listed in the README (Parameters).')


def defaults(n_panels: int) -> dict[str, Any]:
    """The schema's defaults for a chain of n panels (joint keys expanded, joint 1's own)."""
    out: dict[str, Any] = {}
    for p in PARAMS:
        if p.name.startswith(JOINT_PREFIX):
            tail = p.name[len(JOINT_PREFIX):]
            for k in range(1, n_panels + 1):
                out[joint_key(k, tail)] = p.for_joint(joint_key(k, tail), k).default
        else:
            out[p.name] = p.default
    return out


def validate(values: Mapping[str, Any]) -> Config:
    """A complete Config from partial values, or ConfigError for the first problem found.

    A group key ``joint_k.<name>`` sets the joints 2 .. n that ``values`` does not name
    themselves, so ``joint_<i>.<name>`` wins over it whatever the order of ``values``."""
    raw = dict(values)
    count_param = BY_NAME['panels.count']
    n = check_value('panels.count', raw.get('panels.count', count_param.default), count_param)
    out = Config(defaults(n))
    origin: dict[str, str] = {}             # concrete joint key -> the group key that set it
    for key, value in raw.items():
        param = param_of(key)
        if param is None:
            raise _unknown(key, value)
        joint = split_joint_key(key)
        if joint is not None and joint[0] is not None and not 1 <= joint[0] <= n:
            raise ConfigError(f'parameter {key!r} = {value!r} names joint {joint[0]}, but the '
                              f'chain has panels.count = {n} joints: allowed joint_1 .. '
                              f'joint_{n}.')
        value = check_value(key, value, param)
        if joint is None or joint[0] is not None:
            out[key] = value
            continue
        for k in range(2, n + 1):           # group key
            if joint_key(k, joint[1]) not in raw:
                out[joint_key(k, joint[1])] = value
                origin[joint_key(k, joint[1])] = key
    _check_relations(out, origin)
    return out


def _named(key: str, origin: Mapping[str, str]) -> str:
    return f'{key!r}' + (f' (set by {origin[key]!r})' if key in origin else '')


def _check_relations(cfg: Config, origin: Mapping[str, str]) -> None:
    """The rules between keys; the one place each is checked."""
    if cfg['dt'] > cfg['output_period']:
        raise ConfigError(f"parameter 'dt' = {cfg['dt']!r} is larger than 'output_period' = "
                          f"{cfg['output_period']!r}: allowed (0, output_period] s.")
    for k in range(1, cfg.n_panels + 1):
        v0, v1 = joint_key(k, 'v0'), joint_key(k, 'v1')
        if cfg[v0] >= cfg[v1]:
            raise ConfigError(f'parameter {_named(v0, origin)} = {cfg[v0]!r} must be below '
                              f'{_named(v1, origin)} = {cfg[v1]!r}: allowed [0, v1) m/s '
                              f'(friction ramp of Eq. 43).')
