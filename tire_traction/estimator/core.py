"""The estimation core: timestamped input messages in, slip, predictions, measured values and
diagnostics out.  No ROS import: the live node (:mod:`.node`) and ``tire-traction estimate``
(:mod:`.offline`) both run this code, so a recorded run gives the outputs the node would
have given.

Inputs are the raw CDR bytes of each message with its receipt time (the node clock, or a
bag's log time), handed to :meth:`EstimatorCore.wheel`, :meth:`~EstimatorCore.ground` and
:meth:`~EstimatorCore.force`.  Outputs go to the ``emit`` functions given at construction
(:mod:`.outputs`), at the stamp of the input they are computed at.

Pairing rule (docs/node.md "Alignment")
---------------------------------------
One output set per sample of the *reference* speed signal (``slip_reference``: the ground
speed by default, usually the slower sensor: radar or GNSS at 10-20 Hz against a 50-100 Hz
wheel encoder).  The other speed signal, and the drawbar force for the measured values, are
evaluated at the reference stamp t:

1. a sample stamped exactly t: its value;
2. else, with samples a < t < b: linear interpolation between them when b - a is at most
   ``interpolation_span_s`` (0.1 s);
3. else the nearer of a and b when it is within ``sync_tolerance_s`` (0.02 s);
4. else no output for that reference sample (counted ``unmatched``).

A reference sample waits until the other signal has a sample stamped at or after t (or
until it is ``horizon_s`` behind the newest stamp: then it is dropped, counted).  The outputs
are therefore a function of the stamps and values alone, not of the order in which the three
topics happen to arrive.  Every input sample is counted as used (it served an output) or
unused (it was dropped without serving one).

Stamps and clock jumps
----------------------
Per input: a stamp equal to the newest is a duplicate (dropped); an older one is out of
order (processed); one more than 1 s ahead of the receipt time is a future stamp (processed,
not taken as the reference).  A stamp more than ``clock_jump_threshold_s`` older than the
newest of its input is a *regression*: the input's new samples are held back, and when every
active input has regressed the core declares a clock jump: everything waiting to be paired is
cleared, ``clock_jumps`` is counted, and the held samples are processed in the new time line.
Nothing is ever paired across a jump.  A regression of one input alone that lasts
``clock_jump_threshold_s`` (receipt time) resets that input only (``stamp_resets``).
:meth:`EstimatorCore.clock_jump` declares a jump directly (the node's ROS time-jump callback
with ``use_sim_time``).

Tractor mode (``vehicle.kind: tractor``, docs/tractor.md)
-------------------------------------------------------
The wheel JointState carries the joints of both axles (``axle.rear.joints``,
``axle.front.joints``); each wheel sample becomes (rear omega, input power of the driven
axles, front omega), paired with the ground speed by the same rule.  At each reference
stamp: the rear slip from the rear wheels (published on ``~/slip`` and
``~/axle/rear/slip``), the front slip from the front wheels where they are measured, else
from the lead for a driven front axle (``~/axle/front/slip``).  The tractor's prediction
(:meth:`tire_traction.model.vehicle.TractorModel.evaluate_one`) is emitted

* with ``vehicle.weight_transfer: measured`` (default) when the drawbar force at that stamp
  is settled, by the same rule as the measured values: the axle loads follow from the
  measured pull; where there is no force sample for the stamp (unmatched, or dropped
  ``horizon_s`` behind), from the fixed point on the predicted pull;
* with ``predicted``: at once, the fixed point on the predicted pull.

Either way every output is still a function of the stamps and values only.

Online soil identification and slip advice (``identify.*``, ``advice.*``)
------------------------------------------------------------------------
docs/identification.md §10: :class:`tire_traction.estimator.soil.SoilWiring`, built only
when ``identify.enabled`` or ``advice.enabled`` is true; it hooks in by instance attributes
(``_dispatch``, ``_emit_slip`` / ``_emit_tractor``, ``_out_slip``, ``_out_mnt``), so with
both off the per-message path is unchanged.  Its outputs (``soil_estimate``,
``optimal_slip``) and the switch of the predictions (``identify.apply``) are stamp-driven
too.  :meth:`EstimatorCore.poll` (each diagnostics period) and :meth:`EstimatorCore.finish`
(the end of the inputs) close the identifier's last pass.
"""
from __future__ import annotations

import bisect
import collections
import math
import time
from array import array
from dataclasses import dataclass
from typing import Any, Callable, Dict, List, Mapping, Optional

from ..analysis.slip import SlipStatus, slip_ratio
from ..config import (IDENTIFY_PARAMETERS, NODE_PARAMETERS, PARAMETERS, VEHICLE_PARAMETERS,
                      build_model, build_tractor, identify_defaults, identify_settings,
                      is_tractor, validate, validate_vehicle)
from ..config.node import DEFAULT_ROLLING_RADIUS_M, LIVE_NODE_PARAMETERS, node_values
from ..config.spec import check_value
from ..errors import ConfigurationError, ModelError, ParameterError, SignalError
from ..model.vehicle import front_slip_from_lead
from ..signals import WheelGroups, make_decoder
from .inputs import INPUTS, input_types
from .outputs import LEVEL_ERROR, LEVEL_OK, LEVEL_STALE, LEVEL_WARN, Status

__all__ = ["EstimatorCore", "CoreSettings", "Proposal", "INPUTS", "LIVE_NODE_PARAMETERS",
           "READ_ONLY_VEHICLE_PARAMETERS"]

#: input key -> signal
_WHEEL, _GROUND, _FORCE = 0, 1, 2

#: vehicle parameters that need a restart (the others apply live)
READ_ONLY_VEHICLE_PARAMETERS = tuple(n for n, s in VEHICLE_PARAMETERS.items() if s.read_only)

_LATENCY_RING = 256
_RETAIN = 1_000_000_000     # partner samples kept behind the newest reference stamp [ns]
_FUTURE_NS = 1_000_000_000
#: partner samples are pruned in batches: only once this many are older than needed (a
#: one-sample prune per message was a third of the core's time at 3 kHz: three list
#: memmoves of the whole 1-s buffer each)
_PRUNE_BATCH = 32
_OK = SlipStatus.OK
#: and ``_prune`` runs every this many samples (buffers and the waiting lists hold at most
#: that many more; counters of dropped samples move that much later)
_PRUNE_EVERY = 8
_MIN, _MAX = -(1 << 62), 1 << 62


@dataclass(frozen=True)
class CoreSettings:
    """The node parameters the core uses (SI units), from a parameter dict."""

    rolling_radius_m: float = DEFAULT_ROLLING_RADIUS_M
    sync_tolerance_s: float = 0.02
    interpolation_span_s: float = 0.1
    smoothing_window: int = 1
    stale_timeout_s: float = 0.5
    wheel_type: str = "joint_state"
    ground_type: str = "twist"
    wheel_joints: tuple = ()
    slip_reference: str = "ground"
    clock_jump_threshold_s: float = 1.0
    horizon_s: float = 5.0

    @classmethod
    def from_params(cls, p: Mapping[str, Any]) -> "CoreSettings":
        def g(name):
            return p.get(name, NODE_PARAMETERS[name].default)
        joints = g("wheel_joint")
        joints = tuple(j.strip() for j in joints.split(",") if j.strip()) \
            if isinstance(joints, str) else tuple(joints)
        return cls(rolling_radius_m=float(g("rolling_radius_m")),
                   sync_tolerance_s=float(g("sync_tolerance_s")),
                   interpolation_span_s=float(g("interpolation_span_s")),
                   smoothing_window=int(g("smoothing_window")),
                   stale_timeout_s=float(g("stale_timeout_s")),
                   wheel_type=str(g("wheel_speed_type")),
                   ground_type=str(g("ground_speed_type")),
                   wheel_joints=joints,
                   slip_reference=str(g("slip_reference")),
                   clock_jump_threshold_s=float(g("clock_jump_threshold_s")))


@dataclass
class Proposal:
    """A validated, solved parameter change, waiting to be applied (:meth:`apply`)."""

    params: Dict[str, Any]
    model: Any
    model_changed: bool
    solve_ms: float
    vehicle_params: Optional[Dict[str, Any]] = None   #: validated; None: unchanged
    tractor: Any = None                               #: the TractorModel (tractor mode)
    #: ``identify.*`` / ``advice.*``: (all values, (IdentifySettings, AdviceSettings));
    #: None: unchanged
    identify: Any = None


class _Input:
    """Counters of one input (all reported in /diagnostics)."""

    __slots__ = ("name", "topic", "count", "window_count", "window_start", "last_rx",
                 "last_stamp", "decode_errors", "last_problem", "dropped_nonfinite",
                 "nonfinite_since", "duplicates", "out_of_order", "future", "used", "unused",
                 "unmatched", "lat", "lat_i", "lat_n", "incompatible_qos", "regressed_at",
                 "new_last", "stamp_resets", "pre_jump_dropped", "ceiling", "problem_since")

    def __init__(self, name: str, topic: str, steady: float):
        self.name = name
        self.topic = topic
        self.count = 0
        self.window_count = 0
        self.window_start = steady
        self.last_rx = None
        self.last_stamp = None
        self.decode_errors = 0
        self.last_problem = ""
        self.problem_since = 0
        self.dropped_nonfinite = 0
        self.nonfinite_since = 0
        self.duplicates = 0
        self.out_of_order = 0
        self.future = 0
        self.used = 0
        self.unused = 0
        self.unmatched = 0
        self.lat = array("d", bytes(8 * _LATENCY_RING))
        self.lat_i = 0
        self.lat_n = 0
        self.incompatible_qos: Dict[str, int] = {}
        self.regressed_at = None        # receipt time [ns] of the first regressed sample
        self.new_last = None            # newest stamp of the held (regressed) samples
        self.stamp_resets = 0
        self.pre_jump_dropped = 0
        self.ceiling = False            # after clock_jump(): stamps far ahead are pre-jump

    def latency_median(self) -> float:
        n = self.lat_n
        if not n:
            return math.nan
        v = sorted(self.lat[:n])
        return 0.5 * (v[(n - 1) // 2] + v[n // 2])


class _Series:
    """Samples of one signal kept sorted by stamp, with a 'used' flag each; ``inp.used``
    counts the samples that served an output, ``inp.unused`` those dropped without."""

    __slots__ = ("t", "v", "u", "inp")

    def __init__(self, inp=None):
        self.t: List[int] = []
        self.v: List[Any] = []
        self.u: List[bool] = []
        self.inp = inp

    def mark(self, i: int) -> None:
        if not self.u[i]:
            self.u[i] = True
            if self.inp is not None:
                self.inp.used += 1

    def add(self, t: int, v) -> None:
        ts = self.t
        if not ts or t > ts[-1]:
            ts.append(t)
            self.v.append(v)
            self.u.append(False)
        else:
            i = bisect.bisect_left(ts, t)
            ts.insert(i, t)
            self.v.insert(i, v)
            self.u.insert(i, False)

    def prune(self, lim: int) -> int:
        """Drop samples stamped < lim (keeping the newest); the number of unused dropped."""
        ts = self.t
        if len(ts) < 2 or ts[0] >= lim:
            return 0
        k = min(bisect.bisect_left(ts, lim), len(ts) - 1)
        unused = k - sum(self.u[:k])
        del ts[:k], self.v[:k], self.u[:k]
        return unused

    def clear(self) -> int:
        unused = len(self.t) - sum(self.u)
        self.t.clear()
        self.v.clear()
        self.u.clear()
        return unused


_WAIT = object()     # the partner has no sample at or after t yet
_AFTER = object()    # only samples after t, the first too far: an earlier one may come late
_NONE = object()     # no value at t (gap too large, nearest too far)


def _at(series: _Series, t: int, tol: int, span: int):
    """The value of ``series`` at stamp t by the pairing rule, or _WAIT / _NONE; marks the
    samples it uses; returns (value, offset of the nearest sample used [ns])."""
    ts = series.t
    n = len(ts)
    if not n or ts[-1] < t:
        return _WAIT, 0
    i = bisect.bisect_left(ts, t)
    if ts[i] == t:
        series.mark(i)
        return series.v[i], 0
    if i == 0:
        d = ts[0] - t
        if d <= tol:
            series.mark(0)
            return series.v[0], d
        return _AFTER, 0
    ta, tb = ts[i - 1], ts[i]
    if tb - ta <= span:
        series.mark(i - 1)
        series.mark(i)
        va, vb = series.v[i - 1], series.v[i]
        lam = (t - ta) / (tb - ta)
        off = min(t - ta, tb - t)
        if type(va) is float:
            return va + (vb - va) * lam, off
        return tuple(a + (b - a) * lam for a, b in zip(va, vb)), off
    da, db = t - ta, tb - t
    if da <= db and da <= tol:
        series.mark(i - 1)
        return series.v[i - 1], da
    if db < da and db <= tol:
        series.mark(i)
        return series.v[i], db
    return _NONE, 0


class EstimatorCore:
    """Slip, predicted and measured net traction and efficiency, and every diagnostic counter,
    from the raw input messages.

    Parameters
    ----------
    params : mapping
        Model parameters (``tire_traction.config.PARAMETERS`` names) and node parameters
        (``NODE_PARAMETERS`` names); missing ones take their defaults.
    emit : mapping
        ``{output key: emit(stamp_ns, receipt_ns, *values)}`` (:mod:`.outputs`); a missing
        key is not produced.
    topics : mapping, optional
        ``{input key: resolved topic name}``, for the diagnostics.
    clock : callable, optional
        Steady seconds for rates and staleness (default ``time.monotonic``); the offline path
        passes the receipt time instead, so its diagnostics are reproducible.

    Raises
    ------
    ConfigurationError
        A node parameter outside its choices.  A model parameter set without solution does
        not raise: the core runs without predictions (``model`` status ERROR) until a valid
        set is applied.
    """

    def __init__(self, params: Mapping[str, Any], emit: Mapping[str, Callable],
                 topics: Optional[Mapping[str, str]] = None,
                 clock: Optional[Callable[[], float]] = None):
        self._clock = clock or time.monotonic
        now = self._clock()
        self._since_prune = 0
        try:
            self.params: Dict[str, Any] = node_values(params)   # type, range, choice
            self.vehicle_params = validate_vehicle(
                {k: params[k] for k in VEHICLE_PARAMETERS if k in params})
        except ParameterError as exc:
            raise ConfigurationError(str(exc), exc.name) from None
        self.settings = CoreSettings.from_params(self.params)
        s = self.settings
        self.tractor_mode = is_tractor(self.vehicle_params)
        self.tractor = None
        topics = topics or {}
        self.inputs = [_Input(k, topics.get(k, k), now) for k in INPUTS]
        self.input_types = input_types(self.params)
        wtype, gtype = self.input_types["wheel_speed"], self.input_types["ground_speed"]
        if self.tractor_mode:
            self._groups = self._tractor_groups(s)
        else:
            self._groups = WheelGroups((s.wheel_joints,) if s.wheel_joints else (),
                                       s.rolling_radius_m)
        self._dec_w = make_decoder("wheel", wtype, self._groups.joints)
        self._dec_g = make_decoder("ground", gtype)
        self._dec_f = make_decoder("force", "geometry_msgs/msg/WrenchStamped")
        self._ref_is_ground = s.slip_reference == "ground"
        self._apply_settings(s)
        self._emit = dict(emit)
        e = self._emit
        self._out_slip = e.get("slip")
        self._out_pnt = e.get("predicted_net_traction")
        self._out_peff = e.get("predicted_efficiency")
        self._out_mnt = e.get("measured_net_traction")
        self._out_meff = e.get("measured_efficiency")
        self._ser_w = _Series(self.inputs[_WHEEL])   # wheel (omega, power): ground reference
        self._ser_g = _Series(self.inputs[_GROUND])  # ground v: wheel reference
        self._ser_f = _Series(self.inputs[_FORCE])   # force
        self._pend: List[tuple] = []     # reference samples waiting: (t, value, receipt)
        self._pend_f: List[tuple] = []   # outputs waiting for a force: (t, v, power, receipt)
        self._newest = _MIN
        self._held: List[tuple] = []     # samples held back by a regression (sig, t, v, rx)
        self.status_counts = {st.name: 0 for st in SlipStatus}
        self.pairs = 0
        self.slip_min = math.inf
        self.slip_max = -math.inf
        self.clock_jumps = 0
        self.last_jump = ""
        self._jump_reported = 0
        self._offsets = array("d", bytes(8 * _LATENCY_RING))
        self._off_i = self._off_n = 0
        self.published = collections.Counter()
        self._fallback = False       # tractor mode: predict what waited for a force in vain
        self._soil = None            # identify / advice (estimator.soil.SoilWiring), or None
        self._position = None        # GNSS position (estimator.position.PositionWiring)
        # model
        self.model = None
        self.model_error = ""
        self.model_generation = 0
        self.solve_ms = 0.0
        self.rejected_changes = 0
        self.last_rejection = ""
        if self.tractor_mode:
            self._init_tractor()
        mp = {k: params[k] for k in PARAMETERS if k in params}
        try:
            prop = self.propose(mp)
        except (ParameterError, ModelError) as exc:
            self.model_params = validate(mp, allow_unknown=True) if not isinstance(
                exc, ParameterError) else dict(mp)
            self.model_error = f"{type(exc).__name__}: {exc}"
        else:
            self.apply(prop)
        # GNSS position: only when the caller names its topic (the node: position_topic,
        # default 'fix'; estimate: when the bag has it); before the soil wiring, which
        # wraps the slip emitter after us
        if params.get("position_topic"):
            from .position import PositionWiring
            self._position = PositionWiring(
                self, (_Series, _at, _WAIT, _AFTER, _NONE),
                topics.get("position", self.params["position_topic"]),
                float(self.params["position_interpolation_span_s"]))
        self._init_soil(params)

    # ------------------------------------------------------------------ settings, model
    def _apply_settings(self, s: CoreSettings) -> None:
        self.settings = s
        self._radius = s.rolling_radius_m
        self._groups.rolling_radius = s.rolling_radius_m
        self._tol = int(round(s.sync_tolerance_s * 1e9))
        self._span = int(round(s.interpolation_span_s * 1e9))
        self._jump = int(round(s.clock_jump_threshold_s * 1e9))
        self._horizon = int(round(s.horizon_s * 1e9))
        self._window = max(1, int(s.smoothing_window))
        self._slips = collections.deque(maxlen=self._window)
        self._stale_s = s.stale_timeout_s
        if getattr(self, "tractor_mode", False):
            self._slips_f = collections.deque(maxlen=self._window)
            self._apply_radii()

    def model_parameters(self) -> Dict[str, Any]:
        """The model parameter set in use (or last proposed at start-up), paper units."""
        return dict(self.model_params)

    def propose(self, changes: Mapping[str, Any]) -> Proposal:
        """Validate and solve a change of parameters (model, node, vehicle, ``identify.*``
        and ``advice.*`` ones) without applying it.  Raises ParameterError (a value out of
        range, a bad combination) or ModelError (no solution); the running set is untouched
        either way."""
        ident = self._propose_soil(changes)
        prop = self._propose(changes)
        prop.identify = ident
        return prop

    def _propose(self, changes: Mapping[str, Any]) -> Proposal:
        base = dict(getattr(self, "model_params", {}))
        model_changes = {k: v for k, v in changes.items() if k in PARAMETERS}
        for k, v in changes.items():
            if k in NODE_PARAMETERS:
                check_value(NODE_PARAMETERS[k], v)       # type, range, choice
        vehicle_changes = {k: v for k, v in changes.items() if k in VEHICLE_PARAMETERS}
        vp = None
        if vehicle_changes:
            ro = [k for k in vehicle_changes if k in READ_ONLY_VEHICLE_PARAMETERS
                  and validate_vehicle({k: vehicle_changes[k]})[k] != self.vehicle_params[k]]
            if ro:
                raise ParameterError(f"parameter {ro[0]} is read-only (restart the node to "
                                     "change it)", ro[0])
            vp = validate_vehicle({**self.vehicle_params, **vehicle_changes})
        # the rolling radii and the transfer source are per-message settings, not the model
        model_side = [k for k in vehicle_changes if not k.endswith(
            ("rolling_radius_m", "joints", "weight_transfer"))]
        rebuild = self.tractor_mode and (bool(model_side) or self.tractor is None)
        if not model_changes and self.model is not None and not rebuild:
            return Proposal(dict(base), self.model, False, 0.0, vp)
        base.update(model_changes)
        p = validate(base)
        t0 = time.perf_counter()
        if self.tractor_mode:
            tractor = build_tractor(p, vp or self.vehicle_params)
            tractor.table_error()           # measured once, off the per-message path
            return Proposal(p, tractor.wheel_model("rear"), True,
                            (time.perf_counter() - t0) * 1e3, vp, tractor)
        m = build_model(p)
        return Proposal(p, m, True, (time.perf_counter() - t0) * 1e3, vp)

    def apply(self, proposal: Proposal, node_changes: Optional[Mapping[str, Any]] = None
              ) -> None:
        """Apply a :class:`Proposal` (and the live node parameters in ``node_changes``)."""
        if proposal.model_changed or self.model is None:
            self.model = proposal.model
            self.model_params = dict(proposal.params)
            self.model_generation += 1
            self.model_error = ""
            self.solve_ms = proposal.solve_ms
            self._predict = self.model.predict_one
            self._slips.clear()
            if self.tractor_mode:
                self.tractor = proposal.tractor
                self._tpredict = proposal.tractor.evaluate_one
                self._slips_f.clear()
        if proposal.vehicle_params is not None:
            self.vehicle_params = dict(proposal.vehicle_params)
            if self.tractor_mode:
                self._apply_radii()
        if node_changes:
            live = {k: v for k, v in node_changes.items() if k in LIVE_NODE_PARAMETERS}
            if live:
                self.params.update(live)
                self._apply_settings(CoreSettings.from_params(self.params))
        if self._soil is not None or proposal.identify is not None:
            self._apply_soil(proposal)

    def input_stats(self, key: str) -> "_Input":
        """The counters of input ``key`` ('wheel_speed', 'ground_speed', 'drawbar_force'):
        ``count``, ``used``, ``unused``, ``unmatched``, ``dropped_nonfinite``,
        ``decode_errors``, ``last_problem``, ``duplicates``, ``out_of_order``, ``future``,
        ``stamp_resets``, ``pre_jump_dropped``, ``incompatible_qos`` ({policy: count}),
        ``latency_median()`` [s]."""
        return self.inputs[INPUTS.index(key)]

    def reject(self, reason: str) -> None:
        """Count a refused parameter change (by the core, or by rclpy's own checks)."""
        self.rejected_changes += 1
        self.last_rejection = reason

    def count_incompatible_qos(self, key: str, policy: str) -> None:
        """Count an incompatible-QoS event of input ``key`` (the policy that did not match)."""
        if key == "position":
            if self._position is not None:
                q = self._position.incompatible_qos
                q[policy] = q.get(policy, 0) + 1
            return
        inp = self.inputs[INPUTS.index(key)]
        inp.incompatible_qos[policy] = inp.incompatible_qos.get(policy, 0) + 1

    # ------------------------------------------------------------------ identify, advice
    # (docs/identification.md §10; the machinery is estimator.soil.SoilWiring, which hooks
    # into the per-message path only when identify.enabled or advice.enabled is true)
    def _init_soil(self, params: Mapping[str, Any]) -> None:
        vals = identify_defaults()
        vals.update({k: params[k] for k in IDENTIFY_PARAMETERS if k in params})
        try:
            settings = identify_settings(vals)
        except ParameterError as exc:
            raise ConfigurationError(str(exc), exc.name) from None
        self._soil_values = vals
        self._soil_settings = settings
        if settings[0].enabled or settings[1].enabled:
            from .soil import SoilWiring
            self._soil = SoilWiring(self, *settings)
            if settings[0].enabled and self.model is not None and self._soil.ident is None:
                raise ConfigurationError(f"identify: {self._soil.error}", "identify.parameters")

    def _propose_soil(self, changes: Mapping[str, Any]):
        """Validate ``identify.*`` / ``advice.*`` changes (ParameterError); None: none."""
        ch = {k: v for k, v in changes.items() if k in IDENTIFY_PARAMETERS}
        if not ch:
            return None
        vals = dict(getattr(self, "_soil_values", identify_defaults()))
        vals.update(ch)
        ident, advice = identify_settings(vals)
        old = getattr(self, "_soil_settings", (None, None))[0]
        if ident.enabled and self.model is not None and (
                old is None or not old.enabled or ident.parameters != old.parameters):
            from ..errors import CalibrationError
            from .soil import build_identifier
            try:     # what the identifier refuses (a name it cannot fit) is refused here
                build_identifier(self, ident)
            except (CalibrationError, ModelError) as exc:
                raise ParameterError(f"parameter identify.parameters: {exc}",
                                     "identify.parameters") from None
        return vals, (ident, advice)

    def _apply_soil(self, proposal: Proposal) -> None:
        if proposal.identify is not None:
            self._soil_values, self._soil_settings = proposal.identify
        ident, advice = self._soil_settings
        soil = self._soil
        if not (ident.enabled or advice.enabled):
            if soil is not None:
                soil.uninstall()
                self._soil = None
            return
        if soil is None:
            from .soil import SoilWiring
            self._soil = SoilWiring(self, ident, advice)
            return
        if proposal.model_changed:
            soil.model_changed(dict(self.model_params))
        if proposal.identify is not None:
            soil.configure(ident, advice)
        soil.radius_changed()

    def poll(self, now: Optional[float] = None, receipt_ns: Optional[int] = None) -> None:
        """Once per diagnostics period (the node's timer; ``tire-traction estimate`` on log
        time): the online identifier closes the open pass when no input came for 25 s of
        this clock (``now`` [s], default the core's clock) and releases what is pending;
        ``receipt_ns`` is the log time of what it emits.  Nothing without identify.enabled."""
        if self._soil is not None:
            self._soil.poll(self._clock() if now is None else now, receipt_ns)

    def finish(self, receipt_ns: Optional[int] = None) -> None:
        """The end of the inputs (the end of a bag, the node stopping): the online identifier
        closes its open pass and releases every pending estimate (``~/soil_estimate``)."""
        if self._soil is not None:
            self._soil.finish(receipt_ns)

    @property
    def soil(self):
        """The :class:`~tire_traction.estimator.soil.SoilWiring` (``identify.enabled`` or
        ``advice.enabled``), or None: ``soil.ident`` is the
        :class:`~tire_traction.analysis.identification.OnlineIdentifier`, ``soil.current``
        the :class:`~tire_traction.analysis.identification.Estimate` in effect."""
        return self._soil

    # ------------------------------------------------------------------ intake
    def wheel(self, buf, receipt_ns: int) -> None:
        """A wheel-speed message (raw CDR) received at ``receipt_ns``."""
        inp = self.inputs[_WHEEL]
        self._count(inp)
        try:
            r = self._dec_w(buf)
            (omega, power), = self._groups.split(r)
        except SignalError as exc:
            self._problem(inp, exc)
            return
        eff = r.effort
        if not math.isfinite(omega) or (eff is not None and not all(map(math.isfinite, eff))):
            self._nonfinite(inp)
            return
        t = r.stamp_ns or receipt_ns
        self._intake(inp, _WHEEL, t, (omega, power), receipt_ns)

    def position(self, buf, receipt_ns: int) -> None:
        """A NavSatFix message (raw CDR) received at ``receipt_ns`` (ignored without
        ``position_topic``)."""
        if self._position is not None:
            self._position.fix(buf, receipt_ns)

    def ground(self, buf, receipt_ns: int) -> None:
        """A ground-speed message (raw CDR) received at ``receipt_ns``."""
        self._scalar(_GROUND, self._dec_g, buf, receipt_ns)

    def force(self, buf, receipt_ns: int) -> None:
        """A drawbar-force message (raw CDR) received at ``receipt_ns``."""
        self._scalar(_FORCE, self._dec_f, buf, receipt_ns)

    def _scalar(self, sig: int, decode, buf, receipt_ns: int) -> None:
        """The intake of a one-value signal (ground speed [m/s], drawbar force [N])."""
        inp = self.inputs[sig]
        self._count(inp)
        try:
            t, x = decode(buf)
        except SignalError as exc:
            self._problem(inp, exc)
            return
        if not math.isfinite(x):
            self._nonfinite(inp)
            return
        self._intake(inp, sig, t or receipt_ns, x, receipt_ns)

    def _intake(self, inp: _Input, sig: int, t: int, v, rx: int) -> None:
        """Latency, stamp checks, pairing of one decoded, finite sample (every input, both
        modes).  The common case (a stamp newer than the last, not in the future, no jump
        under way) skips ``_stamp``."""
        i = inp.lat_i                       # the latency ring
        inp.lat[i] = (rx - t) * 1e-9
        inp.lat_i = i + 1 if i + 1 < _LATENCY_RING else 0
        if inp.lat_n < _LATENCY_RING:
            inp.lat_n += 1
        last = inp.last_stamp
        if (last is not None and t > last and inp.regressed_at is None and not inp.ceiling
                and t <= rx + _FUTURE_NS):
            inp.last_stamp = t
        elif not self._stamp(inp, sig, t, v, rx):
            return
        self._dispatch(sig, t, v, rx)

    def _count(self, inp: _Input) -> None:
        inp.count += 1
        inp.window_count += 1
        inp.last_rx = self._clock()

    @staticmethod
    def _problem(inp: _Input, exc: Exception) -> None:
        inp.decode_errors += 1
        inp.problem_since += 1
        inp.last_problem = str(exc)

    @staticmethod
    def _nonfinite(inp: _Input) -> None:
        inp.dropped_nonfinite += 1
        inp.nonfinite_since += 1

    # ------------------------------------------------------------------ stamps, jumps
    def _stamp(self, inp: _Input, sig: int, t: int, v, rx: int) -> bool:
        """Duplicate / out-of-order / future / regression checks; True: process now."""
        if inp.ceiling:                     # after clock_jump(): from the old time line?
            if t > rx + self._jump:
                inp.pre_jump_dropped += 1
                return False
            inp.ceiling = False
        if inp.regressed_at is not None:
            return self._hold(inp, sig, t, v, rx)
        last = inp.last_stamp
        if last is not None:
            if t == last:
                inp.duplicates += 1
                return False
            if t < last:
                if last - t > self._jump:
                    inp.regressed_at = rx
                    inp.new_last = None
                    return self._hold(inp, sig, t, v, rx)
                inp.out_of_order += 1
                return True
        if t > rx + _FUTURE_NS and rx:
            inp.future += 1
            return True
        inp.last_stamp = t
        return True

    def _hold(self, inp: _Input, sig: int, t: int, v, rx: int) -> bool:
        if inp.new_last is not None and t == inp.new_last:
            inp.duplicates += 1
            return False
        inp.new_last = t if inp.new_last is None else max(inp.new_last, t)
        self._held.append((sig, t, v, rx))
        active = [i for i in self.inputs if i.last_rx is not None and i.count > 0
                  and i.last_stamp is not None]
        if all(i.regressed_at is not None for i in active):
            self._declare_jump(f"stamps of every input went back by more than "
                               f"{self.settings.clock_jump_threshold_s:g} s", rx)
        elif rx - inp.regressed_at > self._jump:
            self._reset_input(inp)
        return False

    def _declare_jump(self, why: str, rx: int) -> None:
        self.clock_jumps += 1
        self.last_jump = why
        self._clear_pending()
        if self._soil is not None:
            self._soil.clock_jump(rx)
        held, self._held = self._held, []
        for inp in self.inputs:
            inp.last_stamp = inp.new_last
            inp.regressed_at = None
            inp.new_last = None
        self._newest = _MIN
        for sig, t, v, r in held:
            self._dispatch(sig, t, v, r)

    def _reset_input(self, inp: _Input) -> None:
        k = self.inputs.index(inp)
        inp.stamp_resets += 1
        inp.last_stamp = inp.new_last
        inp.regressed_at = None
        inp.new_last = None
        mine = [h for h in self._held if h[0] == k]
        self._held = [h for h in self._held if h[0] != k]
        ser = {_WHEEL: self._ser_w, _GROUND: self._ser_g, _FORCE: self._ser_f}[k]
        inp.unused += ser.clear()
        for sig, t, v, r in mine:
            self._dispatch(sig, t, v, r)

    def clock_jump(self, receipt_ns: int, why: str = "ROS time jumped back") -> None:
        """Declare a clock jump now (the node's time-jump callback): clear what waits to be
        paired; until each input delivers a sample stamped no later than its receipt time
        plus the threshold, its samples stamped later are from before the jump (in flight
        when the clock went back: dropped, counted ``pre_jump_dropped``)."""
        self.clock_jumps += 1
        self.last_jump = why
        self._clear_pending()
        if self._soil is not None:
            self._soil.clock_jump(receipt_ns)
        self._held = []
        for inp in self.inputs:
            inp.last_stamp = None
            inp.regressed_at = None
            inp.new_last = None
            inp.ceiling = True
        self._newest = _MIN

    def _clear_pending(self) -> None:
        ref = self.inputs[_GROUND if self._ref_is_ground else _WHEEL]
        ref.unmatched += len(self._pend)
        self._pend = []
        self._pend_f = []
        self.inputs[_WHEEL].unused += self._ser_w.clear()
        self.inputs[_GROUND].unused += self._ser_g.clear()
        self.inputs[_FORCE].unused += self._ser_f.clear()
        self._slips.clear()
        if self._position is not None:
            self._position.clear()

    # ------------------------------------------------------------------ pairing
    def _dispatch(self, sig: int, t: int, v, rx: int) -> None:
        # a sample may settle what waits for its signal up to its stamp, but never beyond the
        # newest in-order stamp of that signal (a future-stamped glitch settles nothing)
        if t > self._newest and not (rx and t > rx + _FUTURE_NS):
            self._newest = t
        if sig == _FORCE:
            self._ser_f.add(t, v)
            pf = self._pend_f
            if pf:
                upto = min(t, self.inputs[_FORCE].last_stamp or t)
                if pf[0][0] <= upto:
                    self._resolve_force(upto)
                if upto < t:                   # a future stamp: settles its own stamp only
                    self._resolve_exact(pf, t, self._resolve_force)
        elif (sig == _GROUND) == self._ref_is_ground:
            self._on_reference(t, v, rx)
        else:
            ser = self._ser_w if sig == _WHEEL else self._ser_g
            ser.add(t, v)
            pend = self._pend
            if pend:
                upto = min(t, self.inputs[sig].last_stamp or t)
                if pend[0][0] <= upto:
                    self._resolve_reference(upto)
                if upto < t:
                    self._resolve_exact(pend, t, self._resolve_reference)
        self._since_prune += 1
        if self._since_prune >= _PRUNE_EVERY:
            self._prune()

    @staticmethod
    def _resolve_exact(pend: list, t: int, resolve) -> None:
        """Resolve the waiting entries stamped exactly t (behind a future-stamped sample)."""
        i = bisect.bisect_left(pend, (t,))
        j = i
        while j < len(pend) and pend[j][0] == t:
            j += 1
        if j > i:
            head, pend[:] = pend[:i], pend[i:]
            resolve(t)
            pend[:0] = head

    def _ready(self, k: int, t: int, series: _Series) -> bool:
        """Whether signal k can be evaluated at t: it has delivered an in-order sample stamped
        at or after t, or a sample stamped exactly t (a future-stamped one included)."""
        last = self.inputs[k].last_stamp
        if last is not None and last >= t:
            return True
        ts = series.t
        i = bisect.bisect_left(ts, t)
        return i < len(ts) and ts[i] == t

    def _on_reference(self, t: int, v, rx: int) -> None:
        k = _WHEEL if self._ref_is_ground else _GROUND
        partner = self._ser_w if self._ref_is_ground else self._ser_g
        val = _WAIT
        if self._ready(k, t, partner):
            val, off = _at(partner, t, self._tol, self._span)
        if val is _WAIT or val is _AFTER:
            pend = self._pend
            if not pend or t >= pend[-1][0]:
                pend.append((t, v, rx))
            else:
                bisect.insort(pend, (t, v, rx))
            return
        self._pair(t, v, val, off, rx)

    def _resolve_reference(self, upto: int) -> None:
        pend = self._pend
        partner = self._ser_w if self._ref_is_ground else self._ser_g
        k = 0
        while k < len(pend) and pend[k][0] <= upto:
            t, v, rx = pend[k]
            val, off = _at(partner, t, self._tol, self._span)
            self._pair(t, v, val, off, rx)
            k += 1
        del pend[:k]

    def _match(self, ref, other, off: int):
        """The counters of one reference sample and the partner value ``_at`` gave it:
        (ground speed, wheel value), or None when unmatched (both modes)."""
        ref_inp = self.inputs[_GROUND if self._ref_is_ground else _WHEEL]
        if other is _NONE or other is _AFTER or other is _WAIT:
            ref_inp.unmatched += 1
            return None
        ref_inp.used += 1
        self._offsets[self._off_i] = off * 1e-9
        self._off_i = (self._off_i + 1) % _LATENCY_RING
        if self._off_n < _LATENCY_RING:
            self._off_n += 1
        return (ref, other) if self._ref_is_ground else (other, ref)

    def _pair(self, t: int, ref, other, off: int, rx: int) -> None:
        m = self._match(ref, other, off)
        if m is not None:
            v, (omega, power) = m
            self._emit_slip(t, omega, v, power, rx)

    def _emit_slip(self, t: int, omega: float, v: float, power: float, rx: int) -> None:
        s, status = slip_ratio(omega, v, self._radius)
        self.pairs += 1
        if status is not _OK:
            self.status_counts[status.name] += 1
            self._slips.clear()
            return
        self.status_counts["OK"] += 1
        if self._window > 1:
            sl = self._slips
            sl.append(s)
            s = sum(sl) / len(sl)
        if s < self.slip_min:
            self.slip_min = s
        if s > self.slip_max:
            self.slip_max = s
        out = self._out_slip
        if out is not None:
            out(t, rx, s, omega * self._radius, v)
        if self.model is not None:
            f, e = self._predict(s)
            if self._out_pnt is not None:
                self._out_pnt(t, rx, f)
            if self._out_peff is not None:
                self._out_peff(t, rx, e)
        f = self._force_at((t, v, power, rx))
        if f is not _WAIT and f is not _NONE:
            self._emit_measured(t, f, v, power, rx)

    def _force_at(self, item: tuple):
        """The drawbar force [N] at ``item``'s stamp (its first field) for the measured
        outputs: the value; ``_NONE`` (counted unmatched); or ``_WAIT``: ``item`` is queued
        until the force arrives (``_resolve_force``).  Both modes."""
        t = item[0]
        fval = _WAIT
        last = self.inputs[_FORCE].last_stamp          # (_ready, its common case inlined)
        if (last is not None and last >= t) or self._ready(_FORCE, t, self._ser_f):
            fval, _ = _at(self._ser_f, t, self._tol, self._span)
        if fval is _WAIT or fval is _AFTER:
            pf = self._pend_f
            if not pf or t >= pf[-1][0]:
                pf.append(item)
            else:
                bisect.insort(pf, item)
            return _WAIT
        if fval is _NONE:
            self.inputs[_FORCE].unmatched += 1
        return fval

    def _resolve_force(self, upto: int) -> None:
        """Settle the queued outputs stamped up to ``upto`` with the force at their stamp
        (``_force_settled``: the mode's measured outputs; unmatched ones counted)."""
        pf = self._pend_f
        settled = self._force_settled
        k = 0
        while k < len(pf) and pf[k][0] <= upto:
            item = pf[k]
            fval, _ = _at(self._ser_f, item[0], self._tol, self._span)
            if fval is _NONE or fval is _WAIT or fval is _AFTER:
                self.inputs[_FORCE].unmatched += 1
                fval = _NONE
            settled(item, fval)
            k += 1
        del pf[:k]

    def _force_settled(self, item: tuple, f) -> None:
        if f is not _NONE:
            t, v, power, rx = item
            self._emit_measured(t, f, v, power, rx)

    def _emit_measured(self, t: int, f: float, v: float, power: float, rx: int) -> None:
        if self._out_mnt is not None:
            self._out_mnt(t, rx, f)
        if power == power and power > 0.0:
            eta = f * v / power
            if math.isfinite(eta) and self._out_meff is not None:
                self._out_meff(t, rx, eta)

    def _prune(self) -> None:
        """Drop partner samples no output can need any more (older than the newest reference
        stamp by ``_RETAIN`` + the interpolation span, and than anything waiting), counting
        the unused ones; drop waiting samples ``horizon_s`` behind the newest stamp.  Runs
        every ``_PRUNE_EVERY`` dispatched samples."""
        self._since_prune = 0
        ser_w, ser_g, ser_f = self._ser_w, self._ser_g, self._ser_f
        ins = self.inputs
        ref = ins[_GROUND if self._ref_is_ground else _WHEEL].last_stamp
        if ref is not None and (len(ser_w.t) > 64 or len(ser_g.t) > 64 or len(ser_f.t) > 64):
            keep = ref - _RETAIN - self._span - self._tol
            if self._pend:
                keep = min(keep, self._pend[0][0] - self._span - self._tol)
            # (hot path: prune() only where it drops a batch, i.e. the _PRUNE_BATCH-th oldest
            # sample is prunable; most messages leave every series alone)
            tw, tg, tf = ser_w.t, ser_g.t, ser_f.t
            b = _PRUNE_BATCH
            if len(tw) > b and tw[b] < keep:
                ins[_WHEEL].unused += ser_w.prune(keep)
            if len(tg) > b and tg[b] < keep:
                ins[_GROUND].unused += ser_g.prune(keep)
            if len(tf) > b:
                kf = keep if not self._pend_f else min(keep, self._pend_f[0][0] - self._span
                                                       - self._tol)
                if tf[b] < kf:
                    ins[_FORCE].unused += ser_f.prune(kf)
        lim = self._newest - self._horizon - self._tol
        pend = self._pend
        if pend and pend[0][0] < lim:
            k = bisect.bisect_left(pend, (lim,))
            ins[_GROUND if self._ref_is_ground else _WHEEL].unmatched += k
            del pend[:k]
        pf = self._pend_f
        if pf and pf[0][0] < lim:
            k = bisect.bisect_left(pf, (lim,))
            ins[_FORCE].unmatched += k
            if self._fallback:
                for item in pf[:k]:
                    self._emit_tractor(item[0], item[3], item[4], item[5], math.nan)
            del pf[:k]

    # ------------------------------------------------------------------ tractor mode
    def _tractor_groups(self, s: CoreSettings) -> WheelGroups:
        """The wheel groups of tractor mode: (rear joints[, front joints])."""
        vp = self.vehicle_params
        if s.wheel_type != "joint_state":
            raise ConfigurationError("vehicle.kind tractor needs wheel_speed_type joint_state "
                                     "(the wheel speeds of each axle)", "wheel_speed_type")
        rear = tuple(vp["axle.rear.joints"] or ())
        if not rear:
            raise ConfigurationError("vehicle.kind tractor needs axle.rear.joints: the "
                                     "JointState names of the rear wheels", "axle.rear.joints")
        front = tuple(vp["axle.front.joints"] or ())
        return WheelGroups((rear, front) if front else (rear,), s.rolling_radius_m)

    def _init_tractor(self) -> None:
        """Tractor mode: its per-message methods, outputs and counters."""
        self._front_measured = bool(self.vehicle_params["axle.front.joints"])
        self._tpredict = None
        self._slips_f = collections.deque(maxlen=self._window)
        e = self._emit
        self._out_pull = e.get("predicted_drawbar_pull")
        self._out_te = e.get("predicted_tractive_efficiency")
        self._out_mte = e.get("measured_tractive_efficiency")
        self._out_slip_r = e.get("axle_rear_slip")
        self._out_nt_r = e.get("axle_rear_predicted_net_traction")
        self._apply_radii()
        self.wheel = self._wheel_tractor
        self._pair = self._pair_tractor
        self._force_settled = self._force_settled_tractor
        self.vehicle_counts = {"predictions": 0, "from_measured_pull": 0, "fixed_point": 0,
                               "clamped": 0, "not_converged": 0}
        self.vehicle_last = None          # (front load, rear load, evaluations, pull used)
        self.vehicle_max_evaluations = 0
        self.vehicle_problem = ""

    def _apply_radii(self) -> None:
        """The live vehicle settings of the per-message path: radii, lead, which axle is
        driven, the weight-transfer source (after a start or an accepted change)."""
        vp = self.vehicle_params
        r = self.params["rolling_radius_m"]
        rr, rf = vp["axle.rear.rolling_radius_m"], vp["axle.front.rolling_radius_m"]
        self._radius = self._r_rear = float(r if rr is None else rr)
        self._r_front = float(r if rf is None else rf)
        self._lead = float(vp["vehicle.front_lead"])
        self._lead1 = 1.0 + self._lead
        self._front_wheels = int(vp["axle.front.wheels"])
        self._front_driven = bool(vp["axle.front.driven"]) and self._front_wheels > 0
        self._transfer_measured = vp["vehicle.weight_transfer"] == "measured"
        self._fallback = self._transfer_measured
        e = getattr(self, "_emit", None)
        if e is not None:
            on = self._front_wheels > 0
            self._out_slip_f = e.get("axle_front_slip") if on else None
            self._out_nt_f = e.get("axle_front_predicted_net_traction") if on else None

    def _wheel_tractor(self, buf, receipt_ns: int) -> None:
        """A wheel-speed JointState with the joints of both axles (tractor mode)."""
        inp = self.inputs[_WHEEL]
        self._count(inp)
        try:
            r = self._dec_w(buf)
            g = self._groups.split(r)
        except SignalError as exc:
            self._problem(inp, exc)
            return
        wr, power = g[0]
        if self._front_measured:
            wf, pf = g[1]
            if self._front_driven:
                power += pf
            ok = math.isfinite(wr) and math.isfinite(wf)
        else:
            wf = math.nan
            if self._front_driven:
                power = math.nan          # the front axle's input power is not measured
            ok = math.isfinite(wr)
        eff = r.effort
        if not ok or (eff is not None and not all(map(math.isfinite, eff))):
            self._nonfinite(inp)
            return
        self._intake(inp, _WHEEL, r.stamp_ns or receipt_ns, (wr, power, wf), receipt_ns)

    def _pair_tractor(self, t: int, ref, other, off: int, rx: int) -> None:
        m = self._match(ref, other, off)
        if m is not None:
            self._emit_slip_tractor(t, m[1], m[0], rx)

    def _emit_slip_tractor(self, t: int, w: tuple, v: float, rx: int) -> None:
        wr, power, wf = w
        rr = self._r_rear
        s, status = slip_ratio(wr, v, rr)
        self.pairs += 1
        if status is not SlipStatus.OK:
            self.status_counts[status.name] += 1
            self._slips.clear()
            self._slips_f.clear()
            return
        self.status_counts["OK"] += 1
        sf = math.nan
        vf = math.nan
        if self._front_measured:
            vf = wf * self._r_front
            sf = 1.0 - v / vf if vf > 0.0 else math.nan
        if self._window > 1:
            sl = self._slips
            sl.append(s)
            s = sum(sl) / len(sl)
            if sf == sf:
                slf = self._slips_f
                slf.append(sf)
                sf = sum(slf) / len(slf)
        if s < self.slip_min:
            self.slip_min = s
        if s > self.slip_max:
            self.slip_max = s
        vr = wr * rr
        if self._out_slip is not None:
            self._out_slip(t, rx, s, vr, v)
        if self._out_slip_r is not None:
            self._out_slip_r(t, rx, s, vr, v)
        if self._out_slip_f is not None:
            if sf == sf:
                self._out_slip_f(t, rx, sf, vf, v)
            elif self._front_driven:        # the lead rule, as the model applies it
                self._out_slip_f(t, rx, front_slip_from_lead(s, self._lead), vr * self._lead1, v)
        if not self._transfer_measured:
            self._emit_tractor(t, rx, s, sf, math.nan)
        item = (t, v, power, rx, s, sf)
        f = self._force_at(item)
        if f is not _WAIT:
            self._force_settled_tractor(item, f)

    def _force_settled_tractor(self, item: tuple, f) -> None:
        t, v, power, rx, s, sf = item
        if f is not _NONE:
            self._emit_measured_tractor(t, f, v, power, rx, s, sf)
        elif self._transfer_measured:
            self._emit_tractor(t, rx, s, sf, math.nan)

    def _emit_measured_tractor(self, t: int, f: float, v: float, power: float, rx: int,
                               s: float, sf: float) -> None:
        if self._out_mnt is not None:
            self._out_mnt(t, rx, f)
        if power == power and power > 0.0:
            eta = f * v / power
            if math.isfinite(eta) and self._out_mte is not None:
                self._out_mte(t, rx, eta)
        if self._transfer_measured:
            self._emit_tractor(t, rx, s, sf, f)

    def _emit_tractor(self, t: int, rx: int, s: float, sf: float, pull: float) -> None:
        """The tractor's prediction at rear slip s (front slip sf, NaN: from the lead) with
        the weight transfer of ``pull`` (NaN: the fixed point)."""
        tp = self._tpredict
        if tp is None:
            return
        vc = self.vehicle_counts
        try:
            p, te, _sfu, ntf, wf, ntr, wr, ntw, effw, n, clamped = tp(s, sf, pull)
        except ModelError as exc:
            vc["not_converged"] += 1
            self.vehicle_problem = str(exc)
            return
        vc["predictions"] += 1
        vc["from_measured_pull" if n == 0 else "fixed_point"] += 1
        if clamped:
            vc["clamped"] += 1
        if n > self.vehicle_max_evaluations:
            self.vehicle_max_evaluations = n
        self.vehicle_last = (wf, wr, n, pull)
        if self._out_pnt is not None:
            self._out_pnt(t, rx, ntw)
        if self._out_peff is not None:
            self._out_peff(t, rx, effw)
        if self._out_pull is not None:
            self._out_pull(t, rx, p)
        if self._out_te is not None:
            self._out_te(t, rx, te)
        if self._out_nt_f is not None:
            self._out_nt_f(t, rx, ntf, 0.0, wf)
        if self._out_nt_r is not None:
            self._out_nt_r(t, rx, ntr, 0.0, wr)

    def _vehicle_status(self) -> Status:
        vp = self.vehicle_params
        vc = self.vehicle_counts
        last = self.vehicle_last
        tm = self.tractor
        err = max((e["net_n"] for e in tm.table_error().values()), default=0.0) \
            if tm is not None else math.nan
        vals = [("kind", vp["vehicle.kind"]), ("weight_transfer", vp["vehicle.weight_transfer"]),
                ("front_slip", "measured" if self._front_measured else
                 ("lead" if self._front_driven else "not used (undriven)")),
                ("front_lead", f"{vp['vehicle.front_lead']:g}"),
                ("wheelbase_m", f"{vp['vehicle.wheelbase_m']:g}"),
                ("hitch_height_m", f"{vp['vehicle.hitch_height_m']:g}"),
                ("front_static_load_n", f"{vp['axle.front.static_load_kn'] * 1e3:.6g}"),
                ("rear_static_load_n", f"{vp['axle.rear.static_load_kn'] * 1e3:.6g}"),
                ("front_load_n", f"{last[0]:.6g}" if last else "nan"),
                ("rear_load_n", f"{last[1]:.6g}" if last else "nan"),
                ("evaluations", last[2] if last else 0),
                ("max_evaluations", self.vehicle_max_evaluations),
                *[(k, v) for k, v in vc.items()],
                ("load_table_nodes", tm.nodes if tm is not None else 0),
                ("load_table_error_n", f"{err:.3g}"),
                ("last_problem", self.vehicle_problem)]
        level, msg = LEVEL_OK, "tractor"
        if tm is None:
            level, msg = LEVEL_ERROR, f"no tractor model: {self.model_error}"
        elif vc["not_converged"]:
            level, msg = LEVEL_WARN, (f"{vc['not_converged']} prediction(s) without a "
                                      f"converged weight transfer: {self.vehicle_problem}")
        elif vc["clamped"]:
            level, msg = LEVEL_WARN, (f"{vc['clamped']} prediction(s) with a wheel load "
                                      "outside the load table (clamped to its end)")
        return Status("vehicle", level, msg, vals)

    # ------------------------------------------------------------------ diagnostics
    @property
    def unpaired(self) -> Dict[str, int]:
        """Samples waiting now: reference samples and outputs waiting for a force."""
        return {"reference": len(self._pend), "force": len(self._pend_f)}

    def statuses(self, now: Optional[float] = None) -> List[Status]:
        """The /diagnostics statuses (ROS-free); resets the per-period counters."""
        now = self._clock() if now is None else now
        out: List[Status] = []
        tol_s = self.settings.sync_tolerance_s
        lats = [i.latency_median() for i in self.inputs]
        fin = [x for x in lats if math.isfinite(x)]
        base = min(fin) if fin else math.nan
        for inp, lat in zip(self.inputs, lats):
            dt = max(1e-9, now - inp.window_start)
            rate = inp.window_count / dt
            age = None if inp.last_rx is None else now - inp.last_rx
            skew = lat - base if math.isfinite(lat) else math.nan
            level, msg = LEVEL_OK, "ok"
            if age is None:
                level, msg = LEVEL_STALE, "no message received yet"
                if inp.incompatible_qos:
                    pol = ", ".join(f"{k} ({n}×)" for k, n in inp.incompatible_qos.items())
                    level, msg = LEVEL_ERROR, (f"no message: a publisher's QoS is "
                                               f"incompatible ({pol})")
            elif age > self._stale_s:
                level, msg = LEVEL_STALE, f"stale: no message for {age:.2f} s"
            elif inp.problem_since:
                level, msg = LEVEL_WARN, (f"{inp.problem_since} message(s) without a usable "
                                          f"value since the last report: {inp.last_problem}")
                if inp.problem_since >= inp.window_count:
                    level = LEVEL_ERROR
            elif inp.nonfinite_since:
                level, msg = LEVEL_WARN, (f"{inp.nonfinite_since} non-finite sample(s) "
                                          "dropped since the last report")
            elif math.isfinite(skew) and skew > tol_s:
                level, msg = LEVEL_WARN, (f"stamps {skew * 1e3:.0f} ms later than the other "
                                          f"inputs' (receipt - stamp): more than the sync "
                                          f"tolerance {tol_s * 1e3:g} ms; check its clock")
            elif inp.incompatible_qos:
                pol = ", ".join(f"{k} ({n}×)" for k, n in inp.incompatible_qos.items())
                level, msg = LEVEL_WARN, f"a publisher with incompatible QoS: {pol}"
            vals = [("topic", inp.topic), ("rate_hz", f"{rate:.2f}"),
                    ("age_s", "inf" if age is None else f"{age:.3f}"),
                    ("received", inp.count), ("used", inp.used), ("unused", inp.unused),
                    ("unmatched", inp.unmatched),
                    ("dropped_nonfinite", inp.dropped_nonfinite),
                    ("duplicates", inp.duplicates), ("out_of_order", inp.out_of_order),
                    ("future_stamps", inp.future), ("decode_errors", inp.decode_errors),
                    ("last_problem", inp.last_problem),
                    ("latency_median_s", f"{lat:.4f}" if math.isfinite(lat) else "nan"),
                    ("stamp_resets", inp.stamp_resets),
                    ("pre_jump_dropped", inp.pre_jump_dropped),
                    ("incompatible_qos", sum(inp.incompatible_qos.values())),
                    ("incompatible_qos_policy", ",".join(inp.incompatible_qos))]
            out.append(Status(f"input {inp.name}", level, msg, vals))
            inp.window_count = 0
            inp.window_start = now
            inp.nonfinite_since = 0
            inp.problem_since = 0
        sc = self.status_counts
        have = self.slip_min <= self.slip_max
        n = self._off_n
        off = sorted(self._offsets[:n])
        off_med = 0.5 * (off[(n - 1) // 2] + off[n // 2]) if n else math.nan
        level, msg = LEVEL_OK, "ok" if have else "no valid slip yet"
        if self.clock_jumps > self._jump_reported:
            level, msg = LEVEL_WARN, (f"clock jump ({self.last_jump}): pairing restarted, "
                                      "nothing paired across it")
            self._jump_reported = self.clock_jumps
        elif math.isfinite(off_med) and off_med > tol_s:
            level, msg = LEVEL_WARN, (f"median stamp offset of paired samples "
                                      f"{off_med * 1e3:.0f} ms > sync tolerance")
        out.append(Status("slip", level, msg, [
            ("min", f"{self.slip_min:.6f}" if have else "nan"),
            ("max", f"{self.slip_max:.6f}" if have else "nan"),
            ("pairs", self.pairs), *[(f"status_{k.lower()}", v) for k, v in sc.items()],
            ("unpaired_reference", len(self._pend)), ("unpaired_force", len(self._pend_f)),
            ("reference", self.settings.slip_reference),
            ("stamp_offset_median_s", f"{off_med:.4f}" if n else "nan"),
            ("clock_jumps", self.clock_jumps), ("last_clock_jump", self.last_jump),
            ("smoothing_window", self._window)]))
        if self.model is not None:
            c = getattr(self.model, "contact", None)
            vals = [("generation", self.model_generation), ("solve_ms", f"{self.solve_ms:.2f}"),
                    ("kind", self.model_params.get("model.kind", "")),
                    ("model", getattr(self.model, "name", "")),
                    ("deformation", self.model_params.get("model.deformation", "")),
                    ("rejected_changes", self.rejected_changes),
                    ("last_rejection", self.last_rejection)]
            if c is not None:
                for k in ("contact_length", "contact_width", "area", "deflection", "sinkage"):
                    vals.append((k, f"{float(getattr(c, k)):.6g}"))
            out.append(Status("model", LEVEL_OK, "solved", vals))
        else:
            out.append(Status("model", LEVEL_ERROR, f"no model: {self.model_error}",
                              [("rejected_changes", self.rejected_changes),
                               ("last_rejection", self.last_rejection)]))
        if self.tractor_mode:
            out.append(self._vehicle_status())
        if self._position is not None:
            out += self._position.statuses()
        if self._soil is not None:
            out += self._soil.statuses(now)
        return out
