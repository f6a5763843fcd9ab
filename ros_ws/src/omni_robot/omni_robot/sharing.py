"""What the nodes of a container share, and the switch that turns sharing on.

A container (:mod:`omni_robot.container`) turns sharing on before it builds its nodes; from
then on the nodes of one context share the broadcast's subscription
(:mod:`omni_robot.broadcast_hub`) and the simulated robots of one rate share one timer
(:mod:`omni_robot.tick_group`). A node in a process of its own shares nothing, so both
layouts run the same node code.
"""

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
