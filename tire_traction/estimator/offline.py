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
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional

from ..analysis.runs import resolve_topic
from ..bagio import BagError, open_bag
from ..config import NODE_NAME, NODE_PARAMETERS, identify_settings, is_tractor
from ..errors import ConfigurationError, ParameterError
from ..signals import DIAGNOSTIC_ARRAY, SIGNAL_TYPES, type_matches
from .core import INPUTS, EstimatorCore
from .outputs import make_emitters, make_packers, outputs_for

__all__ = ["EstimateResult", "estimate_bag", "output_topic"]

_STAMP = struct.Struct("<iI")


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


def estimate_bag(bag_path, params: Mapping[str, Any], out_dir, *, namespace: str = "",
                 reorder_horizon_s: float = 10.0, progress=None,
                 compression: str = "zstd") -> EstimateResult:
    """Run the estimator core over ``bag_path`` and write its log to ``out_dir`` (a new
    directory; must not exist).  ``params``: model and node parameters (paper units, node
    parameter names as the node's); topics are resolved in ``namespace`` as the node would.

    Raises BagError (missing topic, wrong type, unreadable bag), ConfigurationError (bad
    parameters).  With ``identify.enabled`` / ``advice.enabled`` the log also holds
    ``~/soil_estimate`` / ``~/optimal_slip`` (docs/identification.md): the identifier's
    last pass is closed at the end of the bag, as the node closes it when it stops.
    """
    from ..bagio.writer import BagWriter, _typestore

    p = {k: v for k, v in params.items()}
    node_p = {k: p.get(k, NODE_PARAMETERS[k][0]) for k in NODE_PARAMETERS}
    topics = {k: resolve_topic(str(node_p[f"{k}_topic"]), namespace) for k in INPUTS}
    fqn = (("/" + namespace.strip("/")) if namespace.strip("/") else "") + "/" + NODE_NAME
    warnings: List[str] = []
    out_dir = Path(out_dir)
    if out_dir.exists():
        raise BagError(f"{out_dir} exists (estimate never overwrites; use another --out)")
    with open_bag(bag_path) as bag:
        signal_of = {"wheel_speed": "wheel", "ground_speed": "ground", "drawbar_force": "force"}
        types = {}
        for key in INPUTS:
            types[key] = bag.require(topics[key], SIGNAL_TYPES[signal_of[key]], type_matches)
        writer = BagWriter(path=str(out_dir), compression=compression,
                           custom_data={"tire_traction.node": fqn,
                                        "tire_traction.source": str(bag_path),
                                        "tire_traction.offline": "true"})
        if not writer.open():
            raise BagError(f"{out_dir}: cannot write the log ({writer.error})")
        ch: Dict[str, int] = {}
        for key in INPUTS:
            ch[key] = writer.add_topic(topics[key], types[key])
        out_topics = {}
        try:
            ident_s, advice_s = identify_settings(p)
        except ParameterError as exc:
            raise ConfigurationError(str(exc), exc.name) from None
        features = [f for f, on in (("identify", ident_s.enabled),
                                    ("advice", advice_s.enabled)) if on]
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
        handlers = {topics["wheel_speed"]: ("wheel_speed", core.wheel),
                    topics["ground_speed"]: ("ground_speed", core.ground),
                    topics["drawbar_force"]: ("drawbar_force", core.force)}
        fed = {t: 0 for t in handlers}
        period = int(float(node_p["diagnostics_period_s"]) * 1e9)
        store = _typestore()
        horizon = int(reorder_horizon_s * 1e9)
        heap: list = []
        seq = 0
        next_diag = None
        late = 0
        newest = None
        last_log = [None]

        def feed(item):
            nonlocal next_diag
            _, log_ns, _, topic, data = item
            key, handler = handlers[topic]
            clock_s[0] = log_ns * 1e-9
            if next_diag is None:
                next_diag = log_ns + period
            while log_ns >= next_diag:
                clock_s[0] = next_diag * 1e-9
                core.poll(clock_s[0], next_diag)        # the node's diagnostics timer
                writer.write(ch_diag, _diagnostics_cdr(store, core.statuses(), next_diag, fqn),
                             next_diag)
                next_diag += period
            last_log[0] = log_ns if last_log[0] is None else max(last_log[0], log_ns)
            clock_s[0] = log_ns * 1e-9
            writer.write(ch[key], data, log_ns)
            handler(data, log_ns)
            fed[topic] += 1

        bar = None
        if progress:
            from tqdm import tqdm
            bar = tqdm(total=sum((bag.topics[t].count or 0) for t in handlers), unit="msg",
                       unit_scale=True, desc="estimate", leave=False, mininterval=0.5)
        try:
            for m in bag.messages(list(handlers)):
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
            core.finish(last_log[0])       # the end of the run: the identifier's last pass
        finally:
            if bar is not None:
                bar.close()
            writer.close()
        warnings += bag.warnings
        if late:
            warnings.append(f"{late} message(s) stamped more than {reorder_horizon_s:g} s "
                            "before the newest stamp read: processed late (out of order)")
        if writer.error:
            warnings.append(f"log: {writer.error}")
    return EstimateResult(str(out_dir), fed, counts, warnings, core)
