"""A killed test process leaves no node behind: every node started through ros_helpers.Proc
gets SIGKILL from the kernel when its parent dies (PR_SET_PDEATHSIG)."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

TEST = Path(__file__).resolve().parent

PARENT = r'''
import sys, time
from pathlib import Path
sys.path[:0] = [{ros!r}, {root!r}]
from ros_helpers import Proc, domain_id
p = Proc('spacecraft_sim.ros.simulator_node', ['-p', 'pause:=true'], domain_id(0, 'test_faults'),
         Path({log!r}))
print(p.proc.pid, flush=True)
time.sleep(600)
'''


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f'/proc/{pid}/stat') as f:          # a zombie is gone for our purpose
        return f.read().split(')')[-1].split()[0] != 'Z'


def test_node_dies_with_a_killed_test_process(tmp_path):
    code = PARENT.format(ros=str(TEST), root=str(TEST.parents[1]), log=str(tmp_path / 'sim.log'))
    parent = subprocess.Popen([sys.executable, '-c', code], stdout=subprocess.PIPE, text=True)
    try:
        node = int(parent.stdout.readline())
        assert alive(node)
        parent.send_signal(signal.SIGKILL)            # as a killed pytest or CI run
        parent.wait(timeout=10)
        end = time.monotonic() + 10.0
        while alive(node) and time.monotonic() < end:
            time.sleep(0.05)
        assert not alive(node), f'node {node} outlived its parent'
    finally:
        parent.kill()
