"""Load, override and validate scenario configurations against the schema (``schema.py``).

A scenario file is a ROS 2 parameter file::

    simulator:            # or /** , or /simulator
      ros__parameters:
        panels:
          model: flexible

Nested keys flatten to dotted names. Every value is checked for type, finiteness and range,
unknown keys are refused (with the closest known key suggested), and cross-key rules are
applied (v_0 < v_1, dt not above the output period, joint keys only for existing joints).
Each problem raises :class:`ConfigError` whose message names the key, the value and the
allowed range.
"""
from __future__ import annotations

import difflib
import math
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from spacecraft_sim.config.schema import BY_NAME, JOINT_PREFIX, PARAMS, Param, joint_key, template_of

NODE_NAMES = ('simulator', '/simulator', '/**')


class _Loader(yaml.SafeLoader):
    """YAML 1.1 reads '1e-4' as a string; ROS 2's parameter parser reads it as a double."""


_Loader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$'),
    list('-+0123456789'))


def _yaml(text: str):
    return yaml.load(text, Loader=_Loader)


from spacecraft_sim.errors import ConfigError  # noqa: E402  (re-exported)


class Config(dict):
    """A validated, complete configuration: flat dotted keys -> values (joint keys expanded)."""

    @property
    def n_panels(self) -> int:
        return self['panels.count']

    def joint(self, k: int, name: str) -> Any:
        return self[joint_key(k, name)]

    def replace(self, **changes: Any) -> 'Config':
        """A new validated Config with some keys changed (dotted keys via ``**{'a.b': v}``)."""
        return validate({**self, **changes})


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
    """Defaults, then the file's parameters, then ``overrides``; validated as a whole."""
    values: dict[str, Any] = read_parameter_file(path) if path is not None else {}
    values.update(overrides or {})
    return validate(values)


def _fail(key: str, value: Any, param: Param, why: str) -> ConfigError:
    return ConfigError(f'parameter {key!r} = {value!r} {why}: allowed {param.range_text()}'
                       f'{" " + param.unit if param.unit not in ("-", "") else ""} '
                       f'({param.description}).')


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
    known = [p.name for p in PARAMS]
    close = difflib.get_close_matches(key, known + [p.replace('{k}', '1') for p in known], n=1)
    hint = f' Did you mean {close[0]!r}?' if close else ''
    return ConfigError(f'parameter {key!r} = {value!r} is not a known parameter.{hint} '
                       f'Known parameters are listed in the README (Parameters).')


def validate(values: Mapping[str, Any]) -> Config:
    """A complete Config from partial values, or ConfigError for the first problem found."""
    raw = dict(values)
    count_param = BY_NAME['panels.count']
    n = check_value('panels.count', raw.get('panels.count', count_param.default), count_param)
    out = Config()
    for p in PARAMS:
        if p.name.startswith(JOINT_PREFIX):
            for k in range(1, n + 1):
                out[joint_key(k, p.name[len(JOINT_PREFIX):])] = p.default
        else:
            out[p.name] = p.default
    for key, value in raw.items():
        param = template_of(key)
        if param is None:
            raise _unknown(key, value)
        if param.name.startswith(JOINT_PREFIX):
            k = int(key.split('.')[0][6:])
            if not 1 <= k <= n:
                raise ConfigError(f'parameter {key!r} = {value!r} names joint {k}, but the chain '
                                  f'has panels.count = {n} joints: allowed joint_1 .. joint_{n}.')
        out[key] = check_value(key, value, param)
    _check_relations(out)
    return out


def _check_relations(cfg: Config) -> None:
    """Rules between keys."""
    if cfg['dt'] > cfg['output_period']:
        raise ConfigError(f"parameter 'dt' = {cfg['dt']!r} is larger than output_period = "
                          f"{cfg['output_period']!r}: allowed (0, output_period] s.")
    for k in range(1, cfg.n_panels + 1):
        v0, v1 = cfg.joint(k, 'v0'), cfg.joint(k, 'v1')
        if v0 >= v1:
            raise ConfigError(f'parameter {joint_key(k, "v0")!r} = {v0!r} must be below '
                              f'{joint_key(k, "v1")} = {v1!r}: allowed [0, v1) m/s.')
