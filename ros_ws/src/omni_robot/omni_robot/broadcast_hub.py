"""The broadcast subscription of a process, shared by the nodes of a container that read it.

Every robot publishes on the one broadcast topic. A process of K follower nodes with a
subscription each takes every broadcast K times, and every publisher delivers each message to
K readers of that process: at 10 robots in two containers the broadcast's ``publish`` took
~0.3 ms and the skipped broadcasts 30 us each (py-spy, 2026-12-17), both growing with N^2.
A :class:`BroadcastHub` takes each broadcast once, reads its sender's name from the bytes
(:func:`~omni_robot.messages.child_frame_id_from_cdr`), decodes it once if a node wants that
sender (:func:`~omni_robot.messages.odometry_from_cdr`, the message's fields read with one
``struct`` call: 5 us against 38 for ``deserialize_message``), and hands the same message to
each such node, as its own subscription would. The nodes validate it through the hub
(:meth:`BroadcastHub.validated`), once for all of them: the leader's broadcast reaches every
follower of a container.

In a container (:func:`omni_robot.sharing.share_in_container`) the nodes on one context and
one resolved topic share one hub, whose subscription lives on the first node that asked; a
node in a process of its own gets a hub of its own, so both layouts run the same code.

A container's hub also reads the broadcasts of the container's own robots in process
(:class:`omni_robot.sharing.RawSubscription`): within the robot's ``publish``, or for the
robots of a tick group's batch once all of them have published (:mod:`omni_robot.tick_group`),
not after every event the executor queued before the message's DDS copy. Such a message goes
out over DDS only while someone else subscribes (another container, the recorder:
:class:`omni_robot.sharing.InProcessPublisher`); its DDS copy is then taken and dropped (4-5 us
of the callback's CPU), counted in ``in_process_copies``. A message of another process that
carries a local robot's name has other bytes and is read as ever. Inside one container the
hop from the leader's broadcast to the followers' references was 1.29 ms at the median
through DDS against 1.42 ms across processes, and 0.60-0.74 ms read in process against
1.01-1.54 ms (2026-12-21, ``scripts/bench/formation_hop.py``, docs/RESULTS.md).
"""

from nav_msgs.msg import Odometry

from omni_robot.messages import (MessageRejected, child_frame_id_from_cdr, odometry_from_cdr,
                                 validated_odometry)
from omni_robot.robot_node import BROADCAST_TOPIC, broadcast_qos
from omni_robot.sharing import RawSubscription, call_each, shared_registry, sharing

#: ``(id(context), resolved topic) -> BroadcastHub`` of this process, while sharing is on.
_SHARED_HUBS = shared_registry()

#: Broadcasts read in process kept to recognise their DDS copies, per robot: the queue holds
#: two per robot (:func:`~omni_robot.robot_node.broadcast_qos`), so an older copy is dropped
#: by DDS before it could come.
COPIES_KEPT_PER_ROBOT = 4


class BroadcastHub:
    """One raw subscription of the broadcast, dispatching to registered consumers.

    A consumer has ``wants_broadcast(name) -> bool`` (counting what it skips),
    ``on_broadcast(msg)`` (the fields of a ``nav_msgs/Odometry`` by their names) and
    ``on_broadcast_rejected(reason)`` (bytes that are no such message: ``malformed``).

    Parameters
    ----------
    node : rclpy.node.Node
        Owner of the subscription.
    topic : str
        The resolved broadcast topic.
    robot_count : int
        Robots of the formation: sizes the queue (:func:`~omni_robot.robot_node.broadcast_qos`).
    """

    def __init__(self, node, topic, robot_count):
        self.topic = topic
        self.consumers = []
        self._validated_msg, self._validated = None, None
        # In a container it also reads the container's robots' broadcasts in process.
        self.reader = RawSubscription(node, Odometry, topic, self._dispatch,
                                      broadcast_qos(robot_count),
                                      COPIES_KEPT_PER_ROBOT * robot_count)
        self.subscription = self.reader.subscription

    @property
    def taken(self):
        """Broadcasts taken from DDS (with the copies of those read in process)."""
        return self.reader.taken

    @property
    def read_in_process(self):
        """Broadcasts of this process's robots read in process."""
        return self.reader.read_in_process

    @property
    def in_process_copies(self):
        """DDS copies of broadcasts read in process, taken and dropped."""
        return self.reader.copies.copies

    def add(self, consumer):
        """Deliver the broadcasts ``consumer`` wants to it from now on."""
        self.consumers.append(consumer)

    def validated(self, msg):
        """``(pose, velocity, position_sigma)`` of a broadcast this hub handed out, validated
        once for all its consumers (:func:`~omni_robot.messages.validated_odometry`; each gets
        its own arrays).

        Raises
        ------
        MessageRejected
            As those functions do.
        """
        if msg is not self._validated_msg:
            try:
                self._validated = validated_odometry(msg)
            except MessageRejected as error:
                self._validated = error
            self._validated_msg = msg
        if isinstance(self._validated, MessageRejected):
            raise self._validated
        pose, velocity, sigma = self._validated
        return pose.copy(), velocity.copy(), sigma

    def _dispatch(self, data):
        try:
            name = child_frame_id_from_cdr(data)
        except MessageRejected as error:
            self._deliver(self.consumers, 'on_broadcast_rejected', error.reason)
            return
        users = [c for c in self.consumers if c.wants_broadcast(name)]
        if not users:
            return
        try:
            msg = odometry_from_cdr(data)
        except MessageRejected as error:
            self._deliver(users, 'on_broadcast_rejected', error.reason)
            return
        self._deliver(users, 'on_broadcast', msg)

    @staticmethod
    def _deliver(consumers, method, argument):
        """Call ``method(argument)`` on every consumer; one that raises does not keep the
        message from the others (:func:`~omni_robot.sharing.call_each`)."""
        call_each([getattr(consumer, method) for consumer in consumers], argument)


def broadcast_hub(node, consumer, robot_count, topic=BROADCAST_TOPIC):
    """Register ``consumer`` (see :class:`BroadcastHub`) for ``node``'s broadcast topic.

    Returns the process's shared hub for the node's context and resolved topic while sharing is
    on (creating it on ``node`` if it is the first), else a new hub on ``node``.
    """
    resolved = node.resolve_topic_name(topic)
    key = (id(node.context), resolved)
    hub = _SHARED_HUBS.get(key) if sharing() else None
    if hub is None:
        hub = BroadcastHub(node, resolved, robot_count)
        if sharing():
            _SHARED_HUBS[key] = hub
    hub.add(consumer)
    return hub
