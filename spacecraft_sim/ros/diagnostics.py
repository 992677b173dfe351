"""The simulator node's /diagnostics status, built from a snapshot of the node's state.

``NodeSnapshot`` is what the node copies under its lock once a second (and after a solver
failure); ``diagnostic_status`` turns it, with the previous snapshot, into the level
('OK', 'WARN', 'ERROR'), the one-line message and the key-value pairs that
``ros_messages.diagnostics`` publishes. Rates (achieved real-time factor, wall time and
Newton iterations per step, rejected commands) are differences between the two snapshots;
the odometry publication intervals (mean, standard deviation, maximum in wall ms) are those
of the last second.
Pure Python: no rclpy, so it can be checked without a ROS graph.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional, Sequence


@dataclass(frozen=True)
class NodeSnapshot:
    wall: float                     # time.monotonic() when taken
    t: float                        # simulation time
    stats: dict                     # Simulation.stats()
    outputs: Any                    # last published Simulation.outputs(), or None
    failure: Optional[tuple]        # (t, reason) after a SolverError
    paused: bool
    rtf: float                      # requested real-time factor
    lockstep: bool
    waiting: bool                   # lockstep: waiting for the torque command
    command_state: str              # 'lockstep', 'none', 'timed out' or 'active'
    held: float                     # torque applied now [N m]
    rejected: int                   # torque commands rejected so far
    last_rejection: str
    publish_intervals: tuple = ()   # wall intervals (s) between /spacecraft/odom publications
                                    # since the previous snapshot


def diagnostic_status(s: NodeSnapshot, prev: Optional[NodeSnapshot],
                      joint_models: Sequence[str]) -> tuple[str, str, dict]:
    """(level, message, values) of one /diagnostics status; ``joint_models`` per joint."""
    values = {'sim_time': f'{s.t:.6f}', 'requested_real_time_factor': f'{s.rtf:g}',
              'paused': s.paused, 'lockstep': s.lockstep, 'waiting_for_command': s.waiting,
              'steps': s.stats['steps'],
              'last_step_wall_ms': f"{1e3 * s.stats['last_step_wall']:.3f}",
              'command_state': s.command_state, 'command_torque': f'{s.held:.6g}',
              'commands_rejected': s.rejected, 'last_rejection': s.last_rejection}
    level, notes = 'OK', []
    if prev is not None and s.wall > prev.wall:
        d_steps = s.stats['steps'] - prev.stats['steps']
        achieved = (s.t - prev.t) / (s.wall - prev.wall)
        values['achieved_real_time_factor'] = f'{achieved:.4f}'
        if d_steps:
            values['step_wall_ms'] = \
                f"{1e3 * (s.stats['wall_time'] - prev.stats['wall_time']) / d_steps:.4f}"
            values['newton_iterations_per_step'] = \
                f"{(s.stats['newton_iterations'] - prev.stats['newton_iterations']) / d_steps:.3f}"
        if s.rtf > 0 and not s.paused and s.failure is None and achieved < 0.95 * s.rtf:
            level = 'WARN'
            notes.append(f'cannot keep up: achieved real-time factor {achieved:.3f} '
                         f'< 0.95 x {s.rtf:g}')
        if s.rejected > prev.rejected:
            level = 'WARN'
            notes.append(f'{s.rejected - prev.rejected} torque commands rejected')
    values['newton_iterations'] = s.stats['newton_iterations']
    if len(s.publish_intervals) > 1:
        gaps = s.publish_intervals
        mean = sum(gaps) / len(gaps)
        std = math.sqrt(sum((g - mean) ** 2 for g in gaps) / len(gaps))
        values['odom_interval_mean_ms'] = f'{1e3 * mean:.3f}'
        values['odom_interval_std_ms'] = f'{1e3 * std:.3f}'
        values['odom_interval_max_ms'] = f'{1e3 * max(gaps):.3f}'
    if s.command_state == 'timed out':
        level = 'WARN'
        notes.append('torque command timed out: zero torque')
    o = s.outputs
    if o is not None:
        for k, model in enumerate(joint_models):
            values[f'joint_{k + 1}_latched'] = bool(o.latched[k])
            lt = o.latch_times[k]
            values[f'joint_{k + 1}_latch_time'] = 'nan' if math.isnan(lt) else f'{lt:.6f}'
            if model == 'ideal':
                values[f'joint_{k + 1}_contact'] = 'ideal joint'
            else:
                pen = o.penetration[k]
                values[f'joint_{k + 1}_contact'] = \
                    f'contact, penetration {pen:.3e} m' if pen > 0 else 'free flight'
        values['energy'] = f'{o.energy:.9g}'
        values['yaw'] = f'{o.yaw:.6g}'
    if s.failure is not None:
        level = 'ERROR'
        values['failure_time'] = f'{s.failure[0]:.6f}'
        values['failure_reason'] = s.failure[1]
        reason = s.failure[1]
        if reason.startswith('solver failed at t = '):     # SolverError names the time
            reason = reason.split(': ', 1)[-1]
        notes = [f'solver failure at t = {s.failure[0]:.6f} s: {reason}']
    message = '; '.join(notes) if notes else ('paused' if s.paused else 'running')
    return level, message, values
