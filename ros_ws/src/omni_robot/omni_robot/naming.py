"""Which robot a robot node is, and where its topics live (ROS 2 name resolution).

Pure core. A formation lives in one namespace ``F`` (``/`` unless ``-r __ns:=/F``): its
shared topics are ``F/formation/...`` and robot ``X``'s are ``F/X/reference``, ``F/X/cmd``,
... A robot node is robot ``X`` in either of two ways:

* in the formation's namespace, named by its ``name`` parameter or, without one, by its
  node name (``-r __node:=X``): its own topics are the relative names ``X/...``;
* in its own namespace ``F/X`` with ``name`` left empty (``-r __ns:=/F/X``): the identity
  follows the namespace, its own topics are the relative names ``reference``, ``cmd``, ...
  and the shared ones ``F/formation/...``.

Absolute names given by a parameter are left alone; every name stays remappable with ``-r``.
"""

from dataclasses import dataclass


@dataclass(frozen=True)
class RobotNames:
    """A robot's identity and how its own and the shared topic names are written."""

    robot: str
    own_prefix: str
    shared_prefix: str

    def own(self, topic):
        """The robot's own topic ``topic`` (``'reference'``, ``'cmd'``, ...)."""
        return self.own_prefix + topic

    def shared(self, topic):
        """A formation-wide topic (``'formation/odom'``); an absolute one is kept."""
        return topic if topic.startswith('/') else self.shared_prefix + topic


def robot_names(name, namespace, node_name):
    """:class:`RobotNames` of a robot node from its ``name`` parameter (may be empty), its
    namespace and its node name."""
    if name:
        return RobotNames(name, f'{name}/', '')
    if namespace not in ('', '/'):
        parent, robot = namespace.rstrip('/').rsplit('/', 1)
        return RobotNames(robot, '', f'{parent}/')
    return RobotNames(node_name, f'{node_name}/', '')
