"""One section of docs/RESULTS.md per result file: its question, method, tables and verdicts.

A section's ``render(data)`` returns the Markdown lines of its tables and its
:class:`Claim` objects (the claims table and the verdict line). The text around the numbers
is written here once; the numbers come from the file only.
"""

import math
import statistics
from dataclasses import dataclass, field


class Missing(ValueError):
    """A result file lacks what its section reads, or a page lacks its markers."""


@dataclass
class Claim:
    """A claim of the paper or a target of ours, with its verdict and current figure."""

    text: str
    verdict: str
    figure: str
    glance: str = None
    link: str = ''
    file: str = ''

    def verdict_cell(self):
        return f'**{self.verdict}**'

    def sentence(self):
        return f'{self.text[0].upper()}{self.text[1:]}: **{self.verdict}**, {self.figure}.'

    def missing(self):
        return Claim(self.text, 'not measured', '—', self.glance)


def met(ok):
    return 'met' if ok else 'missed'


def against(value, limit, fmt='{:.2f}', unit=''):
    """``value`` with its unit; over ``limit``, also by how much (a missed target's gap)."""
    text = fmt.format(value) + unit
    if value > limit:
        text += f' (target ≤ {fmt.format(limit)}{unit}: {fmt.format(value - limit)} over)'
    return text


def supported(ok):
    return 'supported' if ok else 'not supported'


def mm(metres, digits=3):
    """Metres as millimetres with ``digits`` significant figures."""
    return f'{metres * 1e3:.{digits}g}'


def table(header, rows):
    """A Markdown table."""
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    lines += ['| ' + ' | '.join(str(c) for c in row) + ' |' for row in rows]
    return lines + ['']


def span(values, fmt='{:.3g}'):
    """``a`` or ``a–b`` for the range of ``values``."""
    low, high = min(values), max(values)
    return fmt.format(low) if fmt.format(low) == fmt.format(high) else \
        f'{fmt.format(low)}–{fmt.format(high)}'


@dataclass(frozen=True)
class Section:
    """One question: the file it reads, its words, and how its numbers are shown."""

    name: str
    group: str
    title: str
    question: str
    method: str
    render: object
    claims_if_missing: tuple = field(default_factory=tuple)


# ----------------------------------------------------------------------------- offline

def offline_circle(data):
    rows = [(key.replace('_', ' '), f"{r['settling_time_s']:.2f} s", mm(r['error_at_4s_m']),
             mm(r['steady_rms_error_m']), mm(r['steady_max_error_m']))
            for key, r in data.items() if key in ('noise_off', 'noise_on')]
    body = table(('case', 'settling (error < 5 cm for good)', 'error at 4 s (mm)',
                  'RMS t ≥ 10 s (mm)', 'max t ≥ 10 s (mm)'), rows)
    worst = max(data[k]['settling_time_s'] for k in ('noise_off', 'noise_on'))
    return body, [Claim('the robot settles on the circle within 4 s (paper, §4), offline',
                        supported(worst <= 4.0), f'{worst:.2f} s')]


CONTROLLER_NAMES = {'pid': 'fixed PID', 'rbf_gradient': 'RBF-PID', 'kf_rbfnn': 'KF-RBFNN',
                    'ga_kf_rbfnn': 'GA-KF-RBFNN'}


def _cells(rows):
    """(scenario, noise, plant) -> {(controller, feedback): row}, in the file's order."""
    cells = {}
    for row in rows:
        key = (row['scenario'], row['noise'], row['plant'])
        cells.setdefault(key, {})[(row['controller'], row['feedback'])] = row
    return cells


def controllers(data):
    cells = _cells(data['rows'])
    nominal = {(s, n): c for (s, n, p), c in cells.items() if p == 'nominal'}
    rows, wins, recovered, mismatched = [], 0, 0, 0
    for (scenario, noise, plant), cell in cells.items():
        pid, ours = cell[('pid', 'estimate')], cell[('ga_kf_rbfnn', 'estimate')]
        allowance = 1.05 if noise == 'off' else 1.0
        won = (ours['leader_rms_m_mean'] <= pid['leader_rms_m_mean']
               and ours['follower_rms_m_mean'] <= allowance * pid['follower_rms_m_mean'])
        wins += won
        half = '—'
        if plant != 'nominal':
            mismatched += 1
            base = nominal[(scenario, noise)][('pid', 'estimate')]['leader_rms_m_mean']
            bound = (pid['leader_rms_m_mean'] + base) / 2
            ok = ours['leader_rms_m_mean'] <= bound
            recovered += ok
            half = f"{'yes' if ok else 'no'} (≤ {mm(bound)})"
        others = ' / '.join(f"{mm(cell[(c, 'estimate')]['leader_rms_m_mean'])}"
                            for c in ('rbf_gradient', 'kf_rbfnn'))
        rows.append((f'{scenario}, noise {noise}, {plant}',
                     f"{mm(pid['leader_rms_m_mean'])} / {mm(pid['follower_rms_m_mean'])}",
                     f"{mm(ours['leader_rms_m_mean'])} / {mm(ours['follower_rms_m_mean'])}",
                     'yes' if won else '**no**', half, others))
    meta = data['meta']
    body = [f"{meta['replications']} replications per cell, {meta['duration_s']:g} s; the fixed "
            f"PID's gains from a grid search on the GA's own scenario set and fitness: K_P "
            f"{meta['pid_gains']['kp'][0]:g}, K_I {meta['pid_gains']['ki'][0]:g}, K_D "
            f"{meta['pid_gains']['kd'][0]:g}. Leader / follower RMS (mm), t ≥ 10 s, mean over "
            'the replications:', '']
    body += table(('cell', 'fixed PID', 'GA-KF-RBFNN', 'at or below the PID?',
                   'half of the mismatch recovered?', 'leader: RBF-PID / KF-RBFNN'), rows)
    noisy = [(k, c) for k, c in cells.items() if k[1] == 'on' and ('pid', 'measurement') in c]
    kf_rows = [(f'{s}, {p}', mm(c[('pid', 'measurement')]['leader_rms_m_mean']),
                mm(c[('pid', 'estimate')]['leader_rms_m_mean'])) for (s, n, p), c in noisy]
    kf_better = sum(c[('pid', 'estimate')]['leader_rms_m_mean']
                    < c[('pid', 'measurement')]['leader_rms_m_mean'] for _, c in noisy)
    body += ['The pose Kalman filter (eq. 1-2): the fixed PID fed the raw measurement against '
             'the same PID fed the estimate, noise on, leader RMS (mm):', '']
    body += table(('cell', 'raw measurement', 'Kalman estimate'), kf_rows)
    cells_n = len(cells)
    claims = [
        Claim('the pose Kalman filter reduces the effect of noise (paper)',
              supported(kf_better == len(noisy)),
              f'lower leader RMS in {kf_better} of {len(noisy)} noisy cells'),
        Claim('GA-KF-RBFNN at or below a PID tuned on the same data, every cell (issue 12; '
              'the paper: the self-tuning controller beats a tuned PID)', met(wins == cells_n),
              f'{wins} of {cells_n} cells', glance='offline: GA-KF-RBFNN at or below a tuned '
              'PID (circle and daisy, noise off/on, four plants)'),
        Claim('at least half of every mismatch recovered (issue 12)',
              met(recovered == mismatched), f'{recovered} of {mismatched} mismatched cells'),
    ]
    return body, claims


def ablation(data):
    names = list(dict.fromkeys(r['variant'] for r in data['rows']))
    cells = {}
    for row in data['rows']:
        cells.setdefault((row['scenario'], row['noise'], row['plant']), {})[row['variant']] = row
    rows = [(f'{s}, noise {n}, {p}',) + tuple(
        f"{mm(c[v]['leader_rms_m_mean'])} / {mm(c[v]['follower_rms_m_mean'])}" for v in names)
        for (s, n, p), c in cells.items()]
    meta = data['meta']
    body = [f"{meta['replications']} replications per cell, {meta['duration_s']:g} s; leader / "
            'follower RMS (mm), t ≥ 10 s:', '']
    return body + table(('cell',) + tuple(n.replace('_', ' ') for n in names), rows), []


def delay(data):
    rows = data['rows']
    sizes = sorted({r['robots'] for r in rows})
    delays = sorted({r['delay_ms'] for r in rows})
    value = {(r['topology'], r['predict'], r['robots'], r['delay_ms']): r['max_rms_m']
             for r in rows}
    out = []
    for tau in delays:
        out.append((f'{tau:g} ms',) + tuple(
            ' / '.join(mm(value[(t, p, n, tau)]) for n in sizes)
            for t, p in (('broadcast', True), ('chain', True), ('broadcast', False),
                         ('chain', False))))
    body = [f"{data['meta']['duration_s']:g} s runs; worst follower's RMS formation error (mm), "
            f"N = {' / '.join(map(str, sizes))} robots:", '']
    body += table(('per-hop delay τ', 'broadcast', 'chain', 'broadcast, no prediction',
                   'chain, no prediction'), out)
    body += ['![delay study](results/delay_study.png)', '']
    late = [t for t in delays if t > 0]
    flat = all(max(value[('broadcast', True, n, t)] for n in sizes)
               <= 1.1 * min(value[('broadcast', True, n, t)] for n in sizes) for t in late)
    grows = all(value[('chain', True, sizes[-1], t)] > 1.5 * value[('chain', True, sizes[0], t)]
                for t in late)
    worst = max(late)

    def errors(topology):
        return ' / '.join(mm(value[(topology, True, n, worst)]) for n in sizes)
    figure = f"τ {worst:g} ms: broadcast {errors('broadcast')} mm, chain {errors('chain')} mm"
    return body, [Claim("the broadcast formation's error does not grow with N under delay, a "
                        "chain's does (paper)", supported(flat and grows), figure,
                        glance='delay: broadcast vs chain, N = 3 / 5 / 10')]


def consensus(data):
    rows = data['rows']
    cells = {}
    for row in rows:
        cells.setdefault((row['robots'], row['delay_ms'], row['noise']), {})[row['controller']] = \
            row['max_rms_m']
    out, pid_wins, tuner_wins, tuner_vs_pid_clean, clean = [], 0, 0, 0, 0
    for (robots, tau, noise), cell in sorted(cells.items()):
        best_name = min((k for k in cell if k.startswith('consensus')), key=cell.get)
        best = cell[best_name]
        pid_wins += cell['broadcast_pid'] < best
        tuner_wins += cell['broadcast_tuner'] < best
        if not noise:
            clean += 1
            tuner_vs_pid_clean += cell['broadcast_tuner'] <= cell['broadcast_pid']
        out.append((robots, f'{tau:g}', 'on' if noise else 'off', mm(cell['broadcast_pid']),
                    mm(cell['broadcast_tuner']),
                    f"{mm(best)} ({best_name.replace('consensus_', '').replace('_', ', ')})"))
    total = len(cells)
    meta = data['meta']
    body = [f"{meta['replications']} runs per cell, {meta['duration_s']:g} s, "
            f"{100 * meta['loss']:g} % of every link's messages lost. Worst follower's RMS "
            'formation error (mm), t ≥ 10 s; the best consensus is the best of line and ring '
            'graphs, the leader pinned to the first follower or to all:', '']
    body += table(('N', 'τ (ms)', 'noise', 'broadcast, fixed gains', 'broadcast, tuner',
                   'best consensus'), out)
    body += ['![consensus study](results/consensus.png)', '']
    claims = [
        Claim('broadcast leader-follower outperforms consensus control (paper), fixed gains',
              'supported' if pid_wins == total else 'partly supported' if pid_wins > total / 2
              else 'not supported', f'below the best consensus in {pid_wins} of {total} cells',
              glance='broadcast vs first-order consensus (delay, loss, noise)'),
        Claim('the same, the broadcast with the tuner', 'supported' if tuner_wins == total else
              'partly supported' if tuner_wins > total / 2 else 'not supported',
              f'below the best consensus in {tuner_wins} of {total} cells'),
        Claim('the tuner at or below the fixed-gain broadcast in every noise-free cell '
              '(issue 34)', met(tuner_vs_pid_clean == clean),
              f'{tuner_vs_pid_clean} of {clean} cells'),
    ]
    return body, claims


def _optimizer_table(data, with_daisy=True):
    rows = []
    for name, v in data['variants'].items():
        cells = [f"{v['best_fitness']['mean']:.5f} ± {v['best_fitness']['ci95']:.2g}",
                 f"{v['median_best_fitness']:.5f}"]
        if with_daisy:
            cells.append(f"{v['daisy']['mean']:.5f} ± {v['daisy']['ci95']:.2g}")
        cells += [f"{v['validation']['mean']:.5f} ± {v['validation']['ci95']:.2g}",
                  f"{v['final_diversity']['mean']:.3f}"]
        rows.append((name.replace('_', ' '),) + tuple(cells))
    header = ('variant', 'best training fitness (m)', 'median')
    header += ('daisy (held out)',) if with_daisy else ()
    header += ('validation (held out)', 'final diversity')
    body = [f"{len(data['seeds'])} seeds, {data['generations'] + 1} batches of "
            f"{data['population']} evaluations, training horizon {data['horizon_s']:g} s; "
            'mean ± 95 % CI over seeds (lower is better):', '']
    return body + table(header, rows)


def _median_gap(data):
    medians = {k: v['median_best_fitness'] for k, v in data['variants'].items()}
    best = min(medians, key=medians.get)
    return medians['ga_levy'] / medians[best] - 1.0, best


def optimizers(data):
    body = _optimizer_table(data)
    body += ['![optimisers](results/optimizers.png)', '']
    d = data['levy_minus_fixed']
    improves = d['mean'] < 0 and abs(d['mean']) > d['ci95']
    gap, best = _median_gap(data)
    return body, [
        Claim('Lévy-flight crossover and mutation probabilities (eq. 10) improve the GA (paper)',
              supported(improves), f"Lévy − fixed {d['mean']:+.2g} ± {d['ci95']:.2g} m "
              f"({d['n']} paired seeds)", glance="Lévy flight improves the paper's GA"),
        Claim("the paper's GA within 5 % of the best optimiser's median, paper fitness (issue 13)",
              met(gap <= 0.05), f'{100 * gap:+.1f} % ({best.replace("_", " ")} best)'),
    ]


def optimizers_default(data):
    body = _optimizer_table(data, with_daisy=False)
    body += ['![optimisers, default fitness](results/optimizers_default.png)', '']
    gap, best = _median_gap(data)
    return body, [Claim("the paper's GA within 5 % of the best optimiser's median, the fitness "
                        'optimize trains with (issue 13)', met(gap <= 0.05),
                        f'{100 * gap:+.1f} % ({best.replace("_", " ")} best)')]


# ----------------------------------------------------------------------------- ROS

def _metrics_rows(metrics):
    leader = metrics['leader']
    settle = leader['settling_time_s']
    rows = [('leader', 'never' if settle is None else f'{settle:.2f} s', mm(leader['rms_error_m']),
             mm(leader['max_error_m']))]
    for name, f in metrics['followers'].items():
        settle = f['settling_time_s']
        rows.append((name, 'never' if settle is None else f'{settle:.2f} s',
                     mm(f['rms_formation_error_m']), mm(f['max_formation_error_m'])))
    ticks = metrics.get('ticks', {})
    return [row + (f"{ticks[row[0]]['missed']}/{ticks[row[0]]['expected']}"
                   if row[0] in ticks else '—',) for row in rows]


def demo(data):
    metrics, bag = data['metrics'], data['bag_check']
    body = [f"{metrics['duration_s']:.1f} s of the circle, noise "
            f"{'on' if metrics['noise'] else 'off'}; "
            "the leader's error against its reference, a follower's against the leader's ground "
            'truth ⊕ its offset; RMS and max over t ≥ 10 s:', '']
    body += table(('robot', 'settling (error < 5 cm)', 'RMS (mm)', 'max (mm)', 'missed ticks'),
                  _metrics_rows(metrics))
    body += [f"The bag, read by mcap-ros2-support: {bag['messages']} messages, "
             f"{bag['decode_failures']} decode failures; counts "
             f"{'match' if bag['metadata_counts_match'] else 'differ from'} metadata.yaml; the "
             f"50 Hz topics within {bag['max_abs_rate_deviation_percent']:.3f} % of rate × span.",
             '', '| paths (the paper\'s Fig. 9) | formation error (Fig. 11-12) | gains |',
             '|---|---|---|', '| ![paths](results/demo_paths.png) | '
             '![formation error](results/demo_formation_error.png) | '
             '![gains](results/demo_gains.png) |', '']
    settle = [metrics['leader']['settling_time_s']] + [
        f['settling_time_s'] for f in metrics['followers'].values()]
    worst = max(math.inf if s is None else s for s in settle)
    return body, [
        Claim('every robot settles within 4 s (paper, §4), in ROS', supported(worst <= 4.0),
              f'{worst:.2f} s at worst', glance='demo: settling on the circle (paper: 4 s)'),
        Claim('a recorded bag decodes with an independent reader',
              met(bag['decode_failures'] == 0 and bag['metadata_counts_match']),
              f"{bag['messages']} messages, {bag['decode_failures']} failures"),
    ]


def tuner_on_off(data):
    rows = []
    for scenario, modes in data.items():
        if scenario in ('provenance', 'exit_code'):
            continue
        for mode, metrics in modes.items():
            followers = ' / '.join(mm(f['rms_formation_error_m'])
                                   for f in metrics['followers'].values())
            rows.append((scenario, mode, mm(metrics['leader']['rms_error_m']), followers))
    body = ['`--tuner on` adapts, `fixed` publishes the artifact\'s gains unchanged, `off` runs no '
            "tuner (the robots' default gains); RMS (mm) over t ≥ 10 s:", '']
    body += table(('scenario', 'tuner', 'leader RMS', 'followers RMS'), rows)
    claims = []
    if 'circle_mismatch' in data:
        m = data['circle_mismatch']
        on, fixed = m['on']['leader']['rms_error_m'], m['fixed']['leader']['rms_error_m']
        claims.append(Claim('adapting beats fixed gains on a mismatched robot (radius −20 %, '
                            '0.05 s lag), ROS', supported(on < fixed),
                            f'leader {mm(on)} vs {mm(fixed)} mm',
                            glance='ROS, mismatched robots: adapting vs fixed gains (leader RMS)'))
    return body, claims


def daisy_noise_ros(data):
    rows = []
    seeds = sorted({k.rsplit('_', 1)[1] for k in data['runs']}, key=int)
    for seed in seeds:
        on, off = data['runs'][f'tuner_on_seed_{seed}'], data['runs'][f'tuner_off_seed_{seed}']
        rows.append((seed, mm(on['leader_rms_m']),
                     mm(statistics.mean(on['follower_rms_m'].values())),
                     mm(off['leader_rms_m']), mm(statistics.mean(off['follower_rms_m'].values()))))
    on, off = data['means']['tuner_on'], data['means']['tuner_off']
    rows.append(('mean', mm(on['leader_rms_m']), mm(on['follower_rms_m']),
                 mm(off['leader_rms_m']), mm(off['follower_rms_m'])))
    body = table(('seed', 'tuner on: leader (mm)', 'followers (mm)', 'tuner off: leader (mm)',
                  'followers (mm)'), rows)
    ok = (on['leader_rms_m'] <= off['leader_rms_m']
          and on['follower_rms_m'] <= off['follower_rms_m'])
    return body, [Claim("the paper's noisy daisy in ROS: the tuner at or below the robots' "
                        'default gains, leader and followers (issue 12)', met(ok),
                        f"{mm(on['leader_rms_m'])} / {mm(on['follower_rms_m'])} vs "
                        f"{mm(off['leader_rms_m'])} / {mm(off['follower_rms_m'])} mm",
                        glance="ROS, the paper's noisy daisy: tuner on vs off (leader / "
                               'followers RMS)')]


def circle_wear_ros(data):
    windows = data['windows']
    names = list(windows['tuner_on']['leader'])
    rows = [(mode.replace('tuner_', ''),) + tuple(mm(windows[mode]['leader'][w]) for w in names)
            for mode in windows]
    body = ['Leader RMS (mm) over trajectory-time windows; every wheel radius −20 % at 20 s:', '']
    body += table(('tuner',) + tuple(f'{w} s' for w in names), rows)
    ratio = data['leader_32_40_ratio']
    return body, [Claim('after wheel wear the adapting leader at most 30 % of the fixed one, '
                        '32-40 s (issue 12)', met(ratio <= 0.30),
                        against(100 * ratio, 30, '{:.1f}', ' %'),
                        glance='ROS, wheel wear mid-run: adapting / fixed leader RMS')]


def base_comparison(data):
    rows, ratios, missed = [], [], []
    for r in data['rows']:
        ratio = r['external_over_sim']
        ratios += [ratio['leader_rms_m'], ratio['follower_rms_m']]
        missed += [r['sim']['max_missed_fraction'], r['external']['max_missed_fraction']]
        rows.append((r['noise'], r['seed'],
                     f"{mm(r['sim']['leader_rms_m'])} / {mm(r['sim']['follower_rms_m'])}",
                     f"{mm(r['external']['leader_rms_m'])} / {mm(r['external']['follower_rms_m'])}",
                     f"{ratio['leader_rms_m']:.2f} / {ratio['follower_rms_m']:.2f}"))
    body = [f"The circle, {data['duration_s']:g} s, tuner on; leader / follower RMS (mm):", '']
    body += table(('noise', 'seed', 'built-in plant', 'external base', 'ratio'), rows)
    ok = max(ratios) <= 1.5 and max(missed) <= 0.02
    within = sum(r <= 1.5 for r in ratios)
    return body, [Claim('an external base within 1.5× of the built-in plant, missed ticks ≤ 2 % '
                        '(issue 16)', met(ok), f'{within} of {len(ratios)} ratios within 1.5×, '
                        f"the largest {against(max(ratios), 1.5, unit='×')}; missed ticks ≤ "
                        f'{100 * max(missed):.2f} %',
                        glance='external base (cmd_vel/odom) vs built-in plant')]


# ----------------------------------------------------------------------------- reliability

def leader_kill(data):
    rows = [(name, f"{f['below_0.03_m_s_after_kill_s']:.2f} s",
             f"{f['below_0.01_m_s_after_kill_s']:.2f} s", f"{f['speed_before_kill_m_s']:.2f}")
            for name, f in data['followers'].items()]
    body = table(('follower', 'below 0.03 m/s after', 'below 0.01 m/s after',
                  'speed before (m/s)'), rows)
    worst = max(f['below_0.03_m_s_after_kill_s'] for f in data['followers'].values())
    return body, [Claim('followers below 0.03 m/s within 0.5 s of the leader robot\'s death '
                        '(issue 14)', met(worst <= 0.5), against(worst, 0.5, '{:.3f}', ' s'),
                        glance='leader killed: followers stop within')]


def recorder_kill(data):
    missed = sum(data['missed_ticks'].values())
    body = [f"Killed after {data['kill_after_s']:g} s: the recovered bag holds "
            f"{data['messages_saved']} messages over {data['recorded_span_s']:.2f} s; "
            f"{missed} robot ticks missed while the formation ran on.", '']
    loss = data['loss_window_s']
    return body, [Claim('a killed recorder loses at most 1 s of data', met(loss <= 1.0),
                        against(loss, 1.0, unit=' s') + ' lost')]


def start_stall(data):
    rows = []
    for transport in ('udp', 'shm'):
        if transport not in data:
            continue
        for robot, gaps in data[transport]['robots'].items():
            largest = max((g['gap_s'] for g in gaps), default=0.0)
            rows.append((transport, robot, f'{largest:.3f} s'))
    body = ["Largest gap in each robot's ground-truth stamps while a recorder process starts "
            'every 4 s and is SIGKILLed 3 s later:', '']
    body += table(('transport', 'robot', 'largest gap'), rows)
    udp = max(g['gap_s'] for gaps in data['udp']['robots'].values() for g in gaps)
    return body, [Claim('no robot loop stalls (gap ≤ 0.1 s) when processes start and die, UDP',
                        met(udp <= 0.1), 'largest gap ' + against(udp, 0.1, '{:.3f}', ' s'))]


def lossy_network(data):
    rows = []
    for run in data['runs']:
        rows.append((run['seed'], ' / '.join(mm(v) for v in run['nominal'].values()),
                     ' / '.join(mm(v) for v in run['lossy'].values())))
    s = data['settings']
    mean = data['mean_follower_rms_m']
    body = [f"{100 * s['loss']:g} % loss and {1e3 * s['delay']:g} ms delay on the broadcast "
            f"(the fault relay), {s['duration']:g} s; followers' RMS formation error (mm):", '']
    body += table(('seed', 'nominal', 'lossy'), rows)
    body += [f"Mean follower RMS: nominal {mm(mean['nominal'])} mm, lossy {mm(mean['lossy'])} mm.",
             '']
    ratio = data['ratio_lossy_over_nominal']
    return body, [Claim('20 % loss + 100 ms delay at most doubles the followers\' error '
                        '(issue 14)', met(ratio <= 2.0), against(ratio, 2.0, '{:.1f}', '×'),
                        glance='lossy, late broadcast: follower error, lossy / nominal')]


def _checks(checks):
    rows = []
    for name, check in checks.items():
        judged = check.get('judged', True)
        rows.append((name, 'passed' if check['passed'] else '**failed**' if judged
                     else 'not judged'))
    return table(('invariant', 'result'), rows)


def _chaos(data, text, glance=None):
    checks = data['checks']
    body = _checks(checks)
    rejoin = [f['rejoined_after_s'] for f in checks.get('rejoin', {}).get('faults', [])
              if f.get('rejoined_after_s') is not None]
    recovered = [f['recovered_after_s'] for f in checks.get('recovery', {}).get('faults', [])
                 if f.get('recovered_after_s') is not None]
    gap = max(checks['ticking']['largest_gap_s'].values())
    parts = [f'{len(data["faults"])} kills']
    if rejoin:
        parts.append(f'nodes publishing again after {span(rejoin, "{:.2f}")} s')
    if recovered:
        parts.append(f'formation back within 5 cm after ≤ {max(recovered):.2f} s')
    parts.append(f'largest loop gap {gap:.3f} s')
    body += ['; '.join(parts).capitalize() + '.', '']
    ok = all(c['passed'] for c in checks.values())
    failed = [n for n, c in checks.items() if not c['passed']]
    return body, [Claim(text, met(ok), 'every invariant held' if ok else
                        'failed: ' + ', '.join(failed), glance=glance)]


def chaos(data):
    return _chaos(data, 'chaos run: every invariant holds through kills, restarts and a leader '
                        'handover under loss and delay (issue 14)',
                  glance='chaos run: kills, restarts, handover under 20 % loss + 100 ms')


def chaos_containers(data):
    return _chaos(data, 'the same with the logic container killed, two containers (issue 15)')


def fuzz(data):
    body = []
    claims = []
    for key, label in (('fuzz', 'bad and forged messages'),
                       ('kill_leader', 'the same, the leader killed while forgeries name it')):
        if key not in data:
            continue
        checks = data[key]['checks']
        body += [f'**{label}**', ''] + _checks(checks)
        ok = all(c['passed'] for c in checks.values())
        figure = 'every check held' if ok else 'failed: ' + ', '.join(
            n for n, c in checks.items() if not c['passed'])
        if 'deviation' in checks:
            worst = max(checks['deviation']['during_fuzz_max_m'].values())
            figure += f'; worst distance to slot during the fuzz {mm(worst)} mm'
        if 'hold' in checks:
            hold = max(checks['hold']['after_last_broadcast_s'].values())
            figure += f"; followers held {hold:.3f} s after the leader's last broadcast"
        if 'report' in checks:
            figure += f"; {checks['report']['skipped_messages']} messages skipped"
        claims.append(Claim(f'{label}: no robot moved by them (issue 14)', met(ok), figure,
                            glance='fuzz: 180 bad/forged messages per second' if key == 'fuzz'
                            else None))
    return body, claims


def netns(data):
    rows = [(name, f"{v['p50_ms']:.2f}", f"{v['p99_ms']:.2f}", v['count'])
            for name, v in data.items() if isinstance(v, dict) and 'p50_ms' in v]
    body = ['Leader broadcast → follower reference, UDP over a veth between two network '
            'namespaces:', '']
    return body + table(('follower', 'p50 (ms)', 'p99 (ms)', 'samples'), rows), []


# ----------------------------------------------------------------------------- benchmarks

def cpu_speed(data):
    body = [f"{len(data['loop_ms'])} repeats of {data['loop']}: median "
            f"{data['median_ms']:.0f} ms, {data['min_ms']:.0f}–{data['max_ms']:.0f} ms "
            f"({data['max_over_min']:.2f}× max / min).", '']
    return body, []


def bench_ga(data):
    t = data['targets']
    budget = data['paper_budget']
    rows = [('paper budget, one circle run', f"{budget['generations']} × {budget['population']}, "
             f"{budget['steps_per_evaluation']} steps", f"{data['paper_budget_wall_s']:.1f} s",
             f"< {t['paper_budget_wall_s']:g} s"),
            ('paper budget, the 5-member training set', f"{data['scenario_set']['evaluations']} "
             'evaluations', f"{data['scenario_set_paper_budget_wall_s']:.1f} s",
             f"< {t['scenario_set_paper_budget_wall_s']:g} s"),
            ('compiled population kernel vs per-individual loop', '',
             f"{data['vectorized_vs_loop_speedup']:.0f}×",
             f"≥ {t['vectorized_vs_loop_speedup']:g}×"),
            ('numpy batched vs per-individual loop', '',
             f"{data['numpy_batched_vs_loop_speedup']:.0f}×", '—')]
    body = table(('measurement', 'size', 'now', 'target'), rows)
    ok = (data['paper_budget_wall_s'] < t['paper_budget_wall_s']
          and data['scenario_set_paper_budget_wall_s'] < t['scenario_set_paper_budget_wall_s'])
    return body, [
        Claim('the GA at the paper budget within 20 s (one run) and 60 s (training set)',
              met(ok), ' / '.join(against(data[k], t[k], '{:.1f}', ' s') for k in
                                  ('paper_budget_wall_s', 'scenario_set_paper_budget_wall_s')),
              glance='GA at the paper budget (150 × 40): one run / the training set'),
        Claim('compiled fitness kernel ≥ 30× the per-individual loop',
              met(data['vectorized_vs_loop_speedup'] >= t['vectorized_vs_loop_speedup']),
              f"{data['vectorized_vs_loop_speedup']:.0f}×"),
    ]


def bench_ga_reference(data):
    rows = [(name.replace('_', ' '), f"{data['median_best_fitness'][name]:.5f}",
             f"{max(m['wall_s']):.1f} s") for name, m in data['methods'].items()]
    body = [f"Seeds {', '.join(map(str, data['seeds']))}, {data['generations']} × "
            f"{data['population']}, the {data['fitness']} fitness:", '']
    body += table(('method', 'median best fitness (m)', 'longest wall time'), rows)
    t = data['targets']
    return body, [Claim("the paper's GA within 5 % of the best method's median, every method "
                        'under 30 s (issue 13)', met(t['ga_median_within_5_percent_of_best']
                                                     and t['every_wall_under_30_s']),
                        f"{100 * (t['ga_median_over_best_median'] - 1):+.1f} %, longest "
                        f"{max(t['max_wall_s'].values()):.1f} s")]


def bench_offline_sim(data):
    rows = [(key.replace('_x_realtime', '').replace('_', ' '), f'{value:.0f}×')
            for key, value in data.items() if key.endswith('_x_realtime')]
    return [f"Simulated seconds per wall second, {data['simulated_s']:g} s at dt "
            f"{data['dt_s']:g} s:", ''] + table(('run', 'x real time'), rows), []


def bench_robot_tick(data):
    rows = [('robot node tick (control, plant, sensor, filter, three messages)',
             f"{data['robot_tick_us']:.0f} µs")]
    for size, value in data.get('core_step_us', {}).items():
        rows.append((f'RobotCore step, batch of {size}', f'{value:.0f} µs'))
    for key, label in (('step_together_13_us', '13 robots stepped as one batch'),
                       ('one_by_one_13_us', '13 robots one by one'),
                       ('rclpy_throttled_warning_us', "a warning rclpy's throttle suppresses"),
                       ('warning_throttle_us', 'the same through WarningThrottle')):
        if key in data:
            rows.append((label, f'{data[key]:.2f} µs' if data[key] < 10 else f'{data[key]:.0f} µs'))
    return table(('operation', 'time'), rows), []


def bench_messages(data):
    rows = [(key.replace('_us', '').replace('_', ' '), f'{value:.1f} µs')
            for key, value in data.items() if key.endswith('_us')]
    return table(('operation (one broadcast Odometry)', 'time'), rows), []


def bench_replay_memory(data):
    rows = [(size, data[size]['messages'], f"{data[size]['bag_mib']:.1f} MiB",
             f"{data[size]['replayer_peak_rss_mib']:.1f} MiB", data[size]['replayer_exit'])
            for size in ('small', 'large')]
    body = table(('bag', 'messages', 'size', 'replayer peak memory', 'exit'), rows)
    body += [f"Holding every message of the large bag in a list: "
             f"{data['load_all_large_peak_rss_mib']:.1f} MiB.", '']
    growth = data['growth_small_to_large_mib']
    return body, [Claim("the replayer's memory does not grow with the bag (streams it)",
                        met(growth < 10), f'{growth:.1f} MiB more for '
                        f"{data['large']['messages'] // data['small']['messages']}× the messages")]


def bench_latency(data):
    rows = [(label, f"{data[key]['p50_ms']:.2f}", f"{data[key]['p99_ms']:.2f}")
            for key, label in (('floor_round_trip', 'floor: raw echo round trip'),
                               ('broadcast_hop_round_trip', 'round trip through the follower'),
                               ('robot_period_jitter', "robot's 50 Hz period jitter"))]
    body = [f"{data['seconds']:g} s over {data['transport']}:", '']
    body += table(('path', 'p50 (ms)', 'p99 (ms)'), rows)
    target = data['target_hop_vs_floor']
    worst = max(data['hop_vs_floor_p50'], data['hop_vs_floor_p99'])
    p50, p99 = (against(data[f'hop_vs_floor_{q}'], target, unit='×') for q in ('p50', 'p99'))
    return body, [Claim(f'the broadcast hop within {target:g}× the rclpy floor, p50 and p99',
                        met(worst <= target), f'p50 {p50}, p99 {p99}')]


def bench_formation_hop(data):
    rows, p50, p99 = [], [], []
    for index, repeat in enumerate(data['repeats'], 1):
        runs = repeat['runs']
        base = runs['processes']
        for layout, run in runs.items():
            if layout == 'processes':
                continue
            rows.append((index, layout.replace('_', ' '),
                         f"{base['p50_ms']:.2f} / {base['p99_ms']:.2f}",
                         f"{run['p50_ms']:.2f} / {run['p99_ms']:.2f}",
                         f"{run['p50_ms'] / base['p50_ms']:.2f}× / "
                         f"{run['p99_ms'] / base['p99_ms']:.2f}×"))
            if layout == 'containers_1':
                p50.append(run['p50_ms'] / base['p50_ms'])
                p99.append(run['p99_ms'] / base['p99_ms'])
    body = ["Leader broadcast → follower reference by their stamps, in a formation run "
            f"({data['duration_s']:g} s, noise {data['noise']}); p50 / p99 in ms:", '']
    body += table(('repeat', 'layout', 'a process per node', 'containers', 'ratio'), rows)
    ok = bool(p50) and max(p50) <= 1.0 and max(p99) <= 1.0
    return body, [Claim('inside one container the hop no slower than across processes, p50 and '
                        'p99, every repeat (issue 15)', met(ok),
                        f'{span(p50, "{:.2f}")}× / {span(p99, "{:.2f}")}×')]


def _scale_rows(data):
    rows = []
    for r in data['summary']:
        followers = r['mean_follower_rms_m']
        rows.append((r['robots'], r['layout'], r['runs'],
                     span([r['missed_tick_percent']['min'], r['missed_tick_percent']['max']],
                          '{:.2f}') + ' %',
                     '—' if followers is None else
                     span([followers['min'] * 1e3, followers['max'] * 1e3], '{:.3f}'),
                     f"{r['cpu_total']['median']:.2f}"))
    return table(('robots', 'layout', 'runs', 'missed ticks', 'followers RMS (mm)', 'cores'), rows)


def _scale_row(data, robots, layout='containers'):
    for r in data['summary']:
        if r['robots'] == robots and r['layout'] == layout:
            return r
    return None


def bench_scale(data):
    body = [f"Followers in single file behind the leader on the circle, tuner on, recorder off, "
            f"{data['seconds']:g} s per run, `--containers {data.get('containers', 2)}` or a "
            'process per node:', ''] + _scale_rows(data)
    claims = []
    small, big, huge = (_scale_row(data, n) for n in (3, 25, 50))
    if small and big and small['mean_follower_rms_m'] and big['mean_follower_rms_m']:
        ratio = big['mean_follower_rms_m']['max'] / small['mean_follower_rms_m']['median']
        missed = big['missed_tick_percent']['max']
        claims.append(Claim('25 robots in two containers: ≤ 5 % missed ticks, followers within 2× '
                            'the 3-robot RMS (issue 15)', met(missed <= 5 and ratio <= 2),
                            f"{against(missed, 5.0, unit=' %')} missed, followers "
                            f"{against(ratio, 2.0, unit='×')}",
                            glance='25 robots at 50 Hz on two cores: missed ticks'))
    if huge:
        missed = huge['missed_tick_percent']['max']
        claims.append(Claim('50 robots: ≤ 5 % missed ticks (issue 15, stretch)', met(missed <= 5),
                            against(missed, 5.0, '{:.1f}', ' %') + ' missed'))
    return body, claims


def bench_scale_25(data):
    body = ['25 robots, two containers, the same run repeated one after the other:', '']
    body += _scale_rows(data)
    runs = [(r['missed_tick_percent'], r.get('machine_loop_ms', {})) for r in data['rows']]
    body += table(('repeat', 'missed ticks', "machine's loop before / after (ms)"),
                  [(i, f'{m:.2f} %', f"{loop.get('before', 0):.0f} / {loop.get('after', 0):.0f}")
                   for i, (m, loop) in enumerate(runs, 1)])
    row = _scale_row(data, 25)
    within = sum(r['missed_tick_percent'] <= 5 for r in data['rows'])
    return body, [Claim('25 robots in two containers: ≤ 5 % missed ticks in every repeat '
                        '(issue 15)', met(within == len(data['rows'])),
                        f"{within} of {len(data['rows'])} repeats; median "
                        f"{row['missed_tick_percent']['median']:.2f} %")]


def bench_callback_cpu(data):
    body = [f"{data['robots']} robots, {data['containers']} containers, {data['seconds']:g} s; "
            f"{data['missed_tick_percent']:.2f} % ticks missed. The costliest callbacks per "
            'process:', '']
    for index, process in enumerate(data['processes']):
        rows = [(c['callback'], c['calls'], f"{c['us_per_call']:.0f}", f"{c['cpu_s']:.2f}")
                for c in process['callbacks'][:6]]
        body += [f"Process {index}: main thread {process['main_thread_cpu_s']:.1f} s CPU, "
                 f"callbacks {process['callbacks_cpu_s']:.1f} s.", '']
        body += table(('callback', 'calls', 'µs a call', 'CPU s'), rows)
    return body, []


def _s(name, group, title, question, method, render, missing=()):
    return Section(name, group, title, question, method, render, tuple(missing))


SECTIONS = (
    _s('offline_circle', 'offline', 'One robot on the circle',
       'How fast does one robot reach the paper\'s circle from 0.71 m off, and how well does it '
       'track it?', 'The robot node\'s cores without ROS (`RobotCore`), start (1.25, −0.5, 0), '
       'fixed gains; with noise: sensor σ 1 cm / 0.01 rad, wheel speeds σ 0.2 rad/s.',
       offline_circle, [Claim('the robot settles on the circle within 4 s (paper, §4), offline',
                              '', '')]),
    _s('controllers', 'offline', 'Controller study',
       'Does the GA-KF-RBFNN beat a well-tuned fixed PID, with and without noise, on the nominal '
       'robot and on mismatched ones? Does the pose Kalman filter help?',
       'The offline three-robot triangle (leader on the circle or the held-out daisy, followers '
       "on the leader's broadcast ⊕ offset), built from the nodes' cores. Fixed PID, RBF-PID "
       '(gradient weights), KF-RBFNN (random networks) and GA-KF-RBFNN (the shipped artifact); '
       'plants nominal, wheel radius −20 %, motor lag 0.1 s, slip 15 % (held out from the GA). '
       'A cell is at or below the PID when the leader is and the followers are (within 5 % '
       "without noise); half of a mismatch is recovered when the leader is at or below the mean "
       "of the PID's mismatched and nominal errors.", controllers,
       [Claim('GA-KF-RBFNN at or below a PID tuned on the same data, every cell (issue 12; '
              'the paper: the self-tuning controller beats a tuned PID)', '', '',
              glance='offline: GA-KF-RBFNN at or below a tuned PID')]),
    _s('ablation', 'offline', 'Ablation of the adaptation law',
       'What does each part of the shipped adaptation law contribute?',
       "The controller study's cells with the shipped artifact, each variant taking one part out "
       '(the feedforward lead, the bandwidth floor, the instrumental plant gain, the noise '
       'schedule, the feedforward correction, the leakage, ...); `fixed` is no adaptation.',
       ablation),
    _s('delay', 'offline', 'Delay study',
       'Does the broadcast formation keep its error as the team grows under network delay, '
       'where a directed chain does not?',
       'Offline single file of N robots on the circle, noise off, fixed gains; every robot '
       "hears its target's broadcast τ late per hop. Broadcast: every follower targets the "
       'leader; chain: follower k targets robot k − 1. "No prediction" leaves out moving the '
       'delayed broadcast forward along its stamped velocity.', delay),
    _s('consensus', 'offline', 'Consensus study',
       "Does broadcast leader-follower outperform first-order consensus (the paper's last "
       'claim), with fixed gains and with the tuner?',
       'Offline single file of N robots on the circle (`gakf_tuner/network_sim.py`), every link '
       'τ late and losing a share of its messages, noise off and on. Every '
       'fixed-gain controller got its gains from the same grid search on one condition (N 5, '
       'τ 60 ms, noise on, its own seed); the tuner runs the shipped artifact.', consensus),
    _s('optimizers', 'offline', 'Optimiser study, paper fitness',
       "Do the Lévy-flight probabilities improve the paper's GA, and how does the GA compare "
       'with CMA-ES and differential evolution at the same budget?',
       "The paper's GA (single-point operators, Lévy-flight p_c and p_m), the same with fixed "
       'probabilities, the GA with Lévy-step operators, CMA-ES (`cmaes`) and DE (SciPy), at the '
       "paper's budget on the paper's fitness (its law on the noise-free mismatched circle, "
       'eq. 11 over the run; deterministic). Lévy − fixed is paired by seed.', optimizers),
    _s('optimizers_default', 'offline', 'Optimiser study, training fitness',
       'The same comparison on the fitness `optimize` trains the shipped artifact with.',
       'The scheduled law on the noisy five-member scenario set, 30 s, fresh noise every batch; '
       'every best chromosome re-scored on one common draw.', optimizers_default,
       [Claim("the paper's GA within 5 % of the best optimiser's median, the fitness optimize "
              'trains with (issue 13)', '', '')]),
    _s('demo', 'ros', 'The demo',
       'What does `scripts/demo.sh` show: three robots on the paper circle, every node its own '
       'process, the tuner adapting and the recorder on?',
       'The demo\'s run (`scripts/run_formation.sh --scenario circle --noise off`), its metrics '
       'from the monitor and its bag checked by an independent MCAP reader.', demo,
       [Claim('every robot settles within 4 s (paper, §4), in ROS', '', '',
              glance='demo: settling on the circle (paper: 4 s)')]),
    _s('tuner_on_off', 'ros', 'Adaptation in the ROS formation',
       'In the ROS formation, what does the tuner add over its own fixed gains and over no tuner, '
       'on the nominal robots and on mismatched ones?',
       'Formation runs of the circle and of `circle_mismatch` (wheel radius −20 %, 0.05 s lag), '
       'noise off, `--tuner on|fixed|off`.', tuner_on_off),
    _s('daisy_noise_ros', 'ros', 'The noisy daisy in ROS',
       "Does the tuner beat the robots' default gains on the paper's noisy daisy in the ROS "
       'system?', '`scripts/run_formation.sh --scenario daisy --noise on --seed N --tuner on|off` '
       'for each seed; RMS over t ≥ 10 s, the followers averaged per run.', daisy_noise_ros),
    _s('circle_wear_ros', 'ros', 'Wheel wear in ROS',
       'Does the adapting robot recover from wear that happens mid-run?',
       '`circle_wear` (every wheel radius −20 % at trajectory time 20 s), noise off, '
       '`--tuner on` against `--tuner fixed`; RMS per trajectory-time window from the bags.',
       circle_wear_ros),
    _s('base_comparison', 'ros', 'External bases',
       'Does the formation work as well behind the `cmd_vel` / `odom` interface of '
       "ros2_controllers' omni controller as with the built-in plant?",
       "Every robot as `base_sim` behind body-frame `cmd_vel` and `odom` plus its robot node with "
       '`base: external`, against the built-in plant, the same seeds, noise off and on.',
       base_comparison),
    _s('leader_kill', 'reliability', 'Leader killed',
       "How fast do the followers stop when the leader's robot process dies?",
       'SIGKILL to the leader robot mid-circle, handover off; the time from the kill until each '
       "follower's ground-truth speed stays below 0.03 m/s (5 % of the circle's speed).",
       leader_kill),
    _s('recorder_kill', 'reliability', 'Recorder killed',
       'How much data does a killed recorder lose, and does the formation notice?',
       'SIGKILL to the recorder, then `bag_recover`; the loss is the time between the kill and '
       "the recovered bag's last message.", recorder_kill),
    _s('start_stall', 'reliability', 'Processes starting and dying',
       "Do other processes starting and being killed stall the robots' control loops?",
       'A formation without recorder or tuner; an extra recorder process starts every 4 s and is '
       'SIGKILLed 3 s later, on the default UDP transport and on Fast DDS shared memory.',
       start_stall),
    _s('lossy_network', 'reliability', 'Lossy and late broadcast',
       "How much worse are the followers when the broadcast loses 20 % and arrives 100 ms late?",
       'Each seed run twice, nominal and through the seeded fault relay on the broadcast; steady '
       "RMS formation error from the ground truth.", lossy_network),
    _s('chaos', 'reliability', 'Chaos run',
       'Do the invariants hold while nodes are killed and restarted and the leader is killed, '
       'under loss and delay?',
       '`scripts/chaos.sh`: seeded kills of followers, the tuner and the trajectory (restarted '
       'from spares) and of the leader robot (handover), the run judged from its bag.', chaos,
       [Claim('chaos run: every invariant holds (issue 14)', '', '',
              glance='chaos run: kills, restarts, handover under loss and delay')]),
    _s('chaos_containers', 'reliability', 'Chaos run in containers',
       'The same with every node packed into two containers, the logic container killed.',
       '`scripts/chaos.sh --containers 2 --kill-leader off`: the container with the trajectory, '
       'followers, tuner and relay killed twice and restarted.', chaos_containers),
    _s('fuzz', 'reliability', 'Fuzzing',
       'Can bad and forged messages on every input topic move the formation?',
       '`scripts/fuzz.sh`: a stream of NaN, 1e300, impossible poses, future stamps and broken '
       'gains on every input topic of a running formation, judged from its bag; then the same '
       'with the leader robot killed while the forgeries keep naming it.', fuzz,
       [Claim('fuzz: no robot moved by bad or forged messages (issue 14)', '', '',
              glance='fuzz: bad and forged messages')]),
    _s('netns', 'reliability', 'Two network namespaces',
       'Does the formation run across a real network link, and what does the hop cost there?',
       '`sudo scripts/netns_formation.sh`: the leader and its trajectory in one network namespace, '
       'the rest in another, Fast DDS over UDPv4 through a veth (the multi-machine recipe).',
       netns),
    _s('cpu_speed', 'bench', "The machine's speed",
       'How steady is this machine\'s own speed?',
       'One fixed pure-Python loop (two million multiply-adds), its thread CPU time, again and '
       'again; nothing else of the project runs.', cpu_speed),
    _s('bench_ga', 'bench', 'GA speed',
       'How long does the GA take at the paper\'s budget, and what does the compiled fitness '
       'kernel buy?', 'A full GA run of 150 generations × 40 on the circle, and on the five-member '
       'training set; the same chromosomes scored by the compiled kernel and by the node cores '
       'one individual at a time.', bench_ga),
    _s('bench_ga_reference', 'bench', 'GA against CMA-ES and DE, timed',
       "Is the paper's GA any good, and is every method fast enough?",
       'Each method alone on the machine, the same budget and fitness.',
       bench_ga_reference),
    _s('bench_offline_sim', 'bench', 'Offline simulator speed',
       'How much faster than real time does the offline simulator run?',
       'One robot, the three-robot formation with fixed gains and with the adapter, and ten '
       'replications at once.', bench_offline_sim),
    _s('bench_robot_tick', 'bench', "A robot's tick",
       "What does one simulated robot's tick cost, and a suppressed warning?",
       "`RobotNode._on_tick` in process with nobody subscribed; the core's step alone and in "
       "batches; a throttled warning through rclpy and through the project's throttle.",
       bench_robot_tick),
    _s('bench_messages', 'bench', 'Message costs',
       "What do rclpy's message conversions cost against the project's CDR codec?",
       'Median of five batches: writing and reading a broadcast Odometry both ways, publishing '
       'it as an object and as bytes to a subscriber in another process.', bench_messages),
    _s('bench_replay_memory', 'bench', 'Replayer memory',
       "Does the replayer's memory grow with the bag?",
       'Peak resident memory playing a 1 000- and a 200 000-message bag to their end, against '
       'holding the large one in a list.', bench_replay_memory),
    _s('bench_latency', 'bench', 'Broadcast hop latency',
       'How much does the follower add to the transport\'s own latency?',
       'A broadcast through a real follower process against a raw echo process, each peer its '
       'own process, on the run script\'s transport.', bench_latency),
    _s('bench_formation_hop', 'bench', 'The hop in a formation',
       'Is the broadcast hop inside a container at least as fast as across processes?',
       '`scripts/run_formation.sh --noise on --record on` once per layout per repeat: a process '
       'per node, `--containers 1`, `--containers 2`; the hop read from the bag by its stamps.',
       bench_formation_hop),
    _s('bench_scale', 'bench', 'Scale',
       'How many robots run at 50 Hz on two cores?',
       "`scripts/run_formation.sh` with N robots, EventsExecutor, a process per node or two "
       "containers; missed ticks from the monitor, CPU from /proc.", bench_scale,
       [Claim('25 robots in two containers: ≤ 5 % missed ticks (issue 15)', '', '',
              glance='25 robots at 50 Hz on two cores: missed ticks')]),
    _s('bench_scale_25', 'bench', 'Scale, 25 robots repeated',
       'Does the 25-robot target hold run after run on this shared machine?',
       'The 25-robot, two-container run of the scale benchmark, repeated, with the machine\'s '
       'loop time before and after each run.', bench_scale_25),
    _s('bench_callback_cpu', 'bench', 'Where the CPU goes',
       "Which callbacks take a container's CPU time?",
       "The scale benchmark's scenario with every callback's calls and thread CPU time summed "
       'per process.', bench_callback_cpu),
)
