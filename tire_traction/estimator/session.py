"""One estimator run's wiring, for the live node and ``tire-traction estimate`` alike (ROS-free).

A :class:`Session` is built from the run's parameters (node parameter names as the node's,
model, vehicle and identification parameters; the node validates them first) and where the
node sits (namespace and name, or the node's own name resolver).  It says

* which topics are read (:attr:`Session.inputs`: key, resolved topic, message type),
* which are written (:attr:`Session.outputs`: the single-wheel outputs, the tractor's with
  ``vehicle.kind: tractor``, ``~/soil_estimate`` / ``~/optimal_slip`` with
  ``identify.enabled`` / ``advice.enabled``, ``~/position`` with a position input),
* the log's channels (:meth:`Session.open_log`: inputs, outputs, ``/diagnostics``, in that
  order) and its MCAP metadata (:meth:`Session.custom_data`),
* the emitters the core calls (:meth:`Session.emitters`: pack the CDR, log it, publish it),
* the core's input handlers (:meth:`Session.handlers`),
* the ``/diagnostics`` encoding (:meth:`Session.diagnostics_cdr`, a ``DiagnosticArray``
  named and stamped as the node publishes it).

The node (:class:`~tire_traction.estimator.node.TractionEstimator`) adapts it to rclpy
(publishers, its name resolver, its QoS), :func:`~tire_traction.estimator.offline.estimate_bag`
to a bag writer; so the two logs of the same inputs have the same topics, types, channel
order and output bytes (test/estimator/test_live_equals_offline.py).

This module is light (no model, no rclpy, not even :mod:`.outputs` until a :class:`Session`
is built): the node reads its input topics from here (:func:`input_topics`) before anything
else is imported (docs/node.md, "Start-up").
"""
from __future__ import annotations

from typing import Any, Callable, Dict, List, Mapping, NamedTuple, Optional

from ..config.node import NODE_NAME, NODE_PARAMETERS
from ..signals.types import DIAGNOSTIC_ARRAY, NAV_SAT_FIX
from .inputs import INPUTS, input_types

__all__ = ["Topic", "LogChannels", "Session", "input_topics", "resolve_name", "log_status",
           "LIVE_FEATURES", "DIAGNOSTICS_TOPIC"]

#: the optional outputs a live parameter change can enable after the start (identify.enabled,
#: advice.enabled); their emitters look up publisher and log channel when they emit
LIVE_FEATURES = ("identify", "advice")
DIAGNOSTICS_TOPIC = "/diagnostics"


class Topic(NamedTuple):
    """One topic of a run: the key the core knows it by, the resolved name, the type."""

    key: str                #: 'wheel_speed', ..., 'slip', ... (OUTPUTS keys)
    name: str               #: resolved, e.g. '/tractor1/tire_traction_estimator/slip'
    msgtype: str            #: e.g. 'geometry_msgs/msg/Vector3Stamped'


class LogChannels:
    """The channel ids of a run's log: ``inputs`` (input key -> channel), ``outputs``
    (output key -> channel), ``diagnostics`` (-1 or absent: not logged)."""

    def __init__(self) -> None:
        self.inputs: Dict[str, int] = {}
        self.outputs: Dict[str, int] = {}
        self.diagnostics = -1


def resolve_name(name: str, namespace: str = "", node_name: str = NODE_NAME) -> str:
    """A topic name as a node ``node_name`` in ``namespace`` resolves it (no remapping):
    ``~/x`` -> ``/ns/node_name/x``, ``x`` -> ``/ns/x``, ``/x`` unchanged."""
    name = name.strip()
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    if name.startswith("~/"):
        return f"{ns}/{node_name}/{name[2:]}"
    return name if name.startswith("/") else f"{ns}/{name}"


def _node_value(params: Mapping[str, Any], name: str):
    return params.get(name, NODE_PARAMETERS[name].default)


def input_topics(params: Mapping[str, Any], resolve: Callable[[str], str]) -> Dict[str, Topic]:
    """``{input key: Topic}`` a node with ``params`` reads: wheel speed, ground speed,
    drawbar force (their ``*_topic`` and ``*_type`` parameters), and ``position``
    (NavSatFix) when ``position_topic`` is not empty.  ``resolve``: the node's name resolver
    (``Node.resolve_topic_name``, which applies remaps) or :func:`resolve_name`."""
    types = input_types({n: _node_value(params, n) for n in ("wheel_speed_type",
                                                             "ground_speed_type")})
    out = {k: Topic(k, resolve(str(_node_value(params, f"{k}_topic"))), types[k])
           for k in INPUTS}
    pos = str(_node_value(params, "position_topic") or "")
    if pos:
        out["position"] = Topic("position", resolve(pos), NAV_SAT_FIX)
    return out


def features(params: Mapping[str, Any], inputs: Mapping[str, Topic]) -> List[str]:
    """The optional output features of a run: 'identify', 'advice' (when enabled in
    ``params``; none when their values do not validate) and 'position' (with a position
    input)."""
    from ..config import identify_settings
    from ..errors import ParameterError
    pos = ["position"] if "position" in inputs else []
    try:
        ident, advice = identify_settings(params)
    except ParameterError:
        return pos
    return [f for f, on in (("identify", ident.enabled), ("advice", advice.enabled))
            if on] + pos


class Session:
    """The wiring of one estimator run (see the module docstring).

    ``params``: the run's parameters (missing node parameters take their defaults).
    ``inputs``: ``{key: Topic}`` read (default :func:`input_topics` of ``params``; the
    offline path gives the bag's types).  ``resolve``: the node's topic name resolver
    (default :func:`resolve_name` in ``namespace`` for ``node_name``).
    """

    def __init__(self, params: Mapping[str, Any], inputs: Optional[Mapping[str, Topic]] = None,
                 *, namespace: str = "", node_name: str = NODE_NAME,
                 resolve: Optional[Callable[[str], str]] = None):
        from ..config import is_tractor
        from .outputs import diagnostic_array_packer
        self.params = params
        ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
        #: the node's fully qualified name: the diagnostics' prefix and hardware id
        self.fqn = f"{ns}/{node_name}"
        self.resolve = resolve or (lambda n: resolve_name(n, namespace, node_name))
        self.inputs: Dict[str, Topic] = dict(inputs if inputs is not None
                                             else input_topics(params, self.resolve))
        self.tractor = is_tractor(params)
        self.frame_id = str(_node_value(params, "frame_id"))
        self.diagnostics_period_s = float(_node_value(params, "diagnostics_period_s"))
        self.outputs: Dict[str, Topic] = {}
        self.enable(params)
        self._pack_diag = diagnostic_array_packer(self.fqn, self.fqn)

    # ------------------------------------------------------------------ topics
    def enable(self, params: Mapping[str, Any]) -> List[str]:
        """Add the outputs ``params`` enable (a live ``identify.enabled`` / ``advice.enabled``
        change) to :attr:`outputs`; the keys added, in
        :data:`~tire_traction.estimator.outputs.OUTPUTS` order."""
        from .outputs import outputs_for
        new = []
        for key, spec in outputs_for(self.tractor, features(params, self.inputs)).items():
            if key not in self.outputs:
                self.outputs[key] = Topic(key, self.resolve(spec.topic), spec.msgtype)
                new.append(key)
        return new

    def input_names(self) -> Dict[str, str]:
        """``{input key: resolved topic}`` (the core's diagnostics name them)."""
        return {k: t.name for k, t in self.inputs.items()}

    def custom_data(self) -> Dict[str, str]:
        """The log's MCAP metadata entries that say which node wrote it."""
        return {"tire_traction.node": self.fqn}

    # ------------------------------------------------------------------ log
    def open_log(self, writer, input_qos=None, output_qos=None) -> LogChannels:
        """The log's channels on an open ``writer`` (:class:`~tire_traction.bagio.writer.
        BagWriter`): every input, every output of :attr:`outputs`, ``/diagnostics``.
        ``input_qos`` / ``output_qos``: the ``rclpy.qos.QoSProfile`` recorded (None offline)."""
        ch = LogChannels()
        for key, t in self.inputs.items():
            ch.inputs[key] = writer.add_topic(t.name, t.msgtype, qos=input_qos)
        for key in self.outputs:
            self.log_output(writer, ch, key, output_qos)
        ch.diagnostics = writer.add_topic(DIAGNOSTICS_TOPIC, DIAGNOSTIC_ARRAY)
        return ch

    def log_output(self, writer, channels: LogChannels, key: str, qos=None) -> int:
        """Add the channel of output ``key`` to ``channels`` (also later: an output enabled
        live); its id."""
        t = self.outputs[key]
        channels.outputs[key] = ch = writer.add_topic(t.name, t.msgtype, qos=qos)
        return ch

    # ------------------------------------------------------------------ core
    def emitters(self, publish: Mapping[str, Callable[[bytes], Any]],
                 log: Optional[Callable[[int, bytes, int], Any]] = None,
                 channels: Optional[LogChannels] = None, *, live: bool = False
                 ) -> Dict[str, Callable]:
        """``{output key: emit(stamp_ns, receipt_ns, *values)}`` for the core: pack the CDR,
        ``log(channel, bytes, receipt_ns)`` it (before publishing: an interrupt never leaves
        a published message unlogged), ``publish[key](bytes)`` it (absent: not published).
        One per output of :attr:`outputs`, bound now; ``live``: also one per output of
        :data:`LIVE_FEATURES` not enabled yet, which looks ``publish`` and
        ``channels.outputs`` up when it emits (a few per minute)."""
        from .outputs import OUTPUTS, make_emitters, make_packers
        channels = channels if channels is not None else LogChannels()
        packers = make_packers(self.frame_id)
        late = [k for k, o in OUTPUTS.items() if live and o.feature in LIVE_FEATURES]
        bound = {k: packers[k] for k in self.outputs if k not in late}
        emit = make_emitters(bound, publish, log, channels.outputs)
        for key in late:
            emit[key] = _late_emitter(key, packers[key], publish, log, channels.outputs)
        return emit

    def handlers(self, core) -> Dict[str, Callable[[bytes, int], None]]:
        """``{input key: handler(raw CDR, receipt_ns)}`` of ``core``
        (:class:`~tire_traction.estimator.core.EstimatorCore`) for :attr:`inputs`."""
        by_key = {"wheel_speed": core.wheel, "ground_speed": core.ground,
                  "drawbar_force": core.force, "position": core.position}
        return {k: by_key[k] for k in self.inputs}

    # ------------------------------------------------------------------ diagnostics
    def diagnostics_cdr(self, statuses, stamp_ns: int) -> bytes:
        """The ``DiagnosticArray`` CDR of the core's statuses
        (:class:`~tire_traction.estimator.outputs.Status`), stamped ``stamp_ns``, each named
        ``<fqn>: <name>`` with the node's fully qualified name as hardware id."""
        return self._pack_diag(stamp_ns, statuses)


def log_status(writer):
    """The ``logging`` diagnostic status of a live log (a
    :class:`~tire_traction.bagio.writer.BagWriter`, or None: ``log_enabled`` is false): OK
    while it writes, WARN once records were dropped (the disk slower than the input), ERROR
    once it stopped; values path, messages, queued, dropped (and the error).  A
    :class:`~tire_traction.estimator.outputs.Status`."""
    from .outputs import LEVEL_ERROR, LEVEL_OK, LEVEL_WARN, Status
    w = writer
    if w is not None and w.error:
        level, msg = LEVEL_ERROR, f"logging stopped: {w.error}"
    elif w is not None and w.ok:
        level, msg = LEVEL_OK, "logging"
    elif w is None:
        level, msg = LEVEL_OK, "logging disabled (log_enabled is false)"
    else:
        level, msg = LEVEL_ERROR, "logging stopped"
    vals = [("path", w.path if w is not None else ""),
            ("messages", w.message_count if w is not None else 0),
            ("queued", w.pending if w is not None else 0),
            ("dropped", w.dropped if w is not None else 0)]
    if w is not None and w.dropped and level == LEVEL_OK:
        level, msg = LEVEL_WARN, (f"{w.dropped} log record(s) dropped: disk slower than "
                                  "the input")
    if w is not None and w.error:
        vals.append(("error", w.error))
    return Status("logging", level, msg, vals)


def _late_emitter(key, pack, publish, log, channels):
    def emit(stamp_ns, receipt_ns, *values):
        b = pack(stamp_ns, *values)
        ch = channels.get(key, -1)
        if log is not None and ch >= 0:
            log(ch, b, receipt_ns)
        pub = publish.get(key)
        if pub is not None:
            pub(b)
    return emit
