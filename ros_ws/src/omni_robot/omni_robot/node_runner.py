"""The Jazzy ``main()`` pattern shared by every node of the project.

``rclpy.init()`` / ``try: spin`` / ``except (KeyboardInterrupt,
ExternalShutdownException)`` / ``finally: rclpy.try_shutdown()``, plus two
rules:

* SIGINT and SIGTERM only set a flag that the spin loop checks. A
  ``KeyboardInterrupt`` raised while rclpy converts a message in C++ turns into
  a ``RuntimeError`` and a non-zero exit; a flag never interrupts a callback.
* A bad parameter or file (``ValueError`` from a core validator, or rclpy's
  ``ParameterException``) prints a message naming it and exits 2 before
  anything is published.
"""

import faulthandler
import os
import signal
import sys

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions


class StopFlag:
    """Set by SIGINT/SIGTERM; read by the spin loop."""

    def __init__(self):
        self.requested = False

    def __call__(self, signum, frame):
        self.requested = True


def make_executor():
    """The executor named by ``OMNI_EXECUTOR``: ``single`` (default) or ``events``
    (rclpy.experimental.EventsExecutor), for the scale benchmark's comparison."""
    kind = os.environ.get('OMNI_EXECUTOR', 'single')
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    if kind != 'single':
        raise ValueError(f"OMNI_EXECUTOR must be 'single' or 'events', got {kind!r}")
    return SingleThreadedExecutor()


def run_node(node_factory, program, args=None):
    """Create the node with ``node_factory()``, spin it until Ctrl-C/SIGTERM, shut down.

    Parameters
    ----------
    node_factory : callable
        Returns the node (whose optional ``on_shutdown()`` runs after spinning); may raise ``ValueError`` or ``ParameterException`` for bad
        configuration.
    program : str
        Name used in the error message.
    args : list of str, optional
        Command line for ``rclpy.init``.

    Returns
    -------
    int
        Process exit code: 0 on a clean stop, 2 on a configuration error.
    """
    stop = StopFlag()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    node = None
    executor = None
    try:
        node = node_factory()
        executor = make_executor()
        executor.add_node(node)
        while not stop.requested and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException) as error:
        print(f'{program}: invalid configuration: {error}', file=sys.stderr)
        return 2
    finally:
        # If teardown ever hangs, say where in the log.
        faulthandler.dump_traceback_later(5.0, exit=False)
        if node is not None:
            if hasattr(node, 'on_shutdown'):
                node.on_shutdown()
            # The executor must let go of the node first: destroy_node() waits until its
            # handle is no longer in use, and an executor that still holds it hangs it for good
            # (seen twice in about forty 9-process runs on two cores).
            if executor is not None:
                executor.shutdown()
            node.destroy_node()
        rclpy.try_shutdown()
        faulthandler.cancel_dump_traceback_later()
    return 0
