"""Wheel slip from wheel and ground speed (ASAE S296 travel reduction), with defined rules
for every input that has no slip.

    s = 1 - v_ground / (omega * r_rolling)                                    [-], 0..1

Rules (the README's "behaviour under faults" table repeats them):

========================  =============================================  ===========
case                      condition                                      status
========================  =============================================  ===========
non-finite input          NaN or inf in omega, v or r, or omega*r        INVALID
                          overflowing to inf (absurdly large inputs)
bad radius                r_rolling <= 0                                 INVALID
standstill                wheel peripheral speed omega*r < ``min_speed``  STANDSTILL
reversing                 omega < 0 or v < -``min_speed``                REVERSING
skid / braking            v > omega*r (s < 0) beyond ``skid_tolerance``  SKID
tiny negative slip        -``skid_tolerance`` <= s < 0 (sensor noise)    OK, s = 0
ordinary                  0 <= s <= 1                                    OK
========================  =============================================  ===========

Only ``OK`` carries a number; every other status returns NaN, and the node publishes no
slip and no prediction for it.  ``min_speed`` defaults to 0.05 m/s (a wheel turning this
slowly is standing still for traction purposes) and ``skid_tolerance`` to 0.01 (1 % of slip,
the noise of a radar against a wheel encoder).
"""
from __future__ import annotations

import enum
import math

import numpy as np

__all__ = ["SlipStatus", "slip_ratio", "slip_ratio_array", "MIN_SPEED", "SKID_TOLERANCE"]

MIN_SPEED = 0.05        # [m/s]
SKID_TOLERANCE = 0.01   # [-]


class SlipStatus(enum.IntEnum):
    OK = 0
    STANDSTILL = 1
    SKID = 2
    REVERSING = 3
    INVALID = 4


def slip_ratio(wheel_angular_speed: float, ground_speed: float, rolling_radius: float,
               *, min_speed: float = MIN_SPEED, skid_tolerance: float = SKID_TOLERANCE,
               wheel_is_linear: bool = False) -> tuple[float, SlipStatus]:
    """Slip of a driven wheel, ASAE S296 travel reduction.

    Parameters
    ----------
    wheel_angular_speed : wheel speed omega [rad/s]; with ``wheel_is_linear`` a wheel-based
        speed omega*r [m/s] (TwistStamped wheel input) and ``rolling_radius`` is ignored.
    ground_speed : true ground speed v [m/s] (radar, GNSS).
    rolling_radius : rolling radius r [m].

    Returns
    -------
    (s, status) : s in [0, 1] when status is ``SlipStatus.OK``, else NaN.
    """
    try:
        w = float(wheel_angular_speed)
        v = float(ground_speed)
        r = 1.0 if wheel_is_linear else float(rolling_radius)
    except (TypeError, ValueError):
        return math.nan, SlipStatus.INVALID
    if not (math.isfinite(w) and math.isfinite(v) and math.isfinite(r)) or r <= 0.0:
        return math.nan, SlipStatus.INVALID
    wheel_speed = w * r
    if not math.isfinite(wheel_speed):      # finite omega and r whose product overflows
        return math.nan, SlipStatus.INVALID
    if w < 0.0 or v < -min_speed:
        return math.nan, SlipStatus.REVERSING
    if wheel_speed < min_speed:
        return math.nan, SlipStatus.STANDSTILL
    s = 1.0 - v / wheel_speed
    if s < 0.0:
        if s < -skid_tolerance:
            return math.nan, SlipStatus.SKID
        s = 0.0
    return min(s, 1.0), SlipStatus.OK


def slip_ratio_array(wheel_angular_speed, ground_speed, rolling_radius: float, *,
                     min_speed: float = MIN_SPEED, skid_tolerance: float = SKID_TOLERANCE,
                     wheel_is_linear: bool = False):
    """Vectorised :func:`slip_ratio`: returns ``(s, status)`` arrays (NaN where not OK)."""
    w = np.asarray(wheel_angular_speed, dtype=float)
    v = np.asarray(ground_speed, dtype=float)
    r = 1.0 if wheel_is_linear else float(rolling_radius)
    w, v = np.broadcast_arrays(w, v)
    status = np.full(w.shape, int(SlipStatus.OK), dtype=np.int8)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
        wheel_speed = w * r
        s = 1.0 - v / wheel_speed
    finite = (np.isfinite(w) & np.isfinite(v) & math.isfinite(r) & (r > 0)
              & np.isfinite(wheel_speed))
    reversing = finite & ((w < 0) | (v < -min_speed))
    standstill = finite & ~reversing & (wheel_speed < min_speed)
    skid = finite & ~reversing & ~standstill & (s < -skid_tolerance)
    status[skid] = SlipStatus.SKID
    status[standstill] = SlipStatus.STANDSTILL
    status[reversing] = SlipStatus.REVERSING
    status[~finite] = SlipStatus.INVALID
    ok = status == SlipStatus.OK
    s = np.where(ok, np.clip(s, 0.0, 1.0), np.nan)
    return s, status
