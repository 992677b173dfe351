"""Contact law of a planar revolute clearance joint (paper Sec. 4, Eqs. 31-43).

Pure functions of the two joint centres' positions and velocities and of the two
bodies' angular rates, independent of how the bodies are parametrised (NCF, ANCF).
World frame, 2-vectors, SI units; the cross product of 2-vectors is the scalar
``a x b = a_x b_y - a_y b_x``; ``omega x r = omega * rot90(r)``.

Geometry (Eqs. 31-34), bearing centre r_b, journal centre r_j:
    d = r_j - r_b,  e = |d|,  n = d / e,  t = rot90(n) = (-n_y, n_x),
    delta = e - c with c = R_b - R_j;  contact while delta > 0.
    P = r_b + R_b n (bearing material point),  Q = r_j + R_j n (journal point).
Penetration rate: delta_dot = n . (v_j - v_b).
Normal force (Eq. 39, Lankarani-Nikravesh, exponent 1.5):
    F_n = K delta^1.5 (1 + 3 (1 - C_e^2) delta_dot / (4 delta_dot_minus)),  clipped to F_n >= 0.
Stiffness (Eq. 41): K = 4 / (3 pi (s_j + s_b)) sqrt(R_j R_b / (R_b - R_j)), s_k = (1 - nu_k^2) / (pi E_k).
Friction (Eqs. 42-43, modified Coulomb): with the sliding speed of the material points
    v_t = (v_Q - v_P) . t = (v_j - v_b) . t + omega_j R_j - omega_b R_b
(the rotation terms that the paper's Eq. 35 omits are kept, after Flores et al.),
    F_t = -c_f c_d(|v_t|) F_n sign(v_t),  c_d = 0 / (|v_t| - v_0)/(v_1 - v_0) / 1.
Force on the JOURNAL: F = -F_n n + F_t t (normal pushes the journal back toward the
bearing centre, friction opposes the journal's sliding relative to the bearing); the
BEARING gets -F.  Both act at ONE point, the midpoint C = (P + Q)/2, so that no spurious
couple appears (model-spec "Joints"; Eq. 38 literally uses P and Q).  Moved to the centres
(Eq. 38 with that correction):
    M_j = (C - r_j) x F = lam_j F_t,   lam_j = (R_b + R_j - e)/2 = R_j - delta/2,
    M_b = (C - r_b) x (-F) = -lam_b F_t,  lam_b = (R_b + R_j + e)/2 = R_b + delta/2.

Onset rate delta_dot_minus (Eq. 40): see ContactState.  Default rule 'paper': the value is
the penetration rate at the first accepted step with delta > 0 after a step without
contact (the paper's Eq. 40); rule 'interpolate' takes the rate linearly interpolated
to the crossing delta = 0 between the last accepted step and the current one.
Either is floored at ``params.delta_dot_minus_floor`` (1e-4 m/s).

Jacobian (contact_jacobian): fully analytic, normal and friction parts, including the
dependence of delta_dot_minus on the trial state at an onset step.  Layout: a 4 x 10
matrix, rows OUTPUTS = (F_x, F_y, M_j, M_b), columns INPUTS =
(r_b x, r_b y, r_j x, r_j y, v_b x, v_b y, v_j x, v_j y, omega_b, omega_j); the kinks of
the clip F_n >= 0 and of the c_d ramp are one-sided (derivative of the active branch).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple, Union

import numpy as np

from spacecraft_sim.config.materials import MATERIALS  # (E [Pa], nu) by material name

OUTPUTS = ('F_x', 'F_y', 'M_j', 'M_b')
INPUTS = ('r_b_x', 'r_b_y', 'r_j_x', 'r_j_y', 'v_b_x', 'v_b_y', 'v_j_x', 'v_j_y',
          'omega_b', 'omega_j')
#: column slices of the Jacobian per input block
COLS = {'r_b': slice(0, 2), 'r_j': slice(2, 4), 'v_b': slice(4, 6), 'v_j': slice(6, 8),
        'omega_b': slice(8, 9), 'omega_j': slice(9, 10)}
#: row slices of the Jacobian per output block
ROWS = {'F': slice(0, 2), 'M_j': slice(2, 3), 'M_b': slice(3, 4)}


def compliance(E: float, nu: float) -> float:
    """Material parameter s_k = (1 - nu^2) / (pi E) of Eq. 41 [1/Pa]."""
    return (1.0 - nu * nu) / (math.pi * E)


def stiffness_eq41(R_j: float, R_b: float, E_j: float, nu_j: float, E_b: float,
                   nu_b: float) -> float:
    """Contact stiffness K [N/m^1.5] of Eq. 41 for a journal in a bearing (R_b > R_j)."""
    if not R_b > R_j > 0.0:
        raise ValueError('need R_b > R_j > 0')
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
        if not self.R_b > self.R_j > 0.0:
            raise ValueError('need R_b > R_j > 0')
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


def friction_ramp(speed: float, v_0: float, v_1: float) -> float:
    """Dynamic correction coefficient c_d of Eq. 43 for a sliding speed |v_t| >= 0."""
    if speed <= v_0:
        return 0.0
    if speed >= v_1:
        return 1.0
    return (speed - v_0) / (v_1 - v_0)


def normal_force(delta: float, delta_dot: float, K: float, C_e: float,
                 delta_dot_minus: float) -> float:
    """Lankarani-Nikravesh normal force of Eq. 39 (exponent 1.5), 0 without contact, >= 0."""
    if delta <= 0.0:
        return 0.0
    f = K * delta ** 1.5 * (1.0 + 3.0 * (1.0 - C_e * C_e) * delta_dot / (4.0 * delta_dot_minus))
    return max(f, 0.0)


class ContactState:
    """Onset bookkeeping for delta_dot_minus (Eq. 40), one per joint, owned by the integrator.

    Call ``onset_rate`` (or pass the state as ``onset`` to contact_force/contact_jacobian)
    for every trial evaluation of a step, and ``accept(delta, delta_dot)`` once the step
    converged.  While the last accepted step was in contact the stored onset rate is used.
    Otherwise the trial evaluation is a (potential) onset step and the rate follows the
    rule: 'paper' -> the trial penetration rate itself (Eq. 40: delta_dot(t_n+1));
    'interpolate' -> linear interpolation of delta_dot to delta = 0 between the last
    accepted step and the trial.  ``accept`` freezes that value at the first accepted step
    with delta > 0 and clears it when an accepted step has delta <= 0.  Use ``copy`` to
    snapshot before a step that may be rejected.
    """

    def __init__(self, floor: float = 1e-4, rule: str = 'paper'):
        if rule not in ('paper', 'interpolate'):
            raise ValueError("rule must be 'paper' or 'interpolate'")
        self.floor = float(floor)
        self.rule = rule
        self.in_contact = False
        self.delta_dot_minus = None  # frozen onset rate while in contact
        self.prev_delta = -math.inf  # last accepted penetration and rate
        self.prev_delta_dot = 0.0

    def copy(self) -> 'ContactState':
        s = ContactState(self.floor, self.rule)
        s.__dict__.update(self.__dict__)
        return s

    def onset_rate(self, delta: float, delta_dot: float):
        """(delta_dot_minus, d/d delta, d/d delta_dot) to use for a trial (delta, delta_dot)."""
        if self.in_contact:
            return self.delta_dot_minus, 0.0, 0.0
        if self.rule == 'interpolate' and math.isfinite(self.prev_delta) and delta > 0.0:
            d0, v0 = self.prev_delta, self.prev_delta_dot
            span = delta - d0
            s = -d0 / span
            v = v0 + s * (delta_dot - v0)
            dv_ddelta, dv_drate = (delta_dot - v0) * d0 / (span * span), s
        else:
            v, dv_ddelta, dv_drate = delta_dot, 0.0, 1.0
        if v <= self.floor:
            return self.floor, 0.0, 0.0
        return v, dv_ddelta, dv_drate

    def accept(self, delta: float, delta_dot: float) -> None:
        """Record a converged step's penetration and rate (freezes/clears the onset rate)."""
        if delta > 0.0:
            if not self.in_contact:
                self.delta_dot_minus = self.onset_rate(delta, delta_dot)[0]
                self.in_contact = True
        else:
            self.in_contact = False
            self.delta_dot_minus = None
        self.prev_delta, self.prev_delta_dot = float(delta), float(delta_dot)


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


def _onset(onset: Onset, delta: float, delta_dot: float, floor: float):
    if isinstance(onset, ContactState):
        return onset.onset_rate(delta, delta_dot)
    return max(float(onset), floor), 0.0, 0.0


def _evaluate(r_b, v_b, omega_b, r_j, v_j, omega_j, p: ClearanceParams, onset: Onset,
              jac: bool):
    dx, dy = float(r_j[0]) - float(r_b[0]), float(r_j[1]) - float(r_b[1])
    wx, wy = float(v_j[0]) - float(v_b[0]), float(v_j[1]) - float(v_b[1])
    e = math.hypot(dx, dy)
    delta = e - p.c
    zeros = np.zeros(2)
    if e == 0.0:
        res = ContactResult(zeros, 0.0, 0.0, delta, 0.0, 0.0, 0.0, 0.0, False, zeros, math.nan)
        return res, (np.zeros((4, 10)) if jac else None)
    nx, ny = dx / e, dy / e
    tx, ty = -ny, nx
    rate = nx * wx + ny * wy
    v_t = tx * wx + ty * wy + float(omega_j) * p.R_j - float(omega_b) * p.R_b
    if delta <= 0.0:
        res = ContactResult(zeros, 0.0, 0.0, delta, rate, 0.0, 0.0, v_t, False,
                            np.array([nx, ny]), math.nan)
        return res, (np.zeros((4, 10)) if jac else None)

    ddm, ddm_dd, ddm_dr = _onset(onset, delta, rate, p.delta_dot_minus_floor)
    b = 3.0 * (1.0 - p.C_e * p.C_e) / 4.0
    k15 = p.K * delta ** 1.5
    bracket = 1.0 + b * rate / ddm
    F_n = k15 * bracket
    clipped = F_n <= 0.0
    if clipped:
        F_n = 0.0
    speed = abs(v_t)
    sgn = 1.0 if v_t > 0.0 else -1.0
    c_d = friction_ramp(speed, p.v_0, p.v_1)
    g = -p.c_f * c_d * sgn  # F_t = g(v_t) F_n
    F_t = g * F_n
    Fx, Fy = -F_n * nx + F_t * tx, -F_n * ny + F_t * ty
    lam_j, lam_b = 0.5 * (p.R_b + p.R_j - e), 0.5 * (p.R_b + p.R_j + e)
    res = ContactResult(np.array([Fx, Fy]), lam_j * F_t, -lam_b * F_t, delta, rate, F_n, F_t,
                        v_t, True, np.array([nx, ny]), ddm)
    if not jac:
        return res, None

    # In 2D  I - n n^T = t t^T, so  dn/dd = t t^T / e  and  dt/dd = -n t^T / e; every
    # derivative with respect to d is written as  a n^T + b t^T.  z = (d, w, omega_b, omega_j)
    # with w = v_j - v_b; d and w enter as +z for the journal and -z for the bearing.
    wt = tx * wx + ty * wy
    if clipped:
        alpha = beta = 0.0
    else:  # dF_n = alpha d(delta) + beta d(delta_dot), incl. a trial-dependent onset rate
        alpha = 1.5 * p.K * delta ** 0.5 * bracket - k15 * b * rate / ddm ** 2 * ddm_dd
        beta = k15 * b * (1.0 / ddm - rate / ddm ** 2 * ddm_dr)
    gp = -p.c_f / (p.v_1 - p.v_0) if p.v_0 < speed < p.v_1 else 0.0  # dg/dv_t
    Fgp = F_n * gp
    # d(delta)/dd = n^T, d(delta_dot)/dd = (wt/e) t^T, d(v_t)/dd = -(rate/e) t^T
    Fn_d = (alpha, beta * wt / e)                                   # dF_n/dd   (n, t)
    Ft_d = (g * alpha, g * beta * wt / e - Fgp * rate / e)          # dF_t/dd   (n, t)
    Ft_w = (g * beta, Fgp)                                          # dF_t/dw   (n, t)
    Ft_o = (-Fgp * p.R_b, Fgp * p.R_j)                              # dF_t/d(omega_b, omega_j)
    # dF/dd = -n dFn/dd - (F_n/e) t t^T + t dFt/dd - (F_t/e) n t^T, as sum C_ab a b^T
    F_d = (-Fn_d[0], -Fn_d[1] - F_t / e, Ft_d[0], Ft_d[1] - F_n / e)
    F_w = (-beta, 0.0, Ft_w[0], Ft_w[1])                            # -n beta n^T + t dFt/dw

    def mat(C):  # C_nn n n^T + C_nt n t^T + C_tn t n^T + C_tt t t^T -> rows (x, y)
        ux, uy = C[0] * nx + C[1] * tx, C[0] * ny + C[1] * ty      # coefficient of n
        sx, sy = C[2] * nx + C[3] * tx, C[2] * ny + C[3] * ty      # coefficient of t
        return (nx * ux + tx * sx, nx * uy + tx * sy), (ny * ux + ty * sx, ny * uy + ty * sy)

    def vec(c):  # c_n n^T + c_t t^T
        return c[0] * nx + c[1] * tx, c[0] * ny + c[1] * ty

    (Fxd, Fyd), (Fxw, Fyw) = mat(F_d), mat(F_w)
    Mj_d = vec((lam_j * Ft_d[0] - 0.5 * F_t, lam_j * Ft_d[1]))
    Mb_d = vec((-lam_b * Ft_d[0] - 0.5 * F_t, -lam_b * Ft_d[1]))
    Mj_w, Mb_w = vec((lam_j * Ft_w[0], lam_j * Ft_w[1])), vec((-lam_b * Ft_w[0], -lam_b * Ft_w[1]))
    rows = []
    for zd, zw, zo in ((Fxd, Fxw, (tx * Ft_o[0], tx * Ft_o[1])),
                       (Fyd, Fyw, (ty * Ft_o[0], ty * Ft_o[1])),
                       (Mj_d, Mj_w, (lam_j * Ft_o[0], lam_j * Ft_o[1])),
                       (Mb_d, Mb_w, (-lam_b * Ft_o[0], -lam_b * Ft_o[1]))):
        rows.append((-zd[0], -zd[1], zd[0], zd[1], -zw[0], -zw[1], zw[0], zw[1], zo[0], zo[1]))
    J = np.array(rows)
    return res, J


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
