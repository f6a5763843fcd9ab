"""What the nodes of a container share, and the switch that turns sharing on.

A container (:mod:`omni_robot.container`) turns sharing on before it builds its nodes; from
then on the nodes of one context share the broadcast's subscription
(:mod:`omni_robot.broadcast_hub`) and the simulated robots of one rate share one timer
(:mod:`omni_robot.tick_group`), and a message published through :func:`in_process` also goes
at once to the readers of its topic in the process (:func:`read_in_process`,
:class:`RawSubscription`), as rclcpp's intra-process communication does for components: over
DDS only while someone else subscribes, and each reader drops the DDS copies of what it read in
process. A robot's broadcast and ground truth go so (the followers' and tuner's hub, the
monitor). A node in a process of its own shares nothing, so both layouts run the same node
code.
"""

from collections import OrderedDict
import contextlib
import functools

#: The registries of shared things (dicts), emptied when sharing is turned off.
_REGISTRIES = []
_state = {'on': False}


def share_in_container(enabled=True):
    """Make the nodes created from now on in this process share what they can (the container
    calls this before it builds its nodes); ``False`` turns it off and forgets what was
    shared."""
    _state['on'] = enabled
    if not enabled:
        for registry in _REGISTRIES:
            registry.clear()


def sharing():
    """Whether nodes created now share (see :func:`share_in_container`)."""
    return _state['on']


def shared_registry():
    """A new dict for a module's shared things, emptied with sharing turned off."""
    registry = {}
    _REGISTRIES.append(registry)
    return registry


#: ``(id(context), resolved topic) -> [callback(data)]``: this process's in-process readers.
_IN_PROCESS_READERS = shared_registry()
#: The in-process reads queued by the innermost :func:`in_process_held` block, or None.
_held = {'calls': None}


def read_in_process(context, topic, callback):
    """Call ``callback(data)`` with every message that a node of ``context`` publishes on the
    resolved ``topic`` through :func:`in_process`: within that ``publish``, or at the end of
    the :func:`in_process_held` block it is in."""
    _IN_PROCESS_READERS.setdefault((id(context), topic), []).append(callback)


class InProcessPublisher:
    """A publisher that also hands each message to the process's readers of its topic.

    The message still goes out over DDS while anyone else subscribes (the recorder, nodes of
    other processes); a reader in the process then gets that copy too and drops it
    (:class:`CopyFilter`).
    """

    def __init__(self, publisher, context):
        self.publisher = publisher
        self._key = (id(context), publisher.topic_name)

    def publish(self, data):
        """Publish ``data`` over DDS unless every subscription it would reach is one of the
        process's in-process readers (rclcpp's rule: its ``get_subscription_count()`` against
        its intra-process subscriptions), then call those readers (the first exception of
        one is raised after all have been called: :func:`call_each`), or queue the calls
        while :func:`in_process_held` is on."""
        readers = _IN_PROCESS_READERS.get(self._key)
        if not readers:
            self.publisher.publish(data)
            return
        if self.publisher.get_subscription_count() > len(readers):
            self.publisher.publish(data)
        if _held['calls'] is None:
            call_each(readers, data)
        else:
            _held['calls'].extend(functools.partial(reader, data) for reader in readers)


@contextlib.contextmanager
def in_process_held():
    """Queue the in-process readers' calls of the messages published within, and make them,
    in order, on leaving (the first exception, of the block or of a call, raised after all).

    A container's tick group holds them while its robots publish, so that the publishes run
    together and then the reads, as they did through DDS. Read within each publish, 25 robots
    in two containers used 0.07-0.08 cores more than through DDS in three interleaved pairs of
    runs (scripts/bench/scale.py, 2026-12-21); held, 0.00-0.10 more, which three pairs do not
    tell from none.
    """
    outer, _held['calls'] = _held['calls'], []
    failure = None
    try:
        yield
    except Exception as error:  # noqa: BLE001 - raised after the held calls
        failure = error
    calls, _held['calls'] = _held['calls'], outer
    try:
        call_each(calls)
    except Exception as error:  # noqa: BLE001 - the first failure is raised
        failure = failure or error
    if failure is not None:
        raise failure


class CopyFilter:
    """Recognises the DDS copies of the messages a reader read in process, by their bytes.

    Parameters
    ----------
    kept : int
        Messages remembered, the oldest forgotten first: at least the subscription's queue
        depth, since DDS drops an older copy before it could come.
    """

    def __init__(self, kept):
        self.kept = kept
        self.copies = 0
        self._awaiting = OrderedDict()  # bytes read in process -> True, oldest first

    def read(self, data):
        """Note ``data``, just read in process."""
        self._awaiting[data] = True
        if len(self._awaiting) > self.kept:
            self._awaiting.popitem(last=False)

    def is_copy(self, data):
        """Whether ``data``, taken from DDS, is the copy of a message read in process (counted
        in ``copies``, and forgotten)."""
        if self._awaiting.pop(data, False):
            self.copies += 1
            return True
        return False


class RawSubscription:
    """A ``raw=True`` subscription of ``node`` calling ``on_bytes(data)``; while sharing is on
    it also reads what this process publishes on the topic through :func:`in_process`, and
    drops those messages' DDS copies (a :class:`CopyFilter` of ``kept`` messages).

    ``taken`` counts the messages taken from DDS (copies included), ``read_in_process`` those
    read in process, ``copies.copies`` the copies dropped.
    """

    def __init__(self, node, msg_type, topic, on_bytes, qos, kept):
        self.on_bytes = on_bytes
        self.taken = 0
        self.read_in_process = 0
        self.copies = CopyFilter(kept)
        self.subscription = node.create_subscription(msg_type, topic, self.on_dds_bytes, qos,
                                                     raw=True)
        self.topic_name = self.subscription.topic_name
        if sharing():
            read_in_process(node.context, self.topic_name, self.on_in_process_bytes)

    def on_dds_bytes(self, data):
        """A message taken from DDS: read unless it is the copy of one read in process."""
        self.taken += 1
        if not self.copies.is_copy(data):
            self.on_bytes(data)

    def on_in_process_bytes(self, data):
        """A message published in this process: read now. Its DDS copy is taken after the
        callback that published it, since a container's executor is single-threaded
        (:func:`omni_robot.node_runner.make_executor`)."""
        self.read_in_process += 1
        self.copies.read(data)
        self.on_bytes(data)


def in_process(node, publisher):
    """``publisher`` of ``node``, or while sharing is on an :class:`InProcessPublisher` of
    it."""
    return InProcessPublisher(publisher, node.context) if sharing() else publisher


def call_each(callbacks, *args):
    """Call every callback with ``args``; one that raises does not keep the call from the
    others (the first exception is raised after them all, for the executor to report)."""
    failure = None
    for callback in callbacks:
        try:
            callback(*args)
        except Exception as error:  # noqa: BLE001 - re-raised below
            failure = failure or error
    if failure is not None:
        raise failure
