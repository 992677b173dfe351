"""``python -m spacecraft_sim plot bags/<run>/ [--out DIR]``: figures from a recorded bag.

Reads a rosbag2 (MCAP) bag with rosbags' AnyReader and rebuilds the studies' time-history
channels from the simulator's topics, then draws the same figures as a study run
(``figures.time_history_figures``):

* ``/spacecraft/odom`` (nav_msgs/Odometry): t (header stamp), x, y, yaw (from the
  quaternion, unwrapped), yaw rate;
* ``/spacecraft/joint_states`` (sensor_msgs/JointState): theta1, theta2;
* ``/spacecraft/hub_wrench`` (geometry_msgs/WrenchStamped): hub force, hub torque;
* ``/spacecraft/joint_k/contact`` (WrenchStamped): contact-force magnitude at joint k.

The CCL torque is not published; it is recomputed from the joint angles as
K_c (2 theta1 - theta2) (shared/model-spec.md) with K_c = ``--ccl-stiffness`` (default: the
schema's). Messages are matched to the odometry by header stamp; a channel with no message
at a stamp is NaN there (and zero if its topic is absent altogether).
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from spacecraft_sim.errors import BagError
from spacecraft_sim.studies.catalog import CHANNELS
from spacecraft_sim.model.quaternion import quaternion_yaw

ODOM, JOINTS, HUB = '/spacecraft/odom', '/spacecraft/joint_states', '/spacecraft/hub_wrench'


def _ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def read_bag(path, ccl_stiffness: float | None = None) -> dict:
    """The bag's time histories as a studies-style history dict (arrays keyed by CHANNELS)."""
    from rosbags.highlevel import AnyReader

    from spacecraft_sim.config.schema import BY_NAME
    kc = BY_NAME['ccl.stiffness'].default if ccl_stiffness is None else ccl_stiffness
    odom, joints, hub, contact = {}, {}, {}, {1: {}, 2: {}}
    with AnyReader([Path(path)]) as reader:
        topics = {c.topic for c in reader.connections}
        if ODOM not in topics:
            raise BagError(f'{path}: no {ODOM} topic (topics: {", ".join(sorted(topics))})')
        for conn, _ts, raw in reader.messages():
            if conn.topic not in (ODOM, JOINTS, HUB) and not conn.topic.endswith('/contact'):
                continue
            m = reader.deserialize(raw, conn.msgtype)
            key = _ns(m.header.stamp)
            if conn.topic == ODOM:
                o = m.pose.pose.orientation
                odom[key] = (m.pose.pose.position.x, m.pose.pose.position.y,
                             quaternion_yaw(o.z, o.w), m.twist.twist.angular.z)
            elif conn.topic == JOINTS:
                p = list(m.position) + [math.nan, math.nan]
                joints[key] = (p[0], p[1])
            elif conn.topic == HUB:
                hub[key] = (m.wrench.force.x, m.wrench.force.y, m.wrench.torque.z)
            else:
                k = int(conn.topic.split('/')[-2].split('_')[-1])
                if k in contact:
                    contact[k][key] = math.hypot(m.wrench.force.x, m.wrench.force.y)
    stamps = sorted(odom)
    if len(stamps) < 2:
        raise BagError(f'{path}: fewer than two odometry messages')
    nan2, nan3 = (math.nan,) * 2, (math.nan,) * 3
    o = np.array([odom[s] for s in stamps])
    j = np.array([joints.get(s, nan2) for s in stamps])
    hw = np.array([hub.get(s, nan3) if hub else (0.0, 0.0, 0.0) for s in stamps])
    h = {'t': (np.array(stamps, dtype=np.int64) - stamps[0]) * 1e-9 + stamps[0] * 1e-9,
         'x': o[:, 0], 'y': o[:, 1], 'yaw': np.unwrap(o[:, 2]), 'yaw_rate': o[:, 3],
         'theta1': j[:, 0], 'theta2': j[:, 1], 'ccl_torque': kc * (2.0 * j[:, 0] - j[:, 1]),
         'hub_fx': hw[:, 0], 'hub_fy': hw[:, 1], 'hub_torque': hw[:, 2]}
    for k in (1, 2):
        h[f'contact{k}'] = np.array([contact[k].get(s, math.nan) if contact[k] else 0.0
                                     for s in stamps])
    n = len(stamps)
    for c in CHANNELS:
        h.setdefault(c, np.zeros(n))
    return h


def plot_bag(path, out=None, ccl_stiffness=None) -> list:
    from spacecraft_sim.studies.figures import time_history_figures
    path = Path(path)
    name = path.resolve().name
    h = read_bag(path, ccl_stiffness)
    out = Path(out) if out else path / 'plots'
    return time_history_figures([(name, h)], out, name)


def add_arguments(p) -> None:
    p.add_argument('bag', help='bag directory (bags/<run>/)')
    p.add_argument('--out', help='output directory (default: <bag>/plots)')
    p.add_argument('--ccl-stiffness', type=float,
                   help='K_c used to recompute the CCL torque from the joint angles')


def cmd_plot(args) -> int:
    try:
        files = plot_bag(args.bag, args.out, args.ccl_stiffness)
    except Exception as exc:          # unreadable bag, missing topics: a message, not a trace
        print(f'error: {exc}', file=sys.stderr)
        return 1
    for fpath in files:
        print(fpath)
    return 0
