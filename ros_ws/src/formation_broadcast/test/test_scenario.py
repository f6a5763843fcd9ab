import os

import pytest
import yaml

from formation_broadcast.formation import Offset
from formation_broadcast.link_faults import LinkFaults
from formation_broadcast.scenario import (ScenarioError, load_scenario, node_plan,
                                          write_parameter_file)

CONFIG = os.path.join(os.path.dirname(__file__), '..', 'config', 'scenarios')


@pytest.mark.parametrize('name', ['circle', 'daisy', 'line', 'figure_eight', 'waypoints',
                                  'circle_mismatch', 'circle_wear'])
def test_shipped_scenarios_load_and_plan(name, tmp_path):
    scenario = load_scenario(os.path.join(CONFIG, f'{name}.yaml'))
    assert scenario.robots[0] == 'leader'
    assert set(scenario.initial_poses) == set(scenario.robots)
    for spec in node_plan(scenario, str(tmp_path)):  # every parameter file must serialise
        write_parameter_file(spec, tmp_path / f'{spec.node_name}.yaml')
        loaded = yaml.safe_load((tmp_path / f'{spec.node_name}.yaml').read_text())
        assert loaded['/**']['ros__parameters'] == spec.parameters


def test_circle_scenario_and_overrides():
    scenario = load_scenario(os.path.join(CONFIG, 'circle.yaml'), noise=True, duration=12.0)
    assert scenario.duration_s == 12.0
    assert scenario.offsets == {'follower_1': Offset(-1.0, 0.6), 'follower_2': Offset(-1.0, -0.6)}
    assert scenario.noise == {'sensor_sigma_xy': 0.01, 'sensor_sigma_theta': 0.01,
                              'wheel_speed_noise_std': 0.2}
    assert load_scenario(os.path.join(CONFIG, 'circle.yaml')).noise['sensor_sigma_xy'] == 0.0


def test_node_plan_and_parameter_files(tmp_path):
    scenario = load_scenario(os.path.join(CONFIG, 'circle.yaml'))
    plan = node_plan(scenario, str(tmp_path), seed=5)
    assert [s.executable for s in plan] == ['recorder', 'formation_monitor'] + ['robot'] * 3 + [
        'leader_trajectory', 'formation_follower', 'formation_follower', 'tuner']
    assert plan[-1].parameters['adapt'] is True
    assert node_plan(scenario, str(tmp_path), tuner='fixed')[-1].parameters['adapt'] is False
    no_tuner = [s.executable for s in node_plan(scenario, str(tmp_path), tuner='off',
                                                 record=False)]
    assert 'tuner' not in no_tuner and 'recorder' not in no_tuner
    # Relative names: they resolve in the formation's namespace (run_formation --namespace).
    assert 'leader/gains std_msgs/msg/Float64MultiArray' in plan[0].parameters['expected_topics']
    assert [s.parameters.get('seed') for s in plan[2:5]] == [5, 6, 7]
    # The leader's robot ticks after its container's batch (omni_robot.tick_group).
    assert [s.parameters.get('tick_last', False) for s in plan[2:5]] == [True, False, False]
    assert plan[2].node_name == 'leader'
    # The formation starts together: t = 0 a start delay after every robot (3), follower (2)
    # and the recorder subscribed to the trajectory clock; the followers wait for it.
    trajectory = plan[5].parameters
    assert (trajectory['wait_for_subscribers'], trajectory['wait_for_clock_subscribers'],
            trajectory['start_delay']) == (4, 6, 1.0)
    assert [s.parameters['start_with_trajectory'] for s in plan[6:8]] == [True, True]
    external = {s.node_name: s for s in node_plan(scenario, str(tmp_path), tuner='off',
                                                  record=False, base='external')}
    assert (external['leader_trajectory'].parameters['wait_for_subscribers'],
            external['leader_trajectory'].parameters['wait_for_clock_subscribers']) == (2, 5)
    write_parameter_file(plan[6], tmp_path / 'f1.yaml')
    data = yaml.safe_load((tmp_path / 'f1.yaml').read_text())
    assert data['/**']['ros__parameters']['offset'] == [-1.0, 0.6, 0.0]


def test_handover_and_fault_relay_in_the_plan(tmp_path):
    scenario = load_scenario(os.path.join(CONFIG, 'circle.yaml'))
    plan = {s.node_name: s for s in node_plan(scenario, str(tmp_path), seed=2,
                                              faults=LinkFaults(drop=0.2, delay_s=0.1))}
    assert plan['follower_2_formation'].parameters['successors'] == ['follower_1', 'follower_2']
    assert plan['follower_2_formation'].parameters['handover_timeout'] == 1.0
    relay = plan['fault_relay'].parameters
    assert (relay['drop'], relay['delay'], relay['seed']) == (0.2, 0.1, 2)
    assert plan['leader'].parameters['broadcast_topic'] == 'formation/odom_sent'
    assert 'formation/odom_sent nav_msgs/msg/Odometry' in plan['recorder'].parameters[
        'expected_topics']
    plain = {s.node_name: s for s in node_plan(scenario, str(tmp_path), handover=False)}
    assert 'fault_relay' not in plain and 'broadcast_topic' not in plain['leader'].parameters
    assert 'successors' not in plain['follower_1_formation'].parameters


def write(tmp_path, text):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    return str(path)


BASE = ('trajectory: {type: circle}\nformation: {shape: triangle}\n'
        'initial_poses: {leader: [0, 0, 0]}\n')


@pytest.mark.parametrize('text, message', [
    ('- a list', 'bad.yaml: a scenario is a YAML mapping'),
    ('trajectory: {type: circle', 'bad.yaml: not valid YAML'),
    ('formation: {shape: triangle}\ninitial_poses: {leader: [0, 0, 0]}\n',
     "bad.yaml: trajectory must be a mapping with a 'type' field"),
    (BASE + 'duration_s: -1\n', 'bad.yaml: duration_s must be > 0.0, got -1'),
    (BASE.replace('[0, 0, 0]', '[0, 0]'),
     r'bad.yaml: initial_poses.leader must be \[x, y, theta\] finite numbers'),
    (BASE + 'noise: {sigma: 1}\n', r'bad.yaml: noise.sigma is not one of'),
    (BASE.replace('triangle', 'triangle, frame: body'), r'bad.yaml: formation.frame must be'),
    (BASE.replace('leader: [0, 0, 0]', 'leader: [0, 0, 0], robot_7: [0, 0, 0]'),
     r"initial_poses names unknown robots \['robot_7'\]"),
    (BASE + 'acceleration_window_s: -0.1\n',
     r'bad.yaml: acceleration_window_s must be >= 0, got -0.1'),
    (BASE + 'handover: {successors: [follower_9]}\n',
     r"handover.successors must list followers of the formation \['follower_1', 'follower_2'\]"),
    (BASE + 'leader_timeout: 0.4\nhandover: {successors: [follower_1], timeout_s: 0.3}\n',
     r'bad.yaml: handover: timeout_s must be > 0.4, got 0.3'),
    (BASE + 'handover: {successors: [follower_1], leader_return: later}\n',
     r"handover.leader_return must be one of \('resume', 'stay'\), got 'later'"),
    (BASE + 'plant_changes: [{time_s: -1, field: slip, value: 0.1}]\n',
     r'bad.yaml: plant_changes\[0\]: time_s must be >= 0 \(trajectory time\), got -1'),
    (BASE + 'plant_changes: [{time_s: 5, field: wheel_radius, value: 0.8}]\n',
     r"bad.yaml: plant_changes\[0\]: field must be one of \('plant_wheel_radius_scale', "
     r"'motor_time_constant', 'slip'\), got 'wheel_radius'"),
    (BASE + 'plant_changes: [{time_s: 5, field: slip, value: 1.5}]\n',
     r'bad.yaml: plant_changes\[0\]: slip must be in \[0, 1\)'),
    (BASE + 'plant_changes: [{time_s: 5, field: slip, value: 0.1, when: now}]\n',
     r"bad.yaml: plant_changes\[0\]: unknown keys \['when'\]"),
])
def test_bad_scenarios_name_the_field(tmp_path, text, message):
    with pytest.raises(ScenarioError, match=message):
        load_scenario(write(tmp_path, text))


def test_circle_wear_schedules_the_radius_drop_on_every_robot(tmp_path):
    scenario = load_scenario(os.path.join(CONFIG, 'circle_wear.yaml'))
    robots = {spec.node_name: spec.parameters for spec in node_plan(scenario, str(tmp_path))
              if spec.executable == 'robot'}
    assert set(robots) == {'leader', 'follower_1', 'follower_2'}
    for parameters in robots.values():
        assert parameters['plant_change_times'] == [20.0]
        assert parameters['plant_change_fields'] == ['plant_wheel_radius_scale']
        assert parameters['plant_change_values'] == [0.8]


def test_missing_file_is_a_clear_error():
    with pytest.raises(ScenarioError, match='cannot read scenario /nonexistent.yaml'):
        load_scenario('/nonexistent.yaml')


def test_external_bases_split_each_robot_into_base_sim_and_robot(tmp_path):
    scenario = load_scenario(os.path.join(CONFIG, 'circle_mismatch.yaml'), noise=True)
    plan = {s.node_name: s for s in node_plan(scenario, str(tmp_path), seed=3, base='external')}
    base, robot = plan['follower_1_base'], plan['follower_1']
    assert (base.package, base.executable) == ('omni_robot', 'base_sim')
    assert robot.parameters['base'] == 'external'
    # The plant and the sensor live in the base, with the robot's seed; the robot keeps its
    # controller's geometry and limits.
    assert base.parameters['seed'] == 4 and 'seed' not in robot.parameters
    assert base.parameters['sensor_sigma_xy'] == 0.01 and 'sensor_sigma_xy' not in robot.parameters
    assert base.parameters['initial_pose'] == robot.parameters['initial_pose']
    for name, value in scenario.robot_parameters.items():
        if name in ('plant_wheel_radius_scale', 'motor_time_constant', 'slip'):
            assert base.parameters[name] == value and name not in robot.parameters
    topics = plan['recorder'].parameters['expected_topics']
    assert 'follower_1/cmd_vel geometry_msgs/msg/TwistStamped' in topics
    assert 'formation/markers visualization_msgs/msg/MarkerArray' in topics
    wear = load_scenario(os.path.join(CONFIG, 'circle_wear.yaml'))
    with pytest.raises(ScenarioError, match='plant_changes need the simulated plant'):
        node_plan(wear, str(tmp_path), base='external')


def test_packing_spreads_the_nodes_over_containers_and_keeps_the_recorder_alone(tmp_path):
    from formation_broadcast.run_tools import pack_rows
    rows = [[name, 'pkg', exe, f'{name}.yaml'] for name, exe in (
        ('recorder', 'recorder'), ('formation_monitor', 'formation_monitor'),
        ('leader', 'robot'), ('follower_1', 'robot'), ('leader_trajectory', 'leader_trajectory'),
        ('tuner', 'tuner'))]
    processes, members = pack_rows(rows, 2, str(tmp_path))
    assert [p[0] for p in processes] == ['recorder', 'container_0', 'container_1']
    assert processes[1][2] == 'container'
    # Costs (NODE_COST, 2 robots): tuner 2.06, robots 1, trajectory 0.39, monitor 0.33; the
    # costliest first to the cheapest container: tuner, leader, follower_1, trajectory, monitor.
    assert dict(members) == {'recorder': 'recorder', 'formation_monitor': 'container_0',
                             'leader': 'container_1', 'follower_1': 'container_1',
                             'leader_trajectory': 'container_1', 'tuner': 'container_0'}
    table = (tmp_path / 'container_1.tsv').read_text().splitlines()
    assert [line.split('\t')[0] for line in table] == [  # in start order, the leader's robot
        'follower_1', 'leader', 'leader_trajectory']    # after the other robots
    assert pack_rows(rows, 0, str(tmp_path)) == (rows, [(r[0], r[0]) for r in rows])
    with pytest.raises(ValueError, match='--containers 6 is more than the 5 nodes to pack'):
        pack_rows(rows, 6, str(tmp_path))


def test_with_respawn_no_container_holds_a_robot_and_a_restartable_node(tmp_path):
    """--respawn on: a restarted container must not restart a robot (it would start again
    at its initial pose) nor the monitor (it would lose what it measured)."""
    from formation_broadcast.run_tools import pack_rows
    rows = [[name, 'pkg', exe, f'{name}.yaml'] for name, exe in (
        ('recorder', 'recorder'), ('formation_monitor', 'formation_monitor'),
        ('leader', 'robot'), ('follower_1', 'robot'), ('leader_trajectory', 'leader_trajectory'),
        ('follower_1_formation', 'formation_follower'), ('tuner', 'tuner'))]
    processes, members = pack_rows(rows, 3, str(tmp_path), apart=True)
    assert [p[0] for p in processes] == ['recorder', 'container_0', 'container_1', 'container_2']
    assert dict(members) == {
        'recorder': 'recorder', 'formation_monitor': 'container_0', 'leader': 'container_0',
        'follower_1': 'container_1', 'leader_trajectory': 'container_2',
        'follower_1_formation': 'container_2', 'tuner': 'container_2'}
    assert dict(pack_rows(rows, 1, str(tmp_path), apart=True)[1][1:]) == {
        r[0]: 'container_0' for r in rows[1:]}  # one container: nothing to keep apart


def test_the_leader_robot_is_built_after_the_other_robots_of_its_container():
    """It ticks last in the container's tick group, so its broadcast, which every follower
    waits for, is not held up by the other robots' ticks."""
    from formation_broadcast.run_tools import leader_robot_last
    rows = [[name, 'pkg', exe, 'p.yaml'] for name, exe in (
        ('formation_monitor', 'formation_monitor'), ('leader', 'robot'),
        ('follower_1', 'robot'), ('follower_2', 'robot'), ('tuner', 'tuner'))]
    assert [row[0] for row in leader_robot_last(rows)] == [
        'formation_monitor', 'follower_1', 'follower_2', 'leader', 'tuner']
    assert leader_robot_last(rows[2:]) == rows[2:]  # no leader here
    assert [row[0] for row in leader_robot_last(rows[:2])] == ['formation_monitor', 'leader']


def test_balanced_packing_evens_the_cost_not_the_count():
    """25 robots, their 24 followers' logic, the tuner, the monitor and the trajectory in two
    containers: the tuner (1.03 of a robot per robot, 25.75) takes the place of robots."""
    from formation_broadcast.run_tools import NODE_COST, balanced
    rows = [['formation_monitor', 'pkg', 'formation_monitor', 'm.yaml'],
            *[[f'r{i}', 'pkg', 'robot', 'r.yaml'] for i in range(25)],
            ['leader_trajectory', 'pkg', 'leader_trajectory', 't.yaml'],
            *[[f'f{i}', 'pkg', 'formation_follower', 'f.yaml'] for i in range(24)],
            ['tuner', 'pkg', 'tuner', 'tu.yaml']]
    parts = balanced(rows, 2, robots=25)
    assert sorted(row[0] for part in parts for row in part) == sorted(row[0] for row in rows)

    def cost(part):
        return sum(NODE_COST[row[2]][0] + 25 * NODE_COST[row[2]][1] for row in part)
    total = 25 * 1.0 + 24 * 0.85 + 25 * 1.03 + 25 * 0.165 + 0.39
    assert cost(parts[0]) + cost(parts[1]) == pytest.approx(total)
    assert abs(cost(parts[0]) - cost(parts[1])) <= 1.0  # at most one robot apart
    with_tuner = next(part for part in parts if any(row[2] == 'tuner' for row in part))
    assert sum(row[2] == 'robot' for row in with_tuner) < 5
    assert [row[0] for row in parts[0]] == [row[0] for row in rows if row in parts[0]]
