"""Before/after figure of two fuzz runs: each follower's distance to its slot over time.

``python scripts/experiments/fuzz_figure.py BEFORE_DIR AFTER_DIR --out runs/fuzz_figure``

BEFORE_DIR and AFTER_DIR are ``scripts/fuzz.sh --out`` folders (the "before" run made with
the nodes of a commit without the plausibility gate, see docs/RELIABILITY.md). Writes
``OUT.png`` and ``OUT.json`` (the largest slot error per follower during the fuzz and over
its last 5 s of run).
"""

import argparse
import json
import os

import matplotlib
import numpy as np

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

from formation_broadcast import bag_checks  # noqa: E402
from formation_broadcast.fuzz import window_max  # noqa: E402


def slot_errors(run):
    """``(grid relative to the fuzz start, {robot: error}, fuzz window)`` of one fuzz run."""
    with open(os.path.join(run, 'fuzz.json'), encoding='utf-8') as stream:
        start, end = json.load(stream)['fuzz_clock_s']
    data = bag_checks.load_bag(os.path.join(run, 'bag'))
    last = min(s.times[-1] for s in data.truth.values())
    grid = np.arange(start - 5.0, last, 0.02)
    errors = bag_checks.slot_errors(data.truth, data.references,
                                    bag_checks.offsets_of(data.run_info),
                                    bag_checks.leader_timeline(data.changes), grid)
    return grid - start, errors, (0.0, end - start)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('before')
    parser.add_argument('after')
    parser.add_argument('--out', required=True, help='path without extension')
    args = parser.parse_args(argv)
    figure, axes = plt.subplots(figsize=(8, 3.8))
    result = {}
    for run, label, style in ((args.before, 'without the gate', '-'),
                              (args.after, 'with the gate', '--')):
        t, errors, (start, end) = slot_errors(run)
        result[label] = {'run': run, 'during_fuzz_max_m': window_max(t, errors, start, end),
                         'last_5_s_max_m': window_max(t, errors, t[-1] - 5.0, t[-1])}
        for robot, error in sorted(errors.items()):
            if robot != 'leader':
                axes.plot(t, np.maximum(error, 1e-5), style, lw=1, label=f'{robot}, {label}')
    axes.axvspan(start, end, color='0.85', label='fuzz (180 bad messages/s)')
    axes.set(xlabel='time from the fuzz start (s)', ylabel='distance to slot (m)',
             yscale='log', title='Followers under bad and forged messages (ground truth)')
    axes.grid(alpha=0.3, which='both')
    axes.legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(args.out + '.png', dpi=110)
    with open(args.out + '.json', 'w', encoding='utf-8') as stream:
        json.dump(result, stream, indent=2)
    print(json.dumps(result, indent=2))


if __name__ == '__main__':
    main()
