"""A node process started ahead of time that becomes the node on a signal: a restart's spare.

    standby PACKAGE EXECUTABLE [ARGUMENTS...]

Imports what ``ros2 run PACKAGE EXECUTABLE`` would run (Python, rclpy, numpy and the node's
own modules: most of a node's start-up), prints ``standby ready (pid N)`` and waits. On
SIGUSR2 it runs that entry point with ``EXECUTABLE ARGUMENTS...`` as its command line, as if
it had just been started; SIGINT or SIGTERM before that end it with exit code 0 and nothing
run. An entry point whose module has ``preload(argv)`` (the container: the node classes of
its table) gets it called before the wait. Exit code 2 for an unknown entry point.

``scripts/run_formation.sh --respawn on`` keeps one spare of every process it restarts, so a
restart costs the node's construction and discovery, not an interpreter's start-up: on the
2-core development machine, a trajectory generator was constructed 0.13-0.17 s after the
signal against 0.62-0.71 s for a fresh process (0.25-0.28 s against 1.09-1.17 s with three
busy loops beside it; throw-away script).
"""

import os
import signal
import sys
from importlib.metadata import entry_points

#: The signal that makes the spare run its node.
GO = signal.SIGUSR2
#: The signals that end a spare that was never used.
STOP = (signal.SIGINT, signal.SIGTERM)


def find_entry_point(package, executable):
    """The ``console_scripts`` entry point ``executable`` of distribution ``package`` (its
    name as ``ros2 run`` spells it, with ``_`` or ``-``), or ``None``."""
    wanted = {package, package.replace('_', '-')}
    for entry in entry_points(group='console_scripts', name=executable):
        if entry.dist is not None and entry.dist.name in wanted:
            return entry
    return None


def main(argv=None):
    """Entry point of ``standby``; see the module docstring."""
    # Blocked before anything slow: a signal that comes early waits for sigwait below.
    signal.pthread_sigmask(signal.SIG_BLOCK, {GO, *STOP})
    argv = sys.argv[1:] if argv is None else argv
    usage = __doc__.split('\n\n')[1].strip()
    if argv[:1] in (['-h'], ['--help']):
        print(usage)
        return 0
    if len(argv) < 2:
        print(f'usage: {usage}', file=sys.stderr)
        return 2
    package, executable, arguments = argv[0], argv[1], argv[2:]
    entry = find_entry_point(package, executable)
    if entry is None:
        print(f'standby: no executable {executable!r} in package {package!r}', file=sys.stderr)
        return 2
    run = entry.load()
    node_argv = [executable, *arguments]
    preload = getattr(sys.modules[run.__module__], 'preload', None)
    if preload is not None:
        preload(node_argv)
    print(f'standby ready (pid {os.getpid()}): {package} {executable}', flush=True)
    if signal.sigwait({GO, *STOP}) != GO:
        return 0
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {GO, *STOP})
    sys.argv = node_argv
    return run()


if __name__ == '__main__':
    sys.exit(main())
