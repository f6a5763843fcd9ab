"""Node health on ``/diagnostics`` (``diagnostic_msgs/DiagnosticArray``), shared by every node.

Thin ROS helper. A node passes a ``health()`` callable returning a
:class:`Health`; :class:`DiagnosticsReporter` publishes it once per
``period`` as one ``DiagnosticStatus`` named ``<node name>: <component>``
with ``hardware_id`` = the robot (or ``formation``), so ``rqt_robot_monitor``
and a recorded bag show every node's state, rejected-message counts,
staleness and resets side by side.
"""

from dataclasses import dataclass, field
import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.qos import QoSProfile, ReliabilityPolicy

DIAGNOSTICS_TOPIC = '/diagnostics'
DIAGNOSTICS_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR
LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR', DiagnosticStatus.STALE: 'STALE'}


@dataclass
class Health:
    """One node's health: a level, a one-line message and named values."""

    level: bytes
    message: str
    values: dict = field(default_factory=dict)


def format_value(value):
    """Text of a diagnostic value: floats with 6 significant digits, ``nan`` for None."""
    if value is None:
        return 'nan'
    if isinstance(value, float):
        return f'{value:.6g}' if math.isfinite(value) else str(value)
    return str(value)


def rejected_values(rejected, prefix='rejected'):
    """``{'rejected': total, 'rejected.<reason>': n, ...}`` from a ``Counter`` of reasons."""
    values = {prefix: sum(rejected.values())}
    values.update({f'{prefix}.{reason}': count for reason, count in sorted(rejected.items())})
    return values


def make_status(name, hardware_id, health):
    """``DiagnosticStatus`` of ``health``."""
    return DiagnosticStatus(
        level=health.level, name=name, message=health.message, hardware_id=hardware_id,
        values=[KeyValue(key=str(k), value=format_value(v)) for k, v in health.values.items()])


class DiagnosticsReporter:
    """Publishes ``health()`` on ``/diagnostics`` every ``period`` seconds.

    Parameters
    ----------
    node : rclpy.node.Node
    component : str
        What the node is (``robot``, ``follower``, ``tuner``...); the status is
        named ``<node name>: <component>``.
    hardware_id : str
        The robot the node belongs to, or ``formation``.
    health : callable
        Returns a :class:`Health`, or a list of ``(component, hardware_id, Health)``
        for a node speaking for several robots (the tuner).
    period : float
        Seconds between reports.
    """

    def __init__(self, node, component, hardware_id, health, period=1.0):
        self.node = node
        self.component = component
        self.hardware_id = hardware_id
        self.health = health
        self.publisher = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC,
                                               DIAGNOSTICS_QOS)
        self.timer = node.create_timer(period, self.publish)

    def statuses(self):
        """The node's current ``DiagnosticStatus`` list."""
        report = self.health()
        if isinstance(report, Health):
            report = [(self.component, self.hardware_id, report)]
        return [make_status(f'{self.node.get_name()}: {component}', hardware_id, health)
                for component, hardware_id, health in report]

    def publish(self):
        """Publish one ``DiagnosticArray`` now."""
        array = DiagnosticArray(status=self.statuses())
        array.header.stamp = self.node.get_clock().now().to_msg()
        self.publisher.publish(array)
