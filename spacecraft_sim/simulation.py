"""A run of the spacecraft model: the facade the offline command, the ROS 2 simulator node
and the studies use.

:class:`Simulation` builds the model (:class:`~spacecraft_sim.model.spacecraft.SpacecraftModel`)
and its integrator (:class:`~spacecraft_sim.solver.newmark.Newmark` with the options of the
config, unless one is given), advances it to target times, turns a failed
:class:`~spacecraft_sim.solver.base.Result` into :class:`SolverError` (with the time and the
reason), and computes the outputs of the current state.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from spacecraft_sim.config.loader import Config
from spacecraft_sim.errors import SolverError
from spacecraft_sim.model.spacecraft import SpacecraftModel
from spacecraft_sim.solver.base import MAX_HALVINGS, Integrator, Options, Result, Status
from spacecraft_sim.solver.compiled.outputs import N_SCALARS
from spacecraft_sim.solver.newmark import Newmark


def penetration_message(t: float, joint: int, penetration: float, limit: float) -> str:
    return (f'solver failed at t = {t:.6f} s: penetration of joint {joint} is '
            f'{penetration:.3e} m, beyond solver.max_penetration = {limit:g} m')


def velocity_violation_message(t: float, violation: float, limit: float) -> str:
    return (f'solver failed at t = {t:.6f} s: velocity constraint violation |Phi_q v| is '
            f'{violation:.3e} m/s, beyond solver.max_velocity_violation = {limit:g} m/s (an '
            'impact the step does not resolve, e.g. a light panel on a stiff latch stop: '
            'reduce dt)')


def failure_message(r: Result) -> str:
    """The SolverError message of a failed advance."""
    if r.status is Status.NEWTON_FAILED:
        return (f'solver failed at t = {r.t:.6f} s: Newton did not converge '
                f'(after {MAX_HALVINGS} step halvings)')
    if r.status is Status.NON_FINITE:
        return f'solver failed at t = {r.t:.6f} s: non-finite state'
    if r.status is Status.PENETRATION:
        return penetration_message(r.t, r.joint, r.value, r.limit)
    if r.status is Status.VELOCITY_VIOLATION:
        return velocity_violation_message(r.t, r.value, r.limit)
    raise ValueError(f'not a failure: {r}')


def make_integrator(cfg: Config, model: SpacecraftModel, **options) -> Newmark:
    """The configured Newmark integrator of ``model`` (``options`` override the config's)."""
    return Newmark(model, Options.from_config(cfg, bool(model.contacts), **options))


@dataclass
class Outputs:
    """Everything published or recorded about the current state (SI units, radians)."""

    t: float
    x: float
    y: float
    yaw: float
    vx: float
    vy: float
    yaw_rate: float
    theta: np.ndarray
    theta_rate: np.ndarray
    joint_torque: np.ndarray
    ccl_torque: float
    hub_force: np.ndarray
    hub_torque: float
    control_torque: float
    contact_force: np.ndarray     # (joints, 2): force on the journal, world frame
    friction_moment: np.ndarray   # (joints,)
    penetration: np.ndarray       # (joints,)
    latched: np.ndarray
    latch_times: np.ndarray
    energy: float


class Simulation:
    """The model and its integrator; advances in time; reports outputs and counters.

    ``integrator``: an :class:`~spacecraft_sim.solver.base.Integrator` built on a model of
    ``cfg`` (its ``model`` is this simulation's), used instead of the configured one until
    :meth:`reset`."""

    def __init__(self, cfg: Config, integrator: Integrator | None = None):
        self.cfg = cfg
        if integrator is None:
            self.reset()
        else:
            self.model, self.solver = integrator.model, integrator

    def reset(self) -> None:
        """A fresh model and configured integrator at t = 0."""
        self.model = SpacecraftModel(self.cfg)
        self.solver = make_integrator(self.cfg, self.model)

    @property
    def t(self) -> float:
        return self.solver.t

    @property
    def latch_times(self) -> np.ndarray:
        """Time each latch engaged (s; NaN while open)."""
        return self.solver.latch_times

    @property
    def peak_contact_force(self) -> np.ndarray:
        """Largest clearance-contact normal force of each joint so far (N)."""
        return self.solver.peak_contact_force

    def set_hub_torque(self, tau: float) -> None:
        """External torque command on the hub (N m), held until changed."""
        self.model.hub_torque.command = float(tau)

    def advance(self, t_target: float) -> None:
        """Step until t == t_target; raises SolverError (time and reason) when the
        integrator cannot go on (its state stays that of the last accepted step)."""
        result = self.solver.advance(t_target)
        if not result.ok:
            raise SolverError(failure_message(result), result.t)

    def stats(self) -> dict:
        """The integrator's counters (steps, newton_iterations, factorizations,
        failed_steps, linear_solves, rejected_steps), smallest_step and wall times."""
        return self.solver.stats()

    def attitude(self) -> tuple[np.ndarray, float]:
        """(theta, yaw) now, without an evaluation: every accepted step sets the model's
        unwrapping references to exactly these values."""
        return self.model.theta_ref.copy(), float(self.model.yaw_ref)

    def constraint_violation(self) -> float:
        phi, _ = self.model.constraints(self.solver.q)
        return float(np.max(np.abs(phi))) if len(phi) else 0.0

    def outputs(self) -> Outputs:
        """The outputs of the current state: from the integrator's compiled kernel
        (``output_values``) when it has one, else from the vectorised model
        (:meth:`outputs_reference`); the two agree to round-off."""
        s = self.solver
        if not hasattr(s, 'output_values'):
            return self.outputs_reference()
        m = self.model
        out, _, _ = s.output_values()
        k = len(m.theta_ref)
        o = N_SCALARS
        theta, theta_dot, tau = out[o:o + k].copy(), out[o + k:o + 2 * k].copy(), \
            out[o + 2 * k:o + 3 * k].copy()
        n_j = self.cfg.n_panels
        contact = np.zeros((n_j, 2))
        friction = np.zeros(n_j)
        pen = np.zeros(n_j)
        oc = o + 3 * k
        for c, joint in enumerate(m.contacts):
            j = joint.joint - 1
            contact[j] = out[oc + 4 * c:oc + 4 * c + 2]
            friction[j], pen[j] = out[oc + 4 * c + 2], out[oc + 4 * c + 3]
        q, v = s.q, s.v
        yaw, yaw_rate = float(out[0]), float(out[1])
        control, _, _ = m.hub_torque(yaw, yaw_rate)
        return Outputs(
            t=s.t, x=float(q[0]), y=float(q[1]), yaw=yaw, vx=float(v[0]), vy=float(v[1]),
            yaw_rate=yaw_rate, theta=theta, theta_rate=theta_dot, joint_torque=tau,
            ccl_torque=float(out[2]), hub_force=out[3:5].copy(), hub_torque=float(out[5]),
            control_torque=float(control), contact_force=contact, friction_moment=friction,
            penetration=pen, latched=m.latches.engaged.copy(),
            latch_times=self.latch_times.copy(), energy=float(out[6]))

    def outputs_reference(self) -> Outputs:
        """The outputs computed on the vectorised model (numpy)."""
        m, s = self.model, self.solver
        q, v = s.q, s.v
        amap = m.chain.joint_angles
        theta = m.angles(q)
        G = amap.jacobian(q)
        theta_dot = G @ v
        tau, _, _ = m.joint_torques(theta, theta_dot)
        d = q[2:4] - q[0:2]
        d_dot = v[2:4] - v[0:2]
        yaw_rate = float((d[0] * d_dot[1] - d[1] * d_dot[0]) / (d @ d))
        yaw = m.yaw(q)
        control, _, _ = m.hub_torque(yaw, yaw_rate)
        # The trapezoidal rule leaves lambda oscillating step to step on index-3 problems;
        # the reactions reported are those of the consistent (index-1) solve at this state.
        _, lam = s.consistent_acceleration()
        hub_force, hub_torque = m.hub_loads(q, v, lam)
        n_j = self.cfg.n_panels
        contact = np.zeros((n_j, 2))
        friction = np.zeros(n_j)
        pen = np.zeros(n_j)
        for c in m.contacts:
            f, mf, p = c.report(q, v)
            contact[c.joint - 1], friction[c.joint - 1], pen[c.joint - 1] = f, mf, p
        ccl = m.springs.ccl_torque(theta)
        return Outputs(
            t=s.t, x=float(q[0]), y=float(q[1]), yaw=yaw, vx=float(v[0]), vy=float(v[1]),
            yaw_rate=yaw_rate, theta=theta, theta_rate=theta_dot, joint_torque=tau,
            ccl_torque=float(ccl[1]) if n_j > 1 else 0.0, hub_force=hub_force,
            hub_torque=hub_torque, control_torque=float(control), contact_force=contact,
            friction_moment=friction, penetration=pen, latched=m.latches.engaged.copy(),
            latch_times=self.latch_times.copy(), energy=m.energy(q, v))


CSV_COLUMNS = ('t', 'x', 'y', 'yaw', 'yaw_rate', 'theta1', 'theta2', 'theta1_rate',
               'theta2_rate', 'ccl_torque', 'hub_torque', 'control_torque', 'contact_force1',
               'contact_force2', 'penetration1', 'penetration2')


def csv_row(o: Outputs) -> list[float]:
    """The offline command's CSV columns (joints beyond 2 are not in the contract)."""
    def at(a, k):
        return float(a[k]) if k < len(a) else 0.0
    force = np.linalg.norm(o.contact_force, axis=1)
    return [o.t, o.x, o.y, o.yaw, o.yaw_rate, at(o.theta, 0), at(o.theta, 1),
            at(o.theta_rate, 0), at(o.theta_rate, 1), o.ccl_torque, o.hub_torque,
            o.control_torque, at(force, 0), at(force, 1), at(o.penetration, 0),
            at(o.penetration, 1)]


def run(cfg: Config, duration: float, sample: float, on_row=None, progress=None) -> dict:
    """Run for ``duration`` s, calling ``on_row(row)`` every ``sample`` s (and at t = 0).

    Returns a summary; raises SolverError (rows written so far stay written)."""
    sim = Simulation(cfg)
    n = int(math.floor(duration / sample + 1e-9))
    if on_row:
        on_row(csv_row(sim.outputs()))
    t_wall = time.perf_counter()
    for i in range(1, n + 1):
        sim.advance(min(i * sample, duration))
        if on_row:
            on_row(csv_row(sim.outputs()))
        if progress:
            progress(sim.t, duration)
    if sim.t < duration - 1e-12:
        sim.advance(duration)
        if on_row:
            on_row(csv_row(sim.outputs()))
    wall = time.perf_counter() - t_wall
    o = sim.outputs()
    return {'latch_times': o.latch_times, 'x': o.x, 'y': o.y, 'yaw': o.yaw, 'wall': wall,
            'rtf': duration / wall if wall > 0 else math.inf, 'stats': sim.stats(),
            'sim': sim}
