"""The Jazzy ``main()`` pattern shared by every node of the project.

``rclpy.init()`` / ``try: spin`` / ``except (KeyboardInterrupt,
ExternalShutdownException)`` / ``finally: rclpy.try_shutdown()``, plus two
rules:

* SIGINT and SIGTERM only set a flag that the spin loop checks. A
  ``KeyboardInterrupt`` raised while rclpy converts a message in C++ turns into
  a ``RuntimeError`` and a non-zero exit; a flag never interrupts a callback.
  A timer of the runner's own checks the flag too and completes the future the executor
  spins on: the events executor's timeout is no bound while callbacks are waiting (its queue
  runs on past the deadline until it is empty), so a saturated container would otherwise
  never see the flag (it went on for seconds after SIGINT at 25 robots, 2026-12-21).
* Exit codes: 2 for a configuration refused while building the node (whatever the
  constructor raised: a core validator's ``ValueError``, rclpy's ``ParameterException``,
  a bad YAML or regular expression in a parameter, a missing file), with a message naming
  it and before anything is published; 1 with a traceback for anything raised while
  running (a runtime bug is not a bad parameter) or by ``on_shutdown``; teardown always
  runs.
* Teardown is bounded and does not destroy the nodes: rclpy's ``destroy_node`` hung in about
  1 of 40 formation runs on two cores (2 of about 35 on 2026-12-16, nine processes each),
  after ``on_shutdown`` had saved the node's outputs, in ``destroy_when_not_in_use`` holding
  the GIL (tracebacks from SIGUSR1 and faulthandler: a robot and a recorder, with either
  executor, the second after its node had left the executor). So after ``on_shutdown``, the
  executor's shutdown and ``rclpy.try_shutdown()``, the process ends with ``os._exit`` (the
  interpreter's finalisation would destroy the nodes); the middleware participant ends with
  it. Two watchdogs bound what is left: a Python thread after ``TEARDOWN_LIMIT_S`` (where it
  hangs, the node's exit code) and faulthandler's C thread, which needs no GIL,
  ``BACKSTOP_S`` later (tracebacks, exit 1).
"""

import faulthandler
import os
import signal
import sys
import threading
import traceback

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from omni_robot.ros_params import parameter_help


#: Callback failures of a container printed with their traceback (then counted per hundred).
FULL_FAILURE_REPORTS = 5
#: How long the executor spins between the runner's checks (its stop flag, a finished node).
SPIN_SLICE_S = 0.1
#: Seconds the teardown (the executor's shutdown and rclpy's) may take before the watchdog
#: exits.
TEARDOWN_LIMIT_S = 5.0
#: Seconds after that at which faulthandler's watchdog, which needs no GIL, ends the process.
BACKSTOP_S = 2.0


def _teardown_watchdog(program, code):
    """A daemon timer that ends a hung teardown with ``code`` and says why."""
    def expire():
        print(f'{program}: teardown hung for {TEARDOWN_LIMIT_S:g} s in rclpy (traceback '
              'below); outputs were already saved, exiting without it', file=sys.stderr)
        faulthandler.dump_traceback(all_threads=True)
        sys.stderr.flush()
        os._exit(code)
    timer = threading.Timer(TEARDOWN_LIMIT_S, expire)
    timer.daemon = True
    return timer


class StopFlag:
    """Set by SIGINT/SIGTERM; read by the spin loop."""

    def __init__(self):
        self.requested = False

    def __call__(self, signum, frame):
        self.requested = True


def make_executor(kind=None, context=None):
    """The executor ``kind``, else the one named by ``OMNI_EXECUTOR``: ``events`` (default,
    rclpy.experimental.EventsExecutor) or ``single`` (SingleThreadedExecutor).

    The events executor costs about a third less CPU per node at 50 Hz (docs/RELIABILITY.md):
    on two cores shared by a dozen nodes that is the headroom a restarted node starts in.
    """
    kind = kind or os.environ.get('OMNI_EXECUTOR', 'events')
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    if kind != 'single':
        raise ValueError(f"OMNI_EXECUTOR must be 'single' or 'events', got {kind!r}")
    return SingleThreadedExecutor(context=context)


def print_help(program, summary, parameters):
    """The ``--help`` text of a node: how to set its parameters, and each of them."""
    print(f'usage: {program} [--ros-args [-p NAME:=VALUE ...] [--params-file FILE] '
          '[-r __node:=NAME]]')
    if summary:
        print(f'\n{summary}')
    if parameters:
        print('\nparameters:')
        print('\n'.join(parameter_help(parameters)))


def wants_help(args):
    """Whether the command line (program name first) asks for help before any ROS arguments."""
    own = list(args[1:])
    if '--ros-args' in own:
        own = own[:own.index('--ros-args')]
    return '-h' in own or '--help' in own


def run_node(node_factory, program, args=None, executor_kind=None, parameters=None,
             summary=None):
    """Create the node with ``node_factory()``, spin it until Ctrl-C/SIGTERM, shut down.

    Parameters
    ----------
    node_factory : callable
        Returns the node (whose optional ``on_shutdown()`` runs after spinning); whatever
        it raises is reported as a configuration error.
    program : str
        Name used in the error message.
    args : list of str, optional
        Command line for ``rclpy.init``.
    executor_kind : str, optional
        ``'single'`` or ``'events'`` for this node whatever ``OMNI_EXECUTOR`` says.
    parameters : list of ParamSpec, optional
        The node's declared parameters, listed by ``--help``.
    summary : str, optional
        One line saying what the node does, for ``--help``.

    Returns
    -------
    int
        0 after ``--help``. Otherwise the process ends here (:func:`run_nodes`) with 0 on a
        clean stop, 2 on a configuration error, 1 on a failure while running or in
        ``on_shutdown`` (the same code when the watchdog cuts a hung teardown short).
    """
    if wants_help(sys.argv if args is None else args):
        print_help(program, summary, parameters)
        return 0
    return run_nodes([node_factory], program, args, executor_kind)


def run_nodes(node_factories, program, args=None, executor_kind=None, keep_going=False):
    """Create every node, spin them on one executor until Ctrl-C/SIGTERM, shut them down.

    Parameters
    ----------
    node_factories : list of callable
        Each returns one node; the first that raises stops the build (exit 2, the nodes built
        so far are torn down).
    program, args, executor_kind
        As for :func:`run_node`.
    keep_going : bool
        A callback that raises is printed with its traceback and counted, and the nodes go
        on (a container of independent nodes); otherwise it stops them all with exit 1.

    Does not return: the process ends with the exit code of :func:`run_node` (the nodes are
    not destroyed, see the module docstring).
    """
    stop = StopFlag()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    # A process that does not stop is sent SIGUSR1 before it is killed: say where it hangs.
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    nodes, executor, code, failures = [], None, 0, 0
    try:
        for factory in node_factories:
            node, code = _build(factory, program)
            if node is None:
                break
            nodes.append(node)
        if code == 0 and nodes:
            executor = make_executor(executor_kind)
            for node in nodes:
                executor.add_node(node)
            stopping = _stop_watch(nodes[0], stop, nodes)
            while not stopping.done():
                try:
                    # A slice of every callback due, not one: the events executor's spin_once
                    # runs one, and a container at 25 robots has ~5000 a second, each paying
                    # this loop's checks.
                    executor.spin_until_future_complete(stopping, timeout_sec=SPIN_SLICE_S)
                except (KeyboardInterrupt, ExternalShutdownException):
                    raise
                except Exception:  # noqa: BLE001 - one node's bug must not stop the others
                    if not keep_going:
                        raise
                    failures += 1
                    # A node failing every tick must not flood the log: the first few in
                    # full, then a count every hundred.
                    if failures <= FULL_FAILURE_REPORTS:
                        traceback.print_exc()
                        print(f'{program}: a callback raised ({failures} so far, traceback '
                              'above); the other nodes go on', file=sys.stderr)
                    elif failures % 100 == 0:
                        print(f'{program}: {failures} callbacks raised so far; the other '
                              'nodes go on', file=sys.stderr)
                _check_stop(stopping, stop, nodes)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:  # noqa: BLE001 - a runtime failure: say where, exit 1
        traceback.print_exc()
        print(f'{program}: failed while running (traceback above)', file=sys.stderr)
        code = 1
    finally:
        code = _teardown(program, nodes, executor, code)
    # Exit here, not through the interpreter's finalisation, which would destroy the nodes.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def _check_stop(stopping, stop, nodes):
    """Complete ``stopping`` once a signal came, rclpy shut down or a node is done (the
    replayer at the end of its bag sets ``finished``)."""
    if not stopping.done() and (stop.requested or not rclpy.ok() or any(
            getattr(node, 'finished', False) for node in nodes)):
        stopping.set_result(True)


def _stop_watch(node, stop, nodes):
    """The future the spin loop waits for, checked every :data:`SPIN_SLICE_S` by a timer on
    ``node`` (steady time: a simulated clock may stand still)."""
    stopping = Future()
    node.create_timer(SPIN_SLICE_S, lambda: _check_stop(stopping, stop, nodes),
                      clock=Clock(clock_type=ClockType.STEADY_TIME))
    return stopping


def _build(node_factory, program):
    """``(node, 0)``, or ``(None, 2)`` after printing why the configuration was refused.

    Whatever a constructor raises (a core's ``ValueError``, rclpy's ``ParameterException``,
    a ``yaml.YAMLError`` or ``re.error`` from a parameter's content, a missing file) is a
    configuration the node cannot run with: a message, no traceback, exit 2.
    """
    try:
        return node_factory(), 0
    except (KeyboardInterrupt, ExternalShutdownException):
        raise
    except Exception as error:  # noqa: BLE001 - every build failure is a configuration error
        kind = '' if isinstance(error, (ValueError, ParameterException)) \
            else f'{type(error).__name__}: '
        print(f'{program}: invalid configuration: {kind}{error}', file=sys.stderr)
        return None, 2


def _teardown(program, nodes, executor, code):
    """Save the nodes' outputs and stop the executor and rclpy, whatever happens; returns the
    exit code."""
    for node in nodes:
        if hasattr(node, 'on_shutdown'):
            try:
                node.on_shutdown()
            except Exception:  # noqa: BLE001 - teardown must go on
                traceback.print_exc()
                print(f'{program}: on_shutdown failed (traceback above)', file=sys.stderr)
                code = code or 1
    watchdog = _teardown_watchdog(program, code)
    watchdog.start()
    # Never cancelled: the process ends before it fires unless something below hangs.
    faulthandler.dump_traceback_later(TEARDOWN_LIMIT_S + BACKSTOP_S, exit=True)
    if executor is not None:
        executor.shutdown()
    # The nodes are not destroyed: rclpy's destroy_node() waits, holding the GIL, until its
    # handle is no longer in use, and hung there for good (module docstring). The process
    # ends right after this, and its middleware participant ends with it.
    rclpy.try_shutdown()
    watchdog.cancel()
    return code
