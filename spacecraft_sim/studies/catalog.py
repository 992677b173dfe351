"""The paper's comparison studies (shared/model-spec.md, "Scenarios") as data.

A *study* is a named set of *runs*; a run is a scenario (a name that
:func:`spacecraft_sim.config.scenario_path` resolves, e.g. ``flexible_clearance``) plus
configuration overrides. Runs are identified by a key, so a run shared by several studies
(e.g. ``flexible_clearance`` is the 0.2 mm case of the clearance-size study, the steel-brass
case of the material study and the "off" case of the control study) is simulated once. Every
run is sampled every ``SAMPLE`` s into a time history: a dict of arrays named by
:data:`CHANNELS`.
"""
from __future__ import annotations

from dataclasses import dataclass

from spacecraft_sim.config import scenario_path
from spacecraft_sim.errors import ConfigError

SAMPLE = 0.01          # s, output period of the studies' time histories
DURATION = 24.0        # s, the paper's simulated span
CHANNELS = ('t', 'x', 'y', 'yaw', 'yaw_rate', 'theta1', 'theta2', 'ccl_torque', 'hub_torque',
            'hub_fx', 'hub_fy', 'control_torque', 'contact1', 'contact2', 'pen1', 'pen2')


@dataclass(frozen=True)
class Run:
    key: str                   # unique id of the simulation (file name of its history)
    config: str                # scenario name or file (spacecraft_sim.config.scenario_path)
    overrides: tuple = ()      # ((key, value), ...) on top of the file

    def label(self) -> str:
        return self.key.replace('_', '-')


def _clr(k: int, c: float, jm: str = 'steel', bm: str = 'brass') -> tuple:
    return ((f'joint_{k}.model', 'clearance'), (f'joint_{k}.clearance', c),
            (f'joint_{k}.journal_material', jm), (f'joint_{k}.bearing_material', bm))


RIGID_IDEAL = Run('rigid_ideal', 'rigid_ideal')
RIGID_CLEARANCE = Run('rigid_clearance', 'rigid_clearance')
FLEX_IDEAL = Run('flexible_ideal', 'flexible_ideal')
FLEX_CLEARANCE = Run('flexible_clearance', 'flexible_clearance')
PD = (('control.mode', 'pd'),)


@dataclass
class Study:
    name: str
    title: str
    figures: str                        # the paper's figures it reproduces
    runs: list                          # [(legend label, Run)]
    reference: Run | None = None        # ideal-joint run for relative yaw increments
    notes: str = ''


STUDIES: dict[str, Study] = {s.name: s for s in (
    Study('attitude', 'Effects on spacecraft attitude (rigid/flexible x ideal/clearance)',
          'Figs. 8-13',
          [('rigid-ideal', RIGID_IDEAL), ('rigid-clearance', RIGID_CLEARANCE),
           ('flexible-ideal', FLEX_IDEAL), ('flexible-clearance', FLEX_CLEARANCE)]),
    Study('clearance_number', 'Effects of clearance number (rigid panels)', 'Figs. 14-15',
          [('0.0-0.2 mm', Run('rigid_clr_0.0-0.2', 'rigid_ideal', _clr(2, 2e-4))),
           ('0.2-0.0 mm', Run('rigid_clr_0.2-0.0', 'rigid_ideal', _clr(1, 2e-4))),
           ('0.2-0.2 mm', RIGID_CLEARANCE)],
          reference=RIGID_IDEAL),
    Study('clearance_size', 'Effects of clearance size (flexible panels, both joints)',
          'Figs. 16-17',
          [('0.05 mm', Run('flexible_clr_0.05mm', 'flexible_ideal',
                           _clr(1, 5e-5) + _clr(2, 5e-5))),
           ('0.2 mm', FLEX_CLEARANCE),
           ('0.5 mm', Run('flexible_clr_0.5mm', 'flexible_ideal',
                          _clr(1, 5e-4) + _clr(2, 5e-4)))],
          reference=FLEX_IDEAL,
          notes='R_b changes, R_j = 10 mm fixed; K follows Eq. 41 and so falls as c grows.'),
    Study('material', 'Effects of local material (flexible panels, 0.2 mm at both joints)',
          'Figs. 18-19',
          [('steel-brass', FLEX_CLEARANCE),
           ('steel-steel', Run('flexible_clr_steel', 'flexible_ideal',
                               _clr(1, 2e-4, 'steel', 'steel') + _clr(2, 2e-4, 'steel', 'steel'))),
           ('aluminium-aluminium', Run('flexible_clr_aluminium', 'flexible_ideal',
                                       _clr(1, 2e-4, 'aluminium', 'aluminium')
                                       + _clr(2, 2e-4, 'aluminium', 'aluminium')))],
          reference=FLEX_IDEAL),
    Study('control', 'PD attitude control on/off (clearance joints)', 'Figs. 20-23',
          [('rigid, no control', RIGID_CLEARANCE),
           ('rigid, PD control', Run('rigid_clearance_pd', 'rigid_clearance', PD)),
           ('flexible, no control', FLEX_CLEARANCE),
           ('flexible, PD control', Run('flexible_clearance_pd', 'flexible_clearance',
                                        PD)),
           ('rigid ideal, no control', RIGID_IDEAL),
           ('rigid ideal, PD control', Run('rigid_ideal_pd', 'rigid_ideal', PD)),
           ('flexible ideal, no control', FLEX_IDEAL),
           ('flexible ideal, PD control', Run('flexible_ideal_pd', 'flexible_ideal', PD))],
          notes='The ideal-joint pairs are an addition to the paper (which uses clearance joints); '
                'they are cheap enough to run the full span.'),
)}


def study_runs(names) -> list:
    """The distinct runs of the named studies (references included), in a stable order."""
    seen: dict[str, Run] = {}
    for n in names:
        s = STUDIES[n]
        for _, r in s.runs + ([('ref', s.reference)] if s.reference else []):
            seen.setdefault(r.key, r)
    return list(seen.values())


def resolve(name: str) -> list:
    """'all' or a study name (or comma-separated names) -> study names; ConfigError if unknown."""
    if name == 'all':
        return list(STUDIES)
    names = [n.strip() for n in name.split(',') if n.strip()]
    for n in names:
        if n not in STUDIES:
            raise ConfigError(f"unknown study {n!r}: allowed all, {', '.join(STUDIES)}")
    return names
