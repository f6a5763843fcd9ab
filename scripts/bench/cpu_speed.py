#!/usr/bin/env python3
"""How steady the machine's own speed is: one fixed pure-Python loop, timed again and again.

    scripts/bench/cpu_speed.py --json FILE [--repeats 40]

Each repeat runs the same loop (two million multiply-adds) and records the thread CPU time it
took, in ms; nothing else of the project runs. On a machine whose speed does not vary, the
repeats agree to a few per cent. On a shared virtual machine they need not: the scale
benchmark's missed ticks (``scale.py``) depend on the CPU time each callback takes, so a
spread here is a spread there.
"""

import argparse
import os
import platform
import statistics
import sys
import time

LOOP = 2_000_000


def loop_ms():
    """Thread CPU time (ms) of one run of the fixed loop."""
    start = time.thread_time()
    total = 0
    for i in range(LOOP):
        total += i * i
    return 1e3 * (time.thread_time() - start)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--json', required=True)
    parser.add_argument('--repeats', type=int, default=40)
    args = parser.parse_args()
    times = [loop_ms() for _ in range(args.repeats)]
    from omni_robot.results import emit_json
    emit_json({'machine': {'cpus': os.cpu_count(), 'python': platform.python_version()},
               'loop': f'{LOOP} multiply-adds', 'loop_ms': [round(t, 2) for t in times],
               'median_ms': statistics.median(times), 'min_ms': min(times),
               'max_ms': max(times), 'max_over_min': max(times) / min(times)}, args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
