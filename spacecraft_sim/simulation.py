"""A run of the spacecraft model: stepping to target times, latch events, outputs.

This is the one interface the offline command, the ROS 2 simulator node and the studies
use. :meth:`Simulation.advance` steps the Newmark solver with the configured dt (shortened
to land exactly on the target, halved on a failed Newton solve) and raises
:class:`SolverError` with the time and the reason when it cannot go on.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from spacecraft_sim.config.loader import Config
from spacecraft_sim.errors import SolverError  # noqa: F401  (re-exported)
from spacecraft_sim.model.spacecraft import SpacecraftModel
from spacecraft_sim.solver.fast import make_solver
from spacecraft_sim.solver.newmark import NewmarkBeta  # noqa: F401  (re-exported)
from spacecraft_sim.solver.step_control import make_stepper

MAX_HALVINGS = 6


def penetration_message(t: float, joint: int, penetration: float, limit: float) -> str:
    return (f'solver failed at t = {t:.6f} s: penetration of joint {joint} is '
            f'{penetration:.3e} m, beyond solver.max_penetration = {limit:g} m')


def velocity_violation_message(t: float, violation: float, limit: float) -> str:
    return (f'solver failed at t = {t:.6f} s: velocity constraint violation |Phi_q v| is '
            f'{violation:.3e} m/s, beyond solver.max_velocity_violation = {limit:g} m/s (an '
            'impact the step does not resolve, e.g. a light panel on a stiff latch stop: '
            'reduce dt)')


def velocity_violation(chain, q: np.ndarray, v: np.ndarray) -> float:
    """max |Phi_q v| in m/s: rigid-length rows |d|^2 - l^2 divided by 2 l, joint rows as is."""
    phi, Phi_q = chain.constraints(q)
    if not len(phi):
        return 0.0
    w = Phi_q @ v
    n_r = len(chain.rig_l2)
    w[:n_r] /= 2.0 * np.sqrt(chain.rig_l2)
    return float(np.max(np.abs(w)))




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
    """Holds the model and the solver; advances in time; reports outputs and counters."""

    def __init__(self, cfg: Config):
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        cfg = self.cfg
        self.model = SpacecraftModel(cfg)
        m = self.model
        self.solver = make_solver(cfg, m)    # NewmarkBeta, or the numba FastNewmark
        self.latch_times = np.full(cfg.n_panels, np.nan)
        self.last_step_wall = 0.0
        self.wall_time = 0.0
        self.peak_contact_force = np.zeros(cfg.n_panels)
        self.stepper = make_stepper(cfg, m)

    @property
    def t(self) -> float:
        return self.solver.t

    def set_hub_torque(self, tau: float) -> None:
        """External torque command on the hub (N m), held until changed."""
        self.model.hub_torque.command = float(tau)

    def advance(self, t_target: float) -> None:
        """Step until t == t_target, in equal steps no longer than dt.

        A remainder below 1e-6 dt (round-off of the time sum) is absorbed by snapping the
        clock: a step that short would divide by beta h^2 ~ 1e-23 in the acceleration."""
        if hasattr(self.solver, 'advance_simulation'):     # numba backend: the loops, compiled
            return self.solver.advance_simulation(self, t_target)
        if self.stepper is not None:
            return self.stepper.advance(self, t_target)
        dt = self.cfg['dt']
        remaining = t_target - self.t
        if remaining <= 1e-6 * dt:
            if remaining > 0.0:
                self.solver.t = t_target
            return
        while remaining > 1e-6 * dt:
            n = max(1, math.ceil(remaining / dt - 1e-6))
            self._step(remaining / n)
            remaining = t_target - self.t
        self.solver.t = t_target

    def _step(self, h: float) -> None:
        s, m = self.solver, self.model
        theta_before = m.theta_ref.copy()
        t0 = time.perf_counter()
        for _ in range(MAX_HALVINGS + 1):
            result = s.step(h) if self.stepper is None else self.stepper.step(s, h)
            if result.success:
                h = getattr(result, 'h', h)
                break
            h /= 2.0
        else:
            raise SolverError(f'solver failed at t = {s.t:.6f} s: {result.message} '
                              f'(after {MAX_HALVINGS} step halvings)', s.t)
        if not np.all(np.isfinite(s.q)):
            raise SolverError(f'solver failed at t = {s.t:.6f} s: non-finite state', s.t)
        new = m.accept(s.t, s.q, s.v)
        for c in m.contacts:
            if c.penetration > self.cfg['solver.max_penetration']:
                raise SolverError(penetration_message(s.t, c.joint, c.penetration,
                                                      self.cfg['solver.max_penetration']), s.t)
        vv = velocity_violation(m.chain, s.q, s.v)
        if vv > self.cfg['solver.max_velocity_violation']:
            raise SolverError(velocity_violation_message(
                s.t, vv, self.cfg['solver.max_velocity_violation']), s.t)
        for k in np.flatnonzero(new):
            th0, th1, thl = theta_before[k], m.theta_ref[k], m.latches.angle[k]
            frac = (thl - th0) / (th1 - th0) if th1 != th0 else 1.0
            self.latch_times[k] = s.t - h + h * min(max(frac, 0.0), 1.0)
        for c in m.contacts:
            self.peak_contact_force[c.joint - 1] = max(self.peak_contact_force[c.joint - 1],
                                                       c.normal_force)
        self.last_step_wall = time.perf_counter() - t0
        self.wall_time += self.last_step_wall

    def stats(self) -> dict:
        s = self.solver
        return {'steps': s.n_steps, 'newton_iterations': s.n_iterations,
                'factorizations': s.n_factorizations, 'failed_steps': s.n_failed,
                'last_step_wall': self.last_step_wall, 'wall_time': self.wall_time}

    def attitude(self) -> tuple[np.ndarray, float]:
        """(theta, yaw) now, for free: every accepted step sets the model's unwrapping
        references to exactly these values (SpacecraftModel.accept, kernels._accept), so a
        sample needs no evaluation (model.angles/yaw cost ~30 us in numpy)."""
        return self.model.theta_ref.copy(), float(self.model.yaw_ref)

    def constraint_violation(self) -> float:
        phi, _ = self.model.constraints(self.solver.q)
        return float(np.max(np.abs(phi))) if len(phi) else 0.0

    def outputs(self) -> Outputs:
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
