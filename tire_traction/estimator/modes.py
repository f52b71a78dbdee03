"""Vehicle modes of the estimation core: what a pair of (ground speed, wheel value) means
for one ``vehicle.kind``, chosen once when the core is built.

A mode (a :class:`VehicleMode` subclass) decodes the wheel-speed message (its joints), is
connected to the :class:`~.pairing.PairingEngine` (it receives every pair and every settled
drawbar force), and emits the outputs: the slip, the predictions (through the prediction
function in effect, :meth:`VehicleMode.set_prediction`), the measured values.  It also
builds its model for a parameter change and adds its own diagnostic statuses.

Modes are looked up by kind in :data:`MODES` ({kind: "module:Class"}, imported when first
used): ``single_wheel`` (:class:`~.single_wheel.SingleWheelMode`, the paper's case) and
``tractor`` (:class:`~.tractor.TractorMode`).  A new kind is a new module with a
:class:`VehicleMode` subclass and one line here; the other modes do not change.

Extension point for the prediction (online soil identification with ``identify.apply``):
:meth:`VehicleMode.set_prediction` sets the function in effect, and
:meth:`VehicleMode.set_prediction_selector` a ``selector(stamp_ns)`` asked before each
prediction for the function of that stamp (None: keep the one in effect).
"""
from __future__ import annotations

import collections
import importlib
import math
from typing import Any, Callable, Dict, List, Mapping, Optional, Tuple

from ..signals import WheelGroups, make_decoder
from ..signals.vocabulary import Signal
from .diagnostics import PairingCounters, Status
from .emitters import Emitters
from .pairing import NONE, PairingEngine

__all__ = ["VehicleMode", "MODES", "mode_class"]

#: vehicle kind -> "module:Class" of its mode (relative to this package)
MODES: Dict[str, str] = {
    "single_wheel": ".single_wheel:SingleWheelMode",
    "tractor": ".tractor:TractorMode",
}


def mode_class(kind: str) -> type:
    """The :class:`VehicleMode` subclass of ``vehicle.kind`` ``kind`` (KeyError: none)."""
    mod, cls = MODES[kind].split(":")
    return getattr(importlib.import_module(mod, __package__), cls)


class VehicleMode:
    """The part of the core that depends on the vehicle kind (see the module docstring).

    Built by :class:`~.core.EstimatorCore` with its pairing engine, emitters, slip counters,
    settings (:class:`~.core.CoreSettings`), vehicle parameters and wheel message type;
    raises ConfigurationError for settings the kind cannot run with.
    """

    kind = ""
    #: the output key of the measured efficiency
    measured_efficiency_key = "measured_efficiency"

    def __init__(self, engine: PairingEngine, emitters: Emitters, counters: PairingCounters,
                 settings, vehicle_params: Mapping[str, Any], wheel_type: str):
        self.engine = engine
        self.emitters = emitters
        self.counters = counters
        self.vehicle_params = dict(vehicle_params)
        self.groups = self.wheel_groups(settings, self.vehicle_params)
        self._dec_w = make_decoder(Signal.WHEEL, wheel_type, self.groups.joints)
        self._inputs = engine.inputs
        self._force_at = engine.force_at
        self._predict: Optional[Callable] = None      # the prediction function in effect
        self._select: Optional[Callable[[int], Optional[Callable]]] = None
        self._configured: Optional[Callable] = None   # the configured model's
        #: the model the predictions come from (the advice's optimum is on it), or None
        self.prediction_model = None
        self.apply_settings(settings)
        emitters.on_change(self.bind_outputs)
        engine.connect(self.paired, self.force_settled, self.force_expired, self.cleared)

    # ------------------------------------------------------------------ set-up
    def wheel_groups(self, settings, vehicle_params: Mapping[str, Any]) -> WheelGroups:
        """The wheel groups the wheel message is split into (the first: the slip's)."""
        raise NotImplementedError

    def apply_settings(self, settings) -> None:
        """The per-message node settings (at start and after a live change)."""
        self.radius = settings.rolling_radius_m
        self.groups.rolling_radius = settings.rolling_radius_m
        self.window = max(1, int(settings.smoothing_window))
        self._slips = collections.deque(maxlen=self.window)
        self.bind_outputs()

    def apply_vehicle(self, vehicle_params: Mapping[str, Any]) -> None:
        """Accepted vehicle parameters (the live ones change the per-message path)."""
        self.vehicle_params = dict(vehicle_params)

    def bind_outputs(self) -> None:
        """Read the emit functions in use (at start, after each wrap / unwrap)."""
        e = self.emitters
        self._out_slip = e.get("slip")
        self._out_pnt = e.get("predicted_net_traction")
        self._out_peff = e.get("predicted_efficiency")
        self._out_mnt = e.get("measured_net_traction")
        self._out_eff = e.get(self.measured_efficiency_key)

    @property
    def slip_radius_m(self) -> float:
        """The rolling radius of the published slip [m]."""
        return float(self.radius)

    # ------------------------------------------------------------------ models
    def needs_model(self, vehicle_changes: Mapping[str, Any]) -> bool:
        """Whether a vehicle change needs the model built again (model parameters aside)."""
        return False

    def build(self, params: Mapping[str, Any], vehicle_params: Mapping[str, Any]
              ) -> Tuple[Any, Any]:
        """(the wheel model, the mode's own model or None) for validated ``params``."""
        raise NotImplementedError

    def model_applied(self, model, own) -> None:
        """A model (``build``'s pair) was applied: the configured prediction changes."""
        raise NotImplementedError

    def build_prediction(self, params: Mapping[str, Any]) -> Callable:
        """The prediction function for the model parameters ``params``, built as a parameter
        change builds it (raises ParameterError / ModelError)."""
        raise NotImplementedError

    def identification_predictor(self, params: Mapping[str, Any]):
        """What the online identifier fits for this kind (None: its one-wheel default)."""
        return None

    def configured_prediction(self) -> Optional[Callable]:
        """The configured model's prediction function, or None (no model)."""
        return self._configured

    def set_prediction(self, predict: Callable) -> None:
        """The prediction function in effect from now on."""
        self._predict = predict

    @property
    def prediction_selector(self) -> Optional[Callable[[int], Optional[Callable]]]:
        """The prediction selector attached, or None."""
        return self._select

    def set_prediction_selector(self, selector: Optional[Callable[[int], Optional[Callable]]]
                                ) -> None:
        """``selector(stamp_ns)``: the prediction function for an output at that stamp (None:
        the one in effect), asked before each prediction; None: no selector."""
        self._select = selector

    # ------------------------------------------------------------------ per message
    def wheel(self, buf, receipt_ns: int) -> None:
        """A wheel-speed message (raw CDR)."""
        raise NotImplementedError

    def paired(self, t: int, v: float, w: tuple, rx: int) -> None:
        """A reference stamp t with ground speed v [m/s] and wheel value w."""
        raise NotImplementedError

    def force_settled(self, item: tuple, f) -> None:
        """A queued output (``item``: stamp, v, power, receipt, ...) with its force [N] or
        :data:`~.pairing.NONE`."""
        if f is not NONE:
            self.emit_measured(item[0], f, item[1], item[2], item[3])

    def force_expired(self, items: List[tuple]) -> None:
        """Queued outputs given up ``horizon_s`` behind the newest stamp."""

    def cleared(self) -> None:
        """Everything waiting was dropped (a clock jump): the smoothing restarts."""
        self._slips.clear()

    def smooth(self, s: float) -> float:
        """Count a valid slip; the published (smoothed) value."""
        if self.window > 1:
            sl = self._slips
            sl.append(s)
            s = sum(sl) / len(sl)
        c = self.counters
        if s < c.slip_min:
            c.slip_min = s
        if s > c.slip_max:
            c.slip_max = s
        return s

    def emit_measured(self, t: int, f: float, v: float, power: float, rx: int) -> None:
        """The measured net traction f [N] and efficiency F v / P at stamp t (both modes)."""
        if self._out_mnt is not None:
            self._out_mnt(t, rx, f)
        if power == power and power > 0.0:
            eta = f * v / power
            if math.isfinite(eta) and self._out_eff is not None:
                self._out_eff(t, rx, eta)

    # ------------------------------------------------------------------ diagnostics
    def statuses(self, model_error: str) -> List[Status]:
        """The mode's own statuses (none by default)."""
        return []


_WHEEL = Signal.WHEEL
