"""Start-up time of the entry points after `make setup`: wall seconds from starting the
process to its first output on the ROS graph; writes docs/performance/startup.md.

* ``simulator``, ``pd_controller``, ``recorder``: the ``ros2 run`` launchers installed in
  ``<prefix>/lib/spacecraft_sim/`` (the installed copy of the package), started from a
  temporary directory without PYTHONPATH. Measured: the simulator's first
  ``/spacecraft/odom`` (on the installed flexible_clearance parameter file); the controller's first ``/spacecraft/torque_command`` (this script
  publishes odometry at 20 Hz for it to answer); the recorder's subscription to
  ``/spacecraft/odom`` (it records only what it subscribed to; this script publishes there).
* ``make main`` in the checkout (the setup stamp current), measured to its simulator's first
  ``/spacecraft/odom``; the job's own start-up (three processes, the recorder's
  subscriptions, releasing the paused simulator) is included. Its bag is removed afterwards.

Every process runs on its own ROS_DOMAIN_ID with localhost-only discovery.

    .venv/bin/python bench/startup.py [--prefix .venv] [--limit 15] [--out docs/performance/startup.md]
"""
from __future__ import annotations

import argparse
import os
import platform
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ODOM, TORQUE = '/spacecraft/odom', '/spacecraft/torque_command'


def _env(domain: int) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1')
    for name in ('PYTHONPATH', 'ROS_LOCALHOST_ONLY'):
        env.pop(name, None)
    return env


class Probe:
    """A node in this process: records when the first message arrives on a topic and can
    publish odometry."""

    def __init__(self, domain: int) -> None:
        os.environ.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
        import rclpy
        from geometry_msgs.msg import WrenchStamped
        from nav_msgs.msg import Odometry
        self.rclpy = rclpy
        rclpy.init()
        self.node = rclpy.create_node('startup_probe')
        self.first: dict[str, float] = {}
        self.Odometry = Odometry
        for topic, cls in ((ODOM, Odometry), (TORQUE, WrenchStamped)):
            self.node.create_subscription(cls, topic, self._on(topic), 10)
        self.odom_pub = self.node.create_publisher(Odometry, ODOM, 10)

    def _on(self, topic: str):
        def cb(_msg) -> None:
            self.first.setdefault(topic, time.monotonic())
        return cb

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.rclpy.spin_once(self.node, timeout_sec=max(0.0, min(0.01, end - time.monotonic())))

    def subscribed(self, topic: str, node_name: str) -> bool:
        return any(i.node_name == node_name for i in self.node.get_subscriptions_info_by_topic(topic))

    def close(self) -> None:
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def measure(probe: Probe, cmd: list, cwd: str, env: dict, ready, publish_odom: bool,
            timeout: float, log: Path) -> float:
    """Seconds from starting cmd until ready(probe, t0) returns a time; nan on timeout."""
    probe.first.clear()
    with open(log, 'wb') as fh:
        t0 = time.monotonic()
        proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=fh, stderr=subprocess.STDOUT,
                                start_new_session=True)
    try:
        next_odom = t0
        while time.monotonic() - t0 < timeout:
            if publish_odom and time.monotonic() >= next_odom:
                msg = probe.Odometry()
                msg.pose.pose.orientation.w = 1.0
                probe.odom_pub.publish(msg)
                next_odom += 0.05
            probe.spin(0.01)
            t = ready(probe)
            if t is not None:
                return t - t0
            if proc.poll() is not None:
                break
        return float('nan')
    finally:
        _stop(proc)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--prefix', default=str(ROOT / '.venv'), help='install prefix of `make setup`')
    ap.add_argument('--domain', type=int, default=102 + os.getpid() % 30, help='ROS_DOMAIN_ID')
    ap.add_argument('--limit', type=float, default=15.0, help='s: the start-up target')
    ap.add_argument('--timeout', type=float, default=180.0, help='s: give up on one entry point')
    ap.add_argument('--out', default=str(ROOT / 'docs' / 'performance' / 'startup.md'))
    a = ap.parse_args(argv)
    prefix = Path(a.prefix).resolve()
    launchers = prefix / 'lib' / 'spacecraft_sim'
    env = _env(a.domain)
    probe = Probe(a.domain)
    work = Path(tempfile.mkdtemp(prefix='startup-'))
    rows = []

    def first(topic):
        return lambda p: p.first.get(topic)

    def recorder_ready(p):
        return time.monotonic() if p.subscribed(ODOM, 'recorder') else None

    cases = [
        ('simulator', [str(launchers / 'simulator'), '--ros-args', '--params-file',
                       str(prefix / 'share' / 'spacecraft_sim' / 'config' / 'flexible_clearance.yaml')],
         str(work), first(ODOM), False, f'first {ODOM}'),
        ('pd_controller', [str(launchers / 'pd_controller')], str(work), first(TORQUE), True,
         f'first {TORQUE} (answering odometry)'),
        ('recorder', [str(launchers / 'recorder'), '--ros-args', '-p', f'output:={work / "bag"}'],
         str(work), recorder_ready, True, f'subscribed to {ODOM}'),
        ('make main', ['make', '-s', 'main'], str(ROOT), first(ODOM), False,
         f'first {ODOM} (all three nodes up, simulator released)'),
    ]
    bags_before = set((ROOT / 'bags').glob('*'))
    try:
        for name, cmd, cwd, ready, pub, what in cases:
            dt = measure(probe, cmd, cwd, env, ready, pub, a.timeout, work / f'{name.replace(" ", "_")}.log')
            rows.append((name, dt, what))
            print(f'{name:14s} {dt:7.2f} s  ({what})', flush=True)
    finally:
        probe.close()
        for path in set((ROOT / 'bags').glob('*')) - bags_before:     # make main's bag and logs
            shutil.rmtree(path, ignore_errors=True)
    ok = all(dt == dt and dt <= a.limit for _, dt, _ in rows)
    lines = ['# Start-up time of the entry points', '',
             'Wall seconds from starting the process to its first output on the ROS graph, after '
             '`make setup` (which compiles the numba kernels for the checkout and for the installed '
             'copy). Regenerate with `.venv/bin/python bench/startup.py`.', '',
             f'Machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; '
             f'{time.strftime("%Y-%m-%d")}. Target: {a.limit:g} s.', '',
             '| entry point | start-up | measured to |', '|---|---|---|']
    lines += [f'| `{n}` | {dt:.2f} s | {w} |' for n, dt, w in rows]
    lines += ['', 'The three nodes are the `ros2 run` launchers in `.venv/lib/spacecraft_sim/`, started '
              'from a temporary directory (so the installed copy runs; the simulator on the installed '
              '`flexible_clearance.yaml`); `make main` runs `python -m spacecraft_sim main` from the '
              'checkout. The controller is fed odometry by the bench; the recorder is ready when it '
              'subscribes to the odometry the bench publishes.', '']
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text('\n'.join(lines))
    print(f'wrote {out}' + ('' if ok else f'; some entry point took longer than {a.limit:g} s'))
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
