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

import heapq
import math
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional

from ..analysis.runs import resolve_topic
from ..bagio import BagError, open_bag
from ..config import NODE_NAME, NODE_PARAMETERS, identify_settings, is_tractor
from ..errors import ConfigurationError, ParameterError
from ..signals import (DIAGNOSTIC_ARRAY, GROUND_SPEED_TYPES, POSITION_TYPES, SIGNAL_TYPES,
                       type_matches)
from .core import INPUTS, EstimatorCore
from .outputs import make_emitters, make_packers, outputs_for

__all__ = ["EstimateResult", "estimate_bag", "output_topic", "Collected", "collect_bag"]

_STAMP = struct.Struct("<iI")
#: /diagnostics periods written at most for a gap in the log time (then it skips ahead)
_DIAG_CATCH_UP = 10


def output_topic(spec_topic: str, namespace: str = "", node_name: str = NODE_NAME) -> str:
    """'~/slip' -> '/ns/tire_traction_estimator/slip' (as the node resolves it)."""
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    return f"{ns}/{node_name}/{spec_topic[2:]}" if spec_topic.startswith("~/") else \
        resolve_topic(spec_topic, namespace)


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


def _diagnostics_cdr(store, statuses, stamp_ns: int, prefix: str) -> bytes:
    T = store.types
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    Arr, St, KV = (T["diagnostic_msgs/msg/DiagnosticArray"],
                   T["diagnostic_msgs/msg/DiagnosticStatus"], T["diagnostic_msgs/msg/KeyValue"])
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    msg = Arr(header=Header(stamp=Time(sec=sec, nanosec=nsec), frame_id=""),
              status=[St(level=s.level, name=f"{prefix}: {s.name}", message=s.message,
                         hardware_id=prefix,
                         values=[KV(key=str(k), value=str(v)) for k, v in s.values])
                      for s in statuses])
    return bytes(store.serialize_cdr(msg, DIAGNOSTIC_ARRAY))


def _inputs(bag, node_p: Mapping[str, Any], namespace: str, p: Dict[str, Any]):
    """The input topics and types the core reads from ``bag`` (the position topic only when
    the bag has it); sets ``p['ground_speed_type']`` / ``p['position_topic']`` to what the
    bag holds.  BagError for a missing topic or a wrong type."""
    topics = {k: resolve_topic(str(node_p[f"{k}_topic"]), namespace) for k in INPUTS}
    signal_of = {"wheel_speed": "wheel", "ground_speed": "ground", "drawbar_force": "force"}
    types = {}
    for key in INPUTS:
        types[key] = bag.require(topics[key], SIGNAL_TYPES[signal_of[key]], type_matches)
    # the node would be configured for the ground-speed message the bag holds
    for name, msgtype in GROUND_SPEED_TYPES.items():
        if type_matches(types["ground_speed"], msgtype):
            p["ground_speed_type"] = name
    pos = str(node_p.get("position_topic") or "")
    p["position_topic"] = ""
    if pos:
        pos = resolve_topic(pos, namespace)
        if pos in bag.topics:
            types["position"] = bag.require(pos, POSITION_TYPES, type_matches)
            topics["position"] = pos
            p["position_topic"] = pos
    return topics, types


def _stamp_ordered(bag, topics, feed, horizon: int, bar=None) -> int:
    """Hand ``bag``'s messages on ``topics`` to ``feed((stamp, log, seq, topic, data))`` in
    header-stamp order (a reorder buffer of ``horizon`` [ns]); the number that came later
    than the buffer could reorder."""
    heap: list = []
    seq = 0
    late = 0
    newest = None
    for m in bag.messages(list(topics)):
        st = _stamp_of(m.data, m.log_time_ns)
        if newest is not None and st < newest - horizon:
            late += 1
        newest = st if newest is None else max(newest, st)
        heapq.heappush(heap, (st, m.log_time_ns, seq, m.topic, m.data))
        seq += 1
        while heap and heap[0][0] < newest - horizon:
            feed(heapq.heappop(heap))
        if bar is not None and not seq & 1023:
            bar.update(1024)
    while heap:
        feed(heapq.heappop(heap))
    return late


def _handlers(core, topics) -> Dict[str, tuple]:
    h = {topics["wheel_speed"]: ("wheel_speed", core.wheel),
         topics["ground_speed"]: ("ground_speed", core.ground),
         topics["drawbar_force"]: ("drawbar_force", core.force)}
    if "position" in topics:
        h[topics["position"]] = ("position", core.position)
    return h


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
    from ..bagio.writer import BagWriter, _typestore

    p = {k: v for k, v in params.items()}
    node_p = {k: p.get(k, NODE_PARAMETERS[k][0]) for k in NODE_PARAMETERS}
    fqn = (("/" + namespace.strip("/")) if namespace.strip("/") else "") + "/" + NODE_NAME
    warnings: List[str] = []
    out_dir = Path(out_dir)
    if out_dir.exists():
        raise BagError(f"{out_dir} exists (estimate never overwrites; use another --out)")
    with open_bag(bag_path) as bag:
        topics, types = _inputs(bag, node_p, namespace, p)
        writer = BagWriter(path=str(out_dir), compression=compression,
                           custom_data={"tire_traction.node": fqn,
                                        "tire_traction.source": str(bag_path),
                                        "tire_traction.offline": "true"})
        if not writer.open():
            raise BagError(f"{out_dir}: cannot write the log ({writer.error})")
        ch: Dict[str, int] = {}
        ch_in = {key: writer.add_topic(topics[key], types[key]) for key in topics}
        out_topics = {}
        try:
            ident_s, advice_s = identify_settings(p)
        except ParameterError as exc:
            raise ConfigurationError(str(exc), exc.name) from None
        features = [f for f, on in (("identify", ident_s.enabled),
                                    ("advice", advice_s.enabled),
                                    ("position", "position" in topics)) if on]
        for key, spec in outputs_for(is_tractor(p), features).items():
            out_topics[key] = output_topic(spec.topic, namespace)
            ch[key] = writer.add_topic(out_topics[key], spec.msgtype)
        ch_diag = writer.add_topic("/diagnostics", DIAGNOSTIC_ARRAY)
        counts = {t: 0 for t in out_topics.values()}

        def counting(key, emit):
            topic = out_topics[key]

            def f(*a):
                counts[topic] += 1
                emit(*a)
            return f

        emit = make_emitters(make_packers(str(node_p["frame_id"])), {}, writer.write, ch)
        emit = {k: counting(k, e) for k, e in emit.items() if k in out_topics}
        clock_s = [0.0]
        core = EstimatorCore(p, emit, topics, clock=lambda: clock_s[0])
        handlers = _handlers(core, topics)
        fed = {t: 0 for t in handlers}
        period = int(float(node_p["diagnostics_period_s"]) * 1e9)
        store = _typestore()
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
                writer.write(ch_diag, _diagnostics_cdr(store, core.statuses(), next_diag, fqn),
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
    return EstimateResult(str(out_dir), fed, counts, warnings, core, dict(topics),
                          dict(types), writer.error)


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
    from ..analysis.segmentation import (FORCE, GROUND, TORQUE, WHEEL, SegmentationConfig,
                                         StreamingSegmenter)
    from ..errors import SegmentationError

    p = {k: v for k, v in params.items() if not k.startswith(("identify.", "advice."))}
    node_p = {k: p.get(k, NODE_PARAMETERS[k][0]) for k in NODE_PARAMETERS}
    with open_bag(bag_path) as bag:
        topics, _types = _inputs(bag, node_p, namespace, p)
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
            rolling_radius_m=float(core._r_rear if tractor else core.settings.rolling_radius_m)
        ), process_every=1 << 62)
        a_s, a_t, a_v = seg.appenders()
        inner = core._dispatch
        nan = math.nan

        def dispatch(sig, t, v, rx):           # every sample the core accepts
            if sig == 0:
                omega, power = v[0], v[1]
                a_s(WHEEL)
                a_t(t)
                a_v(omega)
                if power == power:
                    a_s(TORQUE)
                    a_t(t)
                    a_v(power / omega if omega else nan)
            else:
                a_s(GROUND if sig == 1 else FORCE)
                a_t(t)
                a_v(v)
            inner(sig, t, v, rx)
        core._dispatch = dispatch
        handlers = _handlers(core, topics)
        n = [0]

        def feed(item):
            _, log_ns, _, topic, data = item
            clock_s[0] = log_ns * 1e-9
            handlers[topic][1](data, log_ns)
            n[0] += 1
            if not n[0] & 8191:
                seg.process()

        bar = None
        if progress:
            from tqdm import tqdm
            bar = tqdm(total=sum((bag.topics[t].count or 0) for t in handlers), unit="msg",
                       unit_scale=True, desc=f"map {Path(str(bag_path)).name}", leave=False,
                       mininterval=0.5)
        try:
            late = _stamp_ordered(bag, handlers, feed, int(reorder_horizon_s * 1e9), bar)
        finally:
            if bar is not None:
                bar.close()
        seg.process()
        try:
            out.segmentation = seg.finish()
        except SegmentationError as exc:
            out.segmentation_error = str(exc)
        out.core = core
        out.warnings += list(bag.warnings) + _late_warning(late, reorder_horizon_s)
    return out
