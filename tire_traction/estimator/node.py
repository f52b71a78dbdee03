"""The live estimator node ``tire_traction_estimator`` (``ros2 run tire_traction estimator``).

A thin rclpy shell, in the shape of ros2/demos' ``set_parameters_callback.py``: its
``__init__`` declares the parameters, subscribes to wheel speed, ground speed and drawbar
force (raw CDR, sensor-data QoS by default; first, so nothing is lost while the rest is
built) and adds its callbacks (pre-, on- and post-set parameter callbacks, the diagnostics
timer, the clock-jump watch).  The logic is in ROS-free parts chosen at construction: the
wiring of the run (topics, outputs, log channels, emitters, the ``/diagnostics`` encoding)
is a :class:`~tire_traction.estimator.session.Session`, the estimation an
:class:`~tire_traction.estimator.core.EstimatorCore`; the node only adapts them to rclpy
(publishers, its name resolver, QoS, clock, timer).  Topics, parameters and diagnostics:
docs/node.md.  ``main()`` and the command line are :mod:`tire_traction.estimator.main`.
"""

from __future__ import annotations

import collections
import math
import os
import sys
import threading
import time
from typing import Any, Dict, List, Optional

from rclpy.node import Node
from rclpy.parameter import Parameter

from ..config.node import NODE_NAME, NODE_PARAMETERS
from ..errors import ConfigurationError, ModelError, ParameterError
from .session import LogChannels, input_topics, log_status

__all__ = ['TractionEstimator', 'ConfigurationError', 'NODE_NAME', 'NODE_PARAMETERS',
           'make_executor']

#: ROS parameter type names, for the refusals
_TYPE_WORDS = {Parameter.Type.BOOL: 'a bool (true or false)', Parameter.Type.INTEGER: 'an integer',
               Parameter.Type.DOUBLE: 'a floating-point number', Parameter.Type.STRING: 'a string',
               Parameter.Type.STRING_ARRAY: 'a list of strings',
               Parameter.Type.NOT_SET: 'not set'}
#: inputs queued at start-up before the oldest is dropped (about 30 s of 3 x 1 kHz)
INTAKE_LIMIT = 100_000


def _message_class(msgtype: str):
    import importlib
    pkg, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


def _type_refusal(name: str, value, expected) -> str:
    given = _TYPE_WORDS.get(Parameter.Type.from_parameter_value(value), 'another type')
    return (f'parameter {name} = {value!r} is {given}, expected '
            f'{_TYPE_WORDS.get(expected, str(expected))}')


def _descriptor(spec):
    """The ``ParameterDescriptor`` of a :class:`~tire_traction.config.spec.ParamSpec`: its
    type, description (with the unit), read-only unless live, the ROS range of a bounded
    number (the closed hull of the spec's: strict ends are
    :func:`~tire_traction.config.spec.check_value`'s) and what is allowed, in words."""
    from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                    ParameterType)
    ros_type = {'double': ParameterType.PARAMETER_DOUBLE,
                'integer': ParameterType.PARAMETER_INTEGER,
                'bool': ParameterType.PARAMETER_BOOL, 'string': ParameterType.PARAMETER_STRING,
                'string_array': ParameterType.PARAMETER_STRING_ARRAY}[spec.type]
    unit = f' [{spec.unit}]' if spec.unit and spec.unit != '-' else ''
    d = ParameterDescriptor(name=spec.name, description=spec.description + unit,
                            type=ros_type, read_only=spec.read_only)
    if spec.choices:
        d.additional_constraints = spec.range_text()
    elif spec.bounded:
        lo = -math.inf if spec.min_value is None else spec.min_value
        hi = math.inf if spec.max_value is None else spec.max_value
        if spec.type == 'integer':
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                         to_value=float(hi), step=0.0)]
        d.additional_constraints = f'allowed {spec.range_text()}'
    elif spec.type == 'string_array':
        d.additional_constraints = f'a list of {spec.items}' + (
            ' (or one comma-separated string)' if spec.comma_list else '')
    return d


def _sim_time_refusal(exc: Exception) -> Optional[ConfigurationError]:
    """rclpy's ``ParameterException`` for a ``use_sim_time`` of the wrong type (its
    ``TimeSource`` declares it while the node is created) as a :class:`ConfigurationError`
    naming the parameter, the value and the type expected; None for any other exception."""
    from rclpy.exceptions import ParameterException
    if not isinstance(exc, ParameterException):
        return None
    import re
    m = re.match(r"Trying to set parameter '([^']*)' to '(.*)' of type '(\w+)', "
                 r"expecting type '(\w+)'", str(exc))
    if m is None:
        return ConfigurationError(f'parameter {str(exc)}')
    name, value, given, want = m.groups()
    words = {t.name: w for t, w in _TYPE_WORDS.items()}
    return ConfigurationError(f'parameter {name} = {value!r} is {words.get(given, given)}, '
                              f'expected {words.get(want, want)}', name)


class _Intake:
    """The inputs taken while the node is being built (start-up): the subscriptions exist
    before the core, the model and the log, and a thread spins them on an executor of their
    own, queueing ``(input key, raw CDR, receipt time [ns])`` in arrival order.  The node
    hands the queue to the log and the core, in that order and with those receipt times, once
    they exist (:meth:`TractionEstimator._go_live`), so what the core computes does not depend
    on when it was ready."""

    def __init__(self, node: Node):
        self.queue: collections.deque = collections.deque()
        self.dropped = 0
        self.qos_events: List[tuple] = []
        self._node = node
        self._stop = threading.Event()
        self._ex = make_executor('events', context=node.context)
        self._ex.add_node(node)
        # the build holds the GIL most of the time: hand it to the intake thread sooner
        # (default 5 ms), so a burst (8 000 msg/s) never fills the subscriptions' history
        self._interval = sys.getswitchinterval()
        sys.setswitchinterval(min(self._interval, 0.0005))
        self._thread = threading.Thread(target=self._spin, name='tire_traction-intake',
                                        daemon=True)
        self._thread.start()

    def callback(self, key: str, now):
        queue, append = self.queue, self.queue.append

        def cb(raw, _k=key):
            if len(queue) < INTAKE_LIMIT:
                append((_k, raw, now()))
            else:
                self.dropped += 1
        return cb

    def _spin(self) -> None:
        try:
            while not self._stop.is_set():
                self._ex.spin_once(timeout_sec=0.1)
        except Exception:          # the context shut down under us (a signal): stop taking
            pass

    def stop(self) -> None:
        """Stop taking inputs (bounded: the guard condition wakes the executor)."""
        if self._ex is None:
            return
        self._stop.set()
        self._ex.wake()
        self._thread.join(timeout=5.0)
        sys.setswitchinterval(self._interval)
        self._ex.remove_node(self._node)
        self._node.executor = None
        try:
            self._ex.shutdown(timeout_sec=0.0)
        except Exception:
            pass
        self._ex = None


class TractionEstimator(Node):
    """Live slip, predicted and measured net traction and efficiency, MCAP log, diagnostics.

    Constructible with any ``rclpy.node.Node`` keyword argument (``context=``,
    ``parameter_overrides=``, ``namespace=``), and ``log_encoder``: the MCAP file layer of
    its log, ``'fast'`` (default) or ``'mcap'`` (:class:`~tire_traction.bagio.writer.BagWriter`'s
    ``encoder``; the bench measures both).  Raises :class:`ConfigurationError` for an
    unknown parameter override, a value of the wrong type, out of range (NaN, inf) or
    outside its choices, or a model parameter set that does not validate.

    Start-up order (docs/node.md, "Start-up"): the node's own parameters (topics, types,
    QoS) are declared and the inputs subscribed first; the inputs that arrive while the
    rest is built (the model and identification modules imported, the model solved, the
    log opened) are queued and handed to the log and the core when they are ready.
    """

    def __init__(self, *, log_encoder: str = 'fast', **kwargs):
        self._log_encoder = log_encoder
        # set before rclpy's Node.__init__, which may fail (use_sim_time) or call back
        self._finished = False
        self.core = None
        services = kwargs.pop('start_parameter_services', True)
        try:
            super().__init__(NODE_NAME, start_parameter_services=False, **kwargs)
        except Exception as exc:     # use_sim_time of the wrong type: rclpy's TimeSource
            refusal = _sim_time_refusal(exc)
            if refusal is None:
                raise
            raise refusal from None
        self._own_rejection = False
        self._pending = None
        self._writer = None
        self._intake = None
        self.session = None
        self._ch = LogChannels()
        self._clock = self.get_clock()
        # declare: the node's own parameters (topics, types, QoS) ...
        self._declare_node()
        self._sim = bool(self._pget('use_sim_time'))
        self._set_now(self._sim)
        # ... subscribe: from here on every input is queued ...
        self._subscribe()
        try:
            # ... the rest declared and built (session, publishers, log, core), then the
            # queue handed to the log and the core
            self._build()
            self._go_live()
        except BaseException:
            if self._intake is not None:
                self._intake.stop()
                self._intake = None
            raise
        # callbacks: a parameter change is coerced (pre-set), validated and solved by the
        # core (on-set: nothing applied yet) and applied (post-set), as in ros2/demos'
        # set_parameters_callback.py; then the diagnostics timer and the clock-jump watch
        self.add_pre_set_parameters_callback(self._coerce_parameters)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        if services:
            from rclpy.parameter_service import ParameterService
            self._parameter_service = ParameterService(self)
        self._start_timers()

    def _subscribe(self) -> None:
        """The input subscriptions (raw CDR), first, with the intake queue as callback."""
        from rclpy.event_handler import SubscriptionEventCallbacks
        from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
        g = self._pget
        self._in_qos = QoSProfile(
            history=qos_profile_sensor_data.history, depth=int(g('qos_depth')),
            reliability=(ReliabilityPolicy.RELIABLE if g('qos_reliability') == 'reliable'
                         else ReliabilityPolicy.BEST_EFFORT),
            durability=qos_profile_sensor_data.durability)
        # the topics, resolved (and remapped) as the node resolves names; the position
        # (docs/field.md) with a position_topic
        self._inputs = input_topics({n: g(n) for n in NODE_PARAMETERS}, self.resolve_topic_name)
        self._topics = {k: t.name for k, t in self._inputs.items()}
        self._intake = intake = _Intake(self)
        self._subs = {}
        for key, t in self._inputs.items():
            ev = SubscriptionEventCallbacks(
                incompatible_qos=lambda info, _k=key: self._incompatible(_k, info))
            self._subs[key] = self.create_subscription(
                _message_class(t.msgtype), t.name, intake.callback(key, self._now),
                self._in_qos, raw=True, event_callbacks=ev)

    def _build(self) -> None:
        """Everything but the subscriptions: the model, vehicle and identification
        parameters, the publishers, the log, the core (the model solved)."""
        from ..config import IDENTIFY_PARAMETERS, PARAMETERS
        from .core import EstimatorCore
        from .outputs import OUTPUTS
        from .session import Session
        self._declare_model()
        g = self._pget
        names = list(PARAMETERS) + list(NODE_PARAMETERS) + list(IDENTIFY_PARAMETERS)
        params = {n: self.get_parameter(n).value for n in names}
        params.update(self._vehicle_values())
        self._check_dependencies(params)
        self._validate_declared(params)
        self._out_qos = out_qos = self._output_qos()
        self.session = session = Session(params, self._inputs, namespace=self.get_namespace(),
                                         node_name=self.get_name(),
                                         resolve=self.resolve_topic_name)

        # publishers, one per output of the session (the tractor's too with vehicle.kind:
        # tractor; those of identify.enabled / advice.enabled when enabled, also later, live)
        self._pubs = {}
        for key, t in session.outputs.items():
            self._pubs[key] = self.create_publisher(_message_class(t.msgtype),
                                                    OUTPUTS[key].topic, out_qos)
        self._publish = {k: p.publish for k, p in self._pubs.items()}
        from diagnostic_msgs.msg import DiagnosticArray
        from .session import DIAGNOSTICS_TOPIC
        self._pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)

        # logging (before the core: the inputs' channels are needed by the callbacks)
        self._log_reason = 'log_enabled is false'
        if g('log_enabled'):
            self._start_log()
        w = self._writer
        emit = session.emitters(self._publish, w.write if w is not None else None, self._ch,
                                live=True)
        try:
            self.core = EstimatorCore(params, emit, session.input_names())
        except ConfigurationError as exc:   # e.g. tractor mode without axle.rear.joints
            self._refuse(str(exc), exc.name)
        if self.core.model is None:
            self.get_logger().error(f'model parameters rejected at start-up: '
                                    f'{self.core.model_error}; no predictions until a valid '
                                    'set is given')

    def _output_qos(self):
        from rclpy.qos import QoSProfile
        return QoSProfile(depth=int(self._pget('output_qos_depth')))

    def _go_live(self) -> None:
        """The intake queue into the log and the core, in arrival order: first while the
        intake still takes inputs (the subscriptions' history never fills while the queue
        is worked off), then, once it is empty, the intake stopped, what came meanwhile, and
        the subscriptions' callbacks switched to the live ones (nothing spins in between: no
        input is lost or reordered)."""
        intake = self._intake
        core = self.core
        w = self._writer
        handlers = self.session.handlers(core)
        write = w.write if w is not None else None
        chans = {k: self._ch.inputs.get(k, -1) for k in handlers}
        queue, taken = intake.queue, 0
        for running in (True, False):
            while queue:
                key, raw, t = queue.popleft()
                if write is not None and chans[key] >= 0:
                    write(chans[key], raw, t)
                handlers[key](raw, t)
                taken += 1
            if running:
                intake.stop()
                self._take_waiting(queue)
        self._intake = None
        for key, info in intake.qos_events:
            self._incompatible(key, info)
        self._dropped_at_start = intake.dropped
        if intake.dropped:
            self.get_logger().warning(f'{intake.dropped} input(s) dropped at start-up (more '
                                      f'than {INTAKE_LIMIT} queued while the node was built)')
        now = self._now_ns
        for key, sub in self._subs.items():
            handler = handlers[key]
            ch = chans[key]
            if w is not None and ch >= 0:
                def cb(raw, _h=handler, _ch=ch, _w=w.write):
                    t = now()
                    _w(_ch, raw, t)
                    _h(raw, t)
            else:
                def cb(raw, _h=handler):
                    _h(raw, now())
            sub.callback = cb
        self._taken_at_start = taken

    def _take_waiting(self, queue) -> None:
        """Take what waits in the subscriptions once the intake executor has let go of them,
        as rclpy's executors take a message (``Subscription.handle.take_message``): an
        events executor counts a message when it arrives, so one that arrived before the
        hand-over but was not taken would never be announced to the next executor, which
        would then stay that many messages behind."""
        now = self._now
        for key, sub in self._subs.items():
            with sub.handle:
                while True:
                    got = sub.handle.take_message(sub.msg_type, sub.raw)
                    if got is None:
                        break
                    queue.append((key, got[0], now()))

    def _start_timers(self) -> None:
        """The diagnostics timer (steady clock), the clock-jump watch, the info line."""
        core, w = self.core, self._writer
        from rclpy.clock import Clock, ClockType
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._diag_timer = self.create_timer(float(self._pget('diagnostics_period_s')),
                                             self._publish_diagnostics, clock=steady)
        self._jump_handle = None
        self._watch_jumps()
        types = {k: t.msgtype for k, t in self._inputs.items()}
        topics = self._topics
        self.get_logger().info(
            f'estimating from {topics["wheel_speed"]} ({types["wheel_speed"]}), '
            f'{topics["ground_speed"]} ({types["ground_speed"]}), {topics["drawbar_force"]}; '
            f'model {"solved" if core.model is not None else "NOT solved"}; '
            f'log {w.path if w is not None and w.ok else self._log_reason}; '
            f'{self._taken_at_start} input(s) taken while starting')

    # ------------------------------------------------------------------ identify, advice
    def _ensure_feature_outputs(self) -> None:
        """Publishers (and log channels) of the optional outputs enabled now (live
        ``identify.enabled`` / ``advice.enabled``); their emitters exist since the start
        and look them up when they emit."""
        from ..config import IDENTIFY_PARAMETERS
        from .outputs import OUTPUTS
        params = {n: self._pget(n) for n in IDENTIFY_PARAMETERS}
        for key in self.session.enable(params):
            t = self.session.outputs[key]
            pub = self.create_publisher(_message_class(t.msgtype), OUTPUTS[key].topic,
                                        self._out_qos)
            self._pubs[key] = pub
            self._publish[key] = pub.publish
            w = self._writer
            if w is not None and w.ok:
                self.session.log_output(w, self._ch, key, self._out_qos)

    def finish(self) -> None:
        """The inputs end (the node stops): the online identifier closes its open pass and
        publishes (and logs) its last ``~/soil_estimate``; called once, before the log closes."""
        if self._finished or self.core is None:
            return
        self._finished = True
        try:
            self.core.finish(self._now())
        except Exception as exc:        # never in the way of a clean shutdown
            self.get_logger().error(f'identification finish failed: {exc}')

    # ------------------------------------------------------------------ parameters
    def _declare(self, name: str, value, d, allowed: str = '') -> None:
        """``declare_parameter`` with rclpy's refusals (wrong type, out of range: every double
        parameter has finite bounds, so NaN and inf are out of range) turned into
        :class:`ConfigurationError` naming the parameter, its value and what is allowed."""
        from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
        given = self._parameter_overrides.get(name)
        try:
            self.declare_parameter(name, value, d)
        except InvalidParameterTypeException:
            self._refuse(_type_refusal(name, given.value, Parameter.Type(d.type)), name)
        except InvalidParameterValueException as exc:
            reason = '' if allowed else ' (' + str(exc).split('Reason: ', 1)[-1].rsplit(
                ': ', 1)[0] + ')'
            self._refuse(f'parameter {name} = {given.value if given else value!r} is out of '
                         f'range{" " + allowed if allowed else ""}{reason}', name)

    def _declare_specs(self, specs, overrides) -> None:
        """Declare each parameter of ``specs`` (name -> ParamSpec) with its descriptor
        (:func:`_descriptor`).  An unset default (``axle.*.tyre.*``, ``axle.*.joints``, ...:
        rclpy's "not set") and an empty string array (``identify.parameters``: rclpy cannot
        type ``[]``) are declared by type; the empty array is then set to ``[]`` unless an
        override gives it.  An override's integer for a double is taken as the double, a
        string for a comma-list string array as the list."""
        for name, spec in specs.items():
            d = _descriptor(spec)
            if spec.type == 'double':
                self._coerce_override(overrides, name, float)
            elif spec.comma_list:
                self._coerce_list_override(overrides, name)
            value = spec.default_value()
            by_type = value is None or value == []
            self._declare(name, Parameter.Type(d.type) if by_type else value, d,
                          spec.range_text(unit=False))
            if value == [] and name not in overrides:
                self.set_parameters([Parameter(name, Parameter.Type.STRING_ARRAY, [])])

    def _declare_node(self) -> None:
        """The node's own parameters (:data:`NODE_PARAMETERS`: topics, types, QoS, log):
        declared first, before the subscriptions, which they configure; a value outside its
        choices is refused here (:func:`~tire_traction.config.spec.check_value`)."""
        from ..config.spec import check_value
        self._declare_specs(NODE_PARAMETERS, self._parameter_overrides)
        try:
            for name, spec in NODE_PARAMETERS.items():
                check_value(spec, self.get_parameter(name).value, strict=True)
        except ParameterError as exc:
            self._refuse(str(exc), exc.name)

    def _declare_model(self) -> None:
        """The model, vehicle and identification parameters; then any override that names
        no declared parameter is refused."""
        from ..config import (ALL_PARAMETERS, IDENTIFY_PARAMETERS, PARAMETERS,
                              VEHICLE_PARAMETERS, unknown_message)
        overrides = self._parameter_overrides
        for specs in (PARAMETERS, VEHICLE_PARAMETERS, IDENTIFY_PARAMETERS):
            self._declare_specs(specs, overrides)
        # rclpy ignores overrides of undeclared parameters (a typo in a params file would go
        # unnoticed and the default would run): refuse to start, naming the parameter
        unknown = sorted(n for n in overrides if not self.has_parameter(n))
        if unknown:
            parts = [unknown_message(n, list(ALL_PARAMETERS)).replace('unknown parameter ', '')
                     for n in unknown]
            self._refuse(f'unknown parameter{"s" if len(unknown) > 1 else ""} '
                         f'{", ".join(parts)} for node {self.get_name()}', unknown[0])

    def _validate_declared(self, params) -> None:
        """The declared values checked as ``tire-traction estimate`` checks a params file
        (:func:`tire_traction.config.validate_parameters`: types, ranges, choices, the model's,
        vehicle's and identification's rules): refused, the node does not start."""
        from ..config import validate_parameters
        try:
            validate_parameters(params)
        except ParameterError as exc:
            self._refuse(str(exc), exc.name)

    def _vehicle_values(self) -> Dict[str, Any]:
        """The vehicle parameters that are set (unset ones are left out: they inherit)."""
        from rclpy.exceptions import ParameterUninitializedException
        from ..config import VEHICLE_PARAMETERS
        out = {}
        for name in VEHICLE_PARAMETERS:
            try:
                out[name] = self.get_parameter(name).value
            except ParameterUninitializedException:
                continue
        return out

    def _refuse(self, message: str, name: Optional[str] = None) -> None:
        """Stop the intake, close the log, destroy the half-built node and raise
        :class:`ConfigurationError` (``main`` prints it as the one line on stderr)."""
        if self._intake is not None:
            self._intake.stop()
            self._intake = None
        self.close_log()
        Node.destroy_node(self)
        raise ConfigurationError(message, name)

    def _check_dependencies(self, params) -> None:
        """Fail loudly at start when a package the configuration needs is missing (rosdep
        installs only what package.xml lists; a missing one would stop logging silently)."""
        need = []
        if params.get('log_enabled'):
            need += [('mcap', 'python3-mcap'), ('rosbags', 'rosbags (pip)')]
            comp = params.get('log_compression')
            if comp == 'zstd':
                need.append(('zstandard', 'python3-zstandard'))
            elif comp == 'lz4':
                need.append(('lz4', 'python3-lz4'))
        need += [('mcap_ros2', 'mcap-ros2-support (pip)')]
        import importlib.util
        missing = [(m, key) for m, key in need if importlib.util.find_spec(m) is None]
        if missing:
            self._refuse('missing Python package(s) this configuration needs: '
                         + ', '.join(f'{m} (install: {key})' for m, key in missing)
                         + '; or run with -p log_enabled:=false')

    @staticmethod
    def _coerce_override(overrides, name, typ) -> None:
        """A params file's ``k: 55`` (integer) for a double parameter is taken as 55.0."""
        p = overrides.get(name)
        if p is not None and p.type_ == Parameter.Type.INTEGER:
            overrides[name] = Parameter(name, Parameter.Type.DOUBLE, typ(p.value))

    @staticmethod
    def _coerce_list_override(overrides, name) -> None:
        """``-p identify.parameters:=soil.k,soil.n`` (a string) for a comma-list string
        array is taken as the list; so is any other list (its items as strings).  An empty
        one (``[]``, which rcl gives untyped) is the default's ``[]``: the override goes."""
        p = overrides.get(name)
        if p is None or p.type_ == Parameter.Type.STRING_ARRAY:
            return
        v = p.value
        if isinstance(v, str):
            v = [x.strip() for x in v.split(',') if x.strip()]
        elif isinstance(v, (list, tuple)) or v is None:
            v = [str(x) for x in (v or [])]
        else:
            return                      # a number or a bool: refused as the wrong type
        if v:
            overrides[name] = Parameter(name, Parameter.Type.STRING_ARRAY, v)
        else:
            del overrides[name]

    def _pget(self, name):
        return self.get_parameter(name).value

    def _coerce_parameters(self, parameters):
        """Pre-set callback: integers given for double parameters become doubles."""
        from rclpy.parameter import Parameter
        out = []
        for p in parameters:
            if p.type_ == Parameter.Type.INTEGER and self.has_parameter(p.name) and \
                    self._is_double(p.name):
                p = Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
            out.append(p)
        return out

    def _is_double(self, name: str) -> bool:
        from ..config import ALL_PARAMETERS
        spec = ALL_PARAMETERS.get(name)
        if spec is not None:            # may be unset (no value to ask the type of)
            return spec.type == 'double'
        return self.get_parameter(name).type_ == Parameter.Type.DOUBLE

    def _validate_parameters(self, parameters):
        """On-set callback: validate and solve (nothing is applied here)."""
        from rcl_interfaces.msg import SetParametersResult
        changes = {p.name: p.value for p in parameters}
        try:
            self._pending = (self.core.propose(changes), changes)
        except (ParameterError, ModelError) as exc:
            reason = f'{type(exc).__name__}: {exc}'
            self._own_rejection = True
            self.core.reject(reason)
            self.get_logger().warning(f'parameter change rejected: {reason}')
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters) -> None:
        """Post-set callback: apply what the on-set callback validated."""
        pending, self._pending = self._pending, None
        if pending is None:
            return
        proposal, changes = pending
        self.core.apply(proposal, changes)
        if proposal.identify is not None:
            self._ensure_feature_outputs()
        if 'use_sim_time' in changes:
            self._sim = bool(changes['use_sim_time'])
            self._set_now(self._sim)
            self._watch_jumps()

    def _count_refusals(self, results) -> None:
        """rclpy's own refusals (range, type, read-only) count as rejected changes too."""
        for r in results:
            if not r.successful:
                if not self._own_rejection:
                    self.core.reject(r.reason)
                self._own_rejection = False

    def set_parameters(self, parameter_list):
        from rclpy.exceptions import ParameterNotDeclaredException
        try:
            results = super().set_parameters(parameter_list)
        except ParameterNotDeclaredException as exc:
            self.core.reject(f'not declared: {exc}')
            raise
        self._count_refusals(results)
        return results

    def set_parameters_atomically(self, parameter_list):
        from rclpy.exceptions import ParameterNotDeclaredException
        try:
            result = super().set_parameters_atomically(parameter_list)
        except ParameterNotDeclaredException as exc:
            self.core.reject(f'not declared: {exc}')
            raise
        self._count_refusals([result])
        return result

    def model_parameters(self) -> Dict[str, Any]:
        """The model parameter set in use (paper units)."""
        return self.core.model_parameters()

    # ------------------------------------------------------------------ time
    def _set_now(self, sim: bool) -> None:
        """The receipt clock: the node clock with use_sim_time (follows /clock), else
        ``time.time_ns`` (what the ROS_TIME clock reads without sim time, ~0.1 us instead of
        ~4.5 us for ``Clock.now()``)."""
        if sim:
            clock = self._clock
            self._now = lambda: clock.now().nanoseconds
        else:
            self._now = time.time_ns

    def _now_ns(self) -> int:
        return self._now()

    def _watch_jumps(self) -> None:
        """With use_sim_time, the ROS time-jump callback tells the core when /clock goes back."""
        from rclpy.clock import JumpThreshold
        from rclpy.duration import Duration
        if self._jump_handle is not None:
            try:
                self._jump_handle.unregister()
            except Exception:
                pass
            self._jump_handle = None
        if not self._sim:
            return
        th = float(self._pget('clock_jump_threshold_s'))
        self._jump_handle = self._clock.create_jump_callback(
            JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-int(th * 1e9)),
                          on_clock_change=True),
            post_callback=self._on_jump)

    def _on_jump(self, jump) -> None:
        self.core.clock_jump(self._clock.now().nanoseconds,
                             f'ROS time jumped back {-jump.delta.nanoseconds / 1e9:.3f} s'
                             if jump.delta.nanoseconds < 0 else 'ROS time source changed')

    # ------------------------------------------------------------------ QoS events
    def _incompatible(self, key: str, info) -> None:
        if self._intake is not None:        # starting: counted when the core exists
            self._intake.qos_events.append((key, info))
            return
        from rclpy.qos import QoSPolicyKind
        try:
            policy = QoSPolicyKind(info.last_policy_kind).name.lower()
        except Exception:
            policy = str(info.last_policy_kind)
        self.core.count_incompatible_qos(key, policy)
        self.get_logger().warning(f'input {key}: a publisher with incompatible QoS '
                                  f'({policy}) on {self._topics[key]}')

    # ------------------------------------------------------------------ logging
    def _start_log(self) -> None:
        """The MCAP log (``log_dir``): a new run directory, the session's channels."""
        from ..bagio.writer import BagWriter
        g = self._pget
        log_dir = os.path.expanduser(g('log_dir'))
        w = BagWriter(log_dir, prefix='tire_traction', compression=g('log_compression'),
                      flush_period_s=float(g('log_flush_period_s')),
                      custom_data=self.session.custom_data(), on_error=self._on_log_error,
                      encoder=self._log_encoder)
        self._writer = w
        if not w.open():
            return
        self._ch = self.session.open_log(w, self._in_qos, self._out_qos)
        if w.ok:
            self._log_reason = w.path

    def _on_log_error(self, reason: str) -> None:
        self._log_reason = f'logging stopped: {reason}'
        self.get_logger().error(self._log_reason + ' (estimation goes on)')

    @property
    def log_path(self) -> Optional[str]:
        """The run's rosbag2 directory, or None when not logging."""
        w = self._writer
        return w.path if w is not None else None

    @property
    def log_error(self) -> Optional[str]:
        w = self._writer
        return w.error if w is not None else None

    def close_log(self) -> None:
        """Finish the MCAP log (summary, footer, metadata.yaml closed: true)."""
        w = self._writer
        if w is not None:
            w.close()

    def destroy_node(self):
        self.finish()
        self.close_log()
        return super().destroy_node()

    # ------------------------------------------------------------------ diagnostics
    def _diagnostics_cdr(self):
        """``(DiagnosticArray CDR, stamp [ns])``: the core's statuses and the log's, now."""
        stamp = self._clock.now().nanoseconds
        statuses = self.core.statuses() + [log_status(self._writer)]
        return self.session.diagnostics_cdr(statuses, stamp), stamp

    def diagnostics(self):
        """The ``DiagnosticArray`` published on /diagnostics every period, built now."""
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.serialization import deserialize_message
        return deserialize_message(self._diagnostics_cdr()[0], DiagnosticArray)

    def _publish_diagnostics(self) -> None:
        self.core.poll(receipt_ns=self._now())   # the identifier: inputs stopped? (25 s)
        cdr, stamp = self._diagnostics_cdr()
        self._pub_diag.publish(cdr)
        w = self._writer
        if w is not None and w.ok:
            w.write(self._ch.diagnostics, cdr, stamp)


def make_executor(kind: str = 'events', context=None):
    """The executor main() uses: EventsExecutor (default, measured fastest) or single."""
    if kind == 'single':
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor(context=context)
    from rclpy.experimental import EventsExecutor
    return EventsExecutor(context=context)
