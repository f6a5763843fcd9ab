"""ROS 2 node computing one follower's reference from the shared broadcast.

``ros2 run formation_broadcast formation_follower --ros-args -p name:=follower_1``

One process per follower (so a crash takes one robot's logic, never the
formation's), or many in a container. Subscribes ``/formation/odom`` (as raw bytes, one
subscription per container: :mod:`omni_robot.broadcast_hub`) and keys robots by
``child_frame_id``; publishes ``/<name>/reference`` (leader pose (+) offset,
with the leader moved forward to now along its broadcast twist) as soon as the
leader's broadcast arrives, and ``/<name>/formation_error`` (``[ex, ey, etheta,
|e_xy|]`` of the broadcast estimates). A timer checks staleness: when the
leader's latest broadcast is older than ``leader_timeout`` (by its stamp), the
follower holds where it is.

Leader handover (off unless ``successors`` is set): when the leader has been
silent longer than ``handover_timeout``, the first fresh robot of
``successors`` leads (:mod:`formation_broadcast.handover`). Every follower
decides alike from the broadcast; the new leader's own follower node then
publishes its reference from the scenario's trajectory at the time of the
leader's trajectory clock (latched on ``/formation/trajectory_clock``), the
others follow it at their offsets. Each change is logged, counted on
``/diagnostics`` and published (latched) on ``/formation/handover``.
"""

from collections import Counter
import math
import sys

import numpy as np
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from std_msgs.msg import Float64MultiArray, Header, String

from formation_broadcast.formation import (FRAMES, FormationConfigError, follower_reference,
                                           formation_error, offset_from_list)
from formation_broadcast.handover import LeaderSuccession
from formation_broadcast.prediction import BroadcastPredictor
from formation_broadcast.leader_trajectory_node import LATCHED_QOS, load_trajectory_config
from formation_broadcast.scenario import HANDOVER_TOPIC, TRAJECTORY_CLOCK_TOPIC
from formation_broadcast.trajectories import trajectory_from_config
from omni_robot.broadcast_hub import broadcast_hub
from omni_robot.diagnostics import OK, WARN, DiagnosticsReporter, Health, rejected_values
from omni_robot.log_throttle import WarningThrottle
from omni_robot.messages import (MessageRejected, float64_array_to_cdr, odometry_to_cdr,
                                 stamp_to_seconds)
from omni_robot.plausibility import GATE_PARAMETERS, PlausibilityGate, \
    gate_settings_from_parameters
from omni_robot.node_runner import run_node
from omni_robot.ros_params import ParamSpec, declare_all
from omni_robot.sim_time import ClockJumpDetector, clock_started, read_clock_ns

PARAMETERS = [
    ParamSpec('name', 'follower_1', 'Follower robot name', read_only=True),
    ParamSpec('leader_name', 'leader', 'Robot followed (changeable at runtime)'),
    ParamSpec('robots', [''], 'Robot names accepted from the broadcast ([""] = any)'),
    ParamSpec('offset', [-1.0, 0.6, 0.0], 'Offset [dx m, dy m, dtheta rad] from the leader'),
    ParamSpec('offset_frame', 'leader', "Frame of the offset: 'leader' or 'world'"),
    ParamSpec('leader_timeout', 0.5, 'Hold when the leader broadcast is older than this (s)',
              (0.01, 60.0)),
    ParamSpec('predict_leader', True, 'Move the leader pose forward to now with its twist'),
    ParamSpec('acceleration_window', 0.3, 'Velocity history (s) whose slope adds the '
              'acceleration to the prediction; 0 = constant velocity', (0.0, 10.0),
              read_only=True),
    ParamSpec('rate_hz', 50.0, 'Staleness check rate (and reference rate without '
              'publish_on_broadcast)', (0.1, 1000.0), read_only=True),
    ParamSpec('start_with_trajectory', False, "Publish no reference before the trajectory "
              "clock's time 0 (latched on /formation/trajectory_clock): the formation starts "
              'together from its initial poses, however long before the clock this node '
              'started', read_only=True),
    ParamSpec('publish_on_broadcast', True, "Publish the reference as soon as the leader's "
              'broadcast arrives (one hop of latency) instead of on the timer'),
    ParamSpec('successors', [''], 'Robots that take over a silent leader, in order '
              '([""] = no handover)', read_only=True),
    ParamSpec('handover_timeout', 1.0, 'Leader silence (s) before a successor takes over; '
              'must exceed leader_timeout', (0.01, 600.0), read_only=True),
    ParamSpec('leader_return', 'resume', "When the leader is heard again: 'resume' (it leads "
              "again) or 'stay' (the successor keeps leading)", read_only=True),
    ParamSpec('scenario_file', '', 'Scenario whose trajectory this robot follows when it takes '
              'over (default: the installed circle)', read_only=True),
    *GATE_PARAMETERS,
]
#: Latched with room for several changes: each is an event a late subscriber should see.
HANDOVER_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: A leader never heard since start counts as heard this long after the start (s): DDS
#: discovery can take seconds on a loaded machine, and a wrong handover is worse than a late one.
STARTUP_GRACE_S = 5.0


class FollowerNode(Node):
    """Broadcast leader-follower logic of one follower."""

    def __init__(self, node_name='formation_follower', **kwargs):
        super().__init__(node_name, **kwargs)
        self.warnings = WarningThrottle(self.get_logger())
        self.params = declare_all(self, PARAMETERS)
        self._allowed_from, self._allowed_set = None, set()
        self._used_for, self._used = None, frozenset()
        self.robot_name = self.params['name']
        error = self._configuration_error(self.params)
        if error is not None:
            raise FormationConfigError(error)
        self.offset = self._validated_offset(self.params['offset'], self.params['offset_frame'])
        self.latest = {}
        self.rejected = Counter()
        self.gate = PlausibilityGate(gate_settings_from_parameters(self.params))
        self.clock_jump = ClockJumpDetector()
        self.holding = False
        self.hold_pose = None
        self.last_published_s = -math.inf
        self.succession = self._make_succession(self.params['leader_name'])
        self.trajectory = self._successor_trajectory()
        self.trajectory_origin_s = None
        self.started = not self.params['start_with_trajectory']  # else: at t = 0
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        self.handover_pub = self.create_publisher(String, HANDOVER_TOPIC, HANDOVER_QOS)
        self.create_subscription(Header, TRAJECTORY_CLOCK_TOPIC, self._on_trajectory_clock,
                                 LATCHED_QOS)
        self.reference_pub = self.create_publisher(
            Odometry, f'{self.robot_name}/reference', qos_profile_sensor_data)
        self.error_pub = self.create_publisher(
            Float64MultiArray, f'{self.robot_name}/formation_error', qos_profile_sensor_data)
        # Raw bytes, shared in a container: only the broadcasts used are converted (issue 15).
        self.unused_broadcasts = 0
        self.hub = broadcast_hub(self, self, max(len(self._robot_list()), 3))
        self.leader_gaps = 0
        self.timer = self.create_timer(1.0 / self.params['rate_hz'], self._on_timer)
        self.diagnostics = DiagnosticsReporter(self, 'follower', self.robot_name, self.health)
        successors = self.succession.successors
        self.get_logger().info(
            f'{self.robot_name} follows {self.params["leader_name"]!r} at offset '
            f'{self.params["offset"]} ({self.params["offset_frame"]} frame); handover '
            + (f'to {successors} after {self.params["handover_timeout"]:g} s, leader return: '
               f'{self.params["leader_return"]}' if successors else 'off'))

    @property
    def leader(self):
        """The robot this follower follows now (the configured leader unless handed over)."""
        return self.succession.leader

    @property
    def leading(self):
        """Whether this robot took over the lead."""
        return self.succession.leader == self.robot_name

    def _make_succession(self, leader):
        now_ns = self.get_clock().now().nanoseconds
        # Under simulated time the clock reads 0 until /clock: the grace starts at the
        # first reading instead (_on_timer), or it would have expired long before.
        return LeaderSuccession(leader, self.params['successors'],
                                self.params['handover_timeout'], self.params['leader_return'],
                                started_s=now_ns * 1e-9 if clock_started(now_ns) else None,
                                startup_grace_s=STARTUP_GRACE_S)

    def _successor_trajectory(self):
        """The trajectory this robot would lead on, if it is a successor."""
        if self.robot_name not in self.succession.successors:
            return None
        return trajectory_from_config(load_trajectory_config(self.params['scenario_file'], ''))

    @staticmethod
    def _validated_offset(values, frame):
        if frame not in FRAMES:
            raise FormationConfigError(f'offset_frame must be one of {FRAMES}, got {frame!r}')
        return offset_from_list(values, frame)

    def _allowed(self, name):
        # Asked for every broadcast of every robot: the parameter's set is kept, not rebuilt.
        robots = self.params['robots']
        if robots is not self._allowed_from:
            self._allowed_from, self._allowed_set = robots, {n for n in robots if n}
        return not self._allowed_set or name in self._allowed_set

    def _on_set_parameters(self, parameters):
        """Validate a runtime change against the merged values; never raises."""
        merged = dict(self.params, **{p.name: p.value for p in parameters})
        reason = self._configuration_error(merged)
        return SetParametersResult(successful=reason is None, reason=reason or '')

    @staticmethod
    def _configuration_error(values):
        """Why ``values`` cannot be this follower's parameters, or None."""
        try:
            FollowerNode._validated_offset(values['offset'], values['offset_frame'])
        except FormationConfigError as error:
            return str(error)
        leader = values['leader_name']
        if not leader or leader == values['name']:
            return f'leader_name {leader!r} must name another robot'
        allowed = [n for n in values['robots'] if n]
        if allowed and leader not in allowed:
            return f'leader_name {leader!r} is not in robots {allowed}'
        successors = [n for n in values['successors'] if n]
        if leader in successors:
            return f'leader_name {leader!r} must not be one of successors {successors}'
        if successors and values['handover_timeout'] <= values['leader_timeout']:
            return (f'handover_timeout ({values["handover_timeout"]:g} s) must exceed '
                    f'leader_timeout ({values["leader_timeout"]:g} s)')
        return None

    def _after_set_parameters(self, parameters):
        """Apply an accepted runtime change (the post-set callback)."""
        updates = {p.name: p.value for p in parameters}
        leader_changed = updates.get('leader_name', self.params['leader_name']) \
            != self.params['leader_name']
        self.params.update(updates)
        offset = self._validated_offset(self.params['offset'], self.params['offset_frame'])
        if leader_changed or offset != self.offset:
            self.get_logger().info(f'now following {self.params["leader_name"]!r} at '
                                   f'{list(self.params["offset"])} ({offset.frame} frame)')
        if leader_changed:
            self.succession = self._make_succession(self.params['leader_name'])
        self.offset = offset

    def _robot_list(self):
        return [n for n in self.params['robots'] if n]

    def _used_names(self):
        """The robots whose broadcasts this follower needs: its leader, itself, and the robots
        the leader succession may pick (kept while the succession and its leader stay)."""
        succession = self.succession
        if self._used_for != (succession, succession.leader):
            self._used_for = (succession, succession.leader)
            self._used = frozenset((succession.leader, self.robot_name, succession.original,
                                    *succession.successors))
        return self._used

    def wants_broadcast(self, name):
        """The :class:`~omni_robot.broadcast_hub.BroadcastHub` asks: ``name``'s broadcast is
        converted if this follower uses it, or to be refused as an unknown robot."""
        if name in self._used_names() or not self._allowed(name):
            return True
        self.unused_broadcasts += 1
        return False

    def on_broadcast_rejected(self, reason):
        """Broadcast bytes that are no Odometry (counted, never applied)."""
        self.rejected[reason] += 1

    def on_broadcast(self, msg):
        """A broadcast the hub decoded: validated, gated, kept per robot."""
        name = msg.child_frame_id
        if not self._allowed(name):
            self.rejected['unknown_robot'] += 1
            self.warnings.warning('unknown_robot', 5.0,
                                  f'ignoring broadcast from unknown robot {name!r}')
            return
        try:
            pose, velocity, sigma = self.hub.validated(msg)
        except MessageRejected as error:
            self.rejected[error.reason] += 1
            self.warnings.warning('rejected', 2.0, f'rejected broadcast from {name!r}: {error}')
            return
        stamp_s = stamp_to_seconds(msg.header.stamp)
        verdict = self.gate.check(name, stamp_s, pose, velocity,
                                  read_clock_ns(self.get_clock()) * 1e-9, sigma)
        if not verdict.accepted:
            self.warnings.warning('gated', 2.0,
                                  f'gated broadcast from {name!r}: {verdict.reason}')
            return
        if verdict.acquired or name not in self.latest:
            # A (re-)acquired robot's history before is not continuous with what follows.
            if name in self.latest:
                self.get_logger().info(f're-acquired {name!r} at {np.round(pose, 3).tolist()}')
            self.latest[name] = BroadcastPredictor(self.params['acceleration_window'])
        elif name == self.leader:
            self.leader_gaps += self._missed_between(self.latest[name], stamp_s)
        self.latest[name].add(pose, velocity, stamp_s)
        if self.params['publish_on_broadcast'] and name == self.leader and not self.leading:
            self._on_tick()

    def _forget(self, why, now_s):
        """Clear every stamp-ordered state (a replayed bag looped): the robots are acquired
        anew from their next broadcasts."""
        self.latest = {}  # the gate voids its own tracks on the jump
        self.holding = False
        self.last_published_s = -math.inf
        self.succession = self._make_succession(self.params['leader_name'])
        self.succession.start(now_s)
        self.get_logger().warning(f'{why}: cleared the broadcasts and the leader succession')

    @staticmethod
    def _missed_between(predictor, stamp_s):
        """Broadcasts missing between the sender's last one and ``stamp_s`` (its period from
        the stamps' spacing)."""
        period = 2.0 * predictor.half_period()
        if period <= 0.0:
            return 0
        return max(int(round((stamp_s - predictor.stamp) / period)) - 1, 0)

    def _on_trajectory_clock(self, msg):
        origin_s = stamp_to_seconds(msg.stamp)
        if not math.isfinite(origin_s) or origin_s <= 0.0:
            self.rejected['bad_clock'] += 1
            return
        self.trajectory_origin_s = origin_s

    def leader_age(self, now_s):
        """Age (s) of the leader's latest broadcast by its stamp, or None if never heard."""
        leader = self.latest.get(self.leader)
        return None if leader is None else now_s - leader.stamp

    def _update_leader(self, now_s):
        change = self.succession.update(now_s, {n: p.stamp for n, p in self.latest.items()})
        if change is None:
            return
        self.holding = False
        line = f'{self.robot_name}: new leader: {change.describe()}'
        self.get_logger().warning(line)
        self.handover_pub.publish(String(data=line))

    def _predicted(self, name, now_s):
        """Latest broadcast pose of ``name`` moved forward to ``now_s`` (if predict_leader)."""
        predictor = self.latest[name]
        if not self.params['predict_leader']:
            return predictor.latest[0], predictor.latest[1]
        return predictor.predict(now_s, self.params['leader_timeout'])

    def _on_timer(self):
        """Staleness check; with ``publish_on_broadcast`` the leader's broadcasts drive
        the references and the timer only acts while the leader is silent."""
        now = self.get_clock().now()
        if not clock_started(now.nanoseconds):
            return
        now_s = now.nanoseconds * 1e-9
        if self.succession.assumed_heard_s is None:
            self.succession.start(now_s)
        jump = self.clock_jump.jumped_back(now_s)
        if jump:
            self._forget(f'the clock jumped back by {jump:.2f} s', now_s)
        self._update_leader(now_s)
        if self.leading:
            self._lead(now, now_s)
            return
        if self.params['publish_on_broadcast']:
            age = self.leader_age(now_s)
            # A lost broadcast leaves a gap: fill it with the prediction instead of letting
            # the robot extrapolate the last reference at constant velocity.
            if age is not None and age <= self.params['leader_timeout'] \
                    and now_s - self.last_published_s < 1.5 / self.params['rate_hz']:
                return
        self._on_tick()

    def _lead(self, now, now_s):
        """Publish this robot's reference from the trajectory at the trajectory clock's time."""
        if self.trajectory_origin_s is None:
            self._hold(now, None, 'cannot lead without the trajectory clock')
            return
        self.holding = False
        pose, velocity = self.trajectory.sample(now_s - self.trajectory_origin_s)
        self._publish_reference(now, pose, velocity)

    def _on_tick(self):
        now = self.get_clock().now()
        if not clock_started(now.nanoseconds):
            return
        now_s = now.nanoseconds * 1e-9
        if self.before_start(now_s):
            return
        age = self.leader_age(now_s)
        if age is not None and age <= self.params['leader_timeout']:
            self._follow(now, now_s)
        else:
            self._hold(now, age)

    def before_start(self, now_s):
        """With ``start_with_trajectory``: True until the trajectory clock's time 0."""
        if self.started:
            return False
        if self.trajectory_origin_s is None or now_s < self.trajectory_origin_s:
            return True
        self.started = True
        self.get_logger().info(f'trajectory time 0 at {self.trajectory_origin_s:.3f} s: '
                               'starting the formation')
        return False

    def _follow(self, now, now_s):
        if self.holding:
            self.get_logger().info(f'leader {self.leader!r} is back: resuming formation')
            self.holding = False
        leader_pose, leader_velocity = self._predicted(self.leader, now_s)
        pose, velocity = follower_reference(leader_pose, leader_velocity, self.offset)
        self._publish_reference(now, pose, velocity)
        # The error is for observers (the recorder, a plot): not computed while none listens.
        if self.robot_name in self.latest and self.error_pub.get_subscription_count() > 0:
            own_pose, _ = self._predicted(self.robot_name, now_s)
            error = formation_error(own_pose, pose)
            self.error_pub.publish(float64_array_to_cdr(
                [*error.tolist(), math.hypot(error[0], error[1])]))

    def _hold(self, now, age, reason=None):
        if self.robot_name not in self.latest:
            return
        if not self.holding:
            # Where the robot is now (its last broadcast moved forward), so it brakes in place
            # instead of backing up to where it was a tick ago.
            self.hold_pose, _ = self._predicted(self.robot_name, now.nanoseconds * 1e-9)
            self.holding = True
            if reason is None:
                reason = (f'leader {self.leader!r} ' +
                          ('never heard' if age is None else f'silent for {age:.2f} s'))
            self.get_logger().warning(
                f'{reason}: holding at {np.round(self.hold_pose, 3).tolist()}')
        self._publish_reference(now, self.hold_pose, np.zeros(3))

    def health(self):
        """Following, holding or leading; the leader's age; rejections; handovers."""
        age = self.leader_age(self.get_clock().now().nanoseconds * 1e-9)
        state = ('leading' if self.leading else 'holding' if self.holding else
                 'following' if self.started else 'waiting for the trajectory clock')
        values = {'state': state, 'leader': self.leader, 'leader_age_s': age,
                  'handovers': len(self.succession.changes), **rejected_values(self.rejected),
                  **rejected_values(self.gate.rejected, 'gated'),
                  'acquisitions': sum(self.gate.acquisitions.values()),
                  'leader_broadcasts_missed': self.leader_gaps,
                  'broadcasts_not_used': self.unused_broadcasts}
        if self.holding:
            return Health(WARN, f'holding: leader {self.leader!r} silent', values)
        if self.leading:
            return Health(WARN, 'leading after a handover', values)
        if not self.started:
            return Health(WARN, 'waiting for the trajectory clock', values)
        return Health(OK, f'following {self.leader!r}', values)

    def _publish_reference(self, now, pose, velocity):
        self.last_published_s = now.nanoseconds * 1e-9
        self.reference_pub.publish(odometry_to_cdr(now.to_msg(), self.robot_name, pose,
                                                   velocity))


def main(args=None):
    """Entry point of ``ros2 run formation_broadcast formation_follower``."""
    return run_node(FollowerNode, 'formation_follower', args,
                    parameters=PARAMETERS, summary=__doc__.split('\n')[0])


if __name__ == '__main__':
    sys.exit(main())
