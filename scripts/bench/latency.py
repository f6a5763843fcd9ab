#!/usr/bin/env python3
"""ROS latency benchmark: broadcast hop latency vs the rclpy floor, and 50 Hz loop jitter.

    scripts/bench/latency.py --json FILE [--seconds 20] [--transport udp|shm]
                             [--layouts processes container]

All in one run, each peer its own process, on this host over the run script's Fast DDS
transport (default UDP on the loopback; ``shm``: shared memory):

* floor: this process publishes a message, an echo process republishes it at once (raw bytes,
  no decoding); floor round trip = its receipt minus its publish time, one hop = half of it;
* broadcast hop: this process broadcasts a leader pose on /formation/odom (x encodes a
  sequence number) and a real ``formation_follower`` process publishes /f1/reference; the hop's
  round trip is reference receipt minus the publish time of the broadcast it was computed from.

Both paths cross two transports (here -> peer -> here): the ratio ``hop_vs_floor`` compares
them like for like, so it measures what the follower's work adds to a raw relay. (Until
2026-12-12 it divided the hop's round trip by the floor's one-way half, which charged the
follower for a transport the hop does not contain: 2.6x p50 then, for the same samples.)
* jitter: deviation of a real ``robot`` process's tick period (its ground-truth stamps) from
  20 ms.

Layouts (issue 15), one after the other in one run: ``processes`` (the follower and the robot
each their own process) and ``container`` (both in one ``omni_robot container`` process);
``container_vs_processes_hop_p50`` / ``_p99`` compare their broadcast hops.
"""

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np
import yaml
import rclpy
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data

from formation_broadcast import transport
from omni_robot.messages import make_odometry
from omni_robot.results import emit_json

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PREFIX = os.path.join(ROOT, 'ros_ws', 'install')
ECHO = '''
import rclpy
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from nav_msgs.msg import Odometry
rclpy.init()
node = Node('echo')
pub = node.create_publisher(Odometry, '/bench/pong', qos_profile_sensor_data)
node.create_subscription(Odometry, '/bench/ping', lambda data: pub.publish(data),
                         qos_profile_sensor_data, raw=True)
try:
    rclpy.spin(node)
except BaseException:
    pass
'''
STEP = 1e-3


def percentiles(values_s):
    """p50 and p99 in milliseconds."""
    values = np.asarray(values_s) * 1e3
    return {'p50_ms': float(np.percentile(values, 50)), 'p99_ms': float(np.percentile(values, 99)),
            'samples': int(values.size)}


class Bench(Node):
    """Publishes pings and leader broadcasts; records what comes back."""

    def __init__(self):
        super().__init__('latency_bench')
        self.ping_pub = self.create_publisher(Odometry, '/bench/ping', qos_profile_sensor_data)
        self.odom_pub = self.create_publisher(Odometry, '/formation/odom', qos_profile_sensor_data)
        self.sent_ping, self.sent_leader = {}, {}
        self.round_trips, self.hops, self.robot_stamps = [], [], []
        self.create_subscription(Odometry, '/bench/pong', self.on_pong, qos_profile_sensor_data)
        self.create_subscription(Odometry, '/f1/reference', self.on_reference,
                                 qos_profile_sensor_data)
        self.create_subscription(Odometry, '/r1/ground_truth', self.on_truth,
                                 qos_profile_sensor_data)
        self.sequence = 0
        self.measuring = False
        self.create_timer(0.02, self.tick)

    def tick(self):
        self.sequence += 1
        now = time.perf_counter()
        stamp = self.get_clock().now().to_msg()
        self.sent_ping[self.sequence] = now
        self.ping_pub.publish(make_odometry(stamp, 'ping', (self.sequence * STEP, 0, 0), (0, 0, 0)))
        self.sent_leader[self.sequence] = time.perf_counter()
        self.odom_pub.publish(make_odometry(stamp, 'leader', (self.sequence * STEP, 0, 0),
                                            (0, 0, 0)))
        self.odom_pub.publish(make_odometry(stamp, 'f1', (-1.0, 0, 0), (0, 0, 0)))

    def on_pong(self, msg):
        k = int(round(msg.pose.pose.position.x / STEP))
        if self.measuring and k in self.sent_ping:
            self.round_trips.append(time.perf_counter() - self.sent_ping[k])

    def on_reference(self, msg):
        k = int(round((msg.pose.pose.position.x + 1.0) / STEP))  # offset (-1, 0) at heading 0
        if self.measuring and k in self.sent_leader:
            self.hops.append(time.perf_counter() - self.sent_leader[k])

    def on_truth(self, msg):
        if self.measuring:
            self.robot_stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)


FOLLOWER_PARAMETERS = {'name': 'f1', 'robots': ['leader', 'f1'], 'offset': [-1.0, 0.0, 0.0],
                       'predict_leader': False}


def start_peers(layout, folder):
    """The echo process, and the follower and robot as two processes or one container."""
    echo = subprocess.Popen([sys.executable, '-c', ECHO])
    quiet = {'stdout': subprocess.DEVNULL, 'stderr': subprocess.DEVNULL}
    if layout == 'container':
        rows = []
        for node, package, executable, parameters in (
                ('f1_formation', 'formation_broadcast', 'formation_follower', FOLLOWER_PARAMETERS),
                ('r1', 'omni_robot', 'robot', {'name': 'r1'})):
            path = os.path.join(folder, f'{node}.yaml')
            with open(path, 'w', encoding='utf-8') as stream:
                yaml.safe_dump({'/**': {'ros__parameters': parameters}}, stream)
            rows.append('\t'.join([node, package, executable, path]))
        table = os.path.join(folder, 'table.tsv')
        with open(table, 'w', encoding='utf-8') as stream:
            stream.write('\n'.join(rows) + '\n')
        container = os.path.join(PREFIX, 'omni_robot', 'lib', 'omni_robot', 'container')
        return [echo, subprocess.Popen([container, '--table', table], **quiet)]
    follower = os.path.join(PREFIX, 'formation_broadcast', 'lib', 'formation_broadcast',
                            'formation_follower')
    robot = os.path.join(PREFIX, 'omni_robot', 'lib', 'omni_robot', 'robot')
    # The same parameters as the container's, as command-line values (JSON is valid YAML).
    follower_args = [arg for name, value in FOLLOWER_PARAMETERS.items()
                     for arg in ('-p', f'{name}:={json.dumps(value)}')]
    return [echo, subprocess.Popen([follower, '--ros-args', *follower_args], **quiet),
            subprocess.Popen([robot, '--ros-args', '-p', 'name:=r1'], **quiet)]


def measure(layout, seconds, folder):
    """One layout's floor, hop and jitter."""
    peers = start_peers(layout, folder)
    rclpy.init()
    bench = Bench()
    executor = SingleThreadedExecutor()
    executor.add_node(bench)
    try:
        bench.measuring = True
        deadline = time.monotonic() + 30.0  # bounded wait until every peer answers
        while time.monotonic() < deadline and not (
                bench.round_trips and bench.hops and bench.robot_stamps):
            executor.spin_once(timeout_sec=0.01)
        for samples in (bench.round_trips, bench.hops, bench.robot_stamps):
            samples.clear()
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.005)
    finally:
        executor.shutdown()
        bench.destroy_node()
        rclpy.try_shutdown()
        for peer in peers:
            peer.send_signal(2)
        for peer in peers:
            try:
                peer.wait(timeout=10)
            except subprocess.TimeoutExpired:
                peer.kill()
    floor = percentiles(bench.round_trips)
    hop = percentiles(bench.hops)
    periods = np.diff(np.asarray(bench.robot_stamps))
    return {'floor_round_trip': floor,
            'floor_one_hop': percentiles(np.asarray(bench.round_trips) / 2.0),
            'broadcast_hop_round_trip': hop,
            'hop_vs_floor_p50': hop['p50_ms'] / floor['p50_ms'],
            'hop_vs_floor_p99': hop['p99_ms'] / floor['p99_ms'],
            'robot_period_jitter': percentiles(np.abs(periods - 0.02))}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--json', required=True)
    parser.add_argument('--seconds', type=float, default=20.0)
    parser.add_argument('--transport', choices=transport.TRANSPORTS, default='udp')
    parser.add_argument('--layouts', nargs='+', choices=['processes', 'container'],
                        default=['processes', 'container'])
    args = parser.parse_args()
    # Before rclpy.init: this process and its peers read the same settings.
    os.environ.update(transport.for_this_process(args.transport))
    folder = tempfile.mkdtemp(prefix='latency_')
    layouts = {layout: measure(layout, args.seconds, folder) for layout in args.layouts}
    # The first layout's figures stay at the top level (the report's earlier shape).
    report = dict(layouts[args.layouts[0]], layouts=layouts, target_hop_vs_floor=1.5,
                  seconds=args.seconds, transport=args.transport,
                  machine={'cpus': os.cpu_count(), 'python': platform.python_version()})
    if {'processes', 'container'} <= set(layouts):
        for quantile in ('p50', 'p99'):
            report[f'container_vs_processes_hop_{quantile}'] = (
                layouts['container']['broadcast_hop_round_trip'][f'{quantile}_ms']
                / layouts['processes']['broadcast_hop_round_trip'][f'{quantile}_ms'])
    emit_json(report, args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
