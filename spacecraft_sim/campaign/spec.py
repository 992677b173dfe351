"""A campaign specification: a base scenario, fixed overrides, dispersions, and the runs
they expand into.

A spec is a YAML file with one top-level mapping ``campaign``::

    campaign:
      name: tolerance                 # label of the report (default: the file's stem)
      base: rigid_clearance           # scenario name or file (config.scenario_path)
      set: {control.mode: pd}         # overrides applied to every run
      duration: 24.0                  # simulated seconds of every run (--duration overrides)
      seed: 1                         # seed of the random draws
      samples: 100                    # random draws per grid point (1 if there are none)
      timeout: 600                    # wall seconds per run; a run stopped there is 'timeout'
      metrics: [latch, yaw, contact, penetration, cost]   # the groups to collect (all)
      dispersions:
        joint_1.friction: {dist: uniform, low: 0.005, high: 0.02}
        control.kp: {dist: truncated_normal, mean: 1000, std: 100, low: 700, high: 1300}
        control.kd: {dist: normal, mean: 200, std: 10}
        joint_1.journal_material: {dist: choice, values: [steel, aluminium]}
        clearance: {dist: grid, keys: [joint_1.clearance, joint_2.clearance],
                    values: [5.0e-5, 2.0e-4]}
        material: {dist: grid, keys: [joint_1.journal_material, joint_1.bearing_material],
                   values: [[steel, brass], [steel, steel]]}

A dispersion's name is its configuration key unless it lists ``keys``; every key of a
dispersion takes the same drawn value, or, for a list value of one item per key, the item
of its own. ``grid`` dispersions multiply (their Cartesian product, in spec order); every
grid point gets the same ``samples`` random draws (common random numbers: the draws of
sample s are those of numpy's PCG64 seeded with ``seed``, taken per dispersion in spec
order, the same at every grid point). A truncated normal is drawn by inverse CDF.

Contract: :func:`load_spec` refuses, with a :class:`ConfigError` naming the key, an unknown
spec key, an unknown configuration key, a value outside the key's allowed range (grid values,
choice values, the bounds of uniform and truncated-normal draws, and every drawn value: each
run's configuration is validated by the scenario schema, ``config.loader``), an empty range
(no grid values, low >= high, std <= 0) and a sample count that is not a whole number >= 1.
It imports nothing beyond ``config``, so a bad spec is refused before the model or the
cluster is loaded. The configuration hash of a run (:func:`config_hash`) is the sha256 of
the canonical JSON of its resolved configuration, node-only keys (which no offline run
reads) left out: two runs of equal physics and span share one hash, whatever the file or
overrides they came from.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from statistics import NormalDist
from typing import Any

from spacecraft_sim.config import ConfigError, check_value, load_config, scenario_path
from spacecraft_sim.config.loader import read_parameter_file
from spacecraft_sim.config.schema import BY_NAME, param_of, template_of

SPEC_KEYS = ('name', 'base', 'set', 'duration', 'seed', 'samples', 'timeout', 'metrics',
             'dispersions')
DISTRIBUTIONS = {'grid': ('values',), 'choice': ('values',), 'uniform': ('low', 'high'),
                 'normal': ('mean', 'std'),
                 'truncated_normal': ('mean', 'std', 'low', 'high')}
#: metric groups (columns in ``metrics.columns``)
METRIC_GROUPS = ('latch', 'yaw', 'contact', 'penetration', 'cost')


@dataclass(frozen=True)
class Dispersion:
    name: str
    dist: str
    keys: tuple[str, ...]
    args: dict

    @property
    def is_grid(self) -> bool:
        return self.dist == 'grid'

    def assign(self, value) -> dict:
        """{key: value} of one level or draw (per-key items for a list value)."""
        if isinstance(value, (list, tuple)):
            return dict(zip(self.keys, value))
        return {k: value for k in self.keys}


@dataclass(frozen=True)
class RunSpec:
    """One run of a campaign: its index, the dispersed values, the full overrides on the
    base, its resolved configuration's hash."""

    run_id: int
    values: dict           # dispersed key -> value
    overrides: dict        # set + values + duration
    hash: str


@dataclass
class Spec:
    name: str
    base: str
    fixed: dict
    duration: float
    seed: int
    samples: int
    timeout: float | None
    metrics: tuple[str, ...]
    dispersions: list = field(default_factory=list)
    source: str = ''

    @property
    def dispersed_keys(self) -> list[str]:
        return [k for d in self.dispersions for k in d.keys]

    def with_duration(self, duration: float) -> 'Spec':
        value = check_value('duration', duration, BY_NAME['duration'])
        return Spec(**{**self.__dict__, 'duration': value})


def _fail(where: str, msg: str) -> ConfigError:
    return ConfigError(f'campaign spec {where}: {msg}')


def _number(where: str, value, low=None, whole=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise _fail(where, f'{value!r} is not a finite number')
    if whole and float(value) != int(value):
        raise _fail(where, f'{value!r} is not a whole number')
    if low is not None and value < low:
        raise _fail(where, f'{value!r} is below {low}: allowed [{low}, inf)')
    return int(value) if whole else float(value)


def _check_key(where: str, key: str, value) -> None:
    if not isinstance(key, str) or template_of(key) is None:
        # the loader's message (closest known key, renamed keys)
        try:
            load_config(None, {key: value})
        except ConfigError as exc:
            raise _fail(where, str(exc)) from None
        raise _fail(where, f'{key!r} is not a configuration key')
    if param_of(key).node_only:
        raise _fail(where, f'{key!r} is read by a ROS node only, not by an offline run')


def _in_range(name: str, key: str, value, what: str):
    try:
        return check_value(key, value, param_of(key))
    except ConfigError as exc:
        raise _fail(f'dispersion {name!r} ({what})', str(exc)) from None


def _dispersion(name: str, body) -> Dispersion:
    where = f'dispersion {name!r}'
    if not isinstance(body, dict) or 'dist' not in body:
        raise _fail(where, "must be a mapping with 'dist': one of " + ', '.join(DISTRIBUTIONS))
    dist = body['dist']
    if dist not in DISTRIBUTIONS:
        raise _fail(where, f'dist {dist!r} is not known: allowed ' + ', '.join(DISTRIBUTIONS))
    keys = body.get('keys', [name])
    if isinstance(keys, str):
        keys = [keys]
    if not isinstance(keys, list) or not keys:
        raise _fail(where, "'keys' must be a non-empty list of configuration keys")
    shown = {n: v for n, v in body.items() if n not in ('dist', 'keys')}
    for k in keys:
        _check_key(where, k, f'{dist} {shown}')
    need = DISTRIBUTIONS[dist]
    extra = set(body) - {'dist', 'keys', *need}
    if extra:
        raise _fail(where, f'unknown field(s) {sorted(extra)}: allowed dist, keys, '
                    + ', '.join(need))
    missing = [n for n in need if n not in body]
    if missing:
        raise _fail(where, f'{dist} needs ' + ', '.join(missing))
    args = {n: body[n] for n in need}
    if dist in ('grid', 'choice'):
        values = args['values']
        if not isinstance(values, list) or not values:
            raise _fail(where, 'empty range: values must be a non-empty list')
        for v in values:
            items = v if isinstance(v, list) and len(keys) > 1 else [v] * len(keys)
            if len(items) != len(keys):
                raise _fail(where, f'value {v!r} has {len(items)} items for {len(keys)} keys')
            for k, item in zip(keys, items):
                _in_range(name, k, item, f'value {v!r}')
        return Dispersion(name, dist, tuple(keys), args)
    for n in need:
        args[n] = _number(f'{where} {n}', args[n])
    if 'std' in args and args['std'] <= 0:
        raise _fail(f'{where} std', f"{args['std']!r}: empty range, allowed (0, inf)")
    if 'low' in args:
        if args['low'] >= args['high']:
            raise _fail(where, f"empty range: low = {args['low']!r} is not below "
                        f"high = {args['high']!r}")
        for k in keys:
            if param_of(k).type not in (int, float):
                raise _fail(where, f'{k!r} is not a number: use grid or choice')
            _in_range(name, k, args['low'], 'low')
            _in_range(name, k, args['high'], 'high')
    for k in keys:
        if param_of(k).type is not float:
            raise _fail(where, f'{k!r} is not a real number: use grid or choice')
    return Dispersion(name, dist, tuple(keys), args)


def parse_spec(doc, source: str = '<spec>') -> Spec:
    """A validated Spec from the parsed YAML document (see the module docstring)."""
    if not isinstance(doc, dict) or not isinstance(doc.get('campaign'), dict) or len(doc) != 1:
        raise ConfigError(f"campaign spec {source!r} must hold one mapping 'campaign: {{...}}'")
    c = doc['campaign']
    unknown = [k for k in c if k not in SPEC_KEYS]
    if unknown:
        raise _fail(f'key {unknown[0]!r}', 'is not known: allowed ' + ', '.join(SPEC_KEYS))
    if 'base' not in c:
        raise _fail("key 'base'", 'is missing (a scenario name or file)')
    base = str(scenario_path(c['base']))
    fixed = c.get('set') or {}
    if not isinstance(fixed, dict):
        raise _fail("key 'set'", 'must be a mapping of configuration keys to values')
    for k, v in fixed.items():
        _check_key("key 'set'", k, v)
    base_cfg = load_config(base, fixed)
    duration = check_value('duration', c.get('duration', base_cfg['duration']),
                           BY_NAME['duration'])
    samples = _number("key 'samples'", c.get('samples', 1), whole=True)
    if samples < 1:
        raise _fail("key 'samples'", f'{samples!r} is not a sample count: allowed 1, 2, ...')
    seed = _number("key 'seed'", c.get('seed', 0), low=0, whole=True)
    timeout = c.get('timeout')
    if timeout is not None:
        timeout = _number("key 'timeout'", timeout)
        if timeout <= 0:
            raise _fail("key 'timeout'", f'{timeout!r}: allowed (0, inf) s')
    metrics = c.get('metrics', list(METRIC_GROUPS))
    if not isinstance(metrics, list) or not metrics:
        raise _fail("key 'metrics'", 'must be a non-empty list of ' + ', '.join(METRIC_GROUPS))
    for m in metrics:
        if m not in METRIC_GROUPS:
            raise _fail("key 'metrics'", f'{m!r} is not known: allowed ' + ', '.join(METRIC_GROUPS))
    body = c.get('dispersions') or {}
    if not isinstance(body, dict):
        raise _fail("key 'dispersions'", 'must be a mapping name -> {dist: ...}')
    disp = [_dispersion(str(n), b) for n, b in body.items()]
    seen: dict[str, str] = {}
    for d in disp:
        for k in d.keys:
            if k in seen:
                raise _fail(f'dispersion {d.name!r}', f'{k!r} is dispersed by {seen[k]!r} too')
            seen[k] = d.name
    if samples > 1 and not any(not d.is_grid for d in disp):
        raise _fail("key 'samples'", f'{samples} samples but no random dispersion')
    name = str(c.get('name') or Path(source).stem)
    return Spec(name, base, dict(fixed), duration, seed, samples, timeout, tuple(metrics),
                disp, source)


def load_spec(path: str | Path) -> Spec:
    """Read and validate a spec file; also expands it (:func:`expand`), so every run's
    configuration is checked before the caller starts any."""
    import yaml
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ConfigError(f'cannot read campaign spec {str(path)!r}: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        raise ConfigError(f'campaign spec {str(path)!r} is not valid YAML: {exc}') from None
    spec = parse_spec(doc, str(path))
    expand(spec)
    return spec


def _draws(spec: Spec) -> list[dict]:
    """Per sample s, {dispersion name: value} of the random dispersions."""
    import numpy as np
    rand = [d for d in spec.dispersions if not d.is_grid]
    rng = np.random.Generator(np.random.PCG64(spec.seed))
    cols = {}
    n = spec.samples
    for d in rand:
        a = d.args
        if d.dist == 'uniform':
            cols[d.name] = [float(x) for x in rng.uniform(a['low'], a['high'], n)]
        elif d.dist == 'normal':
            cols[d.name] = [float(x) for x in rng.normal(a['mean'], a['std'], n)]
        elif d.dist == 'truncated_normal':
            nd = NormalDist(a['mean'], a['std'])
            lo, hi = nd.cdf(a['low']), nd.cdf(a['high'])
            if not hi > lo:
                raise _fail(f'dispersion {d.name!r}', 'empty range: [low, high] holds no '
                            'probability of the normal distribution')
            cols[d.name] = [min(max(nd.inv_cdf(lo + u * (hi - lo)), a['low']), a['high'])
                            for u in rng.uniform(0.0, 1.0, n)]
        else:   # choice
            idx = rng.integers(0, len(a['values']), n)
            cols[d.name] = [a['values'][int(i)] for i in idx]
    return [{name: col[s] for name, col in cols.items()} for s in range(n)]


def canonical(cfg: dict) -> dict:
    """The resolved configuration without the node-only keys (what an offline run reads)."""
    out = {}
    for k, v in cfg.items():
        p = template_of(k)
        if p is None or not p.node_only:
            out[k] = v
    return out


def config_hash(cfg: dict) -> str:
    text = json.dumps(canonical(cfg), sort_keys=True, separators=(',', ':'))
    return hashlib.sha256(text.encode()).hexdigest()


def expand(spec: Spec) -> list[RunSpec]:
    """Every run of the spec, in order: grid points (product, spec order) x samples; the
    run id is the index in that order. A run whose configuration equals an earlier one's
    (same hash: e.g. a choice drawn twice alike) is left out, so each configuration runs
    once. Each run's configuration is validated (ConfigError names the dispersion and key)."""
    from spacecraft_sim.config import validate
    base_values = read_parameter_file(spec.base)
    grids = [d for d in spec.dispersions if d.is_grid]
    draws = _draws(spec)
    runs, seen = [], set()
    index = -1
    for point in itertools.product(*[d.args['values'] for d in grids]):
        for draw in draws:
            index += 1
            values: dict[str, Any] = {}
            for d, v in zip(grids, point):
                values.update(d.assign(v))
            for d in spec.dispersions:
                if d.name in draw:
                    values.update(d.assign(draw[d.name]))
            overrides = {**spec.fixed, **values, 'duration': spec.duration}
            try:
                cfg = validate({**base_values, **overrides})
            except ConfigError as exc:
                owner = next((d.name for d in spec.dispersions
                              for k in d.keys if repr(k) in str(exc)), None)
                where = f'dispersion {owner!r}' if owner else f'run {index}'
                raise _fail(where, f'{exc} (values {values})') from None
            h = config_hash(cfg)
            if h not in seen:
                seen.add(h)
                runs.append(RunSpec(index, values, overrides, h))
    return runs
