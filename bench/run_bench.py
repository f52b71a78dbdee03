#!/usr/bin/env python3
"""``make bench``: the issue-5 performance targets, each measured against its baseline in the same run.

Usage::

    python bench/run_bench.py [--quick] [--only NAME[,NAME]] [--json PATH] [--repeats N]
                              [--executor events|single] [--keep-tmp]

Names: estimator_rate, estimator_cpu (attribution, info only), estimator_latency, model_eval,
contact_solve, replay_rate, replay_memory, logger_rate.  Every figure is a median over ``--repeats`` (>= 5 unless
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

NAMES = ('estimator_rate', 'estimator_cpu', 'estimator_latency', 'model_eval', 'contact_solve',
         'replay_rate', 'replay_memory', 'logger_rate')

START_NS = 1_700_000_000 * 1_000_000_000
OMEGA = 2.5                     # rad/s
RADIUS = 0.79
V_GROUND = OMEGA * RADIUS * (1 - 0.15)   # slip 0.15
FORCE_N = 3000.0
TOPICS = ('/wheel_speed', '/ground_speed', '/drawbar_force')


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
                 depth: int = 1000, log_dir=None, log_enabled=True, estimator_overrides=None):
        import rclpy
        from rclpy.context import Context
        from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy, DurabilityPolicy
        from tire_traction.estimator import make_executor
        self.kind = kind
        self.cdr = Cdr()
        self.ctx = Context()
        rclpy.init(context=self.ctx)
        self.nodes = []
        self.executor = make_executor(executor_kind, context=self.ctx)
        rel = ReliabilityPolicy.RELIABLE if reliability == 'reliable' else ReliabilityPolicy.BEST_EFFORT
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
        self.pub_times = []      # (stamp, perf_counter_ns) after the prediction was published
        if kind == 'estimator':
            from rclpy.parameter import Parameter
            from tire_traction.estimator import TractionEstimator
            ov = dict(qos_reliability=reliability, qos_depth=int(depth), log_enabled=bool(log_enabled),
                      log_dir=str(log_dir or tempfile.mkdtemp(prefix='tt_bench_log_')),
                      rolling_radius_m=RADIUS)
            ov.update(estimator_overrides or {})
            self.node = self._add(TractionEstimator(
                context=self.ctx, parameter_overrides=[Parameter(k, value=v) for k, v in ov.items()]))
            self.out_pubs = [self.node._pub_pnt]
            out_topics = [self.node._pub_pnt.topic_name]
            out_qos = self.node._out_qos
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
                relay.create_subscription(c.types[k], t, cb, self.qos, raw=True)
        sink = self._add(rclpy.create_node('bench_sink', context=self.ctx))
        self.sink_count = 0
        self.sink_times = None
        self._pcn = time.perf_counter_ns

        def on_out(raw):
            self.sink_count += 1
            st = self.sink_times
            if st is not None:
                st.append((raw[4:12], self._pcn()))
        out_type = self.node._pub_pnt.msg_type if kind == 'estimator' else None
        self.outputs_per_triple = len(out_topics)   # what the sink counts per input triple
        for i, t in enumerate(out_topics):
            typ = out_type or c.types[('wheel', 'ground', 'force')[i]]
            sink.create_subscription(typ, t, on_out, out_qos, raw=True)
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
            return sum(i.count for i in self.node._in.values())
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
    """One fixed-rate run. Returns the counts and whether it kept up with no loss."""
    rig = Rig(kind, executor_kind, reliability, depth, log_dir=log_dir)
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
        logged = None
        if kind == 'estimator':
            w = rig.node._writer
            if w is not None:
                cnt = w.counts
                logged = sum(cnt.get(t, 0) for t in TOPICS)
        achieved = src.sent / src.elapsed if src.elapsed > 0 else 0.0
        exp_out = per_in * src.sent
        ok = (got_in == 3 * src.sent and got_out == exp_out
              and (logged is None or logged == 3 * src.sent)
              and lag <= max(30, 0.1 * 3 * rate_hz)          # kept up: < 0.1 s backlog at the end
              and achieved >= 0.97 * rate_hz)
        return dict(ok=ok, rate_hz=rate_hz, achieved_hz=achieved, sent=src.sent, received=got_in,
                    outputs=got_out, expected_outputs=exp_out, logged=logged, lag_at_end=lag)
    finally:
        rig.close()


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
                 f'(per topic, x3 topics; executor {cfg.executor}, {cfg.reliability} depth {cfg.depth},'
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


def cpu_trial(kind, rate_hz, seconds, cfg, log_enabled=True):
    """CPU time per input triple, by thread, at a rate the rig sustains (all in one process:
    the source thread, the executor thread (node under test + sink), the node's MCAP writer
    thread, the rmw/DDS threads)."""
    rig = Rig(kind, cfg.executor, cfg.reliability, cfg.depth, log_dir=cfg.tmp / 'cpu_logs',
              log_enabled=log_enabled)
    try:
        if not rig.wait_connected():
            raise RuntimeError('no discovery')
        names = {threading.main_thread().native_id: 'source', rig._thread.native_id: 'executor'}
        w = getattr(rig.node, '_writer', None)
        if w is not None and getattr(w, '_thread', None) is not None:
            names[w._thread.native_id] = 'mcap_writer'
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
        return dict(kind=kind, log_enabled=log_enabled, sent=src.sent,
                    received=rig.received_inputs(), outputs=rig.sink_count, us_per_triple=per)
    finally:
        rig.close()


def bench_estimator_cpu(cfg):
    """Attribution for estimator_rate (info, no target): CPU microseconds per input triple, by
    thread, for the relay, the estimator and the estimator with log_enabled false, interleaved,
    at one rate both sustain.  Every figure that holds the GIL competes for the one core the
    rig can use, so total CPU per triple is what bounds the sustained rate."""
    rate = 3000.0
    seconds = 2.0 if cfg.quick else 4.0
    variants = (('relay', True), ('estimator', True), ('estimator', False))
    runs = {v: [] for v in variants}
    for rep in range(cfg.repeats):
        for kind, log in variants:
            r = cpu_trial(kind, rate, seconds, cfg, log_enabled=log)
            runs[(kind, log)].append(r)
        line = ', '.join(f'{k}{"" if log else " (no log)"} '
                         f'{runs[(k, log)][-1]["us_per_triple"]["total"]:.0f}' for k, log in variants)
        print(f'    repeat {rep + 1}: CPU us per triple: {line}', flush=True)
    med = {v: {part: median([r['us_per_triple'][part] for r in rs])
               for part in ('total', 'executor', 'source', 'mcap_writer', 'rmw')}
           for v, rs in runs.items()}
    rel, est, nolog = med[variants[0]], med[variants[1]], med[variants[2]]

    def parts(m):
        return (f'executor {m["executor"]:.0f}, source {m["source"]:.0f}, writer '
                f'{m["mcap_writer"]:.0f}, rmw {m["rmw"]:.0f}')
    rows = []
    for label, m in (('', est), ('[no logging]', nolog)):
        rows.append(dict(
            name='estimator_cpu' + label,
            what=f'CPU us per input triple at {rate:g} Hz/topic (info: where estimator_rate\'s '
                 f'time goes): estimator{"" if not label else " with log_enabled false"} '
                 f'{parts(m)}; relay {parts(rel)}; ratio = relay / estimator',
            value=m['total'], unit='us', baseline=rel['total'], ratio=rel['total'] / m['total'],
            target='(info)', passed=True, info_only=True,
            extra=dict(estimator=m, relay=rel, rate_hz=rate),
            samples=None if label else {f'{k}{"" if log else "_no_log"}': runs[(k, log)]
                                         for k, log in variants}))
    return rows


def _pct(xs, q):
    xs = sorted(xs)
    if not xs:
        return float('nan')
    k = min(len(xs) - 1, max(0, int(round(q / 100.0 * (len(xs) - 1)))))
    return xs[k]


class _TimedPub:
    """Wraps the node's prediction publisher: records when publish() returned, per stamp."""

    def __init__(self, pub, rec):
        self._pub = pub
        self._rec = rec
        self._pcn = time.perf_counter_ns

    def publish(self, b):
        self._pub.publish(b)
        self._rec.append((b[4:12], self._pcn()))

    def __getattr__(self, name):
        return getattr(self._pub, name)


def latency_trial(seconds, rate_hz, cfg, log_enabled=True):
    rig = Rig('estimator', cfg.executor, cfg.reliability, cfg.depth, log_dir=cfg.tmp / 'lat_logs',
              log_enabled=log_enabled)
    try:
        rec = []
        rig.node._pub_pnt = _TimedPub(rig.node._pub_pnt, rec)
        rig.sink_times = []
        if not rig.wait_connected():
            raise RuntimeError('no discovery')
        src = Source(rig.pubs, rig.cdr, rate_hz, seconds, record=True)
        src.run()
        rig.wait_quiet(src.sent)
        per = src.period_ns

        def lat(pairs):
            out = []
            for sb, t in pairs:
                sec, nsec = struct.unpack('<iI', sb)
                i = (sec * 1_000_000_000 + nsec - START_NS) // per
                if 0 <= i < src.sent:
                    out.append((t - src.t_pub[i]) / 1e3)
            return out
        pub_us = lat(rec)
        e2e_us = lat(list(rig.sink_times))
        return dict(sent=src.sent, predictions=len(pub_us), sink=len(e2e_us),
                    pub_p50=_pct(pub_us, 50), pub_p99=_pct(pub_us, 99), pub_max=max(pub_us),
                    e2e_p50=_pct(e2e_us, 50), e2e_p99=_pct(e2e_us, 99), e2e_max=max(e2e_us))
    finally:
        rig.close()


def bench_estimator_latency(cfg):
    seconds = 3.0 if cfg.quick else 10.0
    runs, nolog = [], []
    for rep in range(cfg.repeats):
        for log, acc in ((True, runs), (False, nolog)):
            r = latency_trial(seconds, 100.0, cfg, log_enabled=log)
            acc.append(r)
            print(f'    repeat {rep + 1} (logging {"on " if log else "off"}): input->published p50 '
                  f'{r["pub_p50"]:.0f} us, p99 {r["pub_p99"]:.0f} us (max {r["pub_max"]:.0f}); '
                  f'->sink p50 {r["e2e_p50"]:.0f} us, p99 {r["e2e_p99"]:.0f} us; '
                  f'{r["predictions"]}/{r["sent"]} predictions', flush=True)
    rows = []
    for label, rs, is_target in (('', runs, True), ('[no logging, info]', nolog, False)):
        p50 = median([r['pub_p50'] for r in rs])
        p99 = median([r['pub_p99'] for r in rs])
        rows.append(dict(
            name='estimator_latency' + label,
            what=f'estimator latency{" (log_enabled false; not a target, for attribution)" if not is_target else ""},'
                 f' ground-speed publish -> prediction published, 3 x 100 Hz for {seconds:g} s: '
                 f'p99 (p50 {p50:.0f} us)',
            value=p99, unit='us', baseline=None, ratio=None, target='p99 <= 1000 us',
            passed=p99 <= 1000.0 and all(r['predictions'] == r['sent'] for r in rs),
            info_only=not is_target,
            extra=dict(p50_us=p50, p99_us=p99,
                       to_sink_p50_us=median([r['e2e_p50'] for r in rs]),
                       to_sink_p99_us=median([r['e2e_p99'] for r in rs])),
            samples=rs))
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


def bench_model_eval(cfg):
    """Net traction and efficiency for 10^5 slips in one call, ``m.predict(s)`` (what the
    issue times: "net traction and efficiency for 10^5 slip values"), both deformation models."""
    import numpy as np
    from tire_traction.params import defaults
    from tire_traction.traction import MODEL_KINDS, TractionModel
    n = 100_000
    s = np.linspace(0.0, 1.0, n)
    rows = []
    for kind in MODEL_KINDS:
        m = TractionModel.from_parameters(defaults(), deformation=kind)
        m.predict(s)
        np.exp(s)
        reps = max(cfg.repeats, 7)
        t_model, t_exp = [], []
        for _ in range(reps):   # interleaved
            t_exp += _timeit(lambda: np.exp(s), 1, 20)
            t_model += _timeit(lambda: m.predict(s), 1, 5)
        tm, te = median(t_model), median(t_exp)
        per = tm / n * 1e6
        ratio = tm / te
        rows.append(dict(name=f'model_eval[{kind}]', what=f'model ({kind}): net traction + efficiency '
                         f'(predict), 10^5 slips ({per:.3f} us/slip)', value=tm * 1e3, unit='ms',
                         baseline=te * 1e3, baseline_what='one np.exp over the same array',
                         ratio=ratio, target='<= 20x and <= 2 us/slip',
                         passed=ratio <= 20.0 and per <= 2.0,
                         extra=dict(us_per_slip=per, shear=m.si.shear, call='predict'),
                         samples=dict(model_s=t_model, exp_s=t_exp)))
    return rows


def bench_contact_solve(cfg):
    from tire_traction.params import defaults
    from tire_traction.traction import MODEL_KINDS, TractionModel
    p = defaults()
    rows = []
    for kind in MODEL_KINDS:
        TractionModel.from_parameters(p, deformation=kind)
        ts = _timeit(lambda: TractionModel.from_parameters(p, deformation=kind), max(cfg.repeats, 7))
        v = median(ts) * 1e3
        rows.append(dict(name=f'contact_solve[{kind}]', what=f'model ({kind}): contact solve, one '
                         'parameter set (TractionModel.from_parameters)', value=v, unit='ms',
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
    from tire_traction.synth import TABLE2, _qos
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
    from tire_traction import replay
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
    return [dict(name='replay_rate', what=f'replay: messages/s scoring a {n}-message bag (3 topics)',
                 value=v, unit='msg/s', baseline=b,
                 baseline_what='rosbags Reader + deserialize_cdr of every message, nothing else',
                 ratio=r, target='>= 0.5', passed=r >= 0.5,
                 samples=dict(replay_s=t_rep, rosbags_s=t_base, ratios=ratios, messages=n))]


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
    env['PYTHONPATH'] = str(ROOT) + (os.pathsep + env['PYTHONPATH'] if env.get('PYTHONPATH') else '')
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
    code = 'import sys; from tire_traction.replay import main; sys.exit(main(sys.argv[1:]))'
    imp = ('import numpy, scipy, mcap.reader, rosbags.typesys, tire_traction.replay, '
           'tire_traction.segmentation, tire_traction.traction, tire_traction.bagio.reader')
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
    return [dict(name='replay_memory', what=f'replay: peak RSS on a {large}-message bag (10x longer)',
                 value=res['large']['maxrss_kb'] / 1024, unit='MiB',
                 baseline=res['small']['maxrss_kb'] / 1024,
                 baseline_what=f'peak RSS on the {small}-message bag (fresh subprocess each)',
                 ratio=r, target='<= 1.2', passed=r <= 1.2,
                 extra=dict(imports_only_maxrss_mib=base_kb / 1024), samples=res)]


# ============================================================================ logger
def bench_logger_rate(cfg):
    from mcap.writer import CompressionType, Writer
    from tire_traction.bagio.writer import BagWriter, message_definition
    n = 60_000 if cfg.quick else 300_000
    cdr = Cdr()
    keys = ('wheel', 'ground', 'force')
    msgs = [(i % 3, cdr.stamped(keys[i % 3], START_NS + (i // 3) * 1_000_000), START_NS + i * 333_333)
            for i in range(n)]
    defs = {k: message_definition(cdr.msgtypes[k])[0].encode() for k in keys}
    d = cfg.tmp / 'logger'
    shutil.rmtree(d, ignore_errors=True)
    d.mkdir()

    def ours(k):
        w = BagWriter(path=str(d / f'ours_{k}'))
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
    ours('warm')
    raw('warm')
    t_o, t_r = [], []
    for rep in range(cfg.repeats):
        t0 = time.perf_counter()
        raw(rep)
        t_r.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        ours(rep)
        t_o.append(time.perf_counter() - t0)
        print(f'    repeat {rep + 1}: BagWriter {n / t_o[-1]:8.0f} msg/s, raw mcap Writer '
              f'{n / t_r[-1]:8.0f} msg/s', flush=True)
        shutil.rmtree(d, ignore_errors=True)
        d.mkdir()
    v, b = n / median(t_o), n / median(t_r)
    return [dict(name='logger_rate', what=f'MCAP logger (BagWriter, zstd): messages/s, {n} messages',
                 value=v, unit='msg/s', baseline=b,
                 baseline_what='raw mcap Writer, same bytes, zstd, 256 KiB chunks',
                 ratio=v / b, target='>= 0.8', passed=v / b >= 0.8,
                 samples=dict(bagwriter_s=t_o, raw_s=t_r, messages=n))]


# ============================================================================ main
BENCHES = {
    'model_eval': bench_model_eval,
    'contact_solve': bench_contact_solve,
    'logger_rate': bench_logger_rate,
    'estimator_latency': bench_estimator_latency,
    'estimator_rate': bench_estimator_rate,
    'estimator_cpu': bench_estimator_cpu,
    'replay_rate': bench_replay_rate,
    'replay_memory': bench_replay_memory,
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
