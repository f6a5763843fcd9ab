#!/usr/bin/env python3
"""Per-message costs: rclpy's conversions against the CDR bytes of ``omni_robot.cdr``.

    scripts/bench/messages.py --json FILE [--count 5000]

Times (median of five batches, microseconds a message) writing and reading a broadcast
``nav_msgs/Odometry`` both ways (``fill_odometry`` + ``serialize_message`` against
``odometry_to_cdr``; ``deserialize_message`` against ``odometry_from_cdr``), and publishing
it as an object and as bytes to a subscriber in another process (loopback, best effort).
"""

import argparse
import os
import platform
import statistics
import subprocess
import sys
import time

import numpy as np

SUBSCRIBER_SECONDS = 60.0


def per_call_us(function, count):
    """Median over five batches of ``count`` calls of ``function``, in us a call."""
    batches = []
    for _ in range(5):
        started = time.perf_counter()
        for _ in range(count):
            function()
        batches.append((time.perf_counter() - started) / count * 1e6)
    return statistics.median(batches)


def codec_costs(count):
    """Writing and reading one broadcast Odometry, each way."""
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message, serialize_message
    from omni_robot.messages import fill_odometry, odometry_from_cdr, odometry_to_cdr
    stamp, msg = Odometry().header.stamp, Odometry()
    pose, velocity, covariance = np.array([1.0, 2.0, 0.3]), np.array([0.1, 0.2, 0.3]), \
        np.eye(3) * 1e-4
    data = odometry_to_cdr(stamp, 'follower_12', pose, velocity, covariance)
    return {
        'fill_odometry_and_serialize_message_us': per_call_us(
            lambda: serialize_message(fill_odometry(msg, stamp, 'follower_12', pose, velocity,
                                                    covariance)), count),
        'odometry_to_cdr_us': per_call_us(
            lambda: odometry_to_cdr(stamp, 'follower_12', pose, velocity, covariance), count),
        'deserialize_message_us': per_call_us(lambda: deserialize_message(data, Odometry),
                                              count),
        'odometry_from_cdr_us': per_call_us(lambda: odometry_from_cdr(data), count)}


def subscriber():
    """The other process: a raw subscription of the benchmark topic, until killed."""
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.qos import qos_profile_sensor_data
    rclpy.init()
    node = rclpy.create_node('bench_messages_subscriber')
    node.create_subscription(Odometry, 'bench_messages', lambda _: None,
                             qos_profile_sensor_data, raw=True)
    deadline = time.monotonic() + SUBSCRIBER_SECONDS
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)


def publish_costs(count):
    """Publishing one Odometry as an object and as its bytes, one subscriber elsewhere."""
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.qos import qos_profile_sensor_data
    from rclpy.serialization import serialize_message
    from omni_robot.messages import make_odometry
    rclpy.init()
    node = rclpy.create_node('bench_messages_publisher')
    publisher = node.create_publisher(Odometry, 'bench_messages', qos_profile_sensor_data)
    other = subprocess.Popen([sys.executable, __file__, '--subscriber'])
    try:
        deadline = time.monotonic() + 30.0
        while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        if publisher.get_subscription_count() == 0:
            raise RuntimeError('the subscriber process never matched')
        msg = make_odometry(Odometry().header.stamp, 'follower_12', (1.0, 2.0, 0.3),
                            (0.1, 0.2, 0.3), np.eye(3) * 1e-4)
        data = serialize_message(msg)
        return {'publish_object_us': per_call_us(lambda: publisher.publish(msg), count),
                'publish_bytes_us': per_call_us(lambda: publisher.publish(data), count)}
    finally:
        other.kill()
        other.wait()
        rclpy.try_shutdown()


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--json')
    parser.add_argument('--count', type=int, default=5000)
    parser.add_argument('--subscriber', action='store_true', help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.subscriber:
        subscriber()
        return 0
    if not args.json:
        parser.error('--json is required')
    from omni_robot.results import emit_json
    emit_json({'machine': {'cpus': os.cpu_count(), 'python': platform.python_version()},
               'count': args.count, **codec_costs(args.count),
               **publish_costs(args.count)}, args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
