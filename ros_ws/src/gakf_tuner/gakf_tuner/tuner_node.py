"""ROS 2 node running the KF-RBFNN gain adaptation of every robot (one batched adapter).

``ros2 run gakf_tuner tuner --ros-args -p robots:="[leader, follower_1, follower_2]"``

Loads the artifact (``params_file``, default: the shipped one), subscribes
``/formation/odom`` (the robots' Kalman estimates, keyed by ``child_frame_id``),
``/<robot>/cmd`` and ``/<robot>/reference``, and publishes
``/<robot>/gains`` every tick in which they changed (12 values, the identified plant gain
last, when the artifact's law corrects the feedforward; 15, the feedforward lead last, when
it has a lead), and unchanged ones once a second (names relative to the node's namespace).
The ``leaders`` (robots tracking the trajectory) get the adapter's lead; a follower, whose
feedforward is its leader's broadcast command and already carries the leader's lead, gets
half a tick (the zero-order hold), as in the offline study
(:func:`gakf_tuner.formation_sim.formation_leads`). An estimate and a command with the same stamp
come from the same robot tick; each such pair is one adapter step, and a tick steps through
every pair that completed since the last one, oldest first (taking only the newest would drop
a sample whenever two ticks of a robot land between two of the tuner's: a quarter of them in
one measured run, and its plant-gain estimate 2.8 times as noisy). All robots are one batch of
:class:`~gakf_tuner.adapter.GainAdapter` (:class:`FormationTuning`): a round of new pairs is
one masked step of the batch, so the adaptation's CPU hardly grows with the number of robots. With
``adapt:=false`` the artifact's initial gains are published unchanged (plant gain 1).
"""

from collections import Counter, deque
from dataclasses import dataclass
import math
import os
import sys

from ament_index_python.packages import get_package_share_directory
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from std_msgs.msg import Float64MultiArray

from gakf_tuner.adapter import GainAdapter, batched_parameters
from gakf_tuner.artifact import load_artifact
from omni_robot.broadcast_hub import broadcast_hub
from omni_robot.controller import acceleration_between_references
from omni_robot.diagnostics import OK, WARN, DiagnosticsReporter, Health, rejected_values
from omni_robot.log_throttle import WarningThrottle
from omni_robot.kinematics import OmniGeometry, peak_wheel_speed, predict_pose
from omni_robot.messages import (WORLD_FRAME, MessageRejected, gains_to_cdr,
                                 odometry_from_cdr, raw_callback, stamp_ns, stamp_to_seconds,
                                 twist_stamped_from_cdr, validated_odometry)
from omni_robot.node_runner import run_node
from omni_robot.plausibility import GATE_PARAMETERS, PlausibilityGate, \
    gate_settings_from_parameters
from omni_robot.robot_node import BROADCAST_TOPIC
from omni_robot.ros_params import ParamSpec, declare_all
from omni_robot.sim_time import ClockJumpDetector, clock_started, read_clock_ns

RELIABLE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
#: The robots' geometry the tuner maps a command to wheel speeds with (saturation check).
NOMINAL_GEOMETRY = OmniGeometry()
#: Unchanged gains (adaptation off, or a robot not adapting) are republished this often (s),
#: for a robot that starts after the tuner; changed gains go out at once.
UNCHANGED_REPUBLISH_S = 1.0
#: Samples kept per robot while waiting for the matching estimate or command.
PAIRING_DEPTH = 10
#: References kept per robot: the broadcast estimate may arrive late (network delay), and is
#: compared with the reference that was current at its own stamp, not the newest one.
REFERENCE_DEPTH = 50
#: A pair further than this (s) from the adapter's previous sample starts its differences
#: again (:meth:`GainAdapter.interrupt`): a velocity or a noise sample across the gap would
#: span the gap.
MAX_PAIR_GAP_S = 0.25


def default_artifact():
    """The artifact shipped in ``share/gakf_tuner/config``."""
    return os.path.join(get_package_share_directory('gakf_tuner'), 'config',
                        'circle_artifact.yaml')


PARAMETERS = [
    ParamSpec('params_file', '', 'Artifact YAML (default: the shipped circle artifact)',
              read_only=True),
    ParamSpec('robots', ['leader', 'follower_1', 'follower_2'], 'Robots to tune',
              read_only=True),
    ParamSpec('leaders', [''], 'Robots among them that track the trajectory (they get the '
              "adapted feedforward lead, the others half a tick; default: the first robot)",
              read_only=True),
    ParamSpec('adapt', True, 'Adapt the gains online (false: publish the initial gains)'),
    ParamSpec('rate_hz', 50.0, 'Adaptation and gain publish rate (changed gains only)',
              (0.1, 1000.0), read_only=True),
    ParamSpec('reference_timeout', 0.5, 'Do not adapt on a reference older than this (s)',
              (0.01, 60.0)),
    ParamSpec('max_wheel_speed', 30.0, "The robots' wheel speed limit (rad/s): a command that "
              "reaches it was saturated, and eq. 17 held its integral", (0.1, 1000.0),
              read_only=True),
    *GATE_PARAMETERS,
]


@dataclass(frozen=True)
class PairStep:
    """What one (estimate, command) pair gives the adapter (:meth:`GainAdapter.step`), and
    whether the adapter's differences start again at it (:meth:`GainAdapter.interrupt`)."""

    pose: np.ndarray
    command: np.ndarray
    reference: np.ndarray
    dt: float
    saturated: bool
    reference_velocity: np.ndarray
    reference_acceleration: np.ndarray
    restart: bool


#: What a robot without a pair in a batched step is given (its state is kept: masked out).
_NO_STEP = PairStep(np.zeros(3), np.zeros(3), np.zeros(3), MAX_PAIR_GAP_S, False, np.zeros(3),
                    np.zeros(3), False)


class RobotTuning:
    """One robot's samples waiting to be paired, and its step count."""

    def __init__(self):
        self.estimates = deque(maxlen=PAIRING_DEPTH)
        self.commands = {}
        self.references = deque(maxlen=REFERENCE_DEPTH)
        self.last_stamp = None
        self.sample_stamp = None
        self.steps = 0
        self.last_step_ns = None
        self.published = None
        self.published_ns = None

    def forget(self):
        """Drop the samples waiting to be paired and the last step's stamp."""
        self.estimates.clear()
        self.commands.clear()
        self.references.clear()
        self.last_stamp = None
        self.sample_stamp = None
        self.published_ns = None

    def add_reference(self, pose, velocity, stamp, max_gap_s):
        """Keep a reference with its acceleration from the previous one, as the robot node
        computes the one its controller leads on."""
        previous = None if not self.references else \
            (self.references[-1][1], self.references[-1][2] * 1e-9)
        acceleration = acceleration_between_references(previous, (velocity, stamp * 1e-9),
                                                       max_gap_s)
        self.references.append((pose, velocity, stamp, acceleration))

    def reference_at(self, stamp):
        """``(pose, velocity, stamp, acceleration)`` of the newest reference stamped at or
        before ``stamp`` (the oldest one kept if all are newer), or None before the first."""
        if not self.references:
            return None
        for reference in reversed(self.references):
            if reference[2] <= stamp:
                return reference
        return self.references[0]

    def new_pairs(self):
        """Every (stamp, pose, command) newer than the last step whose command arrived too,
        oldest first: a tick that finds two new samples steps the adapter through both."""
        return [(stamp, pose, self.commands[stamp]) for stamp, pose in self.estimates
                if (self.last_stamp is None or stamp > self.last_stamp)
                and stamp in self.commands]

    def pair_step(self, stamp, pose, command, reference_timeout, max_wheel_speed):
        """The adapter's inputs from one (estimate, command) pair, with the reference of its
        stamp moved to it; None to skip it.

        A pair whose reference is further than ``reference_timeout`` from it is skipped, and
        the adapter's differences (velocity, the filter's correction, the noise samples)
        start again at the next pair it takes, as they do after a gap of more than
        :data:`MAX_PAIR_GAP_S`: divided by the time since the adapter's previous sample, not
        since the pair visited last, so a skipped stretch never counts as one tick.

        Parameters
        ----------
        stamp : int
            The pair's stamp (ns).
        pose, command : numpy.ndarray, shape (3,)
            The broadcast estimate and the world-frame command of that stamp.
        reference_timeout : float
            Largest ``|pair stamp - reference stamp|`` adapted on (s).
        max_wheel_speed : float
            The robots' wheel limit (rad/s): a command reaching it was saturated.

        Returns
        -------
        PairStep or None
        """
        self.last_stamp = stamp
        ref_pose, ref_velocity, ref_stamp, acceleration = self.reference_at(stamp)
        age = (stamp - ref_stamp) * 1e-9
        if abs(age) > reference_timeout:
            self.sample_stamp = None
            return None
        gap = None if self.sample_stamp is None else (stamp - self.sample_stamp) * 1e-9
        self.sample_stamp = stamp
        continuous = gap is not None and gap <= MAX_PAIR_GAP_S
        peak = peak_wheel_speed(pose[2], command, NOMINAL_GEOMETRY)
        return PairStep(pose, command, predict_pose(ref_pose, ref_velocity, age),
                        gap if continuous else MAX_PAIR_GAP_S,
                        bool(peak >= max_wheel_speed * (1.0 - 1e-9)), ref_velocity,
                        acceleration, not continuous)


class FormationTuning:
    """Every robot's pairing (:class:`RobotTuning`) and one :class:`GainAdapter` for all of
    them, element ``i`` robot ``i``: one batched step per round of new pairs costs about what
    one robot's step does (what still grows with N is taking the robots' messages).

    Parameters
    ----------
    parameters : AdapterParameters
        One adapter's (the artifact's); every robot starts from them.
    robots : list of str
    adapt : bool
        As for :class:`GainAdapter`.
    """

    def __init__(self, parameters, robots, adapt=True):
        self.robots = list(robots)
        self.index = {robot: i for i, robot in enumerate(self.robots)}
        self.tuning = {robot: RobotTuning() for robot in self.robots}
        self.adapter = GainAdapter(batched_parameters(parameters, len(self.robots)),
                                   adapt=adapt)

    def adapt(self, reference_timeout, max_wheel_speed):
        """Step every robot through its new pairs (:meth:`RobotTuning.new_pairs`), oldest
        first: round ``k`` takes the ``k``-th new pair of every robot that has one, in one
        masked batch step. Returns the robots that took a gain step."""
        queues = []
        for robot in self.robots:
            tuning = self.tuning[robot]
            steps = [tuning.pair_step(stamp, pose, command, reference_timeout, max_wheel_speed)
                     for stamp, pose, command in tuning.new_pairs()] if tuning.references else []
            queues.append([step for step in steps if step is not None])
        stepped = set()
        for k in range(max(map(len, queues), default=0)):
            steps = [queue[k] if k < len(queue) else None for queue in queues]
            self._step(steps)
            for robot, step in zip(self.robots, steps):
                if step is not None and not step.restart:
                    self.tuning[robot].steps += 1
                    stepped.add(robot)
        return stepped

    def _step(self, steps):
        """One batched adapter step of the robots whose ``steps`` entry is not None."""
        mask = np.array([step is not None for step in steps])
        filled = [_NO_STEP if step is None else step for step in steps]
        stack = {name: np.array([getattr(step, name) for step in filled])
                 for name in ('pose', 'command', 'reference', 'dt', 'saturated',
                              'reference_velocity', 'reference_acceleration', 'restart')}
        self.adapter.interrupt(stack['restart'] & mask)
        self.adapter.step(stack['pose'], stack['command'], stack['reference'], stack['dt'],
                          saturated=stack['saturated'],
                          reference_acceleration=stack['reference_acceleration'],
                          reference_velocity=stack['reference_velocity'], mask=mask)

    def gains(self, robot):
        """``(kp, ki, kd)`` the controller of ``robot`` uses (the noise schedule applied)."""
        return tuple(self.adapter.applied_gains[self.index[robot]])

    def plant_gain(self, robot):
        """The plant gain identified for ``robot`` (3 axes)."""
        return self.adapter.plant_gain[self.index[robot]]

    def resets(self, robot):
        """Divergence-guard resets of ``robot``'s element so far."""
        return int(self.adapter.reset_counts[self.index[robot]])


class TunerNode(Node):
    """The robots' gain adaptation (:class:`FormationTuning`); publishes ``/<robot>/gains``."""

    def __init__(self, node_name='tuner', **kwargs):
        super().__init__(node_name, **kwargs)
        self.warnings = WarningThrottle(self.get_logger())
        self.params = declare_all(self, PARAMETERS)
        path = self.params['params_file'] or default_artifact()
        parameters, provenance = load_artifact(path)
        self.robots = [r for r in self.params['robots'] if r]
        if not self.robots:
            raise ValueError('robots must name at least one robot')
        self.leaders = [r for r in self.params['leaders'] if r] or self.robots[:1]
        unknown = sorted(set(self.leaders) - set(self.robots))
        if unknown:
            raise ValueError(f'leaders {unknown} are not among robots {self.robots}')
        self.is_leader = np.array([robot in self.leaders for robot in self.robots])
        self.formation = FormationTuning(parameters, self.robots, self.params['adapt'])
        self.tuning = self.formation.tuning
        # The artifact's law leads the feedforward: 15-value gains messages.
        self.uses_lead = parameters.adaptation.uses_lead
        self.rejected = Counter()
        self.gate = PlausibilityGate(gate_settings_from_parameters(self.params))
        self.clock_jump = ClockJumpDetector()
        self.period = 1.0 / self.params['rate_hz']
        self.publishers_ = {r: self.create_publisher(Float64MultiArray, f'{r}/gains',
                                                     RELIABLE_QOS) for r in self.robots}
        self.hub = broadcast_hub(self, self, len(self.robots))  # shared in a container
        # Every robot's command and reference each tick: bytes read without rclpy's
        # conversion (omni_robot.cdr).
        for robot in self.robots:
            self.create_subscription(
                TwistStamped, f'{robot}/cmd',
                raw_callback(twist_stamped_from_cdr, lambda msg, r=robot: self._on_command(r, msg),
                             self._on_malformed),
                qos_profile_sensor_data, raw=True)
            self.create_subscription(
                Odometry, f'{robot}/reference',
                raw_callback(odometry_from_cdr, lambda msg, r=robot: self._on_reference(r, msg),
                             self._on_malformed),
                qos_profile_sensor_data, raw=True)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.timer = self.create_timer(self.period, self._on_tick)
        self.diagnostics = DiagnosticsReporter(self, 'tuner', 'formation', self.health)
        self.get_logger().info(
            f'tuning {self.robots} from {path} (GA best RMSE '
            f'{provenance.get("best_fitness_rmse_m", float("nan")):.4f} m); adaptation '
            f'{"on" if self.params["adapt"] else "off"}')

    def _on_set_parameters(self, parameters):
        for p in parameters:
            if p.name == 'adapt':
                self.formation.adapter.adapt = bool(p.value)
                self.get_logger().info(f'adaptation {"on" if p.value else "off"}')
            self.params[p.name] = p.value
        return SetParametersResult(successful=True)

    def _parse(self, msg, topic, validate=validated_odometry):
        """Validated (by ``validate``, returning pose, velocity and position sigma) and gated
        ``(pose, velocity)`` of an Odometry message, or None."""
        try:
            pose, velocity, sigma = validate(msg)
        except MessageRejected as error:
            self.rejected[error.reason] += 1
            self.warnings.warning('rejected', 2.0, f'rejected {topic} message: {error}')
            return None
        verdict = self.gate.check(f'{topic}:{msg.child_frame_id}',
                                  stamp_to_seconds(msg.header.stamp), pose, velocity,
                                  read_clock_ns(self.get_clock()) * 1e-9, sigma)
        if not verdict.accepted:
            self.warnings.warning('gated', 2.0, f'gated {topic} message of '
                                  f'{msg.child_frame_id!r}: {verdict.reason}')
            return None
        return pose, velocity

    def _on_malformed(self, error):
        """Bytes on a command or reference topic that are no such message (counted)."""
        self.rejected[error.reason] += 1

    def wants_broadcast(self, name):
        """Every broadcast (the hub's question): an unknown robot's is counted as such."""
        return True

    def on_broadcast_rejected(self, reason):
        """Broadcast bytes that are no Odometry (counted, never applied)."""
        self.rejected[reason] += 1

    def on_broadcast(self, msg):
        """A broadcast the hub decoded: the estimate waits for its command (same stamp)."""
        tuning = self.tuning.get(msg.child_frame_id)
        if tuning is None:
            self.rejected['unknown_robot'] += 1
            return
        parsed = self._parse(msg, BROADCAST_TOPIC, self.hub.validated)
        if parsed is not None:
            tuning.estimates.append((stamp_ns(msg.header.stamp), parsed[0]))

    def _on_command(self, robot, msg):
        if msg.header.frame_id != WORLD_FRAME:
            self.rejected['wrong_frame'] += 1
            return
        t = msg.twist
        values = (t.linear.x, t.linear.y, t.angular.z)
        if not all(map(math.isfinite, values)):
            self.rejected['non_finite'] += 1
            return
        command = np.array(values)
        commands = self.tuning[robot].commands
        commands[stamp_ns(msg.header.stamp)] = command
        while len(commands) > PAIRING_DEPTH:
            commands.pop(next(iter(commands)))

    def _on_reference(self, robot, msg):
        parsed = self._parse(msg, f'{robot}/reference')
        if parsed is not None:
            self.tuning[robot].add_reference(*parsed, stamp_ns(msg.header.stamp),
                                             self.params['reference_timeout'])

    def _on_tick(self):
        now_ns = self.get_clock().now().nanoseconds
        if not clock_started(now_ns):
            return
        jump = self.clock_jump.jumped_back(now_ns * 1e-9)
        if jump:
            self._forget_pairs(jump)
        for robot in self.formation.adapt(self.params['reference_timeout'],
                                          self.params['max_wheel_speed']):
            self.tuning[robot].last_step_ns = now_ns
        rows = self.gains_messages()
        finite = np.all(np.isfinite(rows), axis=1)
        for robot, row, publishable in zip(self.robots, rows, finite):
            tuning = self.tuning[robot]
            if not publishable:
                continue
            values = row.tolist()  # finite: list equality is the arrays' equality
            unchanged = values == tuning.published
            if unchanged and tuning.published_ns is not None \
                    and now_ns - tuning.published_ns < UNCHANGED_REPUBLISH_S * 1e9:
                continue
            self.publishers_[robot].publish(gains_to_cdr(values))
            tuning.published, tuning.published_ns = values, now_ns

    def gains_messages(self):
        """Every robot's gains message values, row ``i`` robot ``i`` (9, 12 or 15 values as
        :func:`~omni_robot.messages.make_gains_message` orders them: the gains with the noise
        schedule applied, the identified plant gain, the lead), the schedule evaluated once
        for all."""
        adapter = self.formation.adapter
        blocks = [adapter.applied_gains.reshape(len(self.robots), 9)]
        if adapter.parameters.adaptation.feedforward_correction or self.uses_lead:
            blocks.append(adapter.plant_gain)
        if self.uses_lead:
            blocks.append(self.leads())
        return np.concatenate(blocks, axis=1)

    def leads(self):
        """Every robot's feedforward lead (s, 3 axes; row ``i`` robot ``i``): the adapter's
        for a leader, half a tick for a follower."""
        return np.where(self.is_leader[:, None], self.formation.adapter.lead, 0.5 * self.period)

    def lead(self, robot):
        """The feedforward lead (s, 3 axes) of ``robot`` (see :meth:`leads`)."""
        return self.leads()[self.formation.index[robot]]

    def _forget_pairs(self, jump_s):
        """Clear the stamp-ordered pairing state (a replayed bag looped); the adapters keep
        what they learned."""
        for tuning in self.tuning.values():
            tuning.forget()
        self.get_logger().warning(f'the clock jumped back by {jump_s:.2f} s: cleared the '
                                  'estimates, commands and references waiting to be paired')

    def health(self):
        """Per robot: adapting or stale (no step for a second), steps, resets, gains."""
        now_ns = self.get_clock().now().nanoseconds
        report = []
        adapting = self.formation.adapter.adapt
        for robot, tuning in self.tuning.items():
            kp, ki, kd = self.formation.gains(robot)
            age = None if tuning.last_step_ns is None else (now_ns - tuning.last_step_ns) * 1e-9
            values = {'adapt': adapting, 'steps': tuning.steps,
                      'resets': self.formation.resets(robot),
                      'last_step_age_s': age, **rejected_values(self.rejected),
                      **rejected_values(self.gate.rejected, 'gated'),
                      'kp': np.round(kp, 4).tolist(), 'ki': np.round(ki, 4).tolist(),
                      'kd': np.round(kd, 4).tolist(),
                      'plant_gain': np.round(self.formation.plant_gain(robot), 4).tolist(),
                      'lead_s': np.round(self.lead(robot), 4).tolist() if self.uses_lead
                      else [0.0] * 3}
            if adapting and (age is None or age > 1.0):
                health = Health(WARN, 'no estimate/command pair to adapt on', values)
            else:
                health = Health(OK, 'adapting' if adapting else 'fixed gains', values)
            report.append((f'tuner {robot}', robot, health))
        return report

    def gains(self, robot):
        """Current ``(kp, ki, kd)`` of ``robot``."""
        return tuple(g.copy() for g in self.formation.gains(robot))


def main(args=None):
    """Entry point of ``ros2 run gakf_tuner tuner``."""
    return run_node(TunerNode, 'tuner', args,
                    parameters=PARAMETERS, summary=__doc__.split('\n')[0])


if __name__ == '__main__':
    sys.exit(main())
