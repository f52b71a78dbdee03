"""``identify_cost`` (``bench/run_bench.py --only identify_cost``): what the online soil
identification (docs/identification.md §7, §10) costs, per input set.

Target row ``identify_cost``: **the live node**.  The estimator runs as ``python -m
tire_traction.estimator`` (its own process, logging on, reliable input QoS depth 5000) and is
fed the bundled run's 81 494 messages (raw recorded bytes, ~6 per input set, 13 582 input
sets, 9 passes) over DDS by a publisher in this process at ``RATE`` msg/s.  Two nodes, one
with ``identify.enabled`` true and one with false, subscribe to the same publisher and run at
the same time (who starts first alternates), so the shared machine's load falls on both
alike; per node its process CPU time (all threads: executor, MCAP writer, DDS) from the first
message to the last one logged, per input set (and its executor thread's alone).  The ratio
is the median over the repeats of (on / off - 1).  Target: <= 0.05 ("its cost must not
show in the node's rate").  The nodes run in a domain of their own (150-230).

Info row ``identify_cost[core]``: the ROS-free :class:`~tire_traction.estimator.core.
EstimatorCore` in a hot loop over the same messages (outputs packed to CDR, not published
or logged), ``identify.enabled`` true against false: the identifier against the core's own
work, a far stricter baseline than the node (no executor, no DDS, no logging).
"""
from __future__ import annotations

import os
import random
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / 'bags' / 'plowing_u650'
TOPICS = ('/wheel_speed', '/ground_speed', '/drawbar_force')
RATE = 3000.0               # msg/s into the two live nodes (both keep up, none lost)


def _messages():
    from tire_traction.bagio import open_bag
    with open_bag(BAG) as bag:
        return [(raw.topic, bytes(raw.data), raw.log_time_ns) for raw in bag.messages(TOPICS)]


# ----------------------------------------------------------------------------- the core
def _core_trial(msgs, emit, enabled: bool):
    from tire_traction.config import defaults
    from tire_traction.estimator.core import EstimatorCore
    p = dict(defaults(), **{'identify.enabled': enabled})
    core = EstimatorCore(p, emit, clock=lambda: 0.0)
    f = {'/wheel_speed': core.wheel, '/ground_speed': core.ground, '/drawbar_force': core.force}
    nxt = -1
    rx = 0
    t0 = time.process_time()
    for topic, data, rx in msgs:
        f[topic](data, rx)
        if rx >= nxt:                         # the node's diagnostics timer, on receipt time
            core.poll(rx * 1e-9, rx)
            nxt = rx + 1_000_000_000
    core.finish(rx)
    return time.process_time() - t0, core


# ----------------------------------------------------------------------------- the live node
def _proc_cpu_s(pid: int) -> float:
    """utime + stime of a process [s] (/proc, every thread)."""
    with open(f'/proc/{pid}/stat') as f:
        st = f.read()
    fields = st[st.rindex(')') + 2:].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def _logged(log_root: Path) -> dict:
    runs = sorted(Path(log_root).glob('*/metadata.yaml'))
    if not runs:
        return {}
    try:
        meta = yaml.safe_load(runs[-1].read_text())['rosbag2_bagfile_information']
    except Exception:
        return {}
    return {t['topic_metadata']['name']: t['message_count']
            for t in meta['topics_with_message_count']}


class _Source:
    """A publisher node in this process: the recorded bytes, reliable, depth 5000."""

    def __init__(self, domain_id: int):
        import rclpy
        from geometry_msgs.msg import TwistStamped, WrenchStamped
        from rclpy.context import Context
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.domain_id = domain_id
        self.node = rclpy.create_node('identify_cost_source', context=self.ctx)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000,
                         reliability=ReliabilityPolicy.RELIABLE)
        types = {'/wheel_speed': JointState, '/ground_speed': TwistStamped,
                 '/drawbar_force': WrenchStamped}
        self.pubs = {t: self.node.create_publisher(c, t, qos) for t, c in types.items()}

    def connected(self) -> bool:
        return all(p.get_subscription_count() >= 1 for p in self.pubs.values())

    def publish(self, msgs, rate: float) -> float:
        pubs = self.pubs
        t0 = time.monotonic()
        for n, (topic, data, _rx) in enumerate(msgs, 1):
            pubs[topic].publish(data)
            d = t0 + n / rate - time.monotonic()
            if d > 0:
                time.sleep(d)
        return time.monotonic() - t0

    def close(self):
        from rclpy.duration import Duration
        for p in self.pubs.values():
            p.wait_for_all_acked(Duration(seconds=5))
        self.node.destroy_node()
        self.ctx.try_shutdown()


def _thread_cpu_s(pid: int) -> float:
    """utime + stime of a process's main thread [s] (the node's executor runs there)."""
    with open(f'/proc/{pid}/task/{pid}/stat') as f:
        st = f.read()
    fields = st[st.rindex(')') + 2:].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def _start_node(enabled: bool, tmp: Path, domain_id: int):
    logs = Path(tempfile.mkdtemp(prefix=f'idcost_{"on" if enabled else "off"}_', dir=tmp))
    cmd = [sys.executable, '-m', 'tire_traction.estimator', '--ros-args',
           '-p', f'log_dir:={logs}', '-p', 'qos_reliability:=reliable',
           '-p', 'qos_depth:=5000', '-p', f'identify.enabled:={str(enabled).lower()}']
    err = open(logs / 'node_stderr.txt', 'wb')
    path = os.pathsep.join([str(ROOT)] + ([os.environ['PYTHONPATH']]
                                           if os.environ.get('PYTHONPATH') else []))
    node = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err,
                            env=dict(os.environ, PYTHONPATH=path,
                                     ROS_DOMAIN_ID=str(domain_id)))
    return node, logs, err


def _node_trial(src: _Source, msgs, tmp: Path, rate: float, first: bool) -> dict:
    """One run, both nodes at once (identify.enabled false and true, each its own process)
    subscribed to the same publisher, so the machine's load falls on both alike: each node's
    CPU from the first message published to the last one logged [s]."""
    order = (first, not first)
    nodes = {e: _start_node(e, tmp, src.domain_id) for e in order}
    try:
        end = time.monotonic() + 60
        while not all(p.get_subscription_count() >= 2 for p in src.pubs.values()):
            dead = [e for e, (n, _l, _e) in nodes.items() if n.poll() is not None]
            if time.monotonic() > end or dead:
                raise RuntimeError('a node did not subscribe: ' + '; '.join(
                    (nodes[e][1] / 'node_stderr.txt').read_text()[-300:] for e in dead))
            time.sleep(0.05)
        time.sleep(1.0)                       # discovery settled, start-up done
        want = {t: sum(1 for m in msgs if m[0] == t) for t in TOPICS}
        c0 = {e: (_proc_cpu_s(n.pid), _thread_cpu_s(n.pid)) for e, (n, _l, _e) in
              nodes.items()}
        wall = src.publish(msgs, rate)
        c1 = {}
        end = time.monotonic() + 90
        while time.monotonic() < end and len(c1) < 2:
            for e, (n, logs, _e) in nodes.items():
                if e not in c1 and all(_logged(logs).get(t, -1) >= k for t, k in want.items()):
                    c1[e] = (_proc_cpu_s(n.pid), _thread_cpu_s(n.pid))
            time.sleep(0.1)
        lost = {e: sum(k - _logged(logs).get(t, 0) for t, k in want.items())
                for e, (_n, logs, _e) in nodes.items()}
    finally:
        for n, _logs, _err in nodes.values():
            n.send_signal(signal.SIGINT)
        for n, _logs, err in nodes.values():
            try:
                n.wait(30)
            except subprocess.TimeoutExpired:
                n.kill()
            err.close()
    if len(c1) < 2 or any(lost.values()):
        raise RuntimeError(f'live nodes lost messages at {rate:g} msg/s: {lost}')
    sets = want['/ground_speed']
    return {e: dict(cpu_s=c1[e][0] - c0[e][0], executor_s=c1[e][1] - c0[e][1], sets=sets,
                    wall_s=wall) for e in (False, True)}


def run(cfg, cpu_trial=None):
    from tire_traction.estimator.outputs import make_emitters, make_packers
    msgs = _messages()
    if cfg.quick:
        msgs = msgs[:30000]
    emit = make_emitters(make_packers(), {})       # packed to CDR, not published or logged
    reps = max(cfg.repeats, 5)
    core_t = {False: [], True: []}
    core = None
    for rep in range(reps):
        for enabled in ((False, True) if rep % 2 == 0 else (True, False)):
            dt, c = _core_trial(msgs, emit, enabled)
            core_t[enabled].append(dt)
            if enabled:
                core = c
    ident = core.soil.ident
    n_sets = max(1, core.pairs)
    c_off, c_on = statistics.median(core_t[False]), statistics.median(core_t[True])
    rows = []
    # the live node
    live = {False: [], True: []}
    ratios, ex_ratios = [], []
    try:
        # a domain of its own, outside the 1-101 the tests draw from: another process's
        # publisher on the same topics would add messages to the run
        src = _Source(random.randint(150, 230))
    except Exception as exc:               # no rclpy / no DDS here: the row is an error
        return [dict(name='identify_cost', error=f'live node trial not run: '
                     f'{type(exc).__name__}: {exc}', passed=False)] + _core_rows(
            c_off, c_on, n_sets, ident, core_t, len(msgs))
    try:
        for rep in range(max(5, cfg.repeats) if not cfg.quick else 2):
            r = _node_trial(src, msgs, cfg.tmp, RATE, first=bool(rep % 2))
            got = {e: r[e]['cpu_s'] / r[e]['sets'] for e in r}
            ex = {e: r[e]['executor_s'] / r[e]['sets'] for e in r}
            for e in r:
                live[e].append(r[e])
            ratios.append(got[True] / got[False] - 1.0)
            ex_ratios.append((ex[True] - ex[False]) / got[False])
            print(f'    repeat {rep + 1}: live node CPU per input set: identify off '
                  f'{got[False] * 1e6:.0f} us (executor thread {ex[False] * 1e6:.0f}), on '
                  f'{got[True] * 1e6:.0f} us ({ex[True] * 1e6:.0f}): ratio {ratios[-1]:+.3f}, '
                  f'executor-thread difference / off {ex_ratios[-1]:+.3f}', flush=True)
    finally:
        src.close()
    per = {k: statistics.median([r['cpu_s'] / r['sets'] for r in v]) for k, v in live.items()}
    ratio = statistics.median(ratios)
    ex = {k: statistics.median([r['executor_s'] / r['sets'] for r in v])
          for k, v in live.items()}
    rows.append({
        'name': 'identify_cost',
        'what': (f'the live node (own process, logging on, reliable depth 5000) fed the '
                 f'bundled run over DDS at {RATE:g} msg/s ({len(msgs)} messages, '
                 f'{live[True][-1]["sets"]} input sets, {ident.cpu["fits"]} refits), one node '
                 f'with identify.enabled true and one with false on the same publisher at '
                 f'the same time: process CPU per input set {per[True] * 1e6:.0f} vs '
                 f'{per[False] * 1e6:.0f} us (executor thread {ex[True] * 1e6:.0f} vs '
                 f'{ex[False] * 1e6:.0f} us); value = the difference, ratio = median over '
                 f'the repeats of (on / off - 1); executor-thread difference / off: median '
                 f'{statistics.median(ex_ratios):+.3f}'),
        'value': (per[True] - per[False]) * 1e6, 'unit': 'us/input set',
        'baseline': per[False] * 1e6,
        'baseline_what': 'the same node with identify.enabled false, same run, same time',
        'ratio': ratio, 'target': '<= 0.05 (a few percent)', 'passed': ratio <= 0.05,
        'extra': {'on_us_per_set': per[True] * 1e6, 'off_us_per_set': per[False] * 1e6,
                  'executor_on_us_per_set': ex[True] * 1e6,
                  'executor_off_us_per_set': ex[False] * 1e6,
                  'rate_msg_s': RATE, 'ratios': ratios, 'executor_ratios': ex_ratios},
        'samples': {'on': live[True], 'off': live[False]}})
    return rows + _core_rows(c_off, c_on, n_sets, ident, core_t, len(msgs))


def _core_rows(c_off, c_on, n_sets, ident, core_t, n_msgs):
    us = 1e6 / n_sets
    est = ident.estimate
    return [{
        'name': 'identify_cost[core]',
        'what': (f'EstimatorCore alone in a hot loop ({n_msgs} messages, {n_sets} input sets, '
                 f'outputs packed, no publish, no log): identify.enabled true '
                 f'{c_on * us:.1f} us vs false {c_off * us:.1f} us per input set '
                 f'(segmentation {ident.cpu["segmentation_s"] * 1e3:.0f} ms, '
                 f'{ident.cpu["fits"]} refits {ident.cpu["fit_s"] * 1e3:.0f} ms per run)'),
        'value': (c_on - c_off) * us, 'unit': 'us/input set', 'baseline': c_off * us,
        'baseline_what': 'the core with identify.enabled false, same run, interleaved',
        'ratio': (c_on - c_off) / c_off, 'target': '(info)', 'passed': True,
        'info_only': True,
        'extra': {'segmentation_ms': ident.cpu['segmentation_s'] * 1e3,
                  'fits_ms': ident.cpu['fit_s'] * 1e3, 'fits': ident.cpu['fits'],
                  'model_evaluations': ident.cpu['evaluations'],
                  'final': {n: pe.value for n, pe in est.parameters.items()},
                  'determined': est.determined, 'input_sets': n_sets},
        'samples': {'off_s': core_t[False], 'on_s': core_t[True]}}]
