"""The clearance-joint contact law (paper Sec. 4, Eqs. 31-43) on 2-vectors, for the model.

The law itself is ``laws.contact_law`` (penetration, Lankarani-Nikravesh normal force of
Eq. 39, onset rate of Eq. 40, modified Coulomb friction of Eqs. 42-43, the single contact
point of model-spec "Joints" and the moments of Eq. 38 about it). This module adds what
the law is parametrised by and the vector interface the model and the tests use:

* :class:`ClearanceParams`: radii, stiffness K (Eq. 41 from the joint materials,
  K = 4 / (3 pi (s_j + s_b)) sqrt(R_j R_b / (R_b - R_j)), s_k = (1 - nu_k^2) / (pi E_k),
  or set directly), restitution C_e, friction c_f, v_0, v_1, the onset-rate floor;
* :class:`ContactState`: the onset bookkeeping of one joint (rules 'paper', Eq. 40:
  the rate at the first accepted step with delta > 0; 'interpolate': the rate linearly
  interpolated to the crossing delta = 0);
* :func:`contact_force` / :func:`contact_jacobian`: F on the journal (-F on the bearing),
  the centre moments M_j, M_b, and the analytic 4 x 10 Jacobian with rows OUTPUTS =
  (F_x, F_y, M_j, M_b) and columns INPUTS = (r_b, r_j, v_b, v_j, omega_b, omega_j),
  including the onset rate's dependence on the trial state at an onset step.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple, Union

import numpy as np

from spacecraft_sim.config.materials import MATERIALS  # (E [Pa], nu) by material name
from spacecraft_sim.errors import ConfigError
from spacecraft_sim.model import laws

OUTPUTS = ('F_x', 'F_y', 'M_j', 'M_b')
INPUTS = ('r_b_x', 'r_b_y', 'r_j_x', 'r_j_y', 'v_b_x', 'v_b_y', 'v_j_x', 'v_j_y',
          'omega_b', 'omega_j')
#: column slices of the Jacobian per input block
COLS = {'r_b': slice(0, 2), 'r_j': slice(2, 4), 'v_b': slice(4, 6), 'v_j': slice(6, 8),
        'omega_b': slice(8, 9), 'omega_j': slice(9, 10)}
#: row slices of the Jacobian per output block
ROWS = {'F': slice(0, 2), 'M_j': slice(2, 3), 'M_b': slice(3, 4)}


def _check_radii(R_j: float, R_b: float) -> None:
    if not R_b > R_j > 0.0:
        raise ConfigError(f'journal radius R_j = {R_j!r} m, bearing radius R_b = {R_b!r} m: '
                          'allowed R_b > R_j > 0')


def compliance(E: float, nu: float) -> float:
    """Material parameter s_k = (1 - nu^2) / (pi E) of Eq. 41 [1/Pa]."""
    return (1.0 - nu * nu) / (math.pi * E)


def stiffness_eq41(R_j: float, R_b: float, E_j: float, nu_j: float, E_b: float,
                   nu_b: float) -> float:
    """Contact stiffness K [N/m^1.5] of Eq. 41 for a journal in a bearing (R_b > R_j)."""
    _check_radii(R_j, R_b)
    s = compliance(E_j, nu_j) + compliance(E_b, nu_b)
    return 4.0 / (3.0 * math.pi * s) * math.sqrt(R_j * R_b / (R_b - R_j))


def material_stiffness(journal: str = 'steel', bearing: str = 'brass', R_j: float = 0.0100,
                       R_b: float = 0.0102) -> float:
    """Eq. 41 for named materials of MATERIALS ('steel', 'brass', 'aluminium')."""
    E_j, nu_j = MATERIALS[journal]
    E_b, nu_b = MATERIALS[bearing]
    return stiffness_eq41(R_j, R_b, E_j, nu_j, E_b, nu_b)


@dataclass(frozen=True)
class ClearanceParams:
    """Parameters of one clearance joint; defaults are the reference steel-brass joint."""
    R_j: float = 0.0100
    R_b: float = 0.0102
    K: float = 0.0  # N/m^1.5; 0 -> steel journal in brass bearing by Eq. 41
    C_e: float = 0.9
    c_f: float = 0.01
    v_0: float = 1e-4
    v_1: float = 1e-3
    delta_dot_minus_floor: float = 1e-4

    def __post_init__(self):
        _check_radii(self.R_j, self.R_b)
        if self.K <= 0.0:
            object.__setattr__(self, 'K', material_stiffness('steel', 'brass', self.R_j, self.R_b))

    @property
    def c(self) -> float:
        """Radial clearance c = R_b - R_j [m]."""
        return self.R_b - self.R_j

    @classmethod
    def from_materials(cls, journal: str = 'steel', bearing: str = 'brass', R_j: float = 0.0100,
                       clearance: float = 2e-4, K: float = 0.0, **kw) -> 'ClearanceParams':
        """Joint of journal radius R_j and radial clearance c; K = 0 -> Eq. 41 of the materials."""
        R_b = R_j + clearance
        if K <= 0.0:
            K = material_stiffness(journal, bearing, R_j, R_b)
        return cls(R_j=R_j, R_b=R_b, K=K, **kw)

    def with_(self, **kw) -> 'ClearanceParams':
        return replace(self, **kw)


class ContactState:
    """Onset bookkeeping for delta_dot_minus (Eq. 40) of one joint, owned by the integrator.

    ``st`` = (in contact 0/1, frozen onset rate, last accepted delta, its rate) is the state
    of ``laws.onset_rate`` / ``laws.onset_accept``. Call ``onset_rate`` (or pass the state
    as ``onset`` to contact_force/contact_jacobian) for every trial evaluation of a step,
    and ``accept(delta, delta_dot)`` once the step converged. While the last accepted step
    was in contact the frozen onset rate is used. Otherwise the trial evaluation is a
    (potential) onset step and the rate follows the rule: 'paper' -> the trial penetration
    rate itself (Eq. 40: delta_dot(t_n+1)); 'interpolate' -> linear interpolation of
    delta_dot to delta = 0 between the last accepted step and the trial. ``accept``
    freezes that value at the first accepted step with delta > 0 and clears it when an
    accepted step has delta <= 0. Use ``copy`` to snapshot before a step that may be
    rejected.
    """

    def __init__(self, floor: float = 1e-4, rule: str = 'paper'):
        if rule not in ('paper', 'interpolate'):
            raise ConfigError(f"onset rule {rule!r}: allowed 'paper' or 'interpolate'")
        self.floor = float(floor)
        self.rule = rule
        self.st = np.array([0.0, math.nan, -math.inf, 0.0])

    @property
    def interpolate(self) -> bool:
        return self.rule == 'interpolate'

    @property
    def in_contact(self) -> bool:
        return bool(self.st[0])

    @in_contact.setter
    def in_contact(self, value: bool) -> None:
        self.st[0] = 1.0 if value else 0.0

    @property
    def delta_dot_minus(self):
        """The frozen onset rate while in contact, else None."""
        return float(self.st[1]) if self.st[0] else None

    @delta_dot_minus.setter
    def delta_dot_minus(self, value) -> None:
        self.st[1] = math.nan if value is None else float(value)

    @property
    def prev_delta(self) -> float:
        return float(self.st[2])

    @prev_delta.setter
    def prev_delta(self, value: float) -> None:
        self.st[2] = float(value)

    @property
    def prev_delta_dot(self) -> float:
        return float(self.st[3])

    @prev_delta_dot.setter
    def prev_delta_dot(self, value: float) -> None:
        self.st[3] = float(value)

    def copy(self) -> 'ContactState':
        s = ContactState(self.floor, self.rule)
        s.st[:] = self.st
        return s

    def law_parameters(self, p: ClearanceParams) -> np.ndarray:
        """The ``par`` vector of ``laws.contact_law`` for this state's floor and rule."""
        return np.array([p.R_j, p.R_b, p.K, p.C_e, p.c_f, p.v_0, p.v_1, self.floor,
                         1.0 if self.interpolate else 0.0])

    def onset_rate(self, delta: float, delta_dot: float):
        """(delta_dot_minus, d/d delta, d/d delta_dot) to use for a trial (delta, delta_dot)."""
        return laws.onset_rate(self.st, self.floor, self.interpolate, float(delta),
                               float(delta_dot))

    def accept(self, delta: float, delta_dot: float) -> bool:
        """Record a converged step's penetration and rate (freezes/clears the onset rate);
        True when contact started at this step."""
        return laws.onset_accept(self.st, self.floor, self.interpolate, float(delta),
                                 float(delta_dot))


Onset = Union[float, ContactState]


class ContactResult(NamedTuple):
    """Contact force of one evaluation; F acts on the journal at C, -F on the bearing."""
    F: np.ndarray            # (2,) force on the journal [N]
    M_j: float               # moment on the journal about its centre [N m]
    M_b: float               # moment on the bearing about its centre [N m]
    delta: float             # penetration e - c [m]
    delta_dot: float         # penetration rate [m/s]
    F_n: float               # normal force magnitude (>= 0) [N]
    F_t: float               # friction force along t on the journal [N]
    v_t: float               # sliding speed of Q relative to P along t [m/s]
    in_contact: bool
    n: np.ndarray            # (2,) unit eccentricity (zeros if e = 0)
    delta_dot_minus: float   # onset rate used (nan without contact)

    @property
    def moments(self):
        return self.M_j, self.M_b


class ContactJacobian(NamedTuple):
    """d(F_x, F_y, M_j, M_b) / d(r_b, r_j, v_b, v_j, omega_b, omega_j) as a 4 x 10 matrix."""
    J: np.ndarray
    result: ContactResult

    def block(self, output: str, input_: str) -> np.ndarray:
        """Sub-block, e.g. block('F', 'r_j') (2 x 2), block('M_b', 'omega_j') (1 x 1)."""
        return self.J[ROWS[output], COLS[input_]]


def _evaluate(r_b, v_b, omega_b, r_j, v_j, omega_j, p: ClearanceParams, onset: Onset,
              jac: bool):
    if isinstance(onset, ContactState):
        par, st = onset.law_parameters(p), onset.st
    else:      # a fixed onset rate: the state of a contact in progress with that rate
        par = ContactState(p.delta_dot_minus_floor).law_parameters(p)
        st = np.array([1.0, max(float(onset), p.delta_dot_minus_floor), math.nan, 0.0])
    dx, dy = float(r_j[0]) - float(r_b[0]), float(r_j[1]) - float(r_b[1])
    e = math.hypot(dx, dy)
    J = np.zeros((4, 10))
    Fx, Fy, M_j, M_b, delta, rate, F_n, F_t, v_t, ddm, inside = laws.contact_law(
        par, st, dx, dy, float(v_j[0]) - float(v_b[0]), float(v_j[1]) - float(v_b[1]),
        float(omega_b), float(omega_j), J, jac)
    n = np.array([dx / e, dy / e]) if e > 0.0 else np.zeros(2)
    res = ContactResult(np.array([Fx, Fy]), M_j, M_b, delta, rate, F_n, F_t, v_t,
                        bool(inside), n, ddm)
    return res, (J if jac else None)


def contact_force(r_b, v_b, omega_b, r_j, v_j, omega_j, params: ClearanceParams,
                  onset: Onset) -> ContactResult:
    """Clearance-joint contact force and centre moments (see module docstring).

    ``onset``: the onset penetration rate delta_dot_minus [m/s] (floored), or the joint's
    ContactState, which supplies it by its rule.
    """
    return _evaluate(r_b, v_b, omega_b, r_j, v_j, omega_j, params, onset, False)[0]


def contact_jacobian(r_b, v_b, omega_b, r_j, v_j, omega_j, params: ClearanceParams,
                     onset: Onset) -> ContactJacobian:
    """Result and analytic 4 x 10 Jacobian d(F, M_j, M_b)/d(r_b, r_j, v_b, v_j, omega_b, omega_j).

    All zeros without contact.  With a ContactState at an onset trial, the dependence of
    delta_dot_minus on the trial delta and delta_dot is included.
    """
    res, J = _evaluate(r_b, v_b, omega_b, r_j, v_j, omega_j, params, onset, True)
    return ContactJacobian(J, res)
