"""Broadcast hop latency from a bag: leader broadcast stamp -> follower reference stamp.

``python -m formation_broadcast.hop_latency BAG [--json FILE]``

A follower publishes its reference when the leader's broadcast arrives, stamped
with its own clock; the hop is that stamp minus the stamp of the newest leader
broadcast before it. On one machine (or namespaces of one machine) both clocks
are the same clock; across real machines they need to be synchronised (chrony/PTP)
for this number to mean anything.
"""

import argparse
import sys

import numpy as np

from formation_broadcast.bag import BagError, read_messages
from formation_broadcast.bag_states import matches, robot_of
from formation_broadcast.scenario import LEADER
from omni_robot.robot_node import BROADCAST_TOPIC
from omni_robot.messages import stamp_to_seconds
from omni_robot.results import emit_json


def hop_latencies(leader_stamps, reference_stamps, longest_s=0.1):
    """Per reference, its stamp minus the newest leader stamp at or before it (s).

    References with no leader stamp before them, or further than ``longest_s`` from it
    (holding, or filling a lost broadcast), are not hops and are left out.
    """
    leader = np.sort(np.asarray(leader_stamps, dtype=float))
    reference = np.asarray(reference_stamps, dtype=float)
    index = np.searchsorted(leader, reference, side='right') - 1
    valid = index >= 0
    hops = reference[valid] - leader[index[valid]]
    return hops[hops <= longest_s]


def summary(hops):
    """p50, p99 and count of hop latencies in ms."""
    if hops.size == 0:
        return {'count': 0, 'p50_ms': None, 'p99_ms': None}
    return {'count': int(hops.size), 'p50_ms': float(np.percentile(hops, 50) * 1e3),
            'p99_ms': float(np.percentile(hops, 99) * 1e3)}


def stamps_from_bag(path):
    """``(leader broadcast stamps, {follower: reference stamps})`` in seconds."""
    from rclpy.serialization import deserialize_message
    from nav_msgs.msg import Odometry
    leader, references = [], {}
    for topic, _, _, _, data in read_messages(path):
        if not matches(topic, BROADCAST_TOPIC) and not topic.endswith('/reference'):
            continue
        msg = deserialize_message(data, Odometry)
        stamp = stamp_to_seconds(msg.header.stamp)
        if matches(topic, BROADCAST_TOPIC):
            if msg.child_frame_id == LEADER:
                leader.append(stamp)
        elif not matches(topic, f'{LEADER}/reference'):
            references.setdefault(robot_of(topic), []).append(stamp)
    return leader, references


def main(argv=None):
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog='hop_latency', description=__doc__.split('\n')[0])
    parser.add_argument('bag')
    parser.add_argument('--json', help='write the result here')
    args = parser.parse_args(argv)
    try:
        leader, references = stamps_from_bag(args.bag)
    except BagError as error:
        print(f'hop_latency: {error}', file=sys.stderr)
        return 2
    result = {name: summary(hop_latencies(leader, stamps)) for name, stamps in references.items()}
    emit_json(result, args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
