"""Every stage of ``scripts/results.sh``: what it runs, in full and quick mode, and what it writes.

A stage answers one question and writes one file, ``<name>.json`` (and, for some, the figure
``<name>.png`` drawn from the same data). Its commands run one after the other from the
repository's root with the project's environment; in them ``{work}`` is the stage's work
folder (``runs/results/<name>``, or ``<out>/.work/<name>`` with ``--quick``) and ``{json}`` a
file in it that the command writes. A command's ``reads`` names the JSON it leaves (relative to
``{work}``; ``-`` for its standard output); a stage with several commands keys each one's JSON
by its ``key`` in the stage's file.
"""

from dataclasses import dataclass, field

PYTHON = 'python'


@dataclass(frozen=True)
class Command:
    """One command of a stage: its arguments in full and in quick mode, and the JSON it leaves."""

    full: tuple
    quick: tuple = None
    reads: str = '{json}'
    key: str = None

    def argv(self, quick):
        """The arguments for the given mode (quick falls back to full)."""
        return self.quick if quick and self.quick is not None else self.full


@dataclass(frozen=True)
class Stage:
    """A named question and the commands that measure it."""

    name: str
    group: str
    summary: str
    commands: tuple
    estimate_s: tuple = (60.0, 20.0)
    figure: str = None
    needs_root: bool = False
    copies: dict = field(default_factory=dict)

    def keyed(self):
        """Whether the file holds one JSON per command (several commands) or the only one."""
        return len(self.commands) > 1


def _study(module, name, *options, quick=('--quick',)):
    """An offline study of ``gakf_tuner`` writing ``{work}/<name>.json`` (and its figure)."""
    base = (PYTHON, '-m', f'gakf_tuner.{module}', '--out', '{work}', *options)
    return Command(full=base, quick=base + tuple(quick), reads=f'{name}.json')


def _script(path, full, quick=None, key=None, reads='{json}'):
    """A script of ``scripts/`` taking ``--json {json}``."""
    command = (PYTHON, path) if path.endswith('.py') else (path,)
    tail = ('--json', '{json}') if reads == '{json}' else ()
    return Command(full=command + tuple(full) + tail,
                   quick=None if quick is None else command + tuple(quick) + tail,
                   reads=reads, key=key)


EXPERIMENT = 'scripts/experiments/'
BENCH = 'scripts/bench/'

STAGES = (
    # Offline studies: the nodes' cores without ROS, seeded.
    Stage('offline_circle', 'offline', 'one robot on the paper circle, noise off and on', (
        _script(EXPERIMENT + 'offline_circle.py', (), ('--duration', '20'), key='noise_off'),
        _script(EXPERIMENT + 'offline_circle.py', ('--noise',), ('--noise', '--duration', '20'),
                key='noise_on'),
    ), estimate_s=(10, 6)),
    Stage('controllers', 'offline', 'fixed PID vs RBF-PID vs KF-RBFNN vs GA-KF-RBFNN', (
        _study('controller_study', 'controllers'),), estimate_s=(90, 20)),
    Stage('ablation', 'offline', 'the shipped adaptation law with one part taken out at a time', (
        _study('ablation', 'ablation', '--jobs', '2'),), estimate_s=(200, 30)),
    Stage('delay', 'offline', 'broadcast vs directed chain under per-hop delay', (
        _study('delay_study', 'delay_study'),), estimate_s=(40, 8), figure='delay_study.png'),
    Stage('consensus', 'offline', 'broadcast leader-follower vs first-order consensus', (
        _study('consensus_study', 'consensus'),), estimate_s=(270, 25), figure='consensus.png'),
    Stage('optimizers', 'offline', "the paper's GA against its variants, CMA-ES and DE", (
        _study('optimizer_study', 'optimizers'),), estimate_s=(910, 40), figure='optimizers.png'),
    Stage('optimizers_default', 'offline', 'the same optimisers on the fitness optimize trains', (
        _study('optimizer_study', 'optimizers', '--fitness', 'default'),),
        estimate_s=(2330, 60), figure='optimizers_default.png',
        copies={'optimizers.png': 'optimizers_default.png'}),

    # ROS experiments: scripts/run_formation.sh runs, judged from their metrics and bags.
    Stage('demo', 'ros', "the demo: the paper's circle, three robots, tuner and recorder", (
        Command(full=('scripts/run_formation.sh', '--scenario', 'circle', '--duration', '40',
                      '--noise', 'off', '--out', '{work}/run'),
                quick=('scripts/run_formation.sh', '--scenario', 'circle', '--duration', '10',
                       '--noise', 'off', '--out', '{work}/run'),
                reads='run/metrics.json', key='metrics'),
        Command(full=(PYTHON, EXPERIMENT + 'check_bag.py', '{work}/run/bag'), reads='-',
                key='bag_check'),
    ), estimate_s=(75, 40), figure='demo_paths.png',
        copies={'run/report/xy.png': 'demo_paths.png',
                'run/report/formation_error.png': 'demo_formation_error.png',
                'run/report/gains.png': 'demo_gains.png'}),
    Stage('tuner_on_off', 'ros', 'the formation with the tuner adapting, fixed, or absent', (
        _script(EXPERIMENT + 'tuner_on_off.py', ('--out', '{work}'),
                ('--out', '{work}', '--duration', '10', '--scenarios', 'circle_mismatch')),
    ), estimate_s=(330, 60)),
    Stage('daisy_noise_ros', 'ros', "the paper's noisy daisy in ROS, tuner on and off", (
        Command(full=(PYTHON, EXPERIMENT + 'tuner_ros_targets.py', '--out', '{work}',
                      '--daisy-json', '{json}'),
                quick=(PYTHON, EXPERIMENT + 'tuner_ros_targets.py', '--out', '{work}',
                       '--seeds', '1', '--daisy-duration', '14', '--daisy-json', '{json}')),
    ), estimate_s=(330, 110)),
    Stage('circle_wear_ros', 'ros', 'wheel wear mid-run (radius -20 % at 20 s), adapting/fixed', (
        Command(full=(PYTHON, EXPERIMENT + 'tuner_ros_targets.py', '--out', '{work}',
                      '--wear-json', '{json}')),), estimate_s=(110, 110)),
    Stage('base_comparison', 'ros', 'the built-in plant vs an external base behind cmd_vel/odom', (
        _script(EXPERIMENT + 'base_comparison.py', ('--seeds', '5', '--out', '{work}'),
                ('--seeds', '1', '--duration', '10', '--out', '{work}')),
    ), estimate_s=(1100, 80)),

    # Reliability: faults injected into running formations.
    Stage('leader_kill', 'reliability', 'followers stop when the leader robot is killed', (
        _script(EXPERIMENT + 'leader_kill.py', ('--out', '{work}'),
                ('--kill-at', '6', '--duration', '10', '--out', '{work}')),), estimate_s=(40, 25)),
    Stage('recorder_kill', 'reliability', 'data lost when the recorder is killed', (
        _script(EXPERIMENT + 'recorder_kill.py', ('--out', '{work}'),
                ('--kill-at', '4', '--duration', '8', '--out', '{work}')),), estimate_s=(30, 25)),
    Stage('start_stall', 'reliability', 'robots stalled by other processes starting and dying', (
        _script(EXPERIMENT + 'start_stall.py', ('--out', '{work}/udp'),
                ('--starts', '2', '--out', '{work}/udp'), key='udp'),
        _script(EXPERIMENT + 'start_stall.py', ('--transport', 'shm', '--out', '{work}/shm'),
                ('--starts', '2', '--transport', 'shm', '--out', '{work}/shm'), key='shm'),
    ), estimate_s=(110, 60)),
    Stage('lossy_network', 'reliability', 'formation error on a lossy, late broadcast', (
        _script(EXPERIMENT + 'lossy_network.py',
                ('--seeds', '0', '1', '2', '3', '4', '5', '6', '7', '--out', '{work}'),
                ('--seeds', '0', '--duration', '14', '--out', '{work}')),
    ), estimate_s=(900, 45)),
    Stage('chaos', 'reliability', 'nodes killed and restarted under loss and delay', (
        Command(full=('scripts/chaos.sh', '--loss', '0.2', '--delay', '0.1', '--out', '{work}'),
                quick=('scripts/chaos.sh', '--duration', '26', '--kills', '1', '--warmup', '8',
                       '--spacing', '7', '--tail', '10', '--kill-leader', 'off', '--loss',
                       '0.2', '--delay', '0.1', '--out', '{work}'),
                reads='chaos.json'),), estimate_s=(80, 35)),
    Stage('chaos_containers', 'reliability', 'the logic container killed twice, two containers', (
        Command(full=('scripts/chaos.sh', '--duration', '32', '--kills', '2', '--warmup', '8',
                      '--spacing', '7', '--tail', '10', '--seed', '3', '--loss', '0.2',
                      '--delay', '0.1', '--kill-leader', 'off', '--containers', '2',
                      '--out', '{work}'),
                quick=('scripts/chaos.sh', '--duration', '26', '--kills', '1', '--warmup', '8',
                       '--spacing', '7', '--tail', '10', '--seed', '3', '--loss', '0.2',
                       '--delay', '0.1', '--kill-leader', 'off', '--containers', '2',
                       '--out', '{work}'),
                reads='chaos.json'),), estimate_s=(50, 35)),
    Stage('fuzz', 'reliability', 'bad and forged messages on every input topic', (
        Command(full=('scripts/fuzz.sh', '--out', '{work}/fuzz'),
                quick=('scripts/fuzz.sh', '--duration', '22', '--warmup', '8',
                       '--fuzz-seconds', '4', '--out', '{work}/fuzz'),
                reads='fuzz/fuzz.json', key='fuzz'),
        Command(full=('scripts/fuzz.sh', '--kill-leader', 'on', '--out', '{work}/kill_leader'),
                quick=('scripts/fuzz.sh', '--kill-leader', 'on', '--duration', '22',
                       '--warmup', '8', '--fuzz-seconds', '4', '--out', '{work}/kill_leader'),
                reads='kill_leader/fuzz.json', key='kill_leader'),
    ), estimate_s=(110, 60)),
    Stage('netns', 'reliability', 'the formation split over two network namespaces', (
        Command(full=('scripts/netns_formation.sh', '--out', '{work}'),
                quick=('scripts/netns_formation.sh', '--duration', '8', '--out', '{work}'),
                reads='hop_latency.json'),), estimate_s=(40, 25), needs_root=True),

    # Benchmarks: speed, memory and scale, each beside the machine's loop time.
    Stage('cpu_speed', 'bench', "the machine's own speed: one fixed loop, again and again", (
        _script(BENCH + 'cpu_speed.py', (), ('--repeats', '5')),), estimate_s=(15, 3)),
    Stage('bench_ga', 'bench', 'the GA at the paper budget; the compiled kernel vs the loop', (
        _script(BENCH + 'ga.py', (), ('--generations', '3', '--population', '8', '--duration',
                                      '5', '--speedup-population', '8', '--speedup-duration',
                                      '2')),), estimate_s=(120, 40)),
    Stage('bench_ga_reference', 'bench', "the paper's GA vs CMA-ES and DE at one budget", (
        _script(BENCH + 'ga_reference.py', (), ('--seeds', '1', '--generations', '3',
                                                '--population', '8')),), estimate_s=(300, 40)),
    Stage('bench_offline_sim', 'bench', 'offline simulator speed, x real time', (
        _script(BENCH + 'offline_sim.py', (), ('--duration', '12')),), estimate_s=(40, 12)),
    Stage('bench_robot_tick', 'bench', "a simulated robot's tick and a throttled warning", (
        _script(BENCH + 'robot_tick.py', (), ('--count', '300')),), estimate_s=(20, 8)),
    Stage('bench_messages', 'bench', "rclpy's message conversions vs the CDR codec", (
        _script(BENCH + 'messages.py', (), ('--count', '500')),), estimate_s=(30, 10)),
    Stage('bench_replay_memory', 'bench', "the replayer's peak memory on a small and a large bag", (
        _script(BENCH + 'replay_memory.py', (), ('--messages', '20000')),), estimate_s=(60, 15)),
    Stage('bench_latency', 'bench', 'broadcast hop latency vs the rclpy floor', (
        _script(BENCH + 'latency.py', (), ('--seconds', '4')),), estimate_s=(40, 15)),
    Stage('bench_formation_hop', 'bench', 'the hop in a formation: processes vs containers', (
        _script(BENCH + 'formation_hop.py', ('--repeats', '3', '--out', '{work}'),
                ('--repeats', '1', '--duration', '8', '--containers', '1', '--out',
                 '{work}')),), estimate_s=(300, 40)),
    Stage('bench_scale', 'bench', '3 to 50 robots at 50 Hz on two cores', (
        _script(BENCH + 'scale.py', ('--robots', '3', '10', '25', '50', '--executors', 'events',
                                     '--layouts', 'processes', 'containers'),
                ('--robots', '3', '10', '--executors', 'events', '--layouts', 'containers',
                 '--seconds', '12')),), estimate_s=(480, 50)),
    Stage('bench_scale_25', 'bench', '25 robots in two containers, repeated', (
        _script(BENCH + 'scale.py', ('--robots', '25', '--executors', 'events', '--layouts',
                                     'containers', '--repeats', '5'),
                ('--robots', '25', '--executors', 'events', '--layouts', 'containers',
                 '--seconds', '12')),), estimate_s=(250, 40)),
    Stage('bench_callback_cpu', 'bench', "where a container's CPU time goes, per callback", (
        _script(BENCH + 'callback_cpu.py', (), ('--robots', '10', '--seconds', '12')),),
        estimate_s=(50, 30)),
)

BY_NAME = {stage.name: stage for stage in STAGES}
