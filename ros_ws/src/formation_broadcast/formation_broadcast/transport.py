"""Fast DDS transport and discovery settings of a run, in one place for the run script and
the benchmarks.

``python -m formation_broadcast.transport --transport udp|shm --network on|off [--config DIR]``
prints the ``export`` lines that ``scripts/run_formation.sh`` evaluates (profiles from the
package's ``share/formation_broadcast/config`` unless ``--config``).

* ``udp`` (default): UDPv4 only, no shared memory. A process SIGKILLed while it holds a Fast DDS
  shared-memory port stalls every writer that pushes into that port for 2-3 s
  (docs/RELIABILITY.md); UDP has no such lock. Without ``--network on`` it stays on the
  loopback (``fastdds_udp_localhost.xml``: UDP whitelisted to 127.0.0.1, unicast initial peers)
  with discovery range ``SUBNET``, because with ``LOCALHOST`` rmw_fastrtps replaces a profile's
  transports (shared memory again).
* ``shm``: Fast DDS's built-in transports (shared memory on one host), discovery ``LOCALHOST``,
  with ``fastdds_discovery.xml`` (more initial announcements) unless the user set a profile.
"""

import argparse
import os
import shlex

TRANSPORTS = ('udp', 'shm')
PROFILE_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'
RANGE_VARIABLE = 'ROS_AUTOMATIC_DISCOVERY_RANGE'


def default_config_dir():
    """The installed package's folder of Fast DDS profiles."""
    from ament_index_python.packages import get_package_share_directory
    return os.path.join(get_package_share_directory('formation_broadcast'), 'config')


def environment(transport, network, config_dir=None, user_profile=None):
    """Environment variables for ``transport`` ('udp' or 'shm') and ``network`` (bool).

    Parameters
    ----------
    transport : str
        'udp' or 'shm'.
    network : bool
        Whether discovery may leave this host.
    config_dir : str, optional
        Folder with the Fast DDS profiles (default: the installed package's).
    user_profile : str, optional
        The user's own ``FASTRTPS_DEFAULT_PROFILES_FILE``; it wins on shared memory, where the
        shipped profile only tunes discovery.

    Returns
    -------
    dict
        ``{FASTRTPS_DEFAULT_PROFILES_FILE: path, ROS_AUTOMATIC_DISCOVERY_RANGE: range}``.
    """
    if transport not in TRANSPORTS:
        raise ValueError(f"transport must be one of {', '.join(TRANSPORTS)}, got {transport!r}")
    config_dir = config_dir or default_config_dir()
    if transport == 'udp':
        profile = 'fastdds_udp.xml' if network else 'fastdds_udp_localhost.xml'
        return {PROFILE_VARIABLE: os.path.join(config_dir, profile), RANGE_VARIABLE: 'SUBNET'}
    return {PROFILE_VARIABLE: user_profile or os.path.join(config_dir, 'fastdds_discovery.xml'),
            RANGE_VARIABLE: 'SUBNET' if network else 'LOCALHOST'}


def for_this_process(transport, network=False, config_dir=None):
    """:func:`environment` with the user's own profile, if any, from this process's environment."""
    return environment(transport, network, config_dir, os.environ.get(PROFILE_VARIABLE))


def main(argv=None):
    """Print ``export NAME=value`` lines for the shell."""
    parser = argparse.ArgumentParser(prog='transport', description=__doc__.split('\n')[0])
    parser.add_argument('--transport', choices=TRANSPORTS, default='udp')
    parser.add_argument('--network', choices=['on', 'off'], default='off')
    parser.add_argument('--config', help='folder with the Fast DDS profiles (default: installed)')
    args = parser.parse_args(argv)
    variables = for_this_process(args.transport, args.network == 'on', args.config)
    for name, value in variables.items():
        print(f'export {name}={shlex.quote(value)}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
