#!/usr/bin/env python3
"""Leader and follower RMS over trajectory-time windows of recorded runs (from their bags).

    scripts/experiments/window_rms.py RUN_DIR [RUN_DIR ...] [--windows 10-20 22-30 32-40]
                                      [--json FILE]

Trajectory time counts from the leader's first reference. For ``circle_wear`` (wheel radius
−20 % at 20 s): compare ``--tuner on`` and ``--tuner fixed`` runs over 32–40 s (issue 12).
"""

import argparse
import math

import numpy as np

from formation_broadcast import bag_checks
from omni_robot.results import emit_json


def window_rms(run, windows):
    """``{robot: {window: RMS m}}`` of one run folder's bag."""
    data = bag_checks.load_bag(f'{run}/bag')
    start = data.references['leader'].times[0]
    grid = np.arange(start, data.references['leader'].times[-1], 0.02)
    errors = bag_checks.slot_errors(data.truth, data.references,
                                    bag_checks.offsets_of(data.run_info),
                                    bag_checks.leader_timeline(data.changes), grid)
    result = {}
    for robot, error in errors.items():
        result[robot] = {}
        for low, high in windows:
            inside = error[(grid - start >= low) & (grid - start < high)]
            inside = inside[np.isfinite(inside)]
            result[robot][f'{low:g}-{high:g}'] = \
                math.sqrt(float(np.mean(inside ** 2))) if inside.size else None
    return result


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('runs', nargs='+')
    parser.add_argument('--windows', nargs='+', default=['10-20', '22-30', '32-40'])
    parser.add_argument('--json')
    args = parser.parse_args()
    windows = [tuple(float(v) for v in w.split('-')) for w in args.windows]
    emit_json({run: window_rms(run, windows) for run in args.runs}, args.json)


if __name__ == '__main__':
    main()
