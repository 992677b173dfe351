"""Helpers of the ROS 2 integration tests: node processes and an in-process probe node.

Each test gets its own ROS_DOMAIN_ID (``ros_domains.py``) with localhost discovery. Processes
run in their own session (process group), are killed by group in ``close`` and die with the
test process.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import ros_domains

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile

ROOT = Path(__file__).resolve().parents[2]
STARTUP = 90.0               # s: node start incl. a numba compile when its cache is stale


def domain_id(slot: int, block: str = 'test_ros_nodes') -> int:
    """The ROS_DOMAIN_ID of slot ``slot`` of a test file's block (ros_domains.BLOCKS)."""
    return ros_domains.domain_id(block, slot)


def ros_env(domain: int) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    env['PYTHONPATH'] = os.pathsep.join(filter(None, [str(ROOT), env.get('PYTHONPATH')]))
    return env


class Proc:
    """A node in its own process group, output to a log file."""

    def __init__(self, module: str, ros_args: list, domain: int, log: Path) -> None:
        self.log = log
        with open(log, 'wb') as f:
            self.proc = subprocess.Popen(
                [sys.executable, '-m', module, '--ros-args', *ros_args], cwd=ROOT,
                env=ros_env(domain), stdout=f, stderr=subprocess.STDOUT,
                start_new_session=True, preexec_fn=ros_domains.die_with_parent)

    def output(self) -> str:
        return self.log.read_text(errors='replace')

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, signum=signal.SIGINT, timeout=15.0) -> int:
        if self.alive():
            os.killpg(self.proc.pid, signum)
        return self.proc.wait(timeout=timeout)

    def close(self) -> None:
        if self.alive():
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.proc.wait(timeout=10)


def simulator_args(*overrides: str, params_file: str = 'config/rigid_ideal.yaml') -> list:
    args = ['--params-file', str(ROOT / params_file)]
    for o in overrides:
        args += ['-p', o]
    return args


class Probe:
    """A test node in this process on its own context; its executor spins in a thread.

    ``received[topic]`` holds (monotonic receive time, message) pairs."""

    def __init__(self, domain: int, name: str = 'probe') -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.received: dict[str, list] = {}
        self._lock = threading.Lock()
        self._stop = False
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop and self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:
                if self._stop:
                    return
                raise

    def subscribe(self, topic: str, msg_type, depth: int = 1000) -> None:
        self.received[topic] = []
        store = self.received[topic]

        def on_msg(msg) -> None:
            store.append((time.monotonic(), msg))
        self.node.create_subscription(msg_type, topic, on_msg, QoSProfile(depth=depth))

    def wait_for(self, predicate, timeout: float, procs=(), what: str = 'condition') -> float:
        start = time.monotonic()
        while not predicate():
            for p in procs:
                assert p.alive(), f'{p.proc.args[2]} exited early while waiting for {what}:\n' \
                                  f'{p.output()}'
            if time.monotonic() - start > timeout:
                logs = '\n'.join(p.output()[-3000:] for p in procs)
                raise AssertionError(f'timeout ({timeout} s) waiting for {what}\n{logs}')
            time.sleep(0.01)
        return time.monotonic() - start

    def call(self, srv_type, name: str, request, timeout: float = 10.0):
        client = self.node.create_client(srv_type, name)
        assert client.wait_for_service(timeout_sec=timeout), f'no service {name}'
        future = client.call_async(request)
        end = time.monotonic() + timeout
        while not future.done():
            assert time.monotonic() < end, f'service {name} did not answer'
            time.sleep(0.01)
        return future.result()

    def close(self) -> None:
        self._stop = True
        self._thread.join(timeout=5)
        self.node.destroy_node()
        self.context.try_shutdown()


def offline_run(dt: float, control: str, duration: float, sample: float = 0.01) -> dict:
    """Offline reference (the in-model PD for control='pd'): t, yaw, theta1, theta2 lists."""
    sys.path.insert(0, str(ROOT))
    from spacecraft_sim.config import load_config
    from spacecraft_sim.simulation import Simulation
    sim = Simulation(load_config(ROOT / 'config/rigid_ideal.yaml',
                                 {'dt': dt, 'control.mode': control}))
    out = {'t': [], 'yaw': [], 'theta1': [], 'theta2': []}
    for i in range(int(round(duration / sample)) + 1):
        sim.advance(i * sample)
        o = sim.outputs()
        for k, v in zip(out, (o.t, o.yaw, o.theta[0], o.theta[1])):
            out[k].append(float(v))
    out['latch_times'] = [float(v) for v in sim.latch_times]
    return out


def diag_values(msg):
    """(level, message, {key: value}) of a DiagnosticArray's first status."""
    st = msg.status[0]
    return st.level, st.message, {kv.key: kv.value for kv in st.values}
