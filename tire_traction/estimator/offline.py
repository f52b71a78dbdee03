"""The estimator over a recorded run: ``tire-traction estimate BAG`` (:mod:`.cli.estimate`).

Runs the same :class:`~tire_traction.estimator.core.EstimatorCore` as the live node over a
bag's three input topics, in header-stamp order (a bounded reorder buffer of
``reorder_horizon_s``, so memory stays flat however long the bag), with each message's log
time as its receipt time, and writes a rosbag2 MCAP directory holding what the live node
would have logged for those inputs: the inputs as recorded, every output (same topics, types,
stamps and CDR bytes; the tractor's too with ``vehicle.kind: tractor``) and ``/diagnostics``
every ``diagnostics_period_s`` of log time.
"""
from __future__ import annotations

import bisect
import heapq
import math
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional

import numpy as np

from ..bagio import BagError, open_bag
from ..config import NODE_NAME, identify_settings, is_tractor
from ..errors import ConfigurationError, ParameterError
from ..signals import GROUND_SPEED_TYPES, POSITION_TYPES, SIGNAL_TYPES, type_matches
from .core import INPUTS, EstimatorCore
from .inputs import INPUT_SIGNALS
from .session import Session, Topic, input_topics, resolve_name

__all__ = ["EstimateResult", "estimate_bag", "output_topic", "Collected", "collect_bag"]

_STAMP = struct.Struct("<iI")
#: /diagnostics periods written at most for a gap in the log time (then it skips ahead)
_DIAG_CATCH_UP = 10


def output_topic(spec_topic: str, namespace: str = "", node_name: str = NODE_NAME) -> str:
    """'~/slip' -> '/ns/tire_traction_estimator/slip' (as the node resolves it)."""
    return resolve_name(spec_topic, namespace, node_name)


@dataclass
class EstimateResult:
    """What :func:`estimate_bag` wrote."""

    path: str
    inputs: Dict[str, int]                  #: input topic -> messages fed to the core
    outputs: Dict[str, int]                 #: output topic -> messages written
    warnings: List[str] = field(default_factory=list)
    core: Optional[EstimatorCore] = None
    topics: Dict[str, str] = field(default_factory=dict)   #: input key -> topic read
    types: Dict[str, str] = field(default_factory=dict)    #: input key -> message type
    log_error: Optional[str] = None         #: why the log could not be written completely

    def unusable_input(self) -> Optional[BagError]:
        """The error of the first of the three inputs none of whose messages the core could
        use (undecodable, e.g. joints that disagree, or non-finite), as replay reports it
        (:func:`~tire_traction.analysis.runs.no_usable_messages`); None: each was used."""
        from ..analysis.runs import no_usable_messages
        if self.core is None:
            return None
        for key in INPUTS:
            inp = self.core.input_stats(key)
            bad = inp.decode_errors + inp.dropped_nonfinite
            if inp.count - bad <= 0:
                why = inp.last_problem if inp.decode_errors else "a non-finite value"
                return no_usable_messages(self.topics.get(key, key), self.types.get(key, "?"),
                                          bad, why, warnings=self.warnings)
        return None


def _stamp_of(buf, log_ns: int) -> int:
    if len(buf) >= 12 and buf[0] == 0 and buf[1] == 1:
        sec, nsec = _STAMP.unpack_from(buf, 4)
        t = sec * 1_000_000_000 + nsec
        return t if t else log_ns
    return log_ns   # big-endian or unusual: log order (the core decodes it properly)


def _inputs(bag, namespace: str, p: Dict[str, Any]):
    """The inputs (``{key: Topic}``, :func:`~.session.input_topics`) the core reads from
    ``bag``, with the bag's message types (the position topic only when the bag has it);
    sets ``p['ground_speed_type']`` / ``p['position_topic']`` to what the bag holds.
    BagError for a missing topic or a wrong type."""
    wanted = input_topics(p, lambda n: resolve_name(n, namespace))
    inputs = {}
    for key, signal in zip(INPUTS, INPUT_SIGNALS):
        t = wanted[key]
        inputs[key] = Topic(key, t.name,
                            bag.require(t.name, SIGNAL_TYPES[signal], type_matches))
    # the node would be configured for the ground-speed message the bag holds
    for name, msgtype in GROUND_SPEED_TYPES.items():
        if type_matches(inputs["ground_speed"].msgtype, msgtype):
            p["ground_speed_type"] = name
    p["position_topic"] = ""
    pos = wanted.get("position")
    if pos is not None and pos.name in bag.topics:
        inputs["position"] = Topic("position", pos.name,
                                   bag.require(pos.name, POSITION_TYPES, type_matches))
        p["position_topic"] = pos.name
    return inputs


def _stamps(datas: list, logs: list) -> list:
    """:func:`_stamp_of` of every message of a batch at once (numpy): the header stamp of a
    little-endian CDR message of at least 12 bytes, else (or when it is zero) the log
    time [ns]."""
    n = len(datas)
    if not n or max(logs) >= 1 << 63:       # (log times are unsigned 64-bit in MCAP)
        return [_stamp_of(d, t) for d, t in zip(datas, logs)]
    lens = np.fromiter(map(len, datas), dtype=np.int64, count=n)
    out = np.array(logs, dtype=np.int64)
    ok = np.flatnonzero(lens >= 12)
    if ok.size:
        start = np.zeros(n, dtype=np.int64)
        np.cumsum(lens[:-1], out=start[1:])
        buf = np.frombuffer(b"".join(datas), dtype=np.uint8)
        head = buf[start[ok, None] + np.arange(12)]
        le = (head[:, 0] == 0) & (head[:, 1] == 1)
        sec = np.ascontiguousarray(head[:, 4:8]).view("<i4").ravel().astype(np.int64)
        nsec = np.ascontiguousarray(head[:, 8:12]).view("<u4").ravel().astype(np.int64)
        t = sec * 1_000_000_000 + nsec
        use = le & (t != 0)
        out[ok[use]] = t[use]
    return out.tolist()


def _stamp_batches(bag, topics, horizon: int, late: list, bar=None):
    """``bag``'s messages on ``topics`` as ``(stamp, log, seq, topic, data)`` in header-stamp
    order (a reorder buffer of ``horizon`` [ns]), yielded as lists; ``late[0]`` counts those
    that came later than the buffer could reorder.

    The rule is a heap: after each message, everything stamped more than ``horizon`` before
    the newest stamp is released in (stamp, log time, read order).  Read as the reader's
    lists (:meth:`~tire_traction.bagio.reader.BagReader.message_lists`: a chunk each), a
    list none of whose messages is late releases the same messages in the same order when
    it is sorted in with what waits and cut at the horizon (a message released before a
    later one of the list is never greater than it, or that one would be late); a list with
    a late message goes through the heap message by message."""
    heap: list = []                   # waiting: a heap (sorted after a list without late)
    seq = 0
    newest = None
    for tops, logs, datas in bag.message_lists(list(topics)):
        stamps = _stamps(datas, logs)
        n = len(stamps)
        items = list(zip(stamps, logs, range(seq, seq + n), tops, datas))
        seq += n
        if bar is not None:
            bar.update(n)
        st = np.array(stamps, dtype=np.int64)
        before = np.maximum.accumulate(st)
        top = int(before[-1]) if newest is None else max(newest, int(before[-1]))
        before[1:] = before[:-1]
        before[0] = st[0] if newest is None else newest
        if newest is not None:
            np.maximum(before, newest, out=before)
        if not np.any(st < before - horizon):
            newest = top
            heap.extend(items)
            heap.sort()
            cut = bisect.bisect_left(heap, (newest - horizon,))
            if cut:
                yield heap[:cut]
                del heap[:cut]
            continue
        out = []
        for x in items:
            st = x[0]
            if newest is not None and st < newest - horizon:
                late[0] += 1
            newest = st if newest is None else max(newest, st)
            heapq.heappush(heap, x)
            while heap and heap[0][0] < newest - horizon:
                out.append(heapq.heappop(heap))
        if out:
            yield out
    heap.sort()
    if heap:
        yield heap


def _stamp_ordered(bag, topics, feed, horizon: int, bar=None) -> int:
    """Hand ``bag``'s messages on ``topics`` to ``feed((stamp, log, seq, topic, data))`` in
    header-stamp order (:func:`_stamp_batches`); the number that came later than the buffer
    could reorder."""
    late = [0]
    for batch in _stamp_batches(bag, topics, horizon, late, bar):
        for item in batch:
            feed(item)
    return late[0]


def _handlers(session, core) -> Dict[str, tuple]:
    """``{topic: (input key, handler)}`` of ``core`` for the session's inputs."""
    return {session.inputs[k].name: (k, h) for k, h in session.handlers(core).items()}


def _late_warning(late: int, reorder_horizon_s: float) -> List[str]:
    return [f"{late} message(s) stamped more than {reorder_horizon_s:g} s before the newest "
            "stamp read: processed late (out of order)"] if late else []


def estimate_bag(bag_path, params: Mapping[str, Any], out_dir, *, namespace: str = "",
                 reorder_horizon_s: float = 10.0, progress=None,
                 compression: str = "zstd") -> EstimateResult:
    """Run the estimator core over ``bag_path`` and write its log to ``out_dir`` (a new
    directory; must not exist).  ``params``: model and node parameters (paper units, node
    parameter names as the node's); topics are resolved in ``namespace`` as the node would.

    Raises BagError (missing topic, wrong type, unreadable bag), ConfigurationError (bad
    parameters).  With ``identify.enabled`` / ``advice.enabled`` the log also holds
    ``~/soil_estimate`` / ``~/optimal_slip`` (docs/identification.md): the identifier's
    last pass is closed at the end of the bag, as the node closes it when it stops.  When
    the bag has the ``position_topic`` (NavSatFix), it is fed too and the log holds
    ``~/position`` (docs/field.md); the ground-speed message type is the bag's.
    """
    from ..bagio.writer import BagWriter

    p = {k: v for k, v in params.items()}
    warnings: List[str] = []
    out_dir = Path(out_dir)
    if out_dir.exists():
        raise BagError(f"{out_dir} exists (estimate never overwrites; use another --out)")
    with open_bag(bag_path) as bag:
        inputs = _inputs(bag, namespace, p)
        try:
            identify_settings(p)
        except ParameterError as exc:
            raise ConfigurationError(str(exc), exc.name) from None
        session = Session(p, inputs, namespace=namespace)
        writer = BagWriter(path=str(out_dir), compression=compression,
                           custom_data={**session.custom_data(),
                                        "tire_traction.source": str(bag_path),
                                        "tire_traction.offline": "true"})
        if not writer.open():
            raise BagError(f"{out_dir}: cannot write the log ({writer.error})")
        ch = session.open_log(writer)
        counts = {t.name: 0 for t in session.outputs.values()}

        def counter(topic):
            def count(_cdr):
                counts[topic] += 1
            return count

        # the bag writer is the transport: each output logged, then counted
        emit = session.emitters({k: counter(t.name) for k, t in session.outputs.items()},
                                writer.write, ch)
        clock_s = [0.0]
        core = EstimatorCore(p, emit, session.input_names(), clock=lambda: clock_s[0])
        handlers = _handlers(session, core)
        fed = {t: 0 for t in handlers}
        ch_in, ch_diag = ch.inputs, ch.diagnostics
        period = int(session.diagnostics_period_s * 1e9)
        next_diag = None
        last_log = [None]

        def feed(item):
            nonlocal next_diag
            _, log_ns, _, topic, data = item
            key, handler = handlers[topic]
            clock_s[0] = log_ns * 1e-9
            if next_diag is None:
                next_diag = log_ns + period
            elif log_ns - next_diag > _DIAG_CATCH_UP * period:
                # a jump of the log time (e.g. a recorder clock set forward): the node's
                # steady-clock timer would not have fired for the gap; one report per
                # period for years of it would never end
                next_diag += (log_ns - next_diag) // period * period
            while log_ns >= next_diag:
                clock_s[0] = next_diag * 1e-9
                core.poll(clock_s[0], next_diag)        # the node's diagnostics timer
                writer.write(ch_diag, session.diagnostics_cdr(core.statuses(), next_diag),
                             next_diag)
                next_diag += period
            last_log[0] = log_ns if last_log[0] is None else max(last_log[0], log_ns)
            clock_s[0] = log_ns * 1e-9
            writer.write(ch_in[key], data, log_ns)
            handler(data, log_ns)
            fed[topic] += 1

        bar = None
        if progress:
            from tqdm import tqdm
            bar = tqdm(total=sum((bag.topics[t].count or 0) for t in handlers), unit="msg",
                       unit_scale=True, desc="estimate", leave=False, mininterval=0.5)
        try:
            late = _stamp_ordered(bag, handlers, feed, int(reorder_horizon_s * 1e9), bar)
            core.finish(last_log[0])       # the end of the run: the identifier's last pass
        finally:
            if bar is not None:
                bar.close()
            writer.close()
        warnings += bag.warnings
        warnings += _late_warning(late, reorder_horizon_s)
        if writer.error:
            warnings.append(f"log: {writer.error}")
    return EstimateResult(str(out_dir), fed, counts, warnings, core, session.input_names(),
                          {k: t.msgtype for k, t in session.inputs.items()}, writer.error)


@dataclass
class Collected:
    """What :func:`collect_bag` captured: the core's outputs by stamp, its passes."""

    path: str
    topics: Dict[str, str]                  #: input key -> topic read
    slip: Dict[int, tuple] = field(default_factory=dict)       #: t -> (s, omega r, v)
    predicted: Dict[int, float] = field(default_factory=dict)  #: t -> net traction [N]
    measured: Dict[int, float] = field(default_factory=dict)   #: t -> drawbar force [N]
    efficiency: Dict[int, float] = field(default_factory=dict)  #: t -> measured TE [-]
    #: t -> (status, latitude, longitude, altitude, covariance (9), covariance type)
    position: Dict[int, tuple] = field(default_factory=dict)
    segmentation: Any = None                #: SegmentationResult (None: no usable pass)
    segmentation_error: str = ""
    core: Optional[EstimatorCore] = None
    warnings: List[str] = field(default_factory=list)


def collect_bag(bag_path, params: Mapping[str, Any], *, namespace: str = "",
                reorder_horizon_s: float = 10.0, progress=None) -> Collected:
    """The core over ``bag_path`` as :func:`estimate_bag` runs it (same inputs, same order,
    same outputs), without writing a log: the outputs are captured by stamp
    (:class:`Collected`), and every sample the core accepts also feeds the replay's
    segmentation (:class:`~tire_traction.analysis.segmentation.StreamingSegmenter`, its
    default options with the core's rolling radius), which says which stamps lie in a pass.
    ``identify.*`` / ``advice.*`` are off.  Raises BagError, ConfigurationError."""
    from ..analysis.segmentation import TORQUE, WHEEL, SegmentationConfig, StreamingSegmenter
    from ..errors import SegmentationError

    p = {k: v for k, v in params.items() if not k.startswith(("identify.", "advice."))}
    with open_bag(bag_path) as bag:
        session = Session(p, _inputs(bag, namespace, p), namespace=namespace)
        topics = session.input_names()
        out = Collected(str(bag_path), topics)
        tractor = is_tractor(p)
        slip, pred, meas, eff, pos = (out.slip, out.predicted, out.measured, out.efficiency,
                                      out.position)

        def put(d):
            def f(t, rx, a):
                d[t] = a
            return f

        def put_slip(t, rx, s, vw, v):
            slip[t] = (s, vw, v)

        def put_pos(t, rx, *values):
            pos[t] = values
        emit = {"slip": put_slip, "measured_net_traction": put(meas), "position": put_pos}
        emit["predicted_drawbar_pull" if tractor else "predicted_net_traction"] = put(pred)
        emit["measured_tractive_efficiency" if tractor else "measured_efficiency"] = put(eff)
        clock_s = [0.0]
        core = EstimatorCore(p, emit, topics, clock=lambda: clock_s[0])
        seg = StreamingSegmenter(SegmentationConfig(
            rolling_radius_m=core.slip_radius_m), process_every=1 << 62)
        a_s, a_t, a_v = seg.appenders()
        nan = math.nan

        def tap(sample):                       # every sample the core accepts
            sig, t, v, _rx = sample
            if sig == WHEEL:
                omega, power = v[0], v[1]
                a_s(WHEEL)
                a_t(t)
                a_v(omega)
                if power == power:
                    a_s(TORQUE)
                    a_t(t)
                    a_v(power / omega if omega else nan)
            else:                              # GROUND, FORCE: the segmenter's codes too
                a_s(sig)
                a_t(t)
                a_v(v)
        core.add_sample_tap(tap)
        handlers = _handlers(session, core)
        handle = {topic: h[1] for topic, h in handlers.items()}

        bar = None
        if progress:
            from tqdm import tqdm
            bar = tqdm(total=sum((bag.topics[t].count or 0) for t in handlers), unit="msg",
                       unit_scale=True, desc=f"map {Path(str(bag_path)).name}", leave=False,
                       mininterval=0.5)
        late = [0]
        n = 0                               # messages fed; the segmenter runs every 8192
        try:
            for batch in _stamp_batches(bag, handlers, int(reorder_horizon_s * 1e9), late,
                                        bar):
                i = 0
                while i < len(batch):
                    j = min(len(batch), i + 8192 - (n & 8191))
                    for _, log_ns, _, topic, data in batch[i:j]:
                        clock_s[0] = log_ns * 1e-9
                        handle[topic](data, log_ns)
                    n += j - i
                    i = j
                    if not n & 8191:
                        seg.process()
        finally:
            if bar is not None:
                bar.close()
        late = late[0]
        seg.process()
        try:
            out.segmentation = seg.finish()
        except SegmentationError as exc:
            out.segmentation_error = str(exc)
        out.core = core
        out.warnings += list(bag.warnings) + _late_warning(late, reorder_horizon_s)
    return out
