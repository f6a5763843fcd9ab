#!/usr/bin/env python3
"""Check a recorded bag with an independent reader (mcap-ros2-support) against its metadata.yaml.

    scripts/experiments/check_bag.py BAG [--rate 50]

Decodes every message with mcap_ros2's decoder, compares per-topic counts with
metadata.yaml and with ``rate x span`` for the 50 Hz topics, and prints JSON.
"""

import argparse
import json
import os
import sys

import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('bag')
    parser.add_argument('--rate', type=float, default=50.0)
    args = parser.parse_args()
    mcap_file = [f for f in sorted(os.listdir(args.bag)) if f.endswith('.mcap')][0]
    counts, spans, failures = {}, {}, 0
    with open(os.path.join(args.bag, mcap_file), 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages():
            if decoded is None:
                failures += 1
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            first, _ = spans.get(channel.topic, (message.log_time, 0))
            spans[channel.topic] = (first, message.log_time)
    with open(os.path.join(args.bag, 'metadata.yaml'), encoding='utf-8') as stream:
        info = yaml.safe_load(stream)['rosbag2_bagfile_information']
    declared = {t['topic_metadata']['name']: t['message_count']
                for t in info['topics_with_message_count']}
    rate_topics = {}
    for topic, count in counts.items():
        span = (spans[topic][1] - spans[topic][0]) * 1e-9
        expected = span * args.rate + 1
        # The broadcast carries every robot; gains go out only when they change (issue 17).
        periodic = not topic.endswith(('/formation/odom', '/gains'))
        if periodic and count > 0.5 * expected and span > 1.0:
            rate_topics[topic] = {'count': count, 'expected': round(expected),
                                  'deviation_percent': 100.0 * (count - expected) / expected}
    result = {'messages': sum(counts.values()), 'decode_failures': failures,
              'metadata_counts_match': declared == counts,
              'metadata_total_matches': info['message_count'] == sum(counts.values()),
              'max_abs_rate_deviation_percent': max(abs(v['deviation_percent'])
                                                    for v in rate_topics.values()),
              'topics_at_rate': rate_topics}
    print(json.dumps(result, indent=2))
    return 0 if failures == 0 and result['metadata_counts_match'] else 1


if __name__ == '__main__':
    sys.exit(main())
