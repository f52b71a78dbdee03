#!/usr/bin/env python3
"""``make bench``: the performance targets, each measured against its baseline in the same run.

Usage::

    python bench/run_bench.py [--quick] [--only NAME[,NAME]] [--json PATH] [--repeats N]
                              [--executor events|single] [--keep-tmp]

Names: estimator_rate, estimator_cpu (attribution, info only), estimator_latency, model_eval,
contact_solve, replay_rate, estimate_rate, replay_memory, logger_rate; tractor_cost and
load_table_error (issue 14, docs/tractor.md); identify_cost (issue 15,
docs/identification.md); field_map (issue 23, docs/field.md); season_jobs, season_dask,
season_per_bag, season_scaling (issue 24, docs/season.md; bench/season_bench.py).  Every
figure is a median over ``--repeats`` (>= 5 unless
``--quick``) runs; baselines are measured interleaved with the thing they are compared with,
so a noisy machine moves both.  Results go to ``--json`` (default
``$TMPDIR/tire_traction_bench.json``), never into the repository; generated bags and logs
go to a temporary directory that is removed at the end (``--keep-tmp`` keeps it).
See bench/README.md for what each line means.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import platform
import random
import shutil
import statistics
import struct
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

# ROS 2 isolation, before rclpy is initialised anywhere in this process (subprocesses inherit)
os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(1, 100)))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_LOCALHOST_ONLY', None)

from tire_traction.config.node import DEFAULT_ROLLING_RADIUS_M  # noqa: E402 (light: no numpy)

NAMES = ('estimator_rate', 'estimator_cpu', 'estimator_latency', 'model_eval', 'contact_solve',
         'replay_rate', 'replay_memory', 'logger_rate', 'estimate_rate', 'tractor_cost',
         'load_table_error', 'identify_cost', 'startup', 'field_map', 'season_jobs',
         'season_dask', 'season_per_bag', 'season_scaling')

START_NS = 1_700_000_000 * 1_000_000_000
OMEGA = 2.5                     # rad/s
RADIUS = DEFAULT_ROLLING_RADIUS_M      # m, the node's default
V_GROUND = OMEGA * RADIUS * (1 - 0.15)   # slip 0.15
FORCE_N = 3000.0
TOPICS = ('/wheel_speed', '/ground_speed', '/drawbar_force')
INPUT_KEYS = ('wheel_speed', 'ground_speed', 'drawbar_force')   # EstimatorCore.input_stats keys


# ============================================================================ utilities
def median(xs):
    return statistics.median(xs) if xs else float('nan')


def rss_kb() -> int:
    """Current resident set size of this process [kB] (/proc/self/status VmRSS)."""
    try:
        with open('/proc/self/status') as f:
            for line in f:
                if line.startswith('VmRSS:'):
                    return int(line.split()[1])
    except OSError:
        pass
    return -1


def machine_info() -> dict:
    cpu = ''
    try:
        with open('/proc/cpuinfo') as f:
            for line in f:
                if line.startswith('model name'):
                    cpu = line.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    from importlib import metadata
    rclpy_v = ''
    for dist in ('ros-jazzy-rclpy', 'rclpy', 'ros-rclpy'):
        try:
            rclpy_v = f'{dist} {metadata.version(dist)}'
            break
        except metadata.PackageNotFoundError:
            continue
    vers = {}
    for dist in ('numpy', 'scipy', 'mcap', 'rosbags'):
        try:
            vers[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            vers[dist] = None
    try:
        load = os.getloadavg()
    except OSError:
        load = None
    return dict(platform=platform.platform(), cpu=cpu, cores=os.cpu_count(),
                python=platform.python_version(), rclpy=rclpy_v, packages=vers,
                loadavg_at_start=load, rmw=os.environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp'),
                ros_domain_id=os.environ.get('ROS_DOMAIN_ID'))


# ============================================================================ CDR templates
def _find(buf: bytes, value: float) -> int:
    i = buf.find(struct.pack('<d', value))
    if i < 0:
        raise RuntimeError('sentinel not found in CDR template')
    return i


_MSGTYPES = {'wheel': 'sensor_msgs/msg/JointState', 'ground': 'geometry_msgs/msg/TwistStamped',
             'force': 'geometry_msgs/msg/WrenchStamped'}


def _to_rosbags(store, key, m):
    import numpy as np
    T = store.types
    Time, Header = T['builtin_interfaces/msg/Time'], T['std_msgs/msg/Header']
    V3 = T['geometry_msgs/msg/Vector3']
    h = Header(stamp=Time(sec=0, nanosec=0), frame_id=m.header.frame_id)
    if key == 'wheel':
        return T[_MSGTYPES[key]](header=h, name=list(m.name), position=np.array(m.position),
                                 velocity=np.array(m.velocity), effort=np.zeros(0))
    if key == 'ground':
        return T[_MSGTYPES[key]](header=h, twist=T['geometry_msgs/msg/Twist'](
            linear=V3(x=m.twist.linear.x, y=0.0, z=0.0), angular=V3(x=0.0, y=0.0, z=0.0)))
    return T[_MSGTYPES[key]](header=h, wrench=T['geometry_msgs/msg/Wrench'](
        force=V3(x=m.wrench.force.x, y=0.0, z=0.0), torque=V3(x=0.0, y=0.0, z=0.0)))


class Cdr:
    """Fast CDR for the three inputs: a serialized template, stamp (and value) patched in."""

    def __init__(self, flavour: str = 'rclpy'):
        from geometry_msgs.msg import TwistStamped, WrenchStamped
        from rclpy.serialization import serialize_message
        from sensor_msgs.msg import JointState
        js = JointState()
        js.header.frame_id = 'base_link'
        js.name = ['rear_left_wheel_joint']
        js.position = [-7.25e-301]
        js.velocity = [-3.5e-303]
        tw = TwistStamped()
        tw.header.frame_id = 'radar'
        tw.twist.linear.x = -3.5e-303
        wr = WrenchStamped()
        wr.header.frame_id = 'dynamometric_frame'
        wr.wrench.force.x = -3.5e-303
        self.tpl = {'wheel': serialize_message(js), 'ground': serialize_message(tw),
                    'force': serialize_message(wr)}
        if flavour == 'rosbags':   # rosbags' deserializer rejects Fast CDR's trailing padding
            from rosbags.typesys import Stores, get_typestore
            store = get_typestore(Stores.ROS2_JAZZY)
            from rclpy.serialization import deserialize_message
            self.tpl = {k: bytes(store.serialize_cdr(
                _to_rosbags(store, k, deserialize_message(b, typ)),
                _MSGTYPES[k])) for (k, b), typ in zip(self.tpl.items(), (JointState, TwistStamped,
                                                                       WrenchStamped))}
        self.val_off = {k: _find(b, -3.5e-303) for k, b in self.tpl.items()}
        self.pos_off = _find(self.tpl['wheel'], -7.25e-301)
        self.types = {'wheel': JointState, 'ground': TwistStamped, 'force': WrenchStamped}
        self.msgtypes = dict(_MSGTYPES)
        self._st = struct.Struct('<iI')
        self._d = struct.Struct('<d')
        # fixed-value templates for the live benches
        self.fixed = {}
        for k, v in (('wheel', OMEGA), ('ground', V_GROUND), ('force', FORCE_N)):
            b = bytearray(self.tpl[k])
            self._d.pack_into(b, self.val_off[k], v)
            if k == 'wheel':
                self._d.pack_into(b, self.pos_off, 0.0)
            self.fixed[k] = bytes(b)

    def stamped(self, key: str, stamp_ns: int) -> bytes:
        t = self.fixed[key]
        return t[:4] + self._st.pack(stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000) + t[12:]

    def full(self, key: str, stamp_ns: int, value: float, position: float = 0.0) -> bytes:
        b = bytearray(self.tpl[key])
        self._st.pack_into(b, 4, stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)
        self._d.pack_into(b, self.val_off[key], value)
        if key == 'wheel':
            self._d.pack_into(b, self.pos_off, position)
        return bytes(b)


def stamp_of(b: bytes) -> int:
    sec, nsec = struct.unpack_from('<iI', b, 4)
    return sec * 1_000_000_000 + nsec


# ============================================================================ live rig
class Source:
    """Publishes the three inputs (same stamp per triple) at ``rate_hz`` per topic, paced on
    perf_counter; runs in the calling thread. ``t_pub[i]`` = perf_counter_ns after the ground
    sample of triple i was published (when ``record``)."""

    def __init__(self, pubs, cdr: Cdr, rate_hz: float, seconds: float, record=False):
        self.pubs = pubs
        self.cdr = cdr
        self.rate = float(rate_hz)
        self.n_total = max(1, int(round(rate_hz * seconds)))
        self.period_ns = int(round(1e9 / rate_hz))
        self.t_pub = [0] * self.n_total if record else None
        self.sent = 0
        self.elapsed = 0.0
        self.stop = False

    def run(self, on_second=None):
        pw, pg, pf = self.pubs
        st = self.cdr.stamped
        pc, pcn = time.perf_counter, time.perf_counter_ns
        rate, n_total, per = self.rate, self.n_total, self.period_ns
        rec = self.t_pub
        t0 = pc()
        i = 0
        next_sec = 1.0
        while i < n_total and not self.stop:
            now = pc() - t0
            due = min(n_total, int(now * rate) + 1)
            while i < due:
                s = START_NS + i * per
                pw.publish(st('wheel', s))
                pg.publish(st('ground', s))
                if rec is not None:
                    rec[i] = pcn()
                pf.publish(st('force', s))
                i += 1
            if on_second is not None and now >= next_sec:
                on_second(now)
                next_sec += 1.0
            wait = i / rate - (pc() - t0)
            if wait > 0:
                time.sleep(min(wait, 0.05))
        self.sent = i
        self.elapsed = pc() - t0
        return i


class Rig:
    """One Context: source node, node under test ('estimator' or 'relay'), sink; one executor
    spun (spin_once loop, bounded) in a background thread."""

    def __init__(self, kind: str, executor_kind: str = 'events', reliability: str = 'reliable',
                 depth: int = 1000, log_dir=None, log_enabled=True, estimator_overrides=None,
                 record_publish=False, log_encoder='fast'):
        import rclpy
        from rclpy.context import Context
        from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy, DurabilityPolicy
        from tire_traction.estimator.node import make_executor
        self.kind = kind
        self.cdr = Cdr()
        self.ctx = Context()
        rclpy.init(context=self.ctx)
        self.nodes = []
        self.executor = make_executor(executor_kind, context=self.ctx)
        rel = (ReliabilityPolicy.RELIABLE if reliability == 'reliable'
               else ReliabilityPolicy.BEST_EFFORT)
        self.qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=int(depth), reliability=rel,
                              durability=DurabilityPolicy.VOLATILE)
        pub_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=int(depth),
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)
        src = self._add(rclpy.create_node('bench_source', context=self.ctx))
        c = self.cdr
        self.pubs = [src.create_publisher(c.types[k], t, pub_qos)
                     for k, t in zip(('wheel', 'ground', 'force'), TOPICS)]
        self.out_pubs = []
        # record_publish: (stamp bytes, perf_counter_ns) when the node under test's publish()
        # of the prediction (the relay: of the ground speed) returned
        self.pub_times = [] if record_publish else None
        if kind == 'estimator':
            from rclpy.parameter import Parameter
            from tire_traction.estimator.node import TractionEstimator
            from tire_traction.estimator.outputs import OUTPUTS
            ov = dict(qos_reliability=reliability, qos_depth=int(depth),
                      log_enabled=bool(log_enabled),
                      log_dir=str(log_dir or tempfile.mkdtemp(prefix='tt_bench_log_')),
                      rolling_radius_m=RADIUS)
            ov.update(estimator_overrides or {})
            cls = TractionEstimator if not record_publish else _timed_estimator(
                OUTPUTS['predicted_net_traction'].topic, self.pub_times)
            self.node = self._add(cls(
                context=self.ctx, log_encoder=log_encoder,
                parameter_overrides=[Parameter(k, value=v) for k, v in ov.items()]))
            # the prediction's publisher, through rclpy's public Node API
            pnt_topic = self.node.resolve_topic_name(OUTPUTS['predicted_net_traction'].topic)
            pnt = next(p for p in self.node.publishers if p.topic_name == pnt_topic)
            self.out_pubs = [pnt]
            out_topics = [pnt_topic]
            out_type = pnt.msg_type
            out_qos = QoSProfile(depth=int(self.node.get_parameter('output_qos_depth').value))
        else:
            relay = self._add(rclpy.create_node('bench_relay', context=self.ctx))
            self.node = relay
            relay.count = 0
            out_qos = QoSProfile(depth=1000)   # = the estimator's output_qos_depth default
            out_topics = [t + '_relayed' for t in TOPICS]
            self.relay_pubs = []
            for k, t, ot in zip(('wheel', 'ground', 'force'), TOPICS, out_topics):
                p = relay.create_publisher(c.types[k], ot, out_qos)
                self.relay_pubs.append(p)
                self.out_pubs.append(p)

                def cb(raw, _p=p, _n=relay):
                    _n.count += 1
                    _p.publish(raw)

                def cb_timed(raw, _p=p, _n=relay, _rec=self.pub_times, _pcn=time.perf_counter_ns):
                    _n.count += 1
                    _p.publish(raw)
                    _rec.append((raw[4:12], _pcn()))
                relay.create_subscription(c.types[k], t, cb_timed if record_publish and
                                          k == 'ground' else cb, self.qos, raw=True)
        sink = self._add(rclpy.create_node('bench_sink', context=self.ctx))
        self.sink_count = 0
        self.sink_times = None
        self._pcn = time.perf_counter_ns

        def on_out(raw):
            self.sink_count += 1
            st = self.sink_times
            if st is not None:
                st.append((raw[4:12], self._pcn()))

        def on_other(raw):
            self.sink_count += 1
        if kind != 'estimator':
            out_type = None
        self.outputs_per_triple = len(out_topics)   # what the sink counts per input triple
        for i, t in enumerate(out_topics):
            typ = out_type or c.types[('wheel', 'ground', 'force')[i]]
            # sink_times: the prediction (estimator), the relayed ground speed (relay)
            timed = kind == 'estimator' or i == 1
            sink.create_subscription(typ, t, on_out if timed else on_other, out_qos, raw=True)
        for n in self.nodes:
            self.executor.add_node(n)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name='bench-spin', daemon=True)
        self._thread.start()

    def _add(self, node):
        self.nodes.append(node)
        return node

    def _spin(self):
        ex, stop = self.executor, self._stop
        while not stop.is_set():
            try:
                ex.spin_once(timeout_sec=0.05)
            except Exception:
                if stop.is_set() or not self.ctx.ok():
                    return
                raise

    def received_inputs(self) -> int:
        if self.kind == 'estimator':
            core = self.node.core
            return sum(core.input_stats(k).count for k in INPUT_KEYS)
        return self.node.count

    def wait_connected(self, timeout=10.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if all(p.get_subscription_count() >= 1 for p in self.pubs) and \
                    all(p.get_subscription_count() >= 1 for p in self.out_pubs):
                time.sleep(0.2)   # let the matched endpoints settle (reliable handshakes)
                return True
            time.sleep(0.02)
        return False

    def wait_quiet(self, expected_out: int, timeout=5.0, settle=0.3):
        """Wait until the sink has ``expected_out`` messages or nothing changes for ``settle``."""
        end = time.monotonic() + timeout
        last = (-1, -1)
        t_last = time.monotonic()
        while time.monotonic() < end:
            cur = (self.received_inputs(), self.sink_count)
            if cur != last:
                last, t_last = cur, time.monotonic()
            elif self.sink_count >= expected_out and time.monotonic() - t_last > 0.05:
                return
            elif time.monotonic() - t_last > settle:
                return
            time.sleep(0.01)

    def close(self):
        self._stop.set()
        self._thread.join(timeout=5.0)
        try:
            self.executor.shutdown(timeout_sec=1.0)
        except Exception:
            pass
        for n in reversed(self.nodes):
            try:
                n.destroy_node()
            except Exception:
                pass
        self.nodes = []
        try:
            self.ctx.try_shutdown()
        except Exception:
            pass


def live_trial(kind, rate_hz, seconds, executor_kind='events', reliability='reliable', depth=1000,
               log_dir=None):
    """One fixed-rate run. Returns the counts and whether it kept up with no loss (inputs
    logged: read from the closed log's MCAP summary)."""
    rig = Rig(kind, executor_kind, reliability, depth, log_dir=log_dir)
    log_path = None
    try:
        if not rig.wait_connected():
            return dict(ok=False, reason='no discovery', rate_hz=rate_hz)
        src = Source(rig.pubs, rig.cdr, rate_hz, seconds)
        src.run()
        lag = 3 * src.sent - rig.received_inputs()
        per_in = rig.outputs_per_triple
        rig.wait_quiet(per_in * src.sent)
        got_in = rig.received_inputs()
        got_out = rig.sink_count
        if kind == 'estimator':
            log_path = rig.node.log_path
    finally:
        rig.close()          # (closes the node's log: summary, footer)
    logged = logged_inputs(log_path) if log_path else None
    achieved = src.sent / src.elapsed if src.elapsed > 0 else 0.0
    exp_out = per_in * src.sent
    ok = (got_in == 3 * src.sent and got_out == exp_out
          and (logged is None or logged == 3 * src.sent)
          and lag <= max(30, 0.1 * 3 * rate_hz)          # kept up: < 0.1 s backlog at the end
          and achieved >= 0.97 * rate_hz)
    return dict(ok=ok, rate_hz=rate_hz, achieved_hz=achieved, sent=src.sent, received=got_in,
                outputs=got_out, expected_outputs=exp_out, logged=logged, lag_at_end=lag)


def logged_inputs(bag_dir) -> int:
    """Input messages (the three TOPICS) in a closed log, from its MCAP summary statistics
    (a log without a summary, e.g. logging failed, counts 0)."""
    from mcap.reader import make_reader
    n = 0
    for p in Path(bag_dir).glob('*.mcap'):
        with open(p, 'rb') as f:
            try:
                s = make_reader(f).get_summary()
            except Exception:
                s = None
        if s is None or s.statistics is None:
            continue
        counts = s.statistics.channel_message_counts
        n += sum(counts.get(c.id, 0) for c in s.channels.values() if c.topic in TOPICS)
    return n


class Bisect:
    """Highest passing rate by geometric bisection in ``bracket`` = (pass_lo, fail_hi):
    :meth:`next_rate`, then :meth:`report` the trial's outcome, ``steps`` times."""

    def __init__(self, bracket, steps):
        self.lo, self.hi = bracket
        self.left = steps
        self.best = None

    def next_rate(self) -> float:
        return (self.lo * self.hi) ** 0.5

    def report(self, rate: float, ok: bool) -> None:
        self.left -= 1
        if ok:
            self.lo, self.best = rate, rate
        else:
            self.hi = rate

    @property
    def result(self) -> float:
        return self.best if self.best is not None else float('nan')


def search_rates(kinds, bracket, seconds, steps, executor_kind, reliability, depth, log_dir,
                 trials):
    """One :class:`Bisect` per kind, their trials interleaved step by step (kind A's step k,
    then kind B's step k, ...), so a slow spell of the shared machine lands on both searches
    instead of on whichever happened to run then.  Returns ``{kind: highest passing rate}``."""
    bis = {k: Bisect(bracket, steps) for k in kinds}
    for step in range(steps):
        for kind in kinds:
            b = bis[kind]
            r = b.next_rate()
            t = live_trial(kind, r, seconds, executor_kind, reliability, depth, log_dir)
            trials.append(dict(kind=kind, step=step, **t))
            b.report(r, t['ok'])
    return {k: b.result for k, b in bis.items()}


def bench_estimator_rate(cfg):
    seconds = 1.5 if cfg.quick else 3.0
    steps = 5 if cfg.quick else 7
    bracket = (200.0, 25600.0)    # Hz per topic; 7 geometric halvings: ~4 % resolution
    trials = []
    logd = cfg.tmp / 'rate_logs'
    logd.mkdir(exist_ok=True)
    kw = dict(executor_kind=cfg.executor, reliability=cfg.reliability, depth=cfg.depth)
    est, rel, ratios = [], [], []
    for rep in range(cfg.repeats):
        # interleaved trial by trial; who goes first alternates between repeats
        kinds = ('relay', 'estimator') if rep % 2 == 0 else ('estimator', 'relay')
        got = search_rates(kinds, bracket, seconds, steps, log_dir=logd, trials=trials, **kw)
        r_rel, r_est = got['relay'], got['estimator']
        shutil.rmtree(logd, ignore_errors=True)
        logd.mkdir(exist_ok=True)
        rel.append(r_rel)
        est.append(r_est)
        ratios.append(r_est / r_rel)
        print(f'    repeat {rep + 1}: estimator {r_est:7.0f} Hz/topic, relay {r_rel:7.0f} Hz/topic,'
              f' ratio {r_est / r_rel:.2f}', flush=True)
    ratio = median(ratios)
    return [dict(name='estimator_rate', what='estimator: highest sustained input rate, 0 lost '
                 f'(per topic, x3 topics; executor {cfg.executor}, {cfg.reliability} '
                 f'depth {cfg.depth},'
                 ' logging on; relay and estimator trials interleaved)',
                 value=median(est), unit='Hz/topic', baseline=median(rel),
                 baseline_what='bare rclpy relay (subscribe raw, republish), same executor and QoS',
                 ratio=ratio, target='>= 0.8', passed=ratio >= 0.8,
                 samples=dict(estimator=est, relay=rel, ratios=ratios, trial_seconds=seconds,
                              bracket=bracket, steps=steps),
                 trials=trials)]


# ---------------------------------------------------------------- where the time goes
def _thread_ticks() -> dict:
    """``{native thread id: utime + stime}`` in clock ticks, from /proc (Linux)."""
    out = {}
    for tid in os.listdir('/proc/self/task'):
        try:
            with open(f'/proc/self/task/{tid}/stat') as f:
                st = f.read()
        except OSError:
            continue
        fields = st[st.rindex(')') + 2:].split()
        out[int(tid)] = int(fields[11]) + int(fields[12])
    return out


def cpu_trial(kind, rate_hz, seconds, cfg, log_enabled=True, encoder='fast'):
    """CPU time per input triple, by thread, at a rate the rig sustains (all in one process:
    the source thread, the executor thread (node under test + sink), the node's MCAP writer
    thread, the rmw/DDS threads).  ``encoder``: the node's BagWriter file layer (the node's
    ``log_encoder`` constructor argument)."""
    rig = Rig(kind, cfg.executor, cfg.reliability, cfg.depth, log_dir=cfg.tmp / 'cpu_logs',
              log_enabled=log_enabled, log_encoder=encoder)
    try:
        if not rig.wait_connected():
            raise RuntimeError('no discovery')
        names = {threading.main_thread().native_id: 'source', rig._thread.native_id: 'executor'}
        for t in threading.enumerate():     # the node's BagWriter thread, by its name
            if t.name == 'tire_traction-bagwriter' and t.native_id is not None:
                names[t.native_id] = 'mcap_writer'
        a = _thread_ticks()
        src = Source(rig.pubs, rig.cdr, rate_hz, seconds)
        src.run()
        rig.wait_quiet(rig.outputs_per_triple * src.sent)
        b = _thread_ticks()
        us_per_tick = 1e6 / os.sysconf('SC_CLK_TCK')
        per = {'source': 0.0, 'executor': 0.0, 'mcap_writer': 0.0, 'rmw': 0.0}
        for tid, t in b.items():
            per[names.get(tid, 'rmw')] += (t - a.get(tid, 0)) * us_per_tick / max(1, src.sent)
        per['total'] = sum(per.values())
        return dict(kind=kind, log_enabled=log_enabled, encoder=encoder, sent=src.sent,
                    received=rig.received_inputs(), outputs=rig.sink_count, us_per_triple=per)
    finally:
        rig.close()


def bench_estimator_cpu(cfg):
    """Attribution for estimator_rate (info, no target): CPU microseconds per input triple, by
    thread, for the relay, the estimator, the estimator with log_enabled false and the
    estimator whose MCAP log goes through mcap's public Writer API (BagWriter encoder 'mcap'),
    interleaved (the order rotates between repeats), at one rate all sustain.  Every figure
    that holds the GIL competes for the one core the rig can use, so total CPU per triple is
    what bounds the sustained rate."""
    rate = 3000.0
    seconds = 2.0 if cfg.quick else 4.0
    variants = (('relay', True, 'fast'), ('estimator', True, 'fast'),
                ('estimator', False, 'fast'), ('estimator', True, 'mcap'))
    runs = {v: [] for v in variants}

    def vname(k, log, enc):
        return f'{k}{"" if log else " (no log)"}{" (encoder mcap)" if enc != "fast" else ""}'
    for rep in range(cfg.repeats):
        for v in variants[rep % 4:] + variants[:rep % 4]:
            runs[v].append(cpu_trial(v[0], rate, seconds, cfg, log_enabled=v[1], encoder=v[2]))
        line = ', '.join(f'{vname(*v)} {runs[v][-1]["us_per_triple"]["total"]:.0f}'
                         for v in variants)
        print(f'    repeat {rep + 1}: CPU us per triple: {line}', flush=True)
    med = {v: {part: median([r['us_per_triple'][part] for r in rs])
               for part in ('total', 'executor', 'source', 'mcap_writer', 'rmw')}
           for v, rs in runs.items()}
    rel, est, nolog, mcap_api = (med[v] for v in variants)

    def parts(m):
        return (f'executor {m["executor"]:.0f}, source {m["source"]:.0f}, writer '
                f'{m["mcap_writer"]:.0f}, rmw {m["rmw"]:.0f}')
    rows = []
    for label, m, how in (('', est, ''), ('[no logging]', nolog, ' with log_enabled false'),
                          ('[encoder mcap]', mcap_api, ' logging through mcap\'s Writer API')):
        rows.append(dict(
            name='estimator_cpu' + label,
            what=f'CPU us per input triple at {rate:g} Hz/topic (info: where estimator_rate\'s '
                 f'time goes): estimator{how} '
                 f'{parts(m)}; relay {parts(rel)}; ratio = relay / estimator',
            value=m['total'], unit='us', baseline=rel['total'], ratio=rel['total'] / m['total'],
            target='(info)', passed=True, info_only=True,
            extra=dict(estimator=m, relay=rel, rate_hz=rate),
            samples=None if label else {vname(*v): runs[v] for v in variants}))
    return rows


def _pct(xs, q):
    xs = sorted(xs)
    if not xs:
        return float('nan')
    k = min(len(xs) - 1, max(0, int(round(q / 100.0 * (len(xs) - 1)))))
    return xs[k]


class _TimedPub:
    """Wraps a publisher: records (stamp bytes, perf_counter_ns) when publish() returned."""

    def __init__(self, pub, rec):
        self._pub = pub
        self._rec = rec
        self._pcn = time.perf_counter_ns

    def publish(self, b):
        self._pub.publish(b)
        self._rec.append((b[4:12], self._pcn()))

    def __getattr__(self, name):
        return getattr(self._pub, name)


def _timed_estimator(topic: str, rec: list):
    """A TractionEstimator whose ``topic`` publisher records when each publish() returned.
    The node creates its publishers through ``Node.create_publisher`` (rclpy's public API) and
    binds their ``publish`` into its emitters at construction, so the seam is that method,
    overridden in a subclass: the node's code runs unchanged."""
    from tire_traction.estimator.node import TractionEstimator

    class TimedEstimator(TractionEstimator):
        def create_publisher(self, msg_type, name, *args, **kwargs):
            p = super().create_publisher(msg_type, name, *args, **kwargs)
            return _TimedPub(p, rec) if name == topic else p
    return TimedEstimator


def latency_trial(seconds, rate_hz, cfg, log_enabled=True, kind='estimator'):
    """Input published -> the node under test's publish() returned (the estimator: of the
    prediction; the relay: of the ground speed it republishes), and -> delivered to the sink."""
    rig = Rig(kind, cfg.executor, cfg.reliability, cfg.depth, log_dir=cfg.tmp / 'lat_logs',
              log_enabled=log_enabled, record_publish=True)
    try:
        rec = rig.pub_times
        rig.sink_times = []
        if not rig.wait_connected():
            raise RuntimeError('no discovery')
        src = Source(rig.pubs, rig.cdr, rate_hz, seconds, record=True)
        src.run()
        rig.wait_quiet(rig.outputs_per_triple * src.sent)
        per = src.period_ns

        def lat(pairs):
            out = []
            for sb, t in pairs:
                sec, nsec = struct.unpack('<iI', sb)
                i = (sec * 1_000_000_000 + nsec - START_NS) // per
                if 0 <= i < src.sent:
                    out.append((t - src.t_pub[i]) / 1e3)
            return out
        pub_us = lat(list(rec))
        e2e_us = lat(list(rig.sink_times))
        return dict(kind=kind, log_enabled=log_enabled, sent=src.sent, predictions=len(pub_us),
                    sink=len(e2e_us),
                    pub_p50=_pct(pub_us, 50), pub_p99=_pct(pub_us, 99), pub_max=max(pub_us),
                    e2e_p50=_pct(e2e_us, 50), e2e_p99=_pct(e2e_us, 99), e2e_max=max(e2e_us))
    finally:
        rig.close()


def bench_estimator_latency(cfg):
    """p99 input -> published for the estimator (logging on: the target; off: attribution) and
    the bare relay, interleaved repeat by repeat (the order rotates), so the absolute target
    is also reported against what the same machine gives a node doing nothing."""
    seconds = 3.0 if cfg.quick else 10.0
    variants = (('estimator', True), ('estimator', False), ('relay', True))
    res = {v: [] for v in variants}
    for rep in range(cfg.repeats):
        order = variants[rep % 3:] + variants[:rep % 3]
        for kind, log in order:
            r = latency_trial(seconds, 100.0, cfg, log_enabled=log, kind=kind)
            res[(kind, log)].append(r)
            label = 'relay' if kind == 'relay' else f'estimator, logging {"on " if log else "off"}'
            print(f'    repeat {rep + 1} ({label}): input->published p50 '
                  f'{r["pub_p50"]:.0f} us, p99 {r["pub_p99"]:.0f} us (max {r["pub_max"]:.0f}); '
                  f'->sink p50 {r["e2e_p50"]:.0f} us, p99 {r["e2e_p99"]:.0f} us; '
                  f'{r["predictions"]}/{r["sent"]} published', flush=True)
    relay = res[('relay', True)]
    relay_p99 = median([r['pub_p99'] for r in relay])
    rows = []
    for label, rs, is_target in (('', res[('estimator', True)], True),
                                 ('[no logging, info]', res[('estimator', False)], False)):
        p50 = median([r['pub_p50'] for r in rs])
        p99 = median([r['pub_p99'] for r in rs])
        per_rep = [a['pub_p99'] / b['pub_p99'] for a, b in zip(rs, relay)]
        rows.append(dict(
            name='estimator_latency' + label,
            what='estimator latency'
                 + ('' if is_target else ' (log_enabled false; not a target, for attribution)')
                 + ','
                 f' ground-speed publish -> prediction published, 3 x 100 Hz for {seconds:g} s: '
                 f'p99 (p50 {p50:.0f} us); ratio = median over repeats of p99 / the relay\'s p99 '
                 f'(input -> republished) in the same repeat '
                 f'({min(per_rep):.2f}-{max(per_rep):.2f})',
            value=p99, unit='us', baseline=relay_p99,
            baseline_what='bare relay p99, ground-speed publish -> its republish returned '
                          f'(p50 {median([r["pub_p50"] for r in relay]):.0f} us)',
            ratio=median(per_rep), target='p99 <= 1000 us',
            passed=p99 <= 1000.0 and all(r['predictions'] == r['sent'] for r in rs),
            info_only=not is_target,
            extra=dict(p50_us=p50, p99_us=p99, relay_p99_us=relay_p99, ratio_per_repeat=per_rep,
                       relay_p50_us=median([r['pub_p50'] for r in relay]),
                       to_sink_p50_us=median([r['e2e_p50'] for r in rs]),
                       to_sink_p99_us=median([r['e2e_p99'] for r in rs]),
                       relay_to_sink_p99_us=median([r['e2e_p99'] for r in relay])),
            samples=dict(estimator=rs, relay=relay)))
    return rows


# ============================================================================ model
def _timeit(fn, repeats, inner=1):
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        out.append((time.perf_counter() - t0) / inner)
    return out


def _spread(xs) -> float:
    """Interquartile range / median of xs (how far the middle half of the repeats spread)."""
    if len(xs) < 4:
        return float('nan')
    q1, _q2, q3 = statistics.quantiles(xs, n=4)
    return (q3 - q1) / median(xs)


def _median_ci(xs) -> tuple:
    """~95 % confidence interval of the median of xs, from order statistics (no assumption
    on the distribution): the sorted values n/2 -+ 0.98 sqrt(n) ranks from the middle."""
    v = sorted(xs)
    n = len(v)
    if n < 3:
        return float('nan'), float('nan')
    k = int(round(0.98 * n ** 0.5))
    return v[max(0, (n - 1) // 2 - k)], v[min(n - 1, n // 2 + k)]


def bench_model_eval(cfg):
    """Net traction and efficiency for 10^5 slips in one call, ``m.predict(s)`` (what the
    issue times: "net traction and efficiency for 10^5 slip values"), both deformation models.

    Paired: each repeat times the model and the baseline ``np.exp`` back to back (the order
    alternates), each for ~10 ms of calls, in CPU time of this thread (``time.thread_time``:
    both are single-threaded, and time the shared machine gives other processes is not
    counted), and the ratio is the median of the per-repeat ratios over 31 repeats (11 with
    --quick), so a slow spell of the machine moves both sides of a ratio; the spread
    (interquartile range / median of the per-repeat ratios) is reported with it."""
    import numpy as np
    from tire_traction.config import defaults, to_si
    from tire_traction.model import SEMI_EMPIRICAL_KINDS, TractionModel
    n = 100_000
    s = np.linspace(0.0, 1.0, n)
    reps = 11 if cfg.quick else max(31, cfg.repeats)
    window_s = 0.01

    def inner_for(fn):
        t0 = time.thread_time()
        for _ in range(3):
            fn()
        one = (time.thread_time() - t0) / 3
        return max(3, int(round(window_s / one)))

    def cpu(fn, k):
        t0 = time.thread_time()
        for _ in range(k):
            fn()
        return (time.thread_time() - t0) / k
    rows = []
    for kind in SEMI_EMPIRICAL_KINDS:
        m = TractionModel(to_si(defaults()), kind)

        def model(m=m):
            m.predict(s)

        def base():
            np.exp(s)
        for _ in range(3):      # warm: caches, the allocator's arenas
            model()
            base()
        k_m, k_b = inner_for(model), inner_for(base)
        t_model, t_exp, ratios = [], [], []
        for rep in range(reps):   # paired, the order alternating
            if rep % 2 == 0:
                te = cpu(base, k_b)
                tm = cpu(model, k_m)
            else:
                tm = cpu(model, k_m)
                te = cpu(base, k_b)
            t_model.append(tm)
            t_exp.append(te)
            ratios.append(tm / te)
        tm, te = median(t_model), median(t_exp)
        per = tm / n * 1e6
        ratio = median(ratios)
        spread = _spread(ratios)
        ci = _median_ci(ratios)
        rows.append(dict(name=f'model_eval[{kind}]',
                         what=f'model ({kind}): net traction + efficiency '
                         f'(predict), 10^5 slips ({per:.3f} us/slip); ratio = median of {reps} '
                         f'paired repeats ({k_m} model calls vs {k_b} np.exp each, thread CPU '
                         f'time), 95 % CI of the median {ci[0]:.1f}-{ci[1]:.1f}, spread of the '
                         f'repeats (IQR/median) {spread * 100:.1f} %, range {min(ratios):.1f}-'
                         f'{max(ratios):.1f}', value=tm * 1e3, unit='ms',
                         baseline=te * 1e3, baseline_what='one np.exp over the same array',
                         ratio=ratio, target='<= 20x and <= 2 us/slip',
                         passed=ratio <= 20.0 and per <= 2.0,
                         extra=dict(us_per_slip=per, shear=m.si.shear, call='predict',
                                    ratio_spread_iqr=spread, ratio_median_ci95=ci,
                                    ratio_min=min(ratios),
                                    ratio_max=max(ratios), inner_model=k_m, inner_exp=k_b),
                         samples=dict(model_s=t_model, exp_s=t_exp, ratios=ratios)))
    return rows


def bench_contact_solve(cfg):
    from tire_traction.config import defaults, to_si
    from tire_traction.model import SEMI_EMPIRICAL_KINDS, TractionModel
    p = defaults()
    rows = []
    for kind in SEMI_EMPIRICAL_KINDS:
        TractionModel(to_si(p), kind)
        # validation + SI conversion + solve, as TractionModel.from_parameters did
        ts = _timeit(lambda kind=kind: TractionModel(to_si(p), kind), max(cfg.repeats, 7))
        v = median(ts) * 1e3
        rows.append(dict(name=f'contact_solve[{kind}]', what=f'model ({kind}): contact solve, one '
                         'parameter set (TractionModel(to_si(params), kind))', value=v, unit='ms',
                         baseline=None, ratio=None, target='<= 20 ms', passed=v <= 20.0,
                         samples=dict(seconds=ts)))
    return rows


# ============================================================================ bags
def write_bench_bag(path: Path, n_messages: int, seed: int = 5):
    """A long plowing-like run as a rosbag2 (MCAP, zstd) directory with ~n_messages messages:
    wheel JointState 50 Hz, ground TwistStamped 20 Hz, force WrenchStamped 50 Hz; 60 s passes
    (slip and draft cycling through the paper's table 2) separated by 25 s headland turns.
    A longer bag is the same run, longer (more passes), same rates."""
    import numpy as np
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    from tire_traction.synth.plowing import TABLE2, _qos
    store = get_typestore(Stores.ROS2_JAZZY)
    cdr = Cdr('rosbags')
    rates = {'wheel': 50, 'ground': 20, 'force': 50}
    dur = n_messages / sum(rates.values())
    rng = np.random.default_rng(seed)
    cyc_pass, cyc_turn = 60.0, 25.0
    cyc = cyc_pass + cyc_turn

    def state(t):
        k = np.floor(t / cyc).astype(np.int64)
        x = t - k * cyc
        working = x < cyc_pass
        tab = np.array(TABLE2)
        row = tab[k % len(tab)]
        slip = np.where(working, row[:, 0] / 100.0, 0.03)
        v = np.where(working, 1.95 - 0.025 * (row[:, 0] - 6), 1.0)
        f = np.where(working, row[:, 1] * 1000.0, 0.0)
        return slip, v, f
    series = {}
    for sig, r in rates.items():
        n = int(dur * r)
        t = np.arange(n) / r
        slip, v, f = state(t)
        if sig == 'wheel':
            val = v / (RADIUS * (1 - slip)) * (1 + rng.normal(0, 0.004, n))
        elif sig == 'ground':
            val = v * (1 + rng.normal(0, 0.01, n))
        else:
            val = f * (1 + rng.normal(0, 0.05, n)) + rng.normal(0, 35.0, n)
        series[sig] = (START_NS + np.round(t * 1e9).astype(np.int64), val)
    keys = ('wheel', 'ground', 'force')
    allt = np.concatenate([series[k][0] for k in keys])
    which = np.concatenate([np.full(series[k][0].size, i) for i, k in enumerate(keys)])
    idx = np.concatenate([np.arange(series[k][0].size) for k in keys])
    order = np.lexsort((which, allt))
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    full = cdr.full
    with writer:
        conns = [writer.add_connection(t, cdr.msgtypes[k], typestore=store,
                                       offered_qos_profiles=[_qos()])
                 for k, t in zip(keys, TOPICS)]
        wr = writer.write
        ts_l, val_l = [series[k][0].tolist() for k in keys], [series[k][1].tolist() for k in keys]
        for w, i in zip(which[order].tolist(), idx[order].tolist()):
            st = ts_l[w][i]
            wr(conns[w], st + 2_000_000, full(keys[w], st, val_l[w][i]))
    return int(order.size)


def get_bag(cfg, n_messages: int) -> Path:
    """Generate (once per run) in a subprocess, so this process stays small: a child's
    ru_maxrss includes the RSS of the process it was forked from (Linux keeps the pre-exec
    high-water mark)."""
    p = cfg.tmp / f'bag_{n_messages}'
    if not p.exists():
        t0 = time.perf_counter()
        subprocess.run([sys.executable, str(Path(__file__).resolve()), '--_make-bag', str(p),
                        str(n_messages)], check=True, timeout=1800, env=_child_env())
        n = bag_count(p)
        size = sum(f.stat().st_size for f in p.iterdir())
        print(f'    generated {p} ({n} messages, {size / 1e6:.1f} MB) in '
              f'{time.perf_counter() - t0:.1f} s', flush=True)
    return p


def bag_count(p: Path) -> int:
    import yaml
    with open(p / 'metadata.yaml') as f:
        return int(yaml.safe_load(f)['rosbag2_bagfile_information']['message_count'])


def rosbags_read(p: Path) -> int:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    des = store.deserialize_cdr
    n = 0
    with Reader(p) as r:
        for conn, _ts, raw in r.messages():
            des(raw, conn.msgtype)
            n += 1
    return n


def replay_inproc(p: Path) -> int:
    from tire_traction.cli import replay
    err = io.StringIO()
    out = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        rc = replay.main([str(p), '--quiet'])
    if rc != 0:
        raise RuntimeError(f'replay exited {rc}: {err.getvalue()[-2000:]}')
    return rc


def bench_replay_rate(cfg):
    n = 100_000 if cfg.quick else 1_000_000
    p = get_bag(cfg, n)
    n = bag_count(p)
    rosbags_read(p)      # warm the page cache and the imports
    replay_inproc(p)
    t_rep, t_base = [], []
    for rep in range(cfg.repeats):
        t0 = time.perf_counter()
        got = rosbags_read(p)
        t_base.append(time.perf_counter() - t0)
        assert got == n, (got, n)
        t0 = time.perf_counter()
        replay_inproc(p)
        t_rep.append(time.perf_counter() - t0)
        print(f'    repeat {rep + 1}: replay {n / t_rep[-1]:8.0f} msg/s, rosbags read+deserialize '
              f'{n / t_base[-1]:8.0f} msg/s', flush=True)
    v, b = n / median(t_rep), n / median(t_base)
    ratios = [tb / tr for tr, tb in zip(t_rep, t_base)]
    r = v / b
    return [dict(name='replay_rate',
                 what=f'replay: messages/s scoring a {n}-message bag (3 topics)',
                 value=v, unit='msg/s', baseline=b,
                 baseline_what='rosbags Reader + deserialize_cdr of every message, nothing else',
                 ratio=r, target='>= 1.0', passed=r >= 1.0,
                 extra=dict(ratio_min=min(ratios), ratio_max=max(ratios)),
                 samples=dict(replay_s=t_rep, rosbags_s=t_base, ratios=ratios, messages=n))]


def estimate_inproc(p: Path, out: Path):
    """``tire-traction estimate`` on bag p (``estimate_bag`` with the CLI's default parameters),
    its log to ``out``; returns the EstimateResult."""
    from tire_traction.config import defaults, node_defaults
    from tire_traction.estimator.offline import estimate_bag
    params = {**defaults(), **node_defaults()}
    return estimate_bag(str(p), params, out)


def bench_estimate_rate(cfg):
    """``tire-traction estimate`` (the estimator core over the bag, its MCAP log written)
    against the same rosbags read + deserialize baseline as replay_rate, interleaved."""
    n = 100_000 if cfg.quick else 1_000_000
    p = get_bag(cfg, n)
    n = bag_count(p)
    d = cfg.tmp / 'estimate'
    shutil.rmtree(d, ignore_errors=True)
    d.mkdir()
    rosbags_read(p)
    res = estimate_inproc(p, d / 'warm')
    t_est, t_base = [], []
    for rep in range(cfg.repeats):
        steps = [(lambda: rosbags_read(p), t_base),
                 (lambda rep=rep: estimate_inproc(p, d / f'rep{rep}'), t_est)]
        if rep % 2:
            steps.reverse()
        for fn, acc in steps:
            t0 = time.perf_counter()
            fn()
            acc.append(time.perf_counter() - t0)
        shutil.rmtree(d / f'rep{rep}', ignore_errors=True)
        print(f'    repeat {rep + 1}: estimate {n / t_est[-1]:8.0f} msg/s, rosbags '
              f'read+deserialize {n / t_base[-1]:8.0f} msg/s', flush=True)
    v, b = n / median(t_est), n / median(t_base)
    ratios = [tb / te for te, tb in zip(t_est, t_base)]
    out_n = sum(res.outputs.values())
    assert sum(res.inputs.values()) == n, (res.inputs, n)
    return [dict(name='estimate_rate', what=f'tire-traction estimate (estimate_bag: decode, pair, '
                 f'predict, log every input and output to MCAP): input messages/s on the '
                 f'{n}-message bench bag (per-repeat ratios {min(ratios):.2f}-{max(ratios):.2f})',
                 value=v, unit='msg/s', baseline=b,
                 baseline_what='rosbags Reader + deserialize_cdr of every message (as replay_rate)',
                 ratio=median(ratios), target='(reported)', passed=True, info_only=True,
                 extra=dict(ratio_min=min(ratios), ratio_max=max(ratios), outputs=out_n),
                 samples=dict(estimate_s=t_est, rosbags_s=t_base, ratios=ratios, messages=n))]


_LAUNCHER = '''
import json, os, subprocess, sys, time
t0 = time.perf_counter()
p = subprocess.Popen(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
err = p.stderr.read()
p.stderr.close()
_pid, status, ru = os.wait4(p.pid, 0)
print(json.dumps(dict(rc=os.waitstatus_to_exitcode(status), maxrss_kb=ru.ru_maxrss,
                      wall_s=time.perf_counter() - t0, err=err.decode(errors="replace")[-4000:])))
'''


def _child_env():
    env = dict(os.environ)
    env['PYTHONPATH'] = str(ROOT) + (os.pathsep + env['PYTHONPATH']
                                     if env.get('PYTHONPATH') else '')
    return env


def _child_maxrss_kb(argv, env=None) -> tuple:
    """Run argv in a fresh subprocess started by a small launcher process (so the child's
    ru_maxrss is its own, not this process's inherited high-water mark); return (exit code,
    ru_maxrss [kB], wall s, stderr tail)."""
    out = subprocess.run([sys.executable, '-c', _LAUNCHER, *argv], capture_output=True, text=True,
                         env=env, timeout=3600)
    r = json.loads(out.stdout.strip().splitlines()[-1])
    return r['rc'], r['maxrss_kb'], r['wall_s'], r['err']


def bench_replay_memory(cfg):
    small, large = (100_000, 1_000_000) if cfg.quick else (1_000_000, 10_000_000)
    ps, pl = get_bag(cfg, small), get_bag(cfg, large)
    env = _child_env()
    code = 'import sys; from tire_traction.cli.replay import main; sys.exit(main(sys.argv[1:]))'
    imp = ('import numpy, scipy, mcap.reader, rosbags.typesys, tire_traction.cli.replay, '
           'tire_traction.analysis.runs, tire_traction.analysis.scoring, '
           'tire_traction.analysis.segmentation, tire_traction.model.traction, '
           'tire_traction.bagio.reader')
    res = {}
    rc, base_kb, _, _ = _child_maxrss_kb([sys.executable, '-c', imp], env)
    res['imports_only_kb'] = base_kb
    for label, p in (('small', ps), ('large', pl)):
        rc, kb, wall, err = _child_maxrss_kb([sys.executable, '-c', code, str(p), '--quiet'], env)
        if rc != 0:
            raise RuntimeError(f'replay of {p} exited {rc}: {err[-2000:]}')
        res[label] = dict(messages=bag_count(p), maxrss_kb=kb, wall_s=wall)
        print(f'    {label}: {res[label]["messages"]} messages, peak RSS {kb / 1024:.1f} MiB, '
              f'{wall:.1f} s', flush=True)
    r = res['large']['maxrss_kb'] / res['small']['maxrss_kb']
    return [dict(name='replay_memory',
                 what=f'replay: peak RSS on a {large}-message bag (10x longer)',
                 value=res['large']['maxrss_kb'] / 1024, unit='MiB',
                 baseline=res['small']['maxrss_kb'] / 1024,
                 baseline_what=f'peak RSS on the {small}-message bag (fresh subprocess each)',
                 ratio=r, target='<= 1.2', passed=r <= 1.2,
                 extra=dict(imports_only_maxrss_mib=base_kb / 1024), samples=res)]


# ============================================================================ logger
def bench_logger_rate(cfg):
    """The MCAP logger (BagWriter, both file layers) against mcap's own Writer, and what the
    file layer costs the writer thread per record."""
    import io
    from mcap.writer import CompressionType, Writer
    from tire_traction.bagio.mcap_records import LibraryWriter, RecordWriter
    from tire_traction.bagio.writer import BagWriter, message_definition
    n = 60_000 if cfg.quick else 300_000
    cdr = Cdr()
    keys = ('wheel', 'ground', 'force')
    msgs = [(i % 3, cdr.stamped(keys[i % 3], START_NS + (i // 3) * 1_000_000),
             START_NS + i * 333_333) for i in range(n)]
    defs = {k: message_definition(cdr.msgtypes[k])[0].encode() for k in keys}
    d = cfg.tmp / 'logger'
    shutil.rmtree(d, ignore_errors=True)
    d.mkdir()

    def ours(k, encoder='fast'):
        w = BagWriter(path=str(d / f'ours_{encoder}_{k}'), encoder=encoder)
        w.open()
        ch = [w.add_topic(t, cdr.msgtypes[key]) for key, t in zip(keys, TOPICS)]
        write = w.write
        for c, data, t in msgs:
            write(ch[c], data, t)
        w.close()
        assert w.error is None and w.message_count == n, w.error

    def raw(k):
        with open(d / f'raw_{k}.mcap', 'wb', buffering=1 << 16) as f:
            w = Writer(f, chunk_size=256 * 1024, compression=CompressionType.ZSTD)
            w.start(profile='ros2', library='bench')
            ch = []
            for key, t in zip(keys, TOPICS):
                sid = w.register_schema(name=cdr.msgtypes[key], encoding='ros2msg', data=defs[key])
                ch.append(w.register_channel(topic=t, message_encoding='cdr', schema_id=sid))
            add = w.add_message
            for c, data, t in msgs:
                add(ch[c], t, data, t)
            w.finish()

    # the file layer alone, as the writer thread drives it (batches of 512 flat records,
    # into memory): the writer thread's CPU per record, which shares the GIL with the node
    batches = []
    for a in range(0, n, 512):
        flat = []
        for c, data, t in msgs[a:a + 512]:
            flat += (c + 1, data, t, t)
        batches.append(flat)

    def encode(layer):
        w = layer(io.BytesIO(), compression='zstd', chunk_size=256 * 1024)
        w.start(profile='ros2', library='bench')
        for key, t in zip(keys, TOPICS):
            w.register_channel(t, 'cdr', w.register_schema(cdr.msgtypes[key], 'ros2msg',
                                                           defs[key]))
        t0 = time.thread_time()          # (this thread's CPU: what the writer thread spends)
        for flat in batches:
            w.add_messages(flat)
        w.finish()
        return time.thread_time() - t0

    ours('warm')
    ours('warm', 'mcap')
    raw('warm')
    encode(RecordWriter)
    encode(LibraryWriter)
    t_o, t_m, t_r, e_f, e_m = [], [], [], [], []
    for rep in range(cfg.repeats):
        # interleaved; the order rotates between repeats
        steps = [('raw', lambda rep=rep: raw(rep), t_r), ('fast', lambda rep=rep: ours(rep), t_o),
                 ('mcap', lambda rep=rep: ours(rep, 'mcap'), t_m)]
        steps = steps[rep % 3:] + steps[:rep % 3]
        for _name, fn, acc in steps:
            t0 = time.perf_counter()
            fn()
            acc.append(time.perf_counter() - t0)
        e_f.append(encode(RecordWriter))
        e_m.append(encode(LibraryWriter))
        print(f'    repeat {rep + 1}: BagWriter {n / t_o[-1]:8.0f} msg/s, BagWriter(encoder=mcap) '
              f'{n / t_m[-1]:8.0f} msg/s, raw mcap Writer {n / t_r[-1]:8.0f} msg/s; file layer '
              f'{e_f[-1] / n * 1e6:.2f} us/record (mcap_records) vs {e_m[-1] / n * 1e6:.2f} '
              '(mcap Writer.add_message)', flush=True)
        shutil.rmtree(d, ignore_errors=True)
        d.mkdir()
    v, vm, b = n / median(t_o), n / median(t_m), n / median(t_r)
    rat = [tr / to for to, tr in zip(t_o, t_r)]
    rat_m = [tr / tm for tm, tr in zip(t_m, t_r)]
    uf, um = median(e_f) / n * 1e6, median(e_m) / n * 1e6
    rat_e = [em / ef for ef, em in zip(e_f, e_m)]
    return [dict(name='logger_rate', what=f'MCAP logger (BagWriter, encoder fast = '
                 f'tire_traction.bagio.mcap_records, zstd): messages/s, {n} messages, incl. '
                 f'open/close (per-repeat ratios {min(rat):.2f}-{max(rat):.2f})',
                 value=v, unit='msg/s', baseline=b,
                 baseline_what='raw mcap Writer.add_message, same bytes, zstd, 256 KiB chunks',
                 ratio=v / b, target='>= 0.8', passed=v / b >= 0.8,
                 extra=dict(ratios=rat),
                 samples=dict(bagwriter_s=t_o, raw_s=t_r, messages=n)),
            dict(name='logger_rate[mcap api, info]', what='the same BagWriter on mcap\'s public '
                 'API (encoder mcap: Writer.add_message + Writer.flush) '
                 f'(per-repeat ratios {min(rat_m):.2f}-{max(rat_m):.2f})',
                 value=vm, unit='msg/s', baseline=b, baseline_what='raw mcap Writer, as above',
                 ratio=vm / b, target='(info)', passed=True, info_only=True,
                 extra=dict(ratios=rat_m), samples=dict(bagwriter_mcap_s=t_m)),
            dict(name='logger_encode[info]', what='writer-thread CPU per record of the file '
                 f'layer (batches of 512, zstd, into memory; thread CPU time): mcap_records '
                 f'{uf:.2f} us, mcap '
                 f'Writer.add_message {um:.2f} us; ratio = mcap / ours (per repeat '
                 f'{min(rat_e):.2f}-{max(rat_e):.2f})',
                 value=uf, unit='us', baseline=um, baseline_what='LibraryWriter (mcap '
                 'Writer.add_message per record)', ratio=um / uf, target='(info)', passed=True,
                 info_only=True, samples=dict(fast_s=e_f, mcap_s=e_m, records=n))]


# ============================================================================ main
# ============================================================================ tractor (issue 14)
_TRACTOR_VEHICLE = {
    'vehicle.kind': 'tractor', 'vehicle.wheelbase_m': 2.5, 'vehicle.hitch_height_m': 0.45,
    'vehicle.front_lead': 0.02, 'axle.front.static_load_kn': 18.0, 'axle.front.driven': True,
    'axle.front.joints': ['front_left', 'front_right'], 'axle.front.rolling_radius_m': 0.60,
    'axle.front.tyre.outer_diameter_m': 1.24, 'axle.front.tyre.section_height_m': 0.30,
    'axle.rear.static_load_kn': 26.0, 'axle.rear.joints': ['rear_left', 'rear_right'],
    'axle.rear.rolling_radius_m': RADIUS}
_TRACTOR_JOINTS = ('front_left', 'front_right', 'rear_left', 'rear_right')


def _input_sets(n, joints):
    """n input sets (wheel JointState with ``joints``, ground, force; one stamp each, 50 Hz)
    as CDR bytes from rosbags (an independent serializer)."""
    import numpy as np
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    T = store.types
    V3 = T['geometry_msgs/msg/Vector3']

    def hdr(t):
        return T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
            sec=t // 1_000_000_000, nanosec=t % 1_000_000_000), frame_id='base_link')
    out = []
    k = len(joints)
    for i in range(n):
        t = START_NS + i * 20_000_000
        om = OMEGA * (1 + 0.05 * ((i % 50) / 50))
        vel = np.array([om * 1.3] * (k - 2) + [om, om * 1.001])[-k:] if k > 1 else np.array([om])
        js = T['sensor_msgs/msg/JointState'](header=hdr(t), name=list(joints),
                                             position=np.zeros(k), velocity=vel,
                                             effort=np.full(k, 1500.0))
        tw = T['geometry_msgs/msg/TwistStamped'](header=hdr(t), twist=T['geometry_msgs/msg/Twist'](
            linear=V3(x=V_GROUND, y=0.0, z=0.0), angular=V3(x=0.0, y=0.0, z=0.0)))
        wrench = T['geometry_msgs/msg/Wrench'](
            force=V3(x=FORCE_N + 10.0 * (i % 7), y=0.0, z=0.0), torque=V3(x=0.0, y=0.0, z=0.0))
        wr = T['geometry_msgs/msg/WrenchStamped'](header=hdr(t), wrench=wrench)
        out.append((bytes(store.serialize_cdr(js, 'sensor_msgs/msg/JointState')),
                    bytes(store.serialize_cdr(tw, 'geometry_msgs/msg/TwistStamped')),
                    bytes(store.serialize_cdr(wr, 'geometry_msgs/msg/WrenchStamped')), t))
    return out


def _core_trial(params, sets):
    """Seconds per input set through EstimatorCore with the real emitters (CDR packing, the
    log call), no publish."""
    from tire_traction.estimator.core import EstimatorCore
    from tire_traction.estimator.outputs import OUTPUTS, make_emitters, make_packers
    sink = []
    emit = make_emitters(make_packers(''), {}, lambda ch, b, t: sink.append(b),
                         {k: i for i, k in enumerate(OUTPUTS)})
    core = EstimatorCore(params, emit, clock=lambda: 0.0)
    w, g, f = core.wheel, core.ground, core.force
    t0 = time.perf_counter()
    for jw, jg, jf, t in sets:
        w(jw, t)
        g(jg, t)
        f(jf, t)
    dt = time.perf_counter() - t0
    return dt / len(sets), len(sink) / len(sets)


def _node_trial(node, sets, offset_ns):
    """Seconds per input set through the node's own subscription callbacks (raw bytes in;
    log queue and publish out, as in the executor; no executor or DDS receive)."""
    cbs = [node._subs[k].callback for k in ('wheel_speed', 'ground_speed', 'drawbar_force')]
    cw, cg, cf = cbs
    t0 = time.perf_counter()
    for jw, jg, jf, _t in sets:
        cw(jw)
        cg(jg)
        cf(jf)
    return (time.perf_counter() - t0) / len(sets)


def _restamp(sets, offset_ns):
    """The same sets shifted by offset_ns (a node sees every stamp once)."""
    import struct
    out = []
    for jw, jg, jf, t in sets:
        tt = t + offset_ns
        sec, nsec = divmod(tt, 1_000_000_000)
        hdr = struct.pack('<iI', sec, nsec)
        out.append(tuple(b[:4] + hdr + b[12:] for b in (jw, jg, jf)) + (tt,))
    return out


def _live_trial(params, sets, rate_hz, log_dir, timeout=30.0):
    """CPU seconds of the executor thread per input set for a live TractionEstimator (its
    own Context, DDS in, every output published, logging on), the sets published as raw CDR
    by a source node from this thread at ``rate_hz`` sets/s.  The executor thread is where
    the node's work is (rclpy take and dispatch, the callbacks, decode, pairing, prediction,
    packing, log queue, publish): what is GIL-bound and sets the node's rate."""
    import rclpy
    from geometry_msgs.msg import TwistStamped, WrenchStamped
    from rclpy.context import Context
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from tire_traction.estimator.node import TractionEstimator, make_executor
    ctx = Context()
    rclpy.init(context=ctx)
    est = src = ex = None
    try:
        ov = dict(params, log_dir=log_dir, qos_reliability='reliable', qos_depth=5000)
        est = TractionEstimator(context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in ov.items()])
        src = rclpy.create_node('tractor_bench_source', context=ctx)
        q = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
        pubs = [src.create_publisher(t, n, q) for t, n in
                ((JointState, '/wheel_speed'), (TwistStamped, '/ground_speed'),
                 (WrenchStamped, '/drawbar_force'))]
        ex = make_executor('events', context=ctx)
        ex.add_node(est)
        stop = threading.Event()
        cpu = [0.0]

        def spin():
            t0 = time.thread_time()
            while not stop.is_set():
                ex.spin_once(timeout_sec=0.02)
            cpu[0] = time.thread_time() - t0
        th = threading.Thread(target=spin, name='tractor-bench-spin', daemon=True)
        th.start()
        end = time.monotonic() + 10
        while time.monotonic() < end and not all(p.get_subscription_count() >= 1 for p in pubs):
            time.sleep(0.05)
        time.sleep(0.3)
        base_cpu_t0 = time.monotonic()
        pairs0 = est.core.pairs
        period = 1.0 / rate_hz
        t_next = time.perf_counter()
        for jw, jg, jf, _t in sets:
            pubs[0].publish(jw)
            pubs[1].publish(jg)
            pubs[2].publish(jf)
            t_next += period
            d = t_next - time.perf_counter()
            if d > 0:
                time.sleep(d)
        end = time.monotonic() + timeout
        while time.monotonic() < end and est.core.pairs - pairs0 < len(sets):
            time.sleep(0.02)
        done = est.core.pairs - pairs0
        time.sleep(0.1)
        stop.set()
        th.join(5)
        wall = time.monotonic() - base_cpu_t0
        return cpu[0] / max(done, 1), done, wall
    finally:
        if ex is not None:
            try:
                ex.shutdown(timeout_sec=1.0)
            except Exception:
                pass
        for nd in (est, src):
            if nd is not None:
                nd.destroy_node()
        ctx.try_shutdown()


def bench_tractor_cost(cfg):
    """Issue 14: the estimator's cost per input set (wheel + ground + force) with a 4-joint
    tractor (MFWD, vehicle.kind tractor, the measured pull for the weight transfer) against
    the single-wheel case (1 joint), interleaved repeat by repeat in the same run; in-process
    through (a) the node's subscription callbacks (decode, pairing, prediction, packing, log
    queue, rclpy publish of every output; no executor, no DDS receive) and (b) the ROS-free
    core with the real emitters (no publish).  Also the tractor with the fixed point on the
    predicted pull (info)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter
    from tire_traction.estimator.node import TractionEstimator
    n = 400 if cfg.quick else 2000
    single = _input_sets(n, ('rear_left_wheel_joint',))
    tractor = _input_sets(n, _TRACTOR_JOINTS)
    p_single = dict(rolling_radius_m=RADIUS)
    p_tractor = dict(p_single, **_TRACTOR_VEHICLE)
    p_fixed = dict(p_tractor, **{'vehicle.weight_transfer': 'predicted'})
    reps = max(cfg.repeats, 7)
    core = {'single': [], 'tractor': [], 'fixed': []}
    outs = {}
    for _ in range(reps):
        for key, p, sets in (('single', p_single, single), ('tractor', p_tractor, tractor),
                             ('fixed', p_fixed, tractor)):
            dt, k = _core_trial(p, sets)
            core[key].append(dt)
            outs[key] = k
    ctx = Context()
    rclpy.init(context=ctx)
    node_t = {'single': [], 'tractor': []}
    nodes = {}
    try:
        log_dir = str(cfg.tmp / 'tractor_cost_logs')
        for key, p in (('single', p_single), ('tractor', p_tractor)):
            ov = dict(p, log_dir=log_dir, log_enabled=True)
            nodes[key] = TractionEstimator(context=ctx, parameter_overrides=[
                Parameter(k, value=v) for k, v in ov.items()])
        for r in range(reps):
            for key, sets in (('single', single), ('tractor', tractor)):
                node_t[key].append(_node_trial(nodes[key], _restamp(sets, r * 10**12), 0))
    finally:
        for nd in nodes.values():
            nd.destroy_node()
        ctx.try_shutdown()
    live = {'single': [], 'tractor': []}
    nlive = 300 if cfg.quick else 1500
    for r in range(max(3, cfg.repeats)):
        order = (('single', p_single, single), ('tractor', p_tractor, tractor))
        for key, p, sets in (order if r % 2 == 0 else order[::-1]):
            c, done, _wall = _live_trial(p, _restamp(sets[:nlive], (r + 50) * 10**12), 500.0,
                                         str(cfg.tmp / f'tractor_live_{key}'))
            if done < nlive:
                raise RuntimeError(f'live {key}: {done} of {nlive} input sets paired')
            live[key].append(c)
    rows = []
    ls, lt = median(live['single']), median(live['tractor'])
    rows.append(dict(name='tractor_cost', what='live node, executor-thread CPU per input set '
                     f'(DDS in, every output published, logging on, 500 sets/s): 4-joint MFWD '
                     f'tractor {lt * 1e6:.1f} us (11 outputs per set) vs single wheel '
                     f'{ls * 1e6:.1f} us (5)', value=lt * 1e6, unit='us', baseline=ls * 1e6,
                     baseline_what='single wheel, same run, interleaved', ratio=lt / ls,
                     target='<= 1.5x', passed=lt / ls <= 1.5,
                     samples=dict(single_s=live['single'], tractor_s=live['tractor'])))
    ns, nt = median(node_t['single']), median(node_t['tractor'])
    rows.append(dict(name='tractor_cost[callbacks]', what='node callbacks called directly in a '
                     f'hot loop per input set: tractor {nt * 1e6:.1f} us vs single wheel '
                     f'{ns * 1e6:.1f} us (no executor/DDS: the per-output cost -- pack, log '
                     'queue, publish -- of 11 vs 5 outputs dominates)', value=nt * 1e6,
                     unit='us', baseline=ns * 1e6, baseline_what='single wheel, same run',
                     ratio=nt / ns, target='(info)', passed=True, info_only=True,
                     samples=dict(single_s=node_t['single'], tractor_s=node_t['tractor'])))
    cs, ct, cf = median(core['single']), median(core['tractor']), median(core['fixed'])
    rows.append(dict(name='tractor_cost[core]', what='EstimatorCore per input set with the '
                     f'real emitters (packing + log call, no publish): tractor {ct * 1e6:.1f} '
                     f'us, single wheel {cs * 1e6:.1f} us; outputs per set {outs}',
                     value=ct * 1e6, unit='us', baseline=cs * 1e6,
                     baseline_what='single wheel, same run, interleaved', ratio=ct / cs,
                     target='(info)', passed=True, info_only=True,
                     samples=dict(single_s=core['single'], tractor_s=core['tractor'])))
    rows.append(dict(name='tractor_cost[fixed point]', what='the same core with '
                     'vehicle.weight_transfer predicted (fixed point every set, ~4 '
                     f'evaluations): {cf * 1e6:.1f} us', value=cf * 1e6, unit='us',
                     baseline=cs * 1e6, baseline_what='single wheel core', ratio=cf / cs,
                     target='(info)', passed=True, info_only=True,
                     samples=dict(fixed_s=core['fixed'])))
    return rows


def bench_load_table_error(cfg):
    """Issue 14: the load table's interpolation error against full solves (every interval
    midpoint, slips 0..1), per model kind and axle, for the bundled MFWD tractor and for a
    small front tyre on soft soil (the tests' D497 case); and the table's build time."""
    from tire_traction.config import build_tractor, defaults
    from tire_traction.model import MODEL_KINDS
    from tire_traction.synth.mfwd import TRUE_MODEL_PARAMETERS, TRUE_VEHICLE_PARAMETERS
    cases = {}
    p = defaults()
    p.update(TRUE_MODEL_PARAMETERS)
    cases['mfwd_tractor'] = (p, TRUE_VEHICLE_PARAMETERS)
    p2 = defaults()
    p2['soil.cone_index_kpa'] = 600.0
    v2 = {'vehicle.kind': 'tractor', 'vehicle.wheelbase_m': 2.5, 'vehicle.hitch_height_m': 0.5,
          'axle.front.static_load_kn': 15.0, 'axle.rear.static_load_kn': 30.0,
          'axle.front.driven': True, 'axle.front.tyre.outer_diameter_m': 1.10,
          'axle.front.tyre.section_width_m': 0.28, 'axle.front.tyre.contact_width_m': 0.24,
          'axle.front.tyre.section_height_m': 0.22, 'axle.front.tyre.deflection_m': 0.015}
    cases['small_front_soft_soil'] = (p2, v2)
    worst, detail, builds = 0.0, {}, []
    for case, (mp, vp) in cases.items():
        for kind in MODEL_KINDS:
            for balance in ('volume', 'load'):
                if balance == 'load' and kind not in ('constant', 'elliptic'):
                    continue
                q = dict(mp, **{'model.balance': balance})
                t0 = time.perf_counter()
                tm = build_tractor(q, vp, kind)
                builds.append(time.perf_counter() - t0)
                e = tm.table_error()
                ex = max(abs(tm.solve(s).drawbar_pull - tm.solve(s, exact=True).drawbar_pull)
                         for s in (0.05, 0.1, 0.2, 0.35))
                detail[f'{case}/{kind}/{balance}'] = dict(
                    front_net_n=e['front']['net_n'], rear_net_n=e['rear']['net_n'],
                    relative=max(e['front']['relative'], e['rear']['relative']),
                    pull_vs_exact_n=ex, nodes=e['rear']['nodes'])
                worst = max(worst, e['front']['net_n'], e['rear']['net_n'])
    rel = max(d['relative'] for d in detail.values())
    pull = max(d['pull_vs_exact_n'] for d in detail.values())
    return [dict(name='load_table_error', what='load table (65 nodes) vs full solves at the '
                 'interval midpoints: max |net traction error| per wheel over kinds, balances '
                 f'and both test tractors; relative {rel:.2g} of GT(s=1); tractor pull vs full '
                 f'solves at the fixed point <= {pull:.3g} N; build median '
                 f'{median(builds) * 1e3:.1f} ms', value=worst, unit='N', baseline=None,
                 ratio=None, target='<= 0.4 N (test bound)', passed=worst <= 0.4,
                 extra=detail)]


def bench_identify_cost(cfg):
    """The online soil identification's amortised CPU per input set in the live node:
    identify.enabled true against false, two nodes fed the bundled run at the same time
    (and, info, in the ROS-free core alone); bench/identify_cost.py, docs/identification.md
    §7."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from identify_cost import run
    return run(cfg, cpu_trial=cpu_trial)


# ---------------------------------------------------------------- start-up (issue 22)
#: the baseline of the start-up line: a bare rclpy node with the estimator's three input
#: subscriptions (raw CDR, sensor-data QoS), spun until SIGINT
BARE_SUBSCRIBER = """
import rclpy
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
rclpy.init()
node = rclpy.create_node('bare_subscriber')
for topic, typ in (('wheel_speed', JointState), ('ground_speed', TwistStamped),
                   ('drawbar_force', WrenchStamped)):
    node.create_subscription(typ, topic, lambda raw: None, qos_profile_sensor_data, raw=True)
try:
    rclpy.spin(node)
except BaseException:
    pass
"""


def startup_trial(argv, env, timeout=60.0) -> float:
    """Seconds from the exec of ``argv`` until a publisher on ``/wheel_speed`` in this
    process sees its subscription (``get_subscription_count``, polled every 1 ms).  A fresh
    participant per trial: a killed process's subscription stays in an old participant's
    graph for seconds (measured) and would count at once."""
    import rclpy
    from rclpy.context import Context
    from sensor_msgs.msg import JointState
    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node('startup_probe', context=ctx)
    pub = node.create_publisher(JointState, '/wheel_speed', 10)
    try:
        t0 = time.perf_counter()
        p = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
        try:
            while pub.get_subscription_count() == 0:
                if time.perf_counter() - t0 > timeout or p.poll() is not None:
                    raise RuntimeError(f'{argv[1:4]}: never subscribed (exit {p.poll()})')
                time.sleep(0.001)
            return time.perf_counter() - t0
        finally:
            p.send_signal(2)
            try:
                p.wait(20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
    finally:
        node.destroy_node()
        ctx.try_shutdown()


def bench_startup(cfg):
    """Exec -> subscription matched: the estimator (logging on, default parameters) against a
    bare rclpy node with the same three subscriptions, interleaved trial by trial (who goes
    first alternates), median of the per-trial ratios."""
    env = _child_env()
    logs = cfg.tmp / 'startup_logs'
    cmds = {'estimator': [sys.executable, '-m', 'tire_traction.estimator', '--ros-args',
                          '-p', f'log_dir:={logs}'],
            'bare': [sys.executable, '-c', BARE_SUBSCRIBER]}
    n = 2 * cfg.repeats + 1
    got = {k: [] for k in cmds}
    ratios = []
    for rep in range(n):
        order = ('bare', 'estimator') if rep % 2 == 0 else ('estimator', 'bare')
        for k in order:
            got[k].append(startup_trial(cmds[k], env))
        ratios.append(got['estimator'][-1] / got['bare'][-1])
        print(f'    trial {rep + 1}: estimator {got["estimator"][-1]:.3f} s, bare '
              f'{got["bare"][-1]:.3f} s, ratio {ratios[-1]:.2f}', flush=True)
    shutil.rmtree(logs, ignore_errors=True)
    ratio = median(ratios)
    best = {k: min(v) for k, v in got.items()}
    return [dict(name='startup', what='estimator (python -m tire_traction.estimator, logging '
                 'on): exec until a publisher sees its /wheel_speed subscription, median of '
                 f'{n} trials; fastest {best["estimator"]:.3f} s against {best["bare"]:.3f} s '
                 '(Fast DDS discovery adds ~3 s, its heartbeat period, to a random share of the '
                 'trials of either side: judge the median ratio)',
                 value=median(got['estimator']), unit='s', baseline=median(got['bare']),
                 baseline_what='bare rclpy node with the same three raw sensor-data '
                 'subscriptions, interleaved trial by trial',
                 ratio=ratio, target='<= 1.5', passed=ratio <= 1.5,
                 samples=dict(estimator=got['estimator'], bare=got['bare'], ratios=ratios))]


def bench_field_map(cfg):
    """tire-traction map of the bundled field run against replay of the same bag
    (interleaved, target <= 2x), cells/s, and the soil zones recovered over seeds;
    bench/field_map.py, docs/field.md §4."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from field_map import run
    return run(cfg)


def _season_bench(name):
    def run(cfg):
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from season_bench import BENCHES as SEASON
        return SEASON[name](cfg)
    run.__name__ = f'bench_{name}'
    return run


BENCHES = {
    'model_eval': bench_model_eval,
    'contact_solve': bench_contact_solve,
    'logger_rate': bench_logger_rate,
    'estimator_latency': bench_estimator_latency,
    'estimator_rate': bench_estimator_rate,
    'estimator_cpu': bench_estimator_cpu,
    'replay_rate': bench_replay_rate,
    'estimate_rate': bench_estimate_rate,
    'replay_memory': bench_replay_memory,
    'tractor_cost': bench_tractor_cost,
    'load_table_error': bench_load_table_error,
    'identify_cost': bench_identify_cost,
    'startup': bench_startup,
    'field_map': bench_field_map,
    **{n: _season_bench(n) for n in ('season_jobs', 'season_dask', 'season_per_bag',
                                      'season_scaling')},
}


def _fmt(x, unit=''):
    if x is None:
        return '—'
    if isinstance(x, float):
        if abs(x) >= 1000:
            s = f'{x:,.0f}'
        elif abs(x) >= 10:
            s = f'{x:.1f}'
        else:
            s = f'{x:.3g}'
    else:
        s = str(x)
    return f'{s} {unit}'.strip()


def print_table(rows):
    print()
    hdr = f'{"target":<28} {"value":>18} {"baseline":>18} {"ratio":>7}  {"wanted":<24} result'
    print(hdr)
    print('-' * len(hdr))
    for r in rows:
        if 'error' in r:
            print(f'{r["name"]:<28} ERROR: {r["error"]}')
            continue
        ratio = '—' if r.get('ratio') is None else f'{r["ratio"]:.3g}'
        print(f'{r["name"]:<28} {_fmt(r["value"], r["unit"]):>18} '
              f'{_fmt(r.get("baseline"), r["unit"]):>18} {ratio:>7}  {r["target"]:<24} '
              f'{"(info)" if r.get("info_only") else "PASS" if r["passed"] else "MISS"}')
    print()
    for r in rows:
        if 'error' not in r:
            print(f'  {r["name"]}: {r["what"]}' + (f'; baseline: {r["baseline_what"]}'
                                                    if r.get('baseline_what') else ''))


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ['--_make-bag']:          # internal: bag generation in a child process
        write_bench_bag(Path(argv[1]), int(argv[2]))
        return 0
    ap = argparse.ArgumentParser(prog='run_bench.py', description=__doc__.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true', help='small sizes, 3 repeats: a smoke test')
    ap.add_argument('--only', default='', help='comma-separated subset of: ' + ', '.join(NAMES))
    ap.add_argument('--json', default=None, metavar='PATH',
                    help='results file (default $TMPDIR/tire_traction_bench.json)')
    ap.add_argument('--repeats', type=int, default=None, help='repeats per figure (default 5; '
                    '3 with --quick)')
    ap.add_argument('--executor', choices=('events', 'single'), default='events',
                    help='executor for the live benches (default events, as the node)')
    ap.add_argument('--reliability', choices=('reliable', 'best_effort'), default='reliable',
                    help='input QoS of the node and the relay in the rate bench (default reliable)')
    ap.add_argument('--depth', type=int, default=1000, help='input QoS depth (default 1000)')
    ap.add_argument('--strict', action='store_true', help='exit 1 if any target is missed '
                    '(default: exit 0 when every bench ran, 2 on an error)')
    ap.add_argument('--keep-tmp', action='store_true', help='keep the generated bags and logs')
    cfg = ap.parse_args(argv)
    only = [s.strip() for s in cfg.only.split(',') if s.strip()]
    bad = [s for s in only if s not in NAMES]
    if bad:
        ap.error(f'unknown bench name(s) {", ".join(bad)}; choose from {", ".join(NAMES)}')
    cfg.repeats = cfg.repeats or (3 if cfg.quick else 5)
    json_path = Path(cfg.json or os.path.join(tempfile.gettempdir(), 'tire_traction_bench.json'))
    cfg.tmp = Path(tempfile.mkdtemp(prefix='tire_traction_bench_'))
    info = machine_info()
    print(f'machine: {info["platform"]}; CPU {info["cpu"]} x {info["cores"]}; python '
          f'{info["python"]}; {info["rclpy"]}; load {info["loadavg_at_start"]}')
    print(f'mode: {"quick" if cfg.quick else "full"}, {cfg.repeats} repeats, executor '
          f'{cfg.executor}; temp dir {cfg.tmp}', flush=True)
    rows = []
    t_all = time.perf_counter()
    try:
        for name, fn in BENCHES.items():
            if only and name not in only:
                continue
            print(f'[{name}]', flush=True)
            t0 = time.perf_counter()
            try:
                got = fn(cfg)
            except Exception as exc:   # report, go on with the others
                import traceback
                traceback.print_exc()
                got = [dict(name=name, error=f'{type(exc).__name__}: {exc}', passed=False)]
            for r in got:
                r['seconds'] = time.perf_counter() - t0
            rows += got
    finally:
        if not cfg.keep_tmp:
            shutil.rmtree(cfg.tmp, ignore_errors=True)
    print_table(rows)
    doc = dict(machine=info, mode='quick' if cfg.quick else 'full', repeats=cfg.repeats,
               executor=cfg.executor, reliability=cfg.reliability, depth=cfg.depth,
               started=time.strftime('%Y-%m-%dT%H:%M:%S%z'),
               total_seconds=time.perf_counter() - t_all, results=rows)
    json_path.parent.mkdir(parents=True, exist_ok=True)
    with open(json_path, 'w') as f:
        json.dump(doc, f, indent=2, default=str)
        f.write('\n')
    print(f'\nresults written to {json_path}')
    if any('error' in r for r in rows):
        return 2
    return 1 if cfg.strict and not all(r.get('passed') or r.get('info_only') for r in rows) else 0


if __name__ == '__main__':
    sys.exit(main())
