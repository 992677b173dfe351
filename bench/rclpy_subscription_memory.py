"""Memory of a bare rclpy raw subscription (no recorder code): one process publishes
nav_msgs/Odometry at ~670 msg/s (the recorder's load in bench/soak.py) to its own raw
subscription for 150 s and prints RSS every 30 s. Used to tell the recorder's soak growth
from the middleware's. ``.venv/bin/python bench/rclpy_subscription_memory.py``
"""
import os
import threading
import time
os.environ.setdefault('ROS_DOMAIN_ID', '101')
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
import rclpy  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402


def rss():
    with open('/proc/self/status') as f:
        for line in f:
            if line.startswith('VmRSS'):
                return int(line.split()[1]) / 1024
    return float('nan')



rclpy.init()
pub_node, sub_node = Node('p'), Node('s')
pub = pub_node.create_publisher(Odometry, '/x', 100)
n = [0]
sub_node.create_subscription(Odometry, '/x', lambda d: n.__setitem__(0, n[0] + 1), 100, raw=True)
ex = SingleThreadedExecutor(); ex.add_node(sub_node)


def spin():
    while True:
        ex.spin_once(timeout_sec=0.05)


threading.Thread(target=spin, daemon=True).start()
msg = Odometry()
t0 = time.monotonic()
last, r0 = t0, None
while time.monotonic() - t0 < 150:
    for _ in range(7): pub.publish(msg)
    time.sleep(0.01)
    if time.monotonic() - last > 30:
        last = time.monotonic()
        r = rss()
        r0 = r0 or r
        print(f'{last - t0:5.0f} s  received {n[0]}  RSS {r:.1f} MB', flush=True)
print(f'growth {(rss() - r0) / 2:.3f} MB/min over the last 2 minutes')
os._exit(0)   # skip rclpy teardown (the spinning thread would abort it)
