"""Robot identity and topic names under ROS 2 name resolution (omni_robot.naming)."""

import pytest

from omni_robot.naming import robot_names


@pytest.mark.parametrize('name, namespace, node, robot, own, shared', [
    # name given: its topics under <name>/ in the node's namespace (the run script's layout)
    ('leader', '/', 'robot', 'leader', 'leader/reference', 'formation/odom'),
    ('leader', '/team_a', 'robot', 'leader', 'leader/reference', 'formation/odom'),
    # no name, a namespace: the identity follows it, the shared topics live one level up
    ('', '/leader', 'robot', 'leader', 'reference', '/formation/odom'),
    ('', '/team_a/leader', 'robot', 'leader', 'reference', '/team_a/formation/odom'),
    # no name, no namespace: the node name (-r __node:=leader)
    ('', '/', 'follower_1', 'follower_1', 'follower_1/reference', 'formation/odom'),
])
def test_identity_and_topics(name, namespace, node, robot, own, shared):
    names = robot_names(name, namespace, node)
    assert (names.robot, names.own('reference'), names.shared('formation/odom')) == \
        (robot, own, shared)
    assert names.shared('/elsewhere/odom') == '/elsewhere/odom'  # absolute: left alone
