"""ROS 2 node that evaluates a run from ground truth and writes ``metrics.json`` at shutdown.

``ros2 run formation_broadcast formation_monitor --ros-args -p output:=DIR/metrics.json``

Subscribes ``/<robot>/ground_truth`` of every robot and ``/leader/reference``;
never used for control. Publishes ``/formation/markers`` (``visualization_msgs/MarkerArray``
in ``world``, ``markers_rate_hz``, while anything subscribes): each robot's footprint, heading
and name, the formation polygon, the leader's reference and, in every message of
``trail_rate_hz``, a bounded trail per robot, for Foxglove's 3D panel
(docs/foxglove/formation.json), which keeps a marker until the next one of the same namespace
and id.
"""

from collections import Counter, deque
import json
import os
import sys

from geometry_msgs.msg import Point
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from std_msgs.msg import ColorRGBA, String
from visualization_msgs.msg import Marker, MarkerArray
import yaml

from formation_broadcast.formation import Offset
from formation_broadcast.markers import Trail, footprint, formation_polygon, heading_arrow
from formation_broadcast.run_metrics import RunMetrics
from formation_broadcast.scenario import LEADER, RUN_INFO_TOPIC
from omni_robot.diagnostics import OK, DiagnosticsReporter, Health, rejected_values
from omni_robot.kinematics import OmniGeometry
from omni_robot.messages import (WORLD_FRAME, MessageRejected, odometry_from_cdr,
                                 pose_velocity_from_odometry, raw_callback, stamp_to_seconds)
from omni_robot.node_runner import run_node
from omni_robot.plausibility import GATE_PARAMETERS, PlausibilityGate, \
    gate_settings_from_parameters
from omni_robot.ros_params import ParamSpec, declare_all
from omni_robot.sharing import RawSubscription
from omni_robot.sim_time import ClockJumpDetector, read_clock_ns

#: Relative, like every topic of a formation (it moves with --namespace).
MARKERS_TOPIC = 'formation/markers'
#: Ground-truth messages read in process remembered per robot to drop their DDS copies: the
#: sensor-data queue holds 5.
TRUTH_COPIES_KEPT = 8
#: Marker colours (r, g, b): the leader, the followers, the leader's reference, the polygon.
LEADER_COLOUR, FOLLOWER_COLOUR = (0.85, 0.2, 0.15), (0.15, 0.45, 0.85)
REFERENCE_COLOUR, POLYGON_COLOUR = (0.1, 0.7, 0.2), (0.6, 0.6, 0.6)
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)

PARAMETERS = [
    ParamSpec('scenario_name', 'circle', 'Scenario name written to the metrics', read_only=True),
    ParamSpec('scenario_file', '', 'Scenario file (for the record)', read_only=True),
    ParamSpec('followers', ['follower_1', 'follower_2'], 'Follower names', read_only=True),
    ParamSpec('offsets', [-1.0, 0.6, 0.0, -1.0, -0.6, 0.0],
              'Offsets [dx, dy, dtheta] of the followers, concatenated', read_only=True),
    ParamSpec('offset_frames', ['leader', 'leader'], 'Offset frame per follower',
              read_only=True),
    ParamSpec('rate_hz', 50.0, 'Nominal robot rate (expected ticks)', (0.1, 1000.0),
              read_only=True),
    ParamSpec('steady_from_s', 10.0, 'RMS/max window start (s)', (0.0, 1e6), read_only=True),
    ParamSpec('noise', False, 'Whether the run has noise (for the record)', read_only=True),
    ParamSpec('output', 'metrics.json', 'Where to write the metrics at shutdown', read_only=True),
    ParamSpec('markers_rate_hz', 10.0, 'Rate of /formation/markers (0 = not published)',
              (0.0, 100.0), read_only=True),
    ParamSpec('trail_length', 300, 'Points kept in each robot\'s trail marker', (2, 100000),
              read_only=True),
    ParamSpec('trail_rate_hz', 1.0, 'Rate of the markers messages that carry the trails '
              '(at most markers_rate_hz; 25 trails of 300 points cost 19 ms a message)',
              (0.01, 100.0), read_only=True),
    ParamSpec('timeseries_output', '', 'Where to write the ground-truth series (.npz); '
              "'' = not written", read_only=True),
    *GATE_PARAMETERS,
]


def offsets_from_parameters(followers, flat, frames):
    """``{name: Offset}`` from the monitor's flat parameter lists (validated)."""
    followers = [f for f in followers if f]
    if len(flat) != 3 * len(followers) or len(frames) != len(followers):
        raise ValueError(f'offsets needs 3 values and offset_frames 1 value per follower '
                         f'({len(followers)} followers), got {len(flat)} and {len(frames)}')
    return {name: Offset(*flat[3 * i:3 * i + 3], frame=frames[i])
            for i, name in enumerate(followers)}


class MonitorNode(Node):
    """Collects ground truth; :meth:`write_metrics` computes and saves the metrics."""

    def __init__(self, node_name='formation_monitor', **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = declare_all(self, PARAMETERS)
        offsets = offsets_from_parameters(self.params['followers'], self.params['offsets'],
                                          self.params['offset_frames'])
        self.offsets = offsets
        self.metrics = self._new_metrics()
        self.clock_jump = ClockJumpDetector()
        self.restarts = 0
        self.rejected = Counter()
        self.gate = PlausibilityGate(gate_settings_from_parameters(self.params))
        self.start_s = None
        self.last_reference_s = None
        self.truth_topics = {}
        # Every robot's ground truth each tick: bytes read without rclpy's conversion, in a
        # container those of its robots in process (omni_robot.sharing.RawSubscription).
        for robot in [LEADER] + list(offsets):
            self.truth_topics[robot] = RawSubscription(
                self, Odometry, f'{robot}/ground_truth',
                raw_callback(odometry_from_cdr, lambda msg, r=robot: self._on_truth(r, msg),
                             self._on_malformed),
                qos_profile_sensor_data, TRUTH_COPIES_KEPT).topic_name
        self.create_subscription(
            Odometry, f'{LEADER}/reference',
            raw_callback(odometry_from_cdr, self._on_reference, self._on_malformed),
            qos_profile_sensor_data, raw=True)
        self.run_info_pub = self.create_publisher(String, RUN_INFO_TOPIC, LATCHED_QOS)
        self.run_info_pub.publish(String(data=yaml.safe_dump(self.run_info(), sort_keys=False)))
        self.diagnostics = DiagnosticsReporter(self, 'monitor', 'formation', self.health)
        self.latest = {}
        self.latest_reference = None
        self.trails = {robot: TrailMessage(self.params['trail_length'])
                       for robot in self.truth_topics}
        self.markers_pub = None
        if self.params['markers_rate_hz'] > 0.0:
            self.markers_pub = self.create_publisher(MarkerArray, MARKERS_TOPIC, 10)
            self.create_timer(1.0 / self.params['markers_rate_hz'], self.publish_markers)
        self.trail_every = max(1, round(self.params['markers_rate_hz']
                                        / self.params['trail_rate_hz']))
        self.markers_published = 0
        self.trails_due = True
        self.get_logger().info(f'monitoring {[LEADER] + list(offsets)}; metrics go to '
                               f'{self.params["output"]}; ready')

    def run_info(self):
        """What a report needs to evaluate a bag of this run (published latched)."""
        return {'scenario': self.params['scenario_name'], 'leader': LEADER,
                'followers': {name: {'offset': [o.dx, o.dy, o.dtheta], 'frame': o.frame}
                              for name, o in self.metrics.offsets.items()},
                'rate_hz': self.params['rate_hz'], 'steady_from_s': self.params['steady_from_s'],
                'noise': self.params['noise']}

    def health(self):
        """Ground-truth samples received per robot and rejected messages."""
        values = {f'samples.{robot}': len(series.stamps)
                  for robot, series in self.metrics.truth.items()}
        values.update(rejected_values(self.rejected))
        values.update(rejected_values(self.gate.rejected, 'gated'))
        return Health(OK, 'monitoring', values)

    def _new_metrics(self):
        return RunMetrics(LEADER, self.offsets, self.params['rate_hz'],
                          self.params['steady_from_s'])

    def _check_clock(self):
        """Start the metrics again when the clock jumped back (a replayed bag looped)."""
        now_s = read_clock_ns(self.get_clock()) * 1e-9
        jump = self.clock_jump.jumped_back(now_s)
        if jump:
            self.metrics = self._new_metrics()
            self.start_s = self.last_reference_s = None
            self.restarts += 1
            self.get_logger().warning(f'the clock jumped back by {jump:.2f} s: the metrics '
                                      'start again from here')
        return now_s

    def _samples(self, msg, track):
        """Validated and gated ``[(stamp_s, pose, velocity)]`` of ``msg`` (with the
        consistent messages refused while its sender was acquired)."""
        try:
            pose, velocity = pose_velocity_from_odometry(msg)
        except MessageRejected as error:
            self.rejected[error.reason] += 1
            return []
        stamp_s = stamp_to_seconds(msg.header.stamp)
        verdict = self.gate.check(track, stamp_s, pose, velocity, self._check_clock())
        if not verdict.accepted:
            return []
        return [*verdict.earlier, (stamp_s, pose, velocity)]

    def _on_malformed(self, error):
        """Bytes that are no Odometry (counted, never applied)."""
        self.rejected[error.reason] += 1

    def _on_truth(self, robot, msg):
        for sample in self._samples(msg, f'{robot}/ground_truth'):
            if not self.metrics.truth[robot].stamps:
                self.get_logger().info(f'first message on {self.truth_topics[robot]}')
            self.metrics.add_ground_truth(robot, *sample)
            self.latest[robot] = sample[1]

    def _on_reference(self, msg):
        for sample in self._samples(msg, f'{LEADER}/reference'):
            if self.start_s is None:
                self.start_s = sample[0]
            self.metrics.add_reference(*sample)
            self.latest_reference = sample[1]
            self.last_reference_s = sample[0]

    def publish_markers(self):
        """One MarkerArray of the robots' latest ground truth (nothing before the first, and
        nothing while no one subscribes: the trails grow all the same)."""
        if not self.latest:
            return
        for robot, pose in self.latest.items():
            self.trails[robot].add(pose)
        if self.markers_pub.get_subscription_count() == 0:
            # Building and converting 76 markers of 25 robots took 6.5 % of a container's
            # samples (py-spy, 2026-12-17); a viewer or the recorder subscribes when it wants
            # them, and the first message it gets carries the trails.
            self.trails_due = True
            return
        with_trails = self.trails_due or self.markers_published % self.trail_every == 0
        self.trails_due = False
        self.markers_pub.publish(markers_message(
            self.get_clock().now().to_msg(), self.latest, self.latest_reference,
            self.trails if with_trails else None, [LEADER] + list(self.offsets)))
        self.markers_published += 1

    def compute(self):
        """The metrics dictionary of what was received so far."""
        duration = 0.0 if self.start_s is None else self.last_reference_s - self.start_s
        result = self.metrics.compute(self.params['scenario_name'], duration,
                                      self.params['noise'])
        result['rejected_messages'] = dict(self.rejected)
        result['gated_messages'] = dict(self.gate.rejected)
        return result

    def on_shutdown(self):
        """Write ``output`` (called by the runner when the node stops)."""
        output = self.params['output']
        os.makedirs(os.path.dirname(os.path.abspath(output)), exist_ok=True)
        with open(output, 'w', encoding='utf-8') as stream:
            json.dump(self.compute(), stream, indent=2)
        self.get_logger().info(f'wrote {output}')
        if self.params['timeseries_output']:
            self.metrics.save_timeseries(self.params['timeseries_output'])
            self.get_logger().info(f'wrote {self.params["timeseries_output"]}')


class TrailMessage(Trail):
    """A :class:`~formation_broadcast.markers.Trail` that also keeps its points as
    ``geometry_msgs/Point``, each made once when kept (the markers took 28 % of a 25-robot
    container's samples, py-spy 2026-12-17, most of their build these points)."""

    def __init__(self, length, min_step=0.01):
        super().__init__(length, min_step)
        self.messages = deque(maxlen=int(length))

    def add(self, pose):
        """As :meth:`Trail.add`, keeping the point's message too."""
        kept = super().add(pose)
        if kept:
            self.messages.append(Point(x=float(pose[0]), y=float(pose[1]), z=0.0))
        return kept


def _marker(stamp, namespace, index, kind, colour, scale, points=()):
    """One marker in ``world``; ``points`` are ``(x, y)`` pairs or ``geometry_msgs/Point``."""
    marker = Marker(ns=namespace, id=index, type=kind, action=Marker.ADD)
    marker.header.stamp, marker.header.frame_id = stamp, WORLD_FRAME
    marker.pose.orientation.w = 1.0
    marker.scale.x, marker.scale.y, marker.scale.z = scale
    marker.color = ColorRGBA(r=colour[0], g=colour[1], b=colour[2], a=1.0)
    marker.points = [p if isinstance(p, Point) else Point(x=float(p[0]), y=float(p[1]), z=0.0)
                     for p in points]
    return marker


def markers_message(stamp, poses, reference, trails, order, radius=None):
    """``MarkerArray`` of the robots' ``poses`` (``{name: pose}``), the leader's ``reference``
    pose (or None), their ``trails`` (``{name: TrailMessage}``, or None: no trail markers);
    ``order`` is the leader then the followers (the polygon's order, and each robot's marker
    id)."""
    radius = OmniGeometry().half_length if radius is None else radius
    markers = []
    for index, robot in enumerate(order):
        if robot not in poses:
            continue
        pose = poses[robot]
        colour = LEADER_COLOUR if index == 0 else FOLLOWER_COLOUR
        markers.append(_marker(stamp, 'footprint', index, Marker.LINE_STRIP, colour,
                               (0.02, 0.0, 0.0), footprint(pose, radius)))
        markers.append(_marker(stamp, 'heading', index, Marker.ARROW, colour, (0.03, 0.06, 0.08),
                               heading_arrow(pose, radius)))
        name = _marker(stamp, 'name', index, Marker.TEXT_VIEW_FACING, colour, (0.0, 0.0, 0.15))
        name.pose.position.x, name.pose.position.y = float(pose[0]), float(pose[1])
        name.pose.position.z = 0.35
        name.text = robot
        markers.append(name)
        if trails is not None:
            markers.append(_marker(stamp, 'trail', index, Marker.LINE_STRIP, colour,
                                   (0.01, 0.0, 0.0), trails[robot].messages))
    present = [poses[robot] for robot in order if robot in poses]
    if len(present) >= 2:
        markers.append(_marker(stamp, 'formation', 0, Marker.LINE_STRIP, POLYGON_COLOUR,
                               (0.015, 0.0, 0.0), formation_polygon(present)))
    if reference is not None:
        target = _marker(stamp, 'reference', 0, Marker.SPHERE, REFERENCE_COLOUR, (0.1,) * 3)
        target.pose.position.x, target.pose.position.y = float(reference[0]), float(reference[1])
        markers.append(target)
    return MarkerArray(markers=markers)


def main(args=None):
    """Entry point of ``ros2 run formation_broadcast formation_monitor``."""
    return run_node(MonitorNode, 'formation_monitor', args,
                    parameters=PARAMETERS, summary=__doc__.split('\n')[0])


if __name__ == '__main__':
    sys.exit(main())
