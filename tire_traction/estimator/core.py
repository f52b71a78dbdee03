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

Parts (docs/ARCHITECTURE.md, "The estimation core")
--------------------------------------------------
:class:`EstimatorCore` is the facade; the work is done by

* :class:`~tire_traction.estimator.pairing.PairingEngine` (:mod:`.pairing`): the series,
  the rule above, stamp checks, clock jumps, waiting queues, pruning;
* a vehicle mode (:mod:`.modes`), chosen once by ``vehicle.kind``:
  :class:`~tire_traction.estimator.single_wheel.SingleWheelMode` or
  :class:`~tire_traction.estimator.tractor.TractorMode` (docs/tractor.md): decoding of the
  wheel message, the slip, predictions and measured values of each pair, its model;
* :mod:`.diagnostics`: the counters and the /diagnostics statuses.

Extension points (declared here, used by :mod:`.position` and :mod:`.soil`)
--------------------------------------------------------------------------
* sample taps: :meth:`EstimatorCore.add_sample_tap` -- each accepted sample as a
  :class:`~tire_traction.signals.Sample`, before it is paired;
* jump listeners: :meth:`EstimatorCore.add_jump_listener` -- at each clock jump;
* emitter wrappers: :attr:`EstimatorCore.outputs` (:class:`~.emitters.Emitters`:
  ``wrap(key, wrapper)`` / ``unwrap``);
* the prediction: :meth:`EstimatorCore.set_prediction` (the function in effect) and
  :meth:`EstimatorCore.set_prediction_selector` (the function per output stamp).

Nothing replaces a method at run time: with no tap, wrapper or selector attached the
per-message path is the one of a core without identification or position.

Online soil identification and slip advice (``identify.*``, ``advice.*``)
------------------------------------------------------------------------
docs/identification.md §10: :class:`tire_traction.estimator.soil.SoilWiring`, built only
when ``identify.enabled`` or ``advice.enabled`` is true; it attaches through the extension
points above (a sample tap, the prediction selector with ``identify.apply``, wrappers of
the slip and measured-force emitters for the advice) and detaches when both are switched
off.  Its outputs (``soil_estimate``, ``optimal_slip``) and the switch of the predictions
(``identify.apply``) are stamp-driven too.  :meth:`EstimatorCore.poll` (each diagnostics
period) and :meth:`EstimatorCore.finish` (the end of the inputs) close the identifier's
last pass.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable, Dict, List, Mapping, Optional

from ..config import (IDENTIFY_PARAMETERS, NODE_PARAMETERS, PARAMETERS, VEHICLE_PARAMETERS,
                      identify_defaults, identify_settings, validate, validate_vehicle)
from ..config.node import LIVE_NODE_PARAMETERS, node_values
from ..config.spec import check_value
from ..errors import ConfigurationError, ModelError, ParameterError
from ..signals import make_decoder
from ..signals.vocabulary import Sample, Signal
from .diagnostics import (InputCounters, PairingCounters, Status, input_statuses,
                          model_status, slip_status)
from .emitters import Emitters
from .inputs import INPUT_SIGNALS, INPUTS, input_types
from .modes import mode_class
from .pairing import PairingEngine

__all__ = ["EstimatorCore", "CoreSettings", "Proposal", "INPUTS", "LIVE_NODE_PARAMETERS",
           "READ_ONLY_VEHICLE_PARAMETERS"]

#: vehicle parameters that need a restart (the others apply live)
READ_ONLY_VEHICLE_PARAMETERS = tuple(n for n, s in VEHICLE_PARAMETERS.items() if s.read_only)

_GROUND, _FORCE = Signal.GROUND, Signal.FORCE


@dataclass(frozen=True)
class CoreSettings:
    """The node parameters the core uses (SI units), from a parameter dict."""

    rolling_radius_m: float = NODE_PARAMETERS['rolling_radius_m'].default
    sync_tolerance_s: float = NODE_PARAMETERS['sync_tolerance_s'].default
    interpolation_span_s: float = NODE_PARAMETERS['interpolation_span_s'].default
    smoothing_window: int = NODE_PARAMETERS['smoothing_window'].default
    stale_timeout_s: float = NODE_PARAMETERS['stale_timeout_s'].default
    wheel_type: str = NODE_PARAMETERS['wheel_speed_type'].default
    ground_type: str = NODE_PARAMETERS['ground_speed_type'].default
    wheel_joints: tuple = ()
    slip_reference: str = NODE_PARAMETERS['slip_reference'].default
    clock_jump_threshold_s: float = NODE_PARAMETERS['clock_jump_threshold_s'].default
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
        self.clock = clock or time.monotonic
        now = self.clock()
        try:
            self.params: Dict[str, Any] = node_values(params)   # type, range, choice
            self.vehicle_params = validate_vehicle(
                {k: params[k] for k in VEHICLE_PARAMETERS if k in params})
        except ParameterError as exc:
            raise ConfigurationError(str(exc), exc.name) from None
        self.settings = s = CoreSettings.from_params(self.params)
        kind = self.vehicle_params["vehicle.kind"]
        self.tractor_mode = kind == "tractor"
        self.tractor = None
        topics = topics or {}
        self.inputs = [InputCounters(k, topics.get(k, k), now) for k in INPUTS]
        self.input_types = input_types(self.params)
        self.counters = PairingCounters()
        self.engine = PairingEngine(self.inputs, INPUT_SIGNALS, s.slip_reference == "ground",
                                    self.clock, self.counters)
        self.engine.configure(s.sync_tolerance_s, s.interpolation_span_s,
                              s.clock_jump_threshold_s, s.horizon_s)
        #: the emitters (:class:`~.emitters.Emitters`): the extension point for wrappers
        self.outputs = Emitters(emit)
        #: the vehicle mode (:class:`~.modes.VehicleMode`) of ``vehicle.kind``
        self.mode = mode_class(kind)(self.engine, self.outputs, self.counters, s,
                                     self.vehicle_params, self.input_types["wheel_speed"])
        self._dec_g = make_decoder(Signal.GROUND, self.input_types["ground_speed"])
        self._dec_f = make_decoder(Signal.FORCE, self.input_types["drawbar_force"])
        self._soil = None            # identify / advice (estimator.soil.SoilWiring), or None
        self._position = None        # GNSS position (estimator.position.PositionWiring)
        # model
        self.model = None
        self.model_params: Dict[str, Any] = {}
        self.model_error = ""
        self.model_generation = 0
        self.solve_ms = 0.0
        self.rejected_changes = 0
        self.last_rejection = ""
        self._soil_values, self._soil_settings = self._soil_config(params)
        mp = {k: params[k] for k in PARAMETERS if k in params}
        try:
            prop = self._propose(mp)
        except (ParameterError, ModelError) as exc:
            self.model_params = validate(mp, allow_unknown=True) if not isinstance(
                exc, ParameterError) else dict(mp)
            self.model_error = f"{type(exc).__name__}: {exc}"
        else:
            self.apply(prop)
        # GNSS position: only when the caller names its topic (the node: position_topic,
        # default 'fix'; estimate: when the bag has it); before the soil wiring, whose
        # emitter wrappers then come after its own
        if params.get("position_topic"):
            from .position import PositionWiring
            self._position = PositionWiring(
                self, topics.get("position", self.params["position_topic"]),
                float(self.params["position_interpolation_span_s"]))
        ident, advice = self._soil_settings
        if ident.enabled or advice.enabled:
            from .soil import SoilWiring
            self._soil = SoilWiring(self, ident, advice)
            if ident.enabled and self.model is not None and self._soil.ident is None:
                raise ConfigurationError(f"identify: {self._soil.error}", "identify.parameters")

    # ------------------------------------------------------------------ counters
    @property
    def pairs(self) -> int:
        """Reference samples paired with a partner (a slip computed)."""
        return self.counters.pairs

    @property
    def status_counts(self) -> Dict[str, int]:
        """{SlipStatus name: pairs with that status}."""
        return self.counters.status_counts

    @property
    def slip_min(self) -> float:
        return self.counters.slip_min

    @property
    def slip_max(self) -> float:
        return self.counters.slip_max

    @property
    def clock_jumps(self) -> int:
        """Clock jumps declared (stamps of every input went back, or :meth:`clock_jump`)."""
        return self.counters.clock_jumps

    @property
    def last_jump(self) -> str:
        return self.counters.last_jump

    @property
    def vehicle_counts(self) -> Dict[str, int]:
        """Tractor mode: {predictions, from_measured_pull, fixed_point, clamped,
        not_converged}."""
        return self.mode.vehicle_counts

    @property
    def slip_radius_m(self) -> float:
        """The rolling radius of the published slip [m] (the rear axle's in tractor mode)."""
        return self.mode.slip_radius_m

    @property
    def newest_stamp(self) -> Optional[int]:
        """The newest in-order input stamp of the current time line [ns], or None."""
        n = self.engine.newest
        return None if n <= -(1 << 62) else n

    @property
    def force_wait_stamp(self) -> Optional[int]:
        """The stamp of the oldest output waiting for a drawbar force [ns], or None."""
        return self.engine.force_wait_stamp

    @property
    def received(self) -> int:
        """Messages received on the three inputs so far (decodable or not)."""
        return sum(i.count for i in self.inputs)

    # ------------------------------------------------------------------ extension points
    def add_sample_tap(self, tap: Callable[[Sample], None]) -> None:
        """``tap(sample)`` for every sample the core accepts from now on, before it is paired
        (:meth:`~.pairing.PairingEngine.add_sample_tap`)."""
        self.engine.add_sample_tap(tap)

    def remove_sample_tap(self, tap: Callable[[Sample], None]) -> None:
        self.engine.remove_sample_tap(tap)

    @property
    def sample_taps(self) -> tuple:
        """The sample taps attached, in the order they are called."""
        return self.engine.sample_taps

    def add_jump_listener(self, fn: Callable[[int], None]) -> None:
        """``fn(receipt_ns)`` at each clock jump, once what waited is cleared."""
        self.engine.add_jump_listener(fn)

    def remove_jump_listener(self, fn: Callable[[int], None]) -> None:
        self.engine.remove_jump_listener(fn)

    def set_prediction(self, predict: Callable) -> None:
        """The prediction function in effect (the mode's: ``predict_one(s)`` of a wheel
        model, ``evaluate_one(s, sf, pull)`` of a tractor model)."""
        self.mode.set_prediction(predict)

    def set_prediction_selector(self, selector) -> None:
        """``selector(stamp_ns)`` -> the prediction function of an output at that stamp, or
        None to keep the one in effect; None: no selector."""
        self.mode.set_prediction_selector(selector)

    def configured_prediction(self) -> Optional[Callable]:
        """The prediction function of the configured parameters, or None (no model)."""
        return self.mode.configured_prediction()

    def build_prediction(self, params: Mapping[str, Any]) -> Callable:
        """The prediction function for model parameters ``params``, built exactly as a
        parameter change builds it (ParameterError, ModelError)."""
        return self.mode.build_prediction(params)

    @property
    def prediction_model(self):
        """The configured model the predictions come from (the tractor's in tractor mode),
        or None."""
        return self.mode.prediction_model

    def identification_predictor(self, params: Mapping[str, Any]):
        """What the online identifier fits in this mode (None: its one-wheel default)."""
        return self.mode.identification_predictor(params)

    # ------------------------------------------------------------------ settings, model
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
        base = dict(self.model_params)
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
        rebuild = self.mode.needs_model(vehicle_changes)
        if not model_changes and self.model is not None and not rebuild:
            return Proposal(dict(base), self.model, False, 0.0, vp)
        base.update(model_changes)
        p = validate(base)
        t0 = time.perf_counter()
        model, own = self.mode.build(p, vp or self.vehicle_params)
        return Proposal(p, model, True, (time.perf_counter() - t0) * 1e3, vp, own)

    def apply(self, proposal: Proposal, node_changes: Optional[Mapping[str, Any]] = None
              ) -> None:
        """Apply a :class:`Proposal` (and the live node parameters in ``node_changes``)."""
        if proposal.model_changed or self.model is None:
            self.model = proposal.model
            self.model_params = dict(proposal.params)
            self.model_generation += 1
            self.model_error = ""
            self.solve_ms = proposal.solve_ms
            if self.tractor_mode:
                self.tractor = proposal.tractor
            self.mode.model_applied(proposal.model, proposal.tractor)
        if proposal.vehicle_params is not None:
            self.vehicle_params = dict(proposal.vehicle_params)
            self.mode.apply_vehicle(self.vehicle_params)
        if node_changes:
            live = {k: v for k, v in node_changes.items() if k in LIVE_NODE_PARAMETERS}
            if live:
                self.params.update(live)
                s = self.settings = CoreSettings.from_params(self.params)
                self.engine.configure(s.sync_tolerance_s, s.interpolation_span_s,
                                      s.clock_jump_threshold_s, s.horizon_s)
                self.mode.apply_settings(s)
        if self._soil is not None or proposal.identify is not None:
            self._apply_soil(proposal)

    def input_stats(self, key: str) -> InputCounters:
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
        self.inputs[INPUTS.index(key)].count_incompatible_qos(policy)

    # ------------------------------------------------------------------ identify, advice
    # (docs/identification.md §10; the machinery is estimator.soil.SoilWiring, attached
    # through the extension points only when identify.enabled or advice.enabled is true)
    @staticmethod
    def _soil_config(params: Mapping[str, Any]):
        vals = identify_defaults()
        vals.update({k: params[k] for k in IDENTIFY_PARAMETERS if k in params})
        try:
            return vals, identify_settings(vals)
        except ParameterError as exc:
            raise ConfigurationError(str(exc), exc.name) from None

    def _propose_soil(self, changes: Mapping[str, Any]):
        """Validate ``identify.*`` / ``advice.*`` changes (ParameterError); None: none."""
        ch = {k: v for k, v in changes.items() if k in IDENTIFY_PARAMETERS}
        if not ch:
            return None
        vals = dict(self._soil_values)
        vals.update(ch)
        ident, advice = identify_settings(vals)
        old = self._soil_settings[0]
        if ident.enabled and self.model is not None and (
                not old.enabled or ident.parameters != old.parameters):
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
            self._soil.poll(self.clock() if now is None else now, receipt_ns)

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

    @property
    def positioning(self):
        """The :class:`~tire_traction.estimator.position.PositionWiring` (a
        ``position_topic``), or None: its counters and ``summary()``."""
        return self._position

    # ------------------------------------------------------------------ intake
    def wheel(self, buf, receipt_ns: int) -> None:
        """A wheel-speed message (raw CDR) received at ``receipt_ns``."""
        self.mode.wheel(buf, receipt_ns)

    def position(self, buf, receipt_ns: int) -> None:
        """A NavSatFix message (raw CDR) received at ``receipt_ns`` (ignored without
        ``position_topic``)."""
        if self._position is not None:
            self._position.fix(buf, receipt_ns)

    def ground(self, buf, receipt_ns: int) -> None:
        """A ground-speed message (raw CDR) received at ``receipt_ns``."""
        self.engine.scalar(_GROUND, self._dec_g, buf, receipt_ns)

    def force(self, buf, receipt_ns: int) -> None:
        """A drawbar-force message (raw CDR) received at ``receipt_ns``."""
        self.engine.scalar(_FORCE, self._dec_f, buf, receipt_ns)

    def clock_jump(self, receipt_ns: int, why: str = "ROS time jumped back") -> None:
        """Declare a clock jump now (the node's time-jump callback): clear what waits to be
        paired; until each input delivers a sample stamped no later than its receipt time
        plus the threshold, its samples stamped later are from before the jump (in flight
        when the clock went back: dropped, counted ``pre_jump_dropped``)."""
        self.engine.clock_jump(receipt_ns, why)

    # ------------------------------------------------------------------ diagnostics
    @property
    def unpaired(self) -> Dict[str, int]:
        """Samples waiting now: reference samples and outputs waiting for a force."""
        return self.engine.unpaired

    def statuses(self, now: Optional[float] = None) -> List[Status]:
        """The /diagnostics statuses (ROS-free); resets the per-period counters."""
        now = self.clock() if now is None else now
        s = self.settings
        out = input_statuses(self.inputs, now, s.sync_tolerance_s, s.stale_timeout_s)
        out.append(slip_status(self.counters, self.engine.unpaired, s.slip_reference,
                               self.mode.window, s.sync_tolerance_s))
        out.append(model_status(self.model, self.model_params, self.model_generation,
                                self.solve_ms, self.model_error, self.rejected_changes,
                                self.last_rejection))
        out += self.mode.statuses(self.model_error)
        if self._position is not None:
            out += self._position.statuses()
        if self._soil is not None:
            out += self._soil.statuses(now)
        return out
