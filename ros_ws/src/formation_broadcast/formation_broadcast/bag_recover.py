"""``ros2 run formation_broadcast bag_recover IN OUT``: rebuild a valid bag from a truncated one.

``IN`` is a bag directory or ``.mcap`` file cut short (SIGKILL, power loss);
``OUT`` is a new bag directory. Every message of every complete chunk is kept.
"""

import argparse
import sys

from formation_broadcast.bag import BagError, recover


def main(argv=None):
    """Entry point; prints how many messages were saved."""
    parser = argparse.ArgumentParser(prog='bag_recover', description=__doc__.split('\n')[0])
    parser.add_argument('source', help='truncated bag directory or .mcap file')
    parser.add_argument('destination', help='new bag directory to write')
    args = parser.parse_args(argv)
    try:
        saved, skipped = recover(args.source, args.destination)
    except (BagError, OSError) as error:
        print(f'bag_recover: {error}', file=sys.stderr)
        return 2
    print(f'bag_recover: saved {saved} messages into {args.destination}'
          + (f'; skipped {skipped} whose channel or schema record was lost' if skipped else ''))
    return 0


if __name__ == '__main__':
    sys.exit(main())
