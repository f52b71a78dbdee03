"""``vehicle.kind: single_wheel`` (the default, the paper's case): one driven wheel; the
slip of each pair, the model's net traction and efficiency at that slip, the measured
drawbar force and efficiency F v / (T omega) at the slip stamp."""
from __future__ import annotations

import math
from typing import Any, Callable, Mapping

from ..analysis.slip import SlipStatus, slip_ratio
from ..config import build_model, validate
from ..errors import SignalError
from ..signals import WheelGroups
from ..signals.vocabulary import Signal
from .modes import VehicleMode
from .pairing import NONE, WAIT

__all__ = ["SingleWheelMode"]

_OK = SlipStatus.OK
_WHEEL = Signal.WHEEL


class SingleWheelMode(VehicleMode):
    """One driven wheel (``wheel_joint``: its JointState joint(s); none: every joint)."""

    kind = "single_wheel"

    def wheel_groups(self, settings, vehicle_params: Mapping[str, Any]) -> WheelGroups:
        j = settings.wheel_joints
        return WheelGroups((j,) if j else (), rolling_radius=settings.rolling_radius_m)

    def build(self, params, vehicle_params):
        return build_model(params), None

    def model_applied(self, model, own) -> None:
        self.prediction_model = model
        self._configured = self._predict = model.predict_one
        self._slips.clear()

    def build_prediction(self, params: Mapping[str, Any]) -> Callable:
        return build_model(validate(params)).predict_one

    def wheel(self, buf, receipt_ns: int) -> None:
        eng = self.engine
        inp = eng.received(_WHEEL)
        try:
            r = self._dec_w(buf)
            (omega, power), = self.groups.split(r)
        except SignalError as exc:
            inp.problem(exc)
            return
        eff = r.effort
        if not math.isfinite(omega) or (eff is not None and not all(map(math.isfinite, eff))):
            inp.nonfinite()
            return
        eng.intake(inp, _WHEEL, r.stamp_ns or receipt_ns, (omega, power), receipt_ns)

    def paired(self, t: int, v: float, w: tuple, rx: int) -> None:
        sel = self._select
        if sel is not None:
            p = sel(t)
            if p is not None:
                self._predict = p
        omega, power = w
        s, status = slip_ratio(omega, v, self.radius)
        c = self.counters
        c.pairs += 1
        if status is not _OK:
            c.status_counts[status.name] += 1
            self._slips.clear()
            return
        c.status_counts["OK"] += 1
        s = self.smooth(s)
        out = self._out_slip
        if out is not None:
            out(t, rx, s, omega * self.radius, v)
        predict = self._predict
        if predict is not None:
            f, e = predict(s)
            if self._out_pnt is not None:
                self._out_pnt(t, rx, f)
            if self._out_peff is not None:
                self._out_peff(t, rx, e)
        f = self._force_at((t, v, power, rx))
        if f is not WAIT and f is not NONE:
            self.emit_measured(t, f, v, power, rx)
