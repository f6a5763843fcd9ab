"""ROS 2 node that relays the broadcast through a faulty link (fault injection).

``ros2 run formation_broadcast fault_relay --ros-args -p drop:=0.2 -p delay:=0.1``

The robots publish on ``input_topic`` (their ``broadcast_topic`` parameter);
this node re-publishes every message on ``output_topic`` (``/formation/odom``)
after :class:`~formation_broadcast.link_faults.FaultyLink` has dropped, delayed,
jittered or reordered it, seeded. Messages stay serialized (never decoded), so
the relay adds no conversion cost; due messages leave on a ``tick_hz`` timer.
"""

import sys

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.qos import qos_profile_sensor_data
from rclpy.node import Node

from formation_broadcast.link_faults import FaultyLink, LinkFaults
from formation_broadcast.scenario import SENT_TOPIC
from omni_robot.diagnostics import OK, DiagnosticsReporter, Health
from omni_robot.node_runner import run_node
from omni_robot.robot_node import BROADCAST_TOPIC
from omni_robot.ros_params import ParamSpec, declare_all

PARAMETERS = [
    ParamSpec('input_topic', SENT_TOPIC, 'Topic the robots broadcast on', read_only=True),
    ParamSpec('output_topic', BROADCAST_TOPIC, 'Topic the formation listens on',
              read_only=True),
    ParamSpec('drop', 0.0, 'Probability that a message is lost', (0.0, 1.0), read_only=True),
    ParamSpec('delay', 0.0, 'Fixed delay (s)', (0.0, 60.0), read_only=True),
    ParamSpec('jitter', 0.0, 'Extra delay uniform in [0, jitter] (s)', (0.0, 60.0),
              read_only=True),
    ParamSpec('reorder', False, 'Let jitter reorder messages (otherwise FIFO)', read_only=True),
    ParamSpec('tick_hz', 500.0, 'How often due messages are released', (1.0, 10000.0),
              read_only=True),
    ParamSpec('seed', 0, 'Seed of the drops and the jitter', (0, 2**31 - 1), read_only=True),
]


class FaultRelayNode(Node):
    """Relays ``input_topic`` to ``output_topic`` through a :class:`FaultyLink`."""

    def __init__(self, node_name='fault_relay', **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = declare_all(self, PARAMETERS)
        p = self.params
        self.faults = LinkFaults(p['drop'], p['delay'], p['jitter'], p['reorder'])
        self.link = FaultyLink(self.faults, np.random.default_rng(p['seed']))
        self.publisher = self.create_publisher(Odometry, p['output_topic'],
                                               qos_profile_sensor_data)
        self.create_subscription(Odometry, p['input_topic'], self._on_message,
                                 qos_profile_sensor_data, raw=True)
        self.create_timer(1.0 / p['tick_hz'], self._release)
        self.diagnostics = DiagnosticsReporter(self, 'fault relay', 'formation', self.health)
        self.get_logger().info(
            f'relaying {p["input_topic"]} -> {p["output_topic"]} with drop {p["drop"]:g}, '
            f'delay {p["delay"]:g} s, jitter {p["jitter"]:g} s, '
            f'{"reordering" if p["reorder"] else "FIFO"}, seed {p["seed"]}')

    def _now_s(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_message(self, data):
        self.link.send(self._now_s(), data)
        self._release()

    def _release(self):
        for data in self.link.receive(self._now_s()):
            self.publisher.publish(data)

    def health(self):
        """Messages offered, dropped, delivered and in flight."""
        link = self.link
        return Health(OK, 'relaying', {'offered': link.offered, 'dropped': link.dropped,
                                       'delivered': link.delivered, 'queued': link.queued})

    def on_shutdown(self):
        """Say what the link did (the runner calls this at exit)."""
        link = self.link
        self.get_logger().info(f'offered {link.offered}, dropped {link.dropped}, delivered '
                               f'{link.delivered}, {link.queued} still in flight')


def main(args=None):
    """Entry point of ``ros2 run formation_broadcast fault_relay``."""
    return run_node(FaultRelayNode, 'fault_relay', args,
                    parameters=PARAMETERS, summary=__doc__.split('\n')[0])


if __name__ == '__main__':
    sys.exit(main())
