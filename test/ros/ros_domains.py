"""ROS_DOMAIN_IDs of the tests, one block per test file, and the launch option that makes a
node die with the test process.

No two test files share an id (the benches use 100..131: bench/soak.py 100,
bench/rclpy_subscription_memory.py 101, bench/startup.py 102..131). Within a block, slot
k of one run gets base + (pid + 7 k) % span: distinct for up to ``span`` slots (7 is prime
to every span here), and shifted by the pid against a concurrent run of the same file.
"""
from __future__ import annotations

import ctypes
import os
import signal

BLOCKS = {                                 # test file -> (first id, number of ids)
    'test_recorder_node': (10, 20),
    'test_bad_input.simulator': (30, 10),
    'test_bad_input.controller': (40, 10),
    'test_faults': (50, 10),
    'test_ros_nodes': (60, 20),
    'test_ros_clearance': (80, 10),
}
PR_SET_PDEATHSIG = 1


def domain_id(block: str, slot: int = 0) -> int:
    base, span = BLOCKS[block]
    return base + (os.getpid() + 7 * slot) % span


def die_with_parent() -> None:
    """``preexec_fn`` of a node process: the kernel sends it SIGKILL when the test process
    that started it dies (prctl PR_SET_PDEATHSIG), so a killed test run leaves no orphans."""
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), 'prctl(PR_SET_PDEATHSIG)')
