"""The Jazzy ``main()`` pattern shared by every node of the project.

``rclpy.init()`` / ``try: spin`` / ``except (KeyboardInterrupt,
ExternalShutdownException)`` / ``finally: rclpy.try_shutdown()``, plus one
rule: a bad parameter or file (``ValueError`` from a core validator, or
rclpy's ``ParameterException``) prints a message naming it and exits 2 before
anything is published.
"""

import signal
import sys

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException


def _raise_keyboard_interrupt(signum, frame):
    raise KeyboardInterrupt


def run_node(node_factory, program, args=None):
    """Create the node with ``node_factory()``, spin it until Ctrl-C/SIGTERM, shut down.

    Parameters
    ----------
    node_factory : callable
        Returns the node; may raise ``ValueError`` or ``ParameterException`` for bad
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
    rclpy.init(args=args)
    # SIGTERM stops the node like Ctrl-C, so supervisors get exit code 0 and a closed file.
    signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)
    node = None
    try:
        node = node_factory()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException) as error:
        print(f'{program}: invalid configuration: {error}', file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
