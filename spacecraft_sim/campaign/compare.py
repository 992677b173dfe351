"""Campaign runs against the studies' runs (``studies.catalog``).

:func:`study_matches` pairs each run of the named studies with the campaign run of the same
physics: equal resolved configurations once the solver settings (``solver.*``), the span
and the node-only keys are left out. The pair also lists the solver keys in which the two
differ (none when the campaign reproduces the study's run exactly). :func:`printed` reads
the latch times and 20-24 s mean yaws that ``docs/results/results.md`` prints per run key,
with their digits (without the '+- uncertainty' that follows them), and :func:`same_digits` compares a value at those digits.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from spacecraft_sim.campaign.spec import canonical

LATCH_HEAD, YAW_HEAD = 'latch t1, t2 (s)', '20-24 s mean yaw (rad)'


@dataclass
class Match:
    study_run: object          # studies.catalog.Run
    run: object                # spec.RunSpec
    solver_diff: dict          # key -> (study value, campaign value)


def _physics(cfg: dict) -> dict:
    return {k: v for k, v in canonical(cfg).items()
            if not k.startswith('solver.') and k != 'duration'}


def study_matches(spec, runs, names) -> tuple[list[Match], list]:
    """(matches, study runs with no campaign run of their physics) for the named studies."""
    from spacecraft_sim.config import load_config, scenario_path
    from spacecraft_sim.studies.catalog import study_runs
    cfgs = [(r, load_config(spec.base, r.overrides)) for r in runs]
    phys = [(r, _physics(c), c) for r, c in cfgs]
    matches, missing = [], []
    for sr in study_runs(names):
        scfg = load_config(scenario_path(sr.config), sr.settings())
        p = _physics(scfg)
        hit = next(((r, c) for r, q, c in phys if q == p), None)
        if hit is None:
            missing.append(sr)
            continue
        r, c = hit
        diff = {k: (scfg[k], c[k]) for k in scfg if k.startswith('solver.') and scfg[k] != c[k]}
        matches.append(Match(sr, r, diff))
    return matches, missing


def printed(results_md: str | Path) -> dict:
    """run key -> {'latch': [str, str], 'mean_yaw': str} as results.md prints them."""
    out = {}
    cols = None
    for line in Path(results_md).read_text().splitlines():
        if not line.startswith('|'):
            cols = None if not line.strip() else cols
            continue
        cells = [c.strip() for c in line.strip().strip('|').split('|')]
        if LATCH_HEAD in cells and YAW_HEAD in cells:
            cols = (cells.index(LATCH_HEAD), cells.index(YAW_HEAD))
            continue
        m = re.search(r'\(`([^`]+)`\)', cells[0])
        if cols is None or m is None:
            continue
        out[m.group(1)] = {'latch': [_value(s) for s in cells[cols[0]].split(',')],
                           'mean_yaw': _value(cells[cols[1]])}
    return out


def _value(cell: str) -> str:
    """The printed value of a cell, without its '+- uncertainty'."""
    return cell.split('+-')[0].strip()


def digits(text: str) -> int:
    return len(text.split('.')[1]) if '.' in text else 0


def same_digits(value: float, text: str) -> bool:
    """``value`` printed with the decimals of ``text`` is ``text`` (NaN prints as n/a/never)."""
    if value != value:
        return text in ('n/a', 'never', 'nan')
    shown = f'{value:.{digits(text)}f}'
    return shown == text or (shown.lstrip('-') == text.lstrip('-') and float(text) == 0.0)
