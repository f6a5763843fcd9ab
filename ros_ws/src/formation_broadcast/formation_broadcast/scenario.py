"""Scenario files: robots, start poses, trajectory, formation, noise, duration, plant changes.

Pure core (PyYAML + numpy). :func:`load_scenario` validates a scenario YAML
and names the offending field; :func:`node_plan` turns it into the list of
processes the run script starts, each with its ROS parameter file.
"""

from dataclasses import dataclass, field
import math
import os

import yaml

from formation_broadcast.formation import (FRAMES, FormationConfigError, Offset,
                                           follower_reference, offset_from_list, shape_offsets)
from formation_broadcast.handover import RETURN_POLICIES
from formation_broadcast.link_faults import LinkFaults
from formation_broadcast.trajectories import TrajectoryConfigError, trajectory_from_config
from omni_robot.kinematics import OmniGeometry
from omni_robot.plant import PLANT_CHANGE_FIELDS, PlantConfig, PlantConfigError, changed_plant

LEADER = 'leader'
#: Latched description of a run (scenario, offsets, rates): published by the monitor,
#: recorded into the bag, read by the report.
RUN_INFO_TOPIC = 'formation/run_info'
#: Latched clock time of the leader trajectory's t = 0 (a successor leads on it).
TRAJECTORY_CLOCK_TOPIC = 'formation/trajectory_clock'
#: Latched leader changes, one line per follower and change.
HANDOVER_TOPIC = 'formation/handover'
#: Noise applied when a run asks for ``--noise on`` and the scenario gives none (documented).
DEFAULT_NOISE = {'sensor_sigma_xy': 0.01, 'sensor_sigma_theta': 0.01,
                 'wheel_speed_noise_std': 0.2}
NOISE_KEYS = tuple(DEFAULT_NOISE)
#: How far from its slot a follower without a given start pose starts (m).
DEFAULT_START_DISPLACEMENT = (-0.3, 0.2)


class ScenarioError(ValueError):
    """A scenario file is missing a field or has a bad value; the message names both."""


@dataclass
class Scenario:
    """A validated scenario."""

    name: str
    source: str
    duration_s: float
    rate_hz: float
    steady_from_s: float
    trajectory_config: dict
    offsets: dict
    initial_poses: dict
    noise: dict
    robot_parameters: dict = field(default_factory=dict)
    leader_timeout: float = 0.5
    acceleration_window_s: float = 0.3
    handover: dict = field(default_factory=dict)
    plant_changes: list = field(default_factory=list)

    @property
    def robots(self):
        """All robot names, the leader first."""
        return [LEADER] + list(self.offsets)


def _number(data, key, where, default=None, low=None):
    value = data.get(key, default)
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        raise ScenarioError(f'{where}: {key} must be a finite number, got {value!r}')
    if low is not None and value <= low:
        raise ScenarioError(f'{where}: {key} must be > {low}, got {value!r}')
    return float(value)


def _pose(value, where):
    if (not isinstance(value, (list, tuple)) or len(value) != 3
            or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in value)):
        raise ScenarioError(f'{where} must be [x, y, theta] finite numbers, got {value!r}')
    return [float(v) for v in value]


def _offsets(formation, where):
    frame = formation.get('frame', 'leader')
    if frame not in FRAMES:
        raise ScenarioError(f'{where}.frame must be one of {FRAMES}, got {frame!r}')
    shape = formation.get('shape', 'triangle')
    try:
        if shape == 'explicit':
            raw = formation.get('offsets')
            if not isinstance(raw, dict) or not raw:
                raise ScenarioError(f'{where}.offsets must map follower names to [dx, dy, dtheta]')
            offsets = {str(name): offset_from_list(v, frame) for name, v in raw.items()}
        else:
            count = formation.get('followers', 2)
            spacing = _number(formation, 'spacing', where, 1.0, low=0.0)
            offsets = {name: Offset(o.dx, o.dy, o.dtheta, frame)
                       for name, o in shape_offsets(shape, count, spacing).items()}
    except FormationConfigError as error:
        raise ScenarioError(f'{where}: {error}') from None
    if LEADER in offsets:
        raise ScenarioError(f'{where}: {LEADER!r} cannot be a follower')
    return offsets


def _handover(data, followers, leader_timeout, where):
    """Follower parameters of the ``handover`` section ({} = no handover)."""
    section = data.get('handover')
    if section is None:
        return {}
    if not isinstance(section, dict):
        raise ScenarioError(f'{where}: handover must be a mapping')
    successors = section.get('successors', [])
    if not isinstance(successors, list) or not successors \
            or not set(successors) <= set(followers):
        raise ScenarioError(f'{where}: handover.successors must list followers of the '
                            f'formation {followers}, got {successors!r}')
    timeout = _number(section, 'timeout_s', f'{where}: handover', 1.0, low=leader_timeout)
    policy = section.get('leader_return', 'resume')
    if policy not in RETURN_POLICIES:
        raise ScenarioError(f'{where}: handover.leader_return must be one of '
                            f'{RETURN_POLICIES}, got {policy!r}')
    return {'successors': [str(s) for s in successors], 'handover_timeout': timeout,
            'leader_return': policy}


def _plant_changes(data, robots, where):
    """The ``plant_changes`` section: ``[{time_s, field, value, robots?}]`` (robots: all)."""
    section = data.get('plant_changes', []) or []
    if not isinstance(section, list):
        raise ScenarioError(f'{where}: plant_changes must be a list of '
                            '{time_s, field, value[, robots]}')
    changes = []
    for index, change in enumerate(section):
        at = f'{where}: plant_changes[{index}]'
        if not isinstance(change, dict):
            raise ScenarioError(f'{at} must be a mapping with time_s, field, value')
        unknown = set(change) - {'time_s', 'field', 'value', 'robots'}
        if unknown:
            raise ScenarioError(f'{at}: unknown keys {sorted(unknown)}')
        time_s = _number(change, 'time_s', at)
        if time_s < 0.0:
            raise ScenarioError(f'{at}: time_s must be >= 0 (trajectory time), got {time_s!r}')
        if change.get('field') not in PLANT_CHANGE_FIELDS:
            raise ScenarioError(f'{at}: field must be one of {PLANT_CHANGE_FIELDS}, got '
                                f'{change.get("field")!r}')
        value = _number(change, 'value', at)
        try:
            changed_plant(PlantConfig(), change['field'], value, OmniGeometry().wheel_radius)
        except PlantConfigError as error:
            raise ScenarioError(f'{at}: {error}') from None
        targets = change.get('robots', robots)
        if not isinstance(targets, list) or not set(targets) <= set(robots):
            raise ScenarioError(f'{at}: robots must list robots of the formation {robots}, '
                                f'got {targets!r}')
        changes.append({'time_s': time_s, 'field': change['field'], 'value': value,
                        'robots': [str(r) for r in targets]})
    return changes


def load_scenario(path, noise=None, duration=None):
    """Load and validate a scenario file.

    Parameters
    ----------
    path : str
        Scenario YAML.
    noise : bool, optional
        Override the file's ``noise_enabled``.
    duration : float, optional
        Override the file's ``duration_s``.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        With the file and field in the message.
    """
    where = os.path.basename(path)
    try:
        with open(path, encoding='utf-8') as stream:
            data = yaml.safe_load(stream)
    except OSError as error:
        raise ScenarioError(f'cannot read scenario {path}: {error.strerror}') from None
    except yaml.YAMLError as error:
        raise ScenarioError(f'{where}: not valid YAML: {error}') from None
    if not isinstance(data, dict):
        raise ScenarioError(f'{where}: a scenario is a YAML mapping')
    if duration is not None:
        data['duration_s'] = duration
    try:
        trajectory_from_config(data.get('trajectory'))
    except TrajectoryConfigError as error:
        raise ScenarioError(f'{where}: {error}') from None
    offsets = _offsets(data.get('formation', {}) or {}, f'{where}: formation')
    poses = data.get('initial_poses', {}) or {}
    unknown = set(poses) - {LEADER} - set(offsets)
    if unknown:
        raise ScenarioError(f'{where}: initial_poses names unknown robots {sorted(unknown)}')
    if LEADER not in poses:
        raise ScenarioError(f'{where}: initial_poses.leader is required')
    noise_enabled = data.get('noise_enabled', False) if noise is None else noise
    noise_values = dict(DEFAULT_NOISE, **(data.get('noise') or {}))
    for key in noise_values:
        if key not in NOISE_KEYS:
            raise ScenarioError(f'{where}: noise.{key} is not one of {NOISE_KEYS}')
        _number(noise_values, key, f'{where}: noise')
    robot_parameters = data.get('robot_parameters', {}) or {}
    if not isinstance(robot_parameters, dict):
        raise ScenarioError(f'{where}: robot_parameters must be a mapping')
    scenario = Scenario(
        name=str(data.get('scenario', os.path.splitext(where)[0])),
        source=os.path.abspath(path),
        duration_s=_number(data, 'duration_s', where, 40.0, low=0.0),
        rate_hz=_number(data, 'rate_hz', where, 50.0, low=0.0),
        steady_from_s=_number(data, 'steady_from_s', where, 10.0),
        trajectory_config=data['trajectory'],
        offsets=offsets,
        initial_poses={LEADER: _pose(poses[LEADER], f'{where}: initial_poses.leader')},
        noise=noise_values if noise_enabled else {k: 0.0 for k in NOISE_KEYS},
        robot_parameters=robot_parameters,
        leader_timeout=_number(data, 'leader_timeout', where, 0.5, low=0.0),
        acceleration_window_s=_number(data, 'acceleration_window_s', where, 0.3),
    )
    if scenario.acceleration_window_s < 0.0:
        raise ScenarioError(f'{where}: acceleration_window_s must be >= 0, got '
                            f'{scenario.acceleration_window_s!r}')
    scenario.handover = _handover(data, list(offsets), scenario.leader_timeout, where)
    scenario.plant_changes = _plant_changes(data, scenario.robots, where)
    _fill_initial_poses(scenario, poses, where)
    return scenario


def _fill_initial_poses(scenario, poses, where):
    trajectory = trajectory_from_config(scenario.trajectory_config)
    start_pose, start_velocity = trajectory.sample(0.0)
    for name, offset in scenario.offsets.items():
        if name in poses:
            scenario.initial_poses[name] = _pose(poses[name], f'{where}: initial_poses.{name}')
        else:
            slot, _ = follower_reference(start_pose, start_velocity, offset)
            scenario.initial_poses[name] = [float(slot[0] + DEFAULT_START_DISPLACEMENT[0]),
                                            float(slot[1] + DEFAULT_START_DISPLACEMENT[1]),
                                            float(slot[2])]


@dataclass(frozen=True)
class NodeSpec:
    """One process of a run: ``ros2 run <package> <executable>`` with a node name and parameters."""

    node_name: str
    package: str
    executable: str
    parameters: dict


TUNER_MODES = ('on', 'fixed', 'off')
BASES = ('sim', 'external')
#: Robot parameters that, with an external base, belong to the base_sim node (robot name ->
#: base name); the robot node keeps its geometry and wheel limit too (its controller's).
BASE_SIM_PARAMETERS = {
    'initial_pose': 'initial_pose', 'rate_hz': 'rate_hz', 'seed': 'seed',
    'wheel_radius': 'wheel_radius', 'half_length': 'robot_radius',
    'max_wheel_speed': 'max_wheel_speed', 'plant_wheel_radius_scale': 'plant_wheel_radius_scale',
    'motor_time_constant': 'motor_time_constant', 'slip': 'slip',
    'wheel_speed_noise_std': 'wheel_speed_noise_std', 'sensor_sigma_xy': 'sensor_sigma_xy',
    'sensor_sigma_theta': 'sensor_sigma_theta'}
#: What only the base simulates: the robot node with an external base does not take these.
PLANT_ONLY = ('plant_wheel_radius_scale', 'motor_time_constant', 'slip', 'wheel_speed_noise_std',
              'sensor_sigma_xy', 'sensor_sigma_theta', 'seed')


#: Trajectory time 0 of a run falls this long after every node subscribed (s): the latched
#: clock reaches the followers (``start_with_trajectory``) first, whatever their load, so the
#: formation starts from its initial poses on one tick in every run.
START_DELAY_S = 1.0

#: Where robots broadcast when a fault relay sits between them and ``/formation/odom``.
SENT_TOPIC = 'formation/odom_sent'


def formation_topics(robots, tuned, relayed=False, external=False):
    """``'topic type'`` of every topic a formation run publishes (for the recorder; names
    relative to the formation's namespace, but ``/diagnostics``)."""
    topics = ['formation/odom nav_msgs/msg/Odometry',
              f'{RUN_INFO_TOPIC} std_msgs/msg/String latched',
              f'{TRAJECTORY_CLOCK_TOPIC} std_msgs/msg/Header latched',
              f'{HANDOVER_TOPIC} std_msgs/msg/String latched',
              '/diagnostics diagnostic_msgs/msg/DiagnosticArray',
              'formation/markers visualization_msgs/msg/MarkerArray']
    if relayed:
        topics.append(f'{SENT_TOPIC} nav_msgs/msg/Odometry')
    for robot in robots:
        topics += [f'{robot}/reference nav_msgs/msg/Odometry',
                   f'{robot}/ground_truth nav_msgs/msg/Odometry',
                   f'{robot}/cmd geometry_msgs/msg/TwistStamped',
                   f'{robot}/wheel_speeds sensor_msgs/msg/JointState']
        if external:
            topics += [f'{robot}/cmd_vel geometry_msgs/msg/TwistStamped',
                       f'{robot}/odom nav_msgs/msg/Odometry']
        if robot != LEADER:
            topics.append(f'{robot}/formation_error std_msgs/msg/Float64MultiArray')
        if tuned:
            topics.append(f'{robot}/gains std_msgs/msg/Float64MultiArray')
    return topics


def robot_specs(name, params, base):
    """The robot's process (``base`` 'sim'), or its base_sim and robot node ('external')."""
    if base == 'sim':
        return [NodeSpec(name, 'omni_robot', 'robot', params)]
    base_params = {'name': name, **{BASE_SIM_PARAMETERS[k]: v for k, v in params.items()
                                    if k in BASE_SIM_PARAMETERS}}
    robot_params = {k: v for k, v in params.items() if k not in PLANT_ONLY}
    return [NodeSpec(f'{name}_base', 'omni_robot', 'base_sim', base_params),
            NodeSpec(name, 'omni_robot', 'robot', dict(robot_params, base='external'))]


def node_plan(scenario, output_dir, seed=0, tuner='on', artifact='', record=True,
              faults=LinkFaults(), handover=True, base='sim'):
    """Processes of a formation run, in start order: recorder and monitor first (the run
    script waits until each says it is ready), then robots, trajectory, followers, tuner.

    Parameters
    ----------
    scenario : Scenario
    output_dir : str
        Run folder (the monitor writes ``metrics.json`` there).
    seed : int
        Base seed; robot ``i`` uses ``seed + i``.
    tuner : str
        ``'on'`` (gakf_tuner adapts the gains), ``'fixed'`` (the tuner publishes the
        artifact's initial gains, adaptation off) or ``'off'`` (no tuner: the robots'
        default gains).
    artifact : str
        Artifact file for the tuner ('' = the shipped one).
    record : bool
        Start the recorder first, into ``output_dir/bag``.
    faults : LinkFaults
        Faults of the broadcast; when active, the robots broadcast on ``SENT_TOPIC``
        and a fault relay (seeded with ``seed``) forwards to ``/formation/odom``.
    handover : bool
        Give the followers the scenario's ``handover`` section (if it has one).
    base : str
        ``'sim'`` (each robot node simulates its plant) or ``'external'`` (each robot is a
        ``base_sim`` node behind cmd_vel/odom plus a robot node with ``base: external``).

    Returns
    -------
    list of NodeSpec
    """
    if tuner not in TUNER_MODES:
        raise ScenarioError(f'tuner must be one of {TUNER_MODES}, got {tuner!r}')
    if base not in BASES:
        raise ScenarioError(f'base must be one of {BASES}, got {base!r}')
    if base == 'external' and scenario.plant_changes:
        raise ScenarioError('plant_changes need the simulated plant of the robot node '
                            '(base sim)')
    robots = scenario.robots
    specs = []
    if record:
        specs.append(NodeSpec('recorder', 'formation_broadcast', 'recorder', {
            'output': os.path.join(output_dir, 'bag'),
            'expected_topics': formation_topics(scenario.robots, tuner != 'off',
                                                faults.active, base == 'external')}))
    specs.append(NodeSpec('formation_monitor', 'formation_broadcast', 'formation_monitor', {
        'scenario_file': scenario.source, 'scenario_name': scenario.name,
        'followers': list(scenario.offsets),
        'offsets': [v for o in scenario.offsets.values() for v in (o.dx, o.dy, o.dtheta)],
        'offset_frames': [o.frame for o in scenario.offsets.values()],
        'rate_hz': scenario.rate_hz, 'steady_from_s': scenario.steady_from_s,
        'noise': any(v > 0 for v in scenario.noise.values()),
        'output': os.path.join(output_dir, 'metrics.json'),
        'timeseries_output': os.path.join(output_dir, 'ground_truth.npz')}))
    if faults.active:
        specs.append(NodeSpec('fault_relay', 'formation_broadcast', 'fault_relay', {
            'input_topic': SENT_TOPIC, 'drop': faults.drop, 'delay': faults.delay_s,
            'jitter': faults.jitter_s, 'reorder': faults.reorder, 'seed': seed}))
    for index, name in enumerate(robots):
        params = {'name': name, 'initial_pose': scenario.initial_poses[name],
                  'rate_hz': scenario.rate_hz, 'seed': seed + index}
        if name == LEADER:
            params['tick_last'] = True  # every follower waits for its broadcast
        if faults.active:
            params['broadcast_topic'] = SENT_TOPIC
        params.update(scenario.noise)
        params.update(scenario.robot_parameters)
        changes = [c for c in scenario.plant_changes if name in c['robots']]
        if changes:
            params.update({'plant_change_times': [c['time_s'] for c in changes],
                           'plant_change_fields': [c['field'] for c in changes],
                           'plant_change_values': [c['value'] for c in changes]})
        specs += robot_specs(name, params, base)
    # /leader/reference subscribers: the leader robot, the monitor, recorder and tuner;
    # the clock's: every robot (its node, or its base_sim), every follower and the recorder.
    listeners = 2 + int(record) + int(tuner != 'off')
    clock_listeners = len(robots) + len(scenario.offsets) + int(record)
    specs.append(NodeSpec('leader_trajectory', 'formation_broadcast', 'leader_trajectory', {
        'scenario_file': scenario.source, 'rate_hz': scenario.rate_hz, 'robot': LEADER,
        'wait_for_subscribers': listeners, 'wait_for_clock_subscribers': clock_listeners,
        'start_delay': START_DELAY_S}))
    for name, offset in scenario.offsets.items():
        params = {'name': name, 'leader_name': LEADER, 'robots': robots,
                  'offset': [offset.dx, offset.dy, offset.dtheta], 'offset_frame': offset.frame,
                  'leader_timeout': scenario.leader_timeout, 'rate_hz': scenario.rate_hz,
                  'acceleration_window': scenario.acceleration_window_s,
                  'scenario_file': scenario.source, 'start_with_trajectory': True}
        if handover:
            params.update(scenario.handover)
        specs.append(NodeSpec(f'{name}_formation', 'formation_broadcast', 'formation_follower',
                              params))
    if tuner != 'off':
        specs.append(NodeSpec('tuner', 'gakf_tuner', 'tuner', {
            'params_file': artifact, 'robots': robots, 'leaders': [LEADER],
            'adapt': tuner == 'on',
            'rate_hz': scenario.rate_hz}))
    return specs


def write_parameter_file(spec, path):
    """Write ``spec.parameters`` as a ROS 2 ``--params-file`` YAML for any node name."""
    with open(path, 'w', encoding='utf-8') as stream:
        yaml.safe_dump({'/**': {'ros__parameters': spec.parameters}}, stream, sort_keys=False)
