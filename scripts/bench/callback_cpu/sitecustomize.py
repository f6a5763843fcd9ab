"""Each callback's thread CPU time, per process (loaded by ``scripts/bench/callback_cpu.py``).

With ``OMNI_CALLBACK_CPU=PREFIX`` set, every timer and subscription a node creates is wrapped:
its calls and the thread CPU time they took (``time.thread_time_ns``, so a callback waiting
for the processor is not charged) are added up per ``NodeClass timer|sub:<topic> callback``,
and written to ``PREFIX.<pid>.json`` when the process ends (the runner ends it with
``os._exit``, so that is wrapped too). A diagnostic, not part of the nodes.
"""

import collections
import json
import os
import time

if os.environ.get('OMNI_CALLBACK_CPU'):
    import rclpy.node

    _STATS = collections.defaultdict(lambda: [0, 0])

    def _timed(key, callback):
        stats = _STATS[key]

        def timed(*args):
            start = time.thread_time_ns()
            try:
                return callback(*args)
            finally:
                stats[0] += time.thread_time_ns() - start
                stats[1] += 1
        return timed

    def _key(node, kind, callback):
        return f'{type(node).__name__} {kind} {getattr(callback, "__qualname__", "?")}'

    _create_subscription = rclpy.node.Node.create_subscription
    _create_timer = rclpy.node.Node.create_timer

    def create_subscription(self, msg_type, topic, callback, *args, **kwargs):
        key = _key(self, f'sub:{topic.split("/")[-1]}', callback)
        return _create_subscription(self, msg_type, topic, _timed(key, callback), *args,
                                    **kwargs)

    def create_timer(self, period, callback, *args, **kwargs):
        return _create_timer(self, period, _timed(_key(self, 'timer', callback), callback),
                             *args, **kwargs)

    rclpy.node.Node.create_subscription = create_subscription
    rclpy.node.Node.create_timer = create_timer

    def _write():
        if not _STATS:
            return
        with open(f'{os.environ["OMNI_CALLBACK_CPU"]}.{os.getpid()}.json', 'w',
                  encoding='utf-8') as stream:
            json.dump({'main_thread_cpu_s': time.thread_time(),
                       'process_cpu_s': time.process_time(),
                       'callbacks': {k: {'cpu_s': ns * 1e-9, 'calls': n}
                                     for k, (ns, n) in _STATS.items()}}, stream, indent=1)

    _exit = os._exit

    def _exit_writing(code):
        try:
            _write()
        finally:
            _exit(code)

    os._exit = _exit_writing
