#!/usr/bin/env python3
"""Replayer memory: peak RSS playing a small and a large bag, against loading the large one.

    scripts/bench/replay_memory.py --json FILE [--messages 200000] [--dir DIR]

Writes two bags of broadcast Odometry messages (1 000 and ``--messages``, 1 ms apart), plays
each to its end with the installed replayer at rate 100 (the process exits 0 at the end of
the bag) and reads its peak resident memory; then measures what holding every message of
the large bag in a list costs (what the replayer did before it streamed).
"""

import argparse
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time

from rclpy.serialization import serialize_message

from formation_broadcast.bag import BagWriter, qos_profile_dict
from omni_robot.messages import make_odometry
from omni_robot.results import emit_json

LOAD_ALL = '''
import resource, sys
from formation_broadcast.bag import read_messages
messages = list(read_messages(sys.argv[1]))
print(len(messages), resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
'''


def write_bag(directory, count):
    """A bag of ``count`` Odometry messages on /formation/odom, 1 ms apart."""
    from nav_msgs.msg import Odometry
    writer = BagWriter(directory)
    qos = qos_profile_dict('keep_last', 5, 'best_effort', 'volatile')
    writer.add_topic('/formation/odom', 'nav_msgs/msg/Odometry', [qos])
    stamp = Odometry().header.stamp
    for k in range(count):
        t = 10**9 + k * 10**6
        stamp.sec, stamp.nanosec = divmod(t, 10**9)
        data = serialize_message(make_odometry(stamp, 'leader', (0.001 * k, 0.0, 0.0),
                                               (1.0, 0.0, 0.0), covariance=None))
        writer.write('/formation/odom', data, t, t)
    writer.close()


def peak_rss_mib(command):
    """Run ``command`` to its end; returns ``(exit code, its peak RSS in MiB, wall s)``."""
    started = time.perf_counter()
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(process.pid, 0)
    process.returncode = os.waitstatus_to_exitcode(status)
    return process.returncode, usage.ru_maxrss / 1024.0, time.perf_counter() - started


def replayer():
    prefix = os.environ['COLCON_PREFIX_PATH'].split(':')[0]
    return os.path.join(prefix, 'formation_broadcast', 'lib', 'formation_broadcast', 'replayer')


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--json', required=True)
    parser.add_argument('--messages', type=int, default=200_000)
    parser.add_argument('--dir', help='where the bags go (default: a temporary folder)')
    args = parser.parse_args()
    root = args.dir or tempfile.mkdtemp(prefix='replay_memory_')
    result = {'machine': platform.machine(), 'python': sys.version.split()[0],
              'cpus': os.cpu_count(), 'replay_rate': 100.0}
    for name, count in (('small', 1000), ('large', args.messages)):
        bag = os.path.join(root, name)
        write_bag(bag, count)
        code, rss, wall = peak_rss_mib([replayer(), '--ros-args', '-p', f'bag:={bag}',
                                        '-p', 'rate:=100.0'])
        result[name] = {'messages': count, 'bag_mib': os.path.getsize(
            os.path.join(bag, f'{name}_0.mcap')) / 2**20, 'replayer_exit': code,
            'replayer_peak_rss_mib': rss, 'replayer_wall_s': wall}
    done = subprocess.run([sys.executable, '-c', LOAD_ALL, os.path.join(root, 'large')],
                          capture_output=True, text=True, check=True)
    count, rss_kib = (int(v) for v in done.stdout.split())
    result['load_all_large_peak_rss_mib'] = rss_kib / 1024.0
    result['growth_small_to_large_mib'] = (result['large']['replayer_peak_rss_mib']
                                           - result['small']['replayer_peak_rss_mib'])
    emit_json(result, args.json)
    return 0 if result['large']['replayer_exit'] == 0 and count == args.messages else 1


if __name__ == '__main__':
    sys.exit(main())
