"""``vehicle.kind: tractor`` (docs/tractor.md): the wheel JointState carries the joints of
both axles (``axle.rear.joints``, ``axle.front.joints``); each wheel sample is (rear omega,
input power of the driven axles, front omega).  At each reference stamp: the rear slip
(``~/slip``, ``~/axle/rear/slip``), the front slip from the front wheels where measured,
else from the lead for a driven front axle (``~/axle/front/slip``), and the tractor's
prediction (:meth:`tire_traction.model.vehicle.TractorModel.evaluate_one`):

* with ``vehicle.weight_transfer: measured`` (default) once the drawbar force at that stamp
  is settled: the axle loads follow from the measured pull; without a force sample for the
  stamp (unmatched, or given up ``horizon_s`` behind), from the fixed point on the
  predicted pull;
* with ``predicted``: at once, the fixed point on the predicted pull.
"""
from __future__ import annotations

import collections
import math
from typing import Any, Callable, List, Mapping

from ..analysis.slip import SlipStatus, slip_ratio
from ..config import build_tractor, validate
from ..errors import ConfigurationError, ModelError, SignalError
from ..model.vehicle import front_slip_from_lead
from ..signals import WheelGroups
from ..signals.vocabulary import Signal
from .diagnostics import LEVEL_ERROR, LEVEL_OK, LEVEL_WARN, Status
from .modes import VehicleMode
from .pairing import NONE, WAIT

__all__ = ["TractorMode"]

_WHEEL = Signal.WHEEL
_NAN = math.nan


class TractorMode(VehicleMode):
    """Two axles, the tractor's drawbar pull and tractive efficiency (see the module
    docstring).  Counters: ``vehicle_counts`` ({predictions, from_measured_pull,
    fixed_point, clamped, not_converged}), ``vehicle_last`` ((front load [N], rear load
    [N], evaluations, pull used [N]) of the newest prediction), ``vehicle_max_evaluations``,
    ``vehicle_problem``."""

    kind = "tractor"
    measured_efficiency_key = "measured_tractive_efficiency"

    def __init__(self, *args, **kwargs):
        self.vehicle_counts = {"predictions": 0, "from_measured_pull": 0, "fixed_point": 0,
                               "clamped": 0, "not_converged": 0}
        self.vehicle_last = None
        self.vehicle_max_evaluations = 0
        self.vehicle_problem = ""
        self.tractor = None
        super().__init__(*args, **kwargs)
        self._front_measured = bool(self.vehicle_params["axle.front.joints"])

    def wheel_groups(self, settings, vehicle_params: Mapping[str, Any]) -> WheelGroups:
        """(rear joints[, front joints])."""
        if settings.wheel_type != "joint_state":
            raise ConfigurationError("vehicle.kind tractor needs wheel_speed_type joint_state "
                                     "(the wheel speeds of each axle)", "wheel_speed_type")
        rear = tuple(vehicle_params["axle.rear.joints"] or ())
        if not rear:
            raise ConfigurationError("vehicle.kind tractor needs axle.rear.joints: the "
                                     "JointState names of the rear wheels", "axle.rear.joints")
        front = tuple(vehicle_params["axle.front.joints"] or ())
        return WheelGroups((rear, front) if front else (rear,),
                           rolling_radius=settings.rolling_radius_m)

    # ------------------------------------------------------------------ settings, models
    def apply_settings(self, settings) -> None:
        self._r_default = settings.rolling_radius_m
        self.window = max(1, int(settings.smoothing_window))
        self._slips_f = collections.deque(maxlen=self.window)
        self._radii()
        super().apply_settings(settings)
        self.radius = self._r_rear

    def apply_vehicle(self, vehicle_params: Mapping[str, Any]) -> None:
        super().apply_vehicle(vehicle_params)
        self._radii()
        self.radius = self._r_rear
        self.bind_outputs()

    def _radii(self) -> None:
        """The live vehicle settings of the per-message path: radii, lead, which axle is
        driven, the weight-transfer source."""
        vp = self.vehicle_params
        r = self._r_default
        rr, rf = vp["axle.rear.rolling_radius_m"], vp["axle.front.rolling_radius_m"]
        self._r_rear = float(r if rr is None else rr)
        self._r_front = float(r if rf is None else rf)
        self._lead = float(vp["vehicle.front_lead"])
        self._lead1 = 1.0 + self._lead
        self._front_wheels = int(vp["axle.front.wheels"])
        self._front_driven = bool(vp["axle.front.driven"]) and self._front_wheels > 0
        self._transfer_measured = vp["vehicle.weight_transfer"] == "measured"

    def bind_outputs(self) -> None:
        super().bind_outputs()
        e = self.emitters
        self._out_pull = e.get("predicted_drawbar_pull")
        self._out_te = e.get("predicted_tractive_efficiency")
        self._out_slip_r = e.get("axle_rear_slip")
        self._out_nt_r = e.get("axle_rear_predicted_net_traction")
        on = self._front_wheels > 0
        self._out_slip_f = e.get("axle_front_slip") if on else None
        self._out_nt_f = e.get("axle_front_predicted_net_traction") if on else None

    @property
    def slip_radius_m(self) -> float:
        return float(self._r_rear)

    def needs_model(self, vehicle_changes: Mapping[str, Any]) -> bool:
        # the rolling radii and the transfer source are per-message settings, not the model
        return self.tractor is None or any(not k.endswith(
            ("rolling_radius_m", "joints", "weight_transfer")) for k in vehicle_changes)

    def build(self, params, vehicle_params):
        tractor = build_tractor(params, vehicle_params)
        tractor.table_error()           # measured once, off the per-message path
        return tractor.wheel_model("rear"), tractor

    def model_applied(self, model, own) -> None:
        self.tractor = self.prediction_model = own
        self._configured = self._predict = own.evaluate_one
        self._slips.clear()
        self._slips_f.clear()

    def build_prediction(self, params: Mapping[str, Any]) -> Callable:
        return build_tractor(validate(params), self.vehicle_params).evaluate_one

    def identification_predictor(self, params: Mapping[str, Any]):
        from ..analysis.calibration import TractorPredictor
        from ..analysis.identification import fit_kind
        return TractorPredictor(params, self.vehicle_params, fit_kind(params))

    # ------------------------------------------------------------------ per message
    def wheel(self, buf, receipt_ns: int) -> None:
        """A wheel-speed JointState with the joints of both axles."""
        eng = self.engine
        inp = eng.received(_WHEEL)
        try:
            r = self._dec_w(buf)
            g = self.groups.split(r)
        except SignalError as exc:
            inp.problem(exc)
            return
        wr, power = g[0]
        if self._front_measured:
            wf, pf = g[1]
            if self._front_driven:
                power += pf
            ok = math.isfinite(wr) and math.isfinite(wf)
        else:
            wf = _NAN
            if self._front_driven:
                power = _NAN              # the front axle's input power is not measured
            ok = math.isfinite(wr)
        eff = r.effort
        if not ok or (eff is not None and not all(map(math.isfinite, eff))):
            inp.nonfinite()
            return
        eng.intake(inp, _WHEEL, r.stamp_ns or receipt_ns, (wr, power, wf), receipt_ns)

    def paired(self, t: int, v: float, w: tuple, rx: int) -> None:
        wr, power, wf = w
        rr = self._r_rear
        s, status = slip_ratio(wr, v, rr)
        c = self.counters
        c.pairs += 1
        if status is not SlipStatus.OK:
            c.status_counts[status.name] += 1
            self._slips.clear()
            self._slips_f.clear()
            return
        c.status_counts["OK"] += 1
        sf = _NAN
        vf = _NAN
        if self._front_measured:
            vf = wf * self._r_front
            sf = 1.0 - v / vf if vf > 0.0 else _NAN
        if self.window > 1 and sf == sf:
            slf = self._slips_f
            slf.append(sf)
            sf = sum(slf) / len(slf)
        s = self.smooth(s)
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
            self._emit_tractor(t, rx, s, sf, _NAN)
        item = (t, v, power, rx, s, sf)
        f = self._force_at(item)
        if f is not WAIT:
            self.force_settled(item, f)

    def force_settled(self, item: tuple, f) -> None:
        t, v, power, rx, s, sf = item
        if f is not NONE:
            self.emit_measured(t, f, v, power, rx)
            if self._transfer_measured:
                self._emit_tractor(t, rx, s, sf, f)
        elif self._transfer_measured:
            self._emit_tractor(t, rx, s, sf, _NAN)

    def force_expired(self, items: List[tuple]) -> None:
        """With the measured weight transfer: predict what waited for a force in vain (the
        fixed point on the predicted pull)."""
        if self._transfer_measured:
            for item in items:
                self._emit_tractor(item[0], item[3], item[4], item[5], _NAN)

    def _emit_tractor(self, t: int, rx: int, s: float, sf: float, pull: float) -> None:
        """The tractor's prediction at rear slip s (front slip sf, NaN: from the lead) with
        the weight transfer of ``pull`` (NaN: the fixed point)."""
        sel = self._select
        if sel is not None:
            p = sel(t)
            if p is not None:
                self._predict = p
        tp = self._predict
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

    # ------------------------------------------------------------------ diagnostics
    def statuses(self, model_error: str) -> List[Status]:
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
            level, msg = LEVEL_ERROR, f"no tractor model: {model_error}"
        elif vc["not_converged"]:
            level, msg = LEVEL_WARN, (f"{vc['not_converged']} prediction(s) without a "
                                      f"converged weight transfer: {self.vehicle_problem}")
        elif vc["clamped"]:
            level, msg = LEVEL_WARN, (f"{vc['clamped']} prediction(s) with a wheel load "
                                      "outside the load table (clamped to its end)")
        return [Status("vehicle", level, msg, vals)]
