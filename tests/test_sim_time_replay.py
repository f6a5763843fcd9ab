"""A recorded run replayed with its /clock, looping: the followers, the tuner and the monitor
run on the simulated time and follow it across the loop's backward jump."""

import math
import time

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from rclpy.serialization import serialize_message

from formation_broadcast.bag import BagWriter
from formation_broadcast.follower_node import FollowerNode
from formation_broadcast.formation import Offset, follower_reference
from formation_broadcast.monitor_node import MonitorNode
from formation_broadcast.replayer_node import ReplayerNode
from formation_broadcast.trajectories import Circle
from gakf_tuner.tuner_node import TunerNode
from omni_robot.messages import make_odometry, make_twist_stamped, stamp_to_seconds

pytestmark = [pytest.mark.ros, pytest.mark.slow]

BAG_START_S = 1000.0
BAG_SECONDS = 2.0
OFFSET = Offset(-1.0, 0.6)


def stamp_of(t):
    stamp = Odometry().header.stamp
    stamp.sec, stamp.nanosec = int(t), int(round(t % 1 * 1e9))
    return stamp


def write_run(directory):
    """2 s of a leader on the circle and a follower in its slot, as the recorder writes them."""
    writer = BagWriter(directory)
    odometry = {'extra_metadata': {'twist_frame': 'body'}}
    for topic in ('/formation/odom', '/leader/reference', '/leader/ground_truth',
                  '/f1/ground_truth'):
        writer.add_topic(topic, 'nav_msgs/msg/Odometry', [], **odometry)
    writer.add_topic('/leader/cmd', 'geometry_msgs/msg/TwistStamped', [])
    circle = Circle()
    for k in range(int(BAG_SECONDS * 50)):
        t = BAG_START_S + 0.02 * k
        pose, velocity = circle.sample(0.02 * k)
        slot, slot_velocity = follower_reference(pose, velocity, OFFSET)
        stamp, log = stamp_of(t), int(round(t * 1e9))
        for topic, msg in (
                ('/leader/reference', make_odometry(stamp, 'leader', pose, velocity)),
                ('/formation/odom', make_odometry(stamp, 'leader', pose, velocity)),
                ('/formation/odom', make_odometry(stamp, 'f1', slot, slot_velocity)),
                ('/leader/cmd', make_twist_stamped(stamp, velocity)),
                ('/leader/ground_truth', make_odometry(stamp, 'leader', pose, velocity)),
                ('/f1/ground_truth', make_odometry(stamp, 'f1', slot, slot_velocity))):
            writer.write(topic, serialize_message(msg), log, log)
    writer.close()


def test_replay_with_clock_and_loop_is_followed_across_the_backward_jump(ros_context, tmp_path):
    write_run(str(tmp_path / 'bag'))
    sim = Parameter('use_sim_time', value=True)
    replayer = ReplayerNode(context=ros_context, parameter_overrides=[
        Parameter('bag', value=str(tmp_path / 'bag')), Parameter('clock', value=True),
        Parameter('loop', value=True)])
    follower = FollowerNode(context=ros_context, parameter_overrides=[
        sim, Parameter('name', value='f1'), Parameter('robots', value=['leader', 'f1']),
        Parameter('offset', value=[-1.0, 0.6, 0.0])])
    tuner = TunerNode(context=ros_context, parameter_overrides=[
        sim, Parameter('robots', value=['leader'])])
    monitor = MonitorNode(context=ros_context, parameter_overrides=[
        sim, Parameter('followers', value=['f1']), Parameter('offsets', value=[-1.0, 0.6, 0.0]),
        Parameter('offset_frames', value=['leader']),
        Parameter('output', value=str(tmp_path / 'metrics.json'))])
    peer = Node('peer', context=ros_context)
    references = []
    peer.create_subscription(Odometry, '/f1/reference', references.append,
                             qos_profile_sensor_data)
    nodes = (replayer, follower, tuner, monitor, peer)
    executor = SingleThreadedExecutor(context=ros_context)

    def spin_until(condition, timeout_s):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not condition():
            executor.spin_once(timeout_sec=0.005)
        return condition()
    try:
        for node in nodes:
            executor.add_node(node)
        assert spin_until(lambda: replayer.loops >= 1 and follower.clock_jump.jumps >= 1
                          and tuner.clock_jump.jumps >= 1 and monitor.restarts >= 1, 8.0)
        stamps_before = [stamp_to_seconds(r.header.stamp) for r in references]
        steps_before = tuner.tuning['leader'].steps
        assert spin_until(lambda: replayer.loops >= 2, 4.0)
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
    # The first loop: followed on the bag's time, in the slot (not the stamp-0 of a clock
    # that had not started).
    assert len(stamps_before) > 40
    assert BAG_START_S <= min(stamps_before) and max(stamps_before) <= BAG_START_S + BAG_SECONDS
    # After the jump back: followed again (it used to reject every broadcast as out of order).
    after = [r for r in references[len(stamps_before):]
             if stamp_to_seconds(r.header.stamp) < max(stamps_before) - 0.5]
    assert len(after) > 40
    last = after[-1]
    t = stamp_to_seconds(last.header.stamp) - BAG_START_S
    slot, _ = follower_reference(*Circle().sample(t), OFFSET)
    assert math.hypot(last.pose.pose.position.x - slot[0],
                      last.pose.pose.position.y - slot[1]) < 0.02
    # The tuner pairs again after the jump; the monitor's series start again.
    assert tuner.tuning['leader'].steps > steps_before + 40
    assert len(monitor.metrics.truth['f1'].stamps) > 40
    assert np.all(np.diff(monitor.metrics.truth['f1'].stamps) > 0)
