"""One decode path for the four signals of :data:`~.types.SIGNAL_TYPES`, used by the node,
replay, calibrate, play, estimate and map.

Each decoder takes the CDR bytes of one message and returns the signal's fields; it tries
the ``struct`` fast path (:mod:`tire_traction.signals.cdr`) and falls back to the well-kept
``mcap_ros2`` decoder with the Jazzy message definition (from the rosbags typestore), so it
accepts what real publishers and recorders write: rclpy's trailing padding bytes, big-endian
CDR, a bag whose schema text is empty or ``ros2idl`` (the definition used is always the
Jazzy one, never the bag's), type names without ``/msg/``.

=====================  ====================================================================
decoder                returns
=====================  ====================================================================
:class:`WheelDecoder`  :class:`WheelReading` ``(stamp_ns, names, velocity, effort, linear)``
:class:`ScalarDecoder` ``(stamp_ns, value)``: ground speed [m/s] or drawbar force [N]
:class:`FixDecoder`    :class:`Fix` (a GNSS position)
=====================  ====================================================================

A message that cannot be decoded, or lacks a selected joint, raises
:class:`~tire_traction.errors.SignalError` whose text says why (e.g. ``joint 'rear_left'
not in the JointState (its joints: rear_left_wheel_joint)``).

:class:`WheelGroups` turns a wheel reading into the angular speed [rad/s] and input power
T omega [W] of each group of wheels (one group for the paper's single driven wheel; the rear
and the front axle for a tractor).
"""
from __future__ import annotations

import math
from typing import NamedTuple, Optional, Sequence

from ..errors import SignalError
from .cdr import (MISSING, JointStateReader, header_double, header_horizontal_speed,
                  nav_sat_fix, odometry_speed)
from .types import (JOINT_STATE, NAV_SAT_FIX, ODOMETRY, POSITION_TYPES, SIGNAL_TYPES,
                    TWIST_STAMPED, TWIST_WITH_COVARIANCE_STAMPED, WRENCH_STAMPED,
                    normalize_type)
from .vocabulary import Signal

__all__ = ["WheelReading", "WheelDecoder", "ScalarDecoder", "WheelGroups", "make_decoder",
           "Fix", "FixDecoder",
           "library_decoder", "AGREEMENT"]

#: joints whose speeds agree within this relative difference are averaged when no joint is
#: selected (slip is usually taken over the two wheels of the driven axle)
AGREEMENT = 0.01


class WheelReading(NamedTuple):
    """One wheel-speed message.

    stamp_ns : header stamp [ns]
    names : joint names of ``velocity`` (``()`` for a TwistStamped)
    velocity : tuple of angular speeds [rad/s] (JointState) or one wheel-based speed omega r
        [m/s] (TwistStamped, ``linear`` True)
    effort : tuple of axle torques [N m], or None (no effort for some selected joint)
    linear : True for a TwistStamped wheel speed
    """

    stamp_ns: int
    names: tuple
    velocity: tuple
    effort: Optional[tuple]
    linear: bool = False


_LIB_DECODERS: dict = {}
_SCALAR = (Signal.GROUND, Signal.FORCE)


def library_decoder(msgtype: str):
    """``bytes -> message object`` for ``msgtype`` by ``mcap_ros2`` (the public
    ``DecoderFactory``), with the Jazzy ``.msg`` definition from the rosbags typestore."""
    msgtype = normalize_type(msgtype)
    dec = _LIB_DECODERS.get(msgtype)
    if dec is None:
        from mcap.records import Schema
        from mcap_ros2.decoder import DecoderFactory
        from rosbags.typesys import Stores, get_typestore

        text, _ = get_typestore(Stores.ROS2_JAZZY).generate_msgdef(msgtype, ros_version=2)
        schema = Schema(id=1, name=msgtype, encoding="ros2msg", data=text.encode())
        dec = DecoderFactory().decoder_for("cdr", schema)
        if dec is None:   # pragma: no cover - mcap_ros2 always decodes ros2msg/cdr
            raise SignalError(f"no decoder for {msgtype}")
        _LIB_DECODERS[msgtype] = dec
    return dec


def _slow(msgtype: str, buf):
    try:
        return library_decoder(msgtype)(bytes(buf))
    except SignalError:
        raise
    except Exception as exc:
        raise SignalError(f"undecodable {msgtype} ({type(exc).__name__}: "
                          f"{str(exc).splitlines()[0] if str(exc) else ''})") from None


def _stamp(header) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


class WheelDecoder:
    """Wheel speed from JointState (the joints ``joints``, or every joint when empty) or
    TwistStamped (``twist.linear.x`` = omega r [m/s])."""

    def __init__(self, msgtype: str = JOINT_STATE, joints: Sequence[str] = ()):
        self.msgtype = normalize_type(msgtype)
        if self.msgtype not in SIGNAL_TYPES[Signal.WHEEL]:
            raise SignalError(f"wheel speed cannot come from {msgtype} "
                              f"(accepted: {', '.join(SIGNAL_TYPES[Signal.WHEEL])})")
        self.joints = tuple(joints)
        self.linear = self.msgtype == TWIST_STAMPED
        self._fast = JointStateReader(self.joints) if not self.linear else None

    def __call__(self, buf) -> WheelReading:
        if self.linear:
            r = header_double(buf)
            if r is None:
                m = _slow(self.msgtype, buf)
                r = (_stamp(m.header), float(m.twist.linear.x))
            return WheelReading(r[0], (), (r[1],), None, True)
        r = self._fast(buf)
        if r is MISSING:
            raise SignalError(self._fast.problem)
        if r is None:
            r = self._slow_joint_state(buf)
        return WheelReading(r[0], r[1], r[2], r[3], False)

    def _slow_joint_state(self, buf):
        m = _slow(self.msgtype, buf)
        names = tuple(m.name)
        vel, eff = list(m.velocity), list(m.effort)
        if self.joints:
            missing = [j for j in self.joints if j not in names]
            if missing:
                raise SignalError(
                    f"joint{'s' if len(missing) > 1 else ''} {', '.join(map(repr, missing))} "
                    f"not in the JointState (its joints: {', '.join(names) or 'none'})")
            idx = [names.index(j) for j in self.joints]
        else:
            idx = list(range(len(names)))
            if not names:
                raise SignalError("JointState with no joint")
        if max(idx) >= len(vel):
            raise SignalError(f"JointState has {len(vel)} velocities for {len(names)} joints")
        v = tuple(float(vel[i]) for i in idx)
        e = None if max(idx) >= len(eff) else tuple(float(eff[i]) for i in idx)
        return _stamp(m.header), self.joints or names, v, e


class ScalarDecoder:
    """Ground speed (TwistStamped ``twist.linear.x`` or Odometry ``twist.twist.linear.x``
    [m/s], body frame; TwistWithCovarianceStamped: the horizontal speed
    sqrt(x^2 + y^2) of ``twist.twist.linear`` [m/s], as GNSS drivers publish it in ENU) or
    drawbar force (WrenchStamped ``wrench.force.x`` [N]): ``(stamp_ns, value)``."""

    def __init__(self, signal: Signal, msgtype: str):
        self.msgtype = normalize_type(msgtype)
        if not isinstance(signal, Signal) or signal not in _SCALAR:
            raise SignalError(f"ScalarDecoder takes Signal.GROUND or Signal.FORCE, "
                              f"not {signal!r}")
        if self.msgtype not in SIGNAL_TYPES[signal]:
            raise SignalError(f"{signal.name.lower()} cannot come from {msgtype} "
                              f"(accepted: {', '.join(SIGNAL_TYPES[signal])})")
        self.signal = signal
        self._fast = {ODOMETRY: odometry_speed, TWIST_WITH_COVARIANCE_STAMPED:
                      header_horizontal_speed}.get(self.msgtype, header_double)

    def __call__(self, buf) -> tuple:
        r = self._fast(buf)
        if r is not None:
            return r
        m = _slow(self.msgtype, buf)
        if self.msgtype == ODOMETRY:
            return _stamp(m.header), float(m.twist.twist.linear.x)
        if self.msgtype == WRENCH_STAMPED:
            return _stamp(m.header), float(m.wrench.force.x)
        if self.msgtype == TWIST_WITH_COVARIANCE_STAMPED:
            lin = m.twist.twist.linear
            return _stamp(m.header), math.hypot(float(lin.x), float(lin.y))
        return _stamp(m.header), float(m.twist.linear.x)


class Fix(NamedTuple):
    """One GNSS fix (sensor_msgs/NavSatFix).

    stamp_ns : header stamp [ns]
    status : ``status.status`` (-1 no fix, 0 fix, 1 SBAS, 2 GBAS / RTK)
    latitude, longitude : [deg, WGS84]
    altitude : [m]
    covariance : ``position_covariance``, 9 doubles, ENU [m^2], row-major
    covariance_type : ``position_covariance_type`` (0 unknown .. 3 known)
    """

    stamp_ns: int
    status: int
    latitude: float
    longitude: float
    altitude: float
    covariance: tuple
    covariance_type: int


class FixDecoder:
    """A NavSatFix's :class:`Fix` (``struct`` fast path, the library decoder otherwise)."""

    def __init__(self, msgtype: str = NAV_SAT_FIX):
        self.msgtype = normalize_type(msgtype)
        if self.msgtype not in POSITION_TYPES:
            raise SignalError(f"position cannot come from {msgtype} "
                              f"(accepted: {', '.join(POSITION_TYPES)})")

    def __call__(self, buf) -> Fix:
        r = nav_sat_fix(buf)
        if r is not None:
            return Fix(r[0], r[1], r[2], r[3], r[4], tuple(r[5]), int(r[6]))
        m = _slow(self.msgtype, buf)
        return Fix(_stamp(m.header), int(m.status.status), float(m.latitude),
                   float(m.longitude), float(m.altitude),
                   tuple(float(x) for x in m.position_covariance),
                   int(m.position_covariance_type))


def make_decoder(signal: Signal, msgtype: str, joints: Sequence[str] = ()):
    """The decoder of ``signal`` (a :class:`Signal` with message types in
    :data:`SIGNAL_TYPES`: ``WHEEL``, ``GROUND``, ``FORCE``, ``POSITION``) for messages of
    ``msgtype``; ``joints`` selects the wheel's joints."""
    if signal is Signal.WHEEL:
        return WheelDecoder(msgtype, joints)
    if signal is Signal.POSITION:
        return FixDecoder(msgtype)
    return ScalarDecoder(signal, msgtype)


class WheelGroups:
    """From a :class:`WheelReading` to (omega [rad/s], input power T omega [W]) per group.

    ``groups``: a tuple of joint-name tuples, one per group of wheels (the driven wheel(s) of
    the paper's case: one group; a tractor: rear, front).  A group's omega is the mean of its
    joints' velocities; its input power is the sum of T_i omega_i (NaN unless every joint of
    the group has a finite effort).  An empty groups tuple means "no joint selected": every
    joint of the message forms the one group, and their speeds must agree within
    :data:`AGREEMENT` (1 %), else :class:`SignalError` lists the joints and how to choose.

    ``rolling_radius`` [m] converts a TwistStamped wheel speed (omega r) to omega.
    """

    def __init__(self, groups: Sequence[Sequence[str]] = (), *, rolling_radius: float):
        self.groups = tuple(tuple(g) for g in groups)
        self.joints = tuple(dict.fromkeys(j for g in self.groups for j in g))
        self._index = tuple(tuple(self.joints.index(j) for j in g) for g in self.groups)
        self.rolling_radius = float(rolling_radius)
        self.n_groups = max(1, len(self.groups))

    def split(self, r: WheelReading) -> tuple:
        """((omega, power), ...) per group; :class:`SignalError` if speeds disagree."""
        vel = r.velocity
        if r.linear:
            return ((vel[0] / self.rolling_radius, math.nan),)
        eff = r.effort
        if not self.groups:
            if len(vel) > 1:
                lo, hi = min(vel), max(vel)
                scale = max(abs(lo), abs(hi))
                if hi - lo > AGREEMENT * scale:
                    listing = ", ".join(f"{n} {v:.4g} rad/s" for n, v in zip(r.names, vel))
                    raise SignalError(
                        f"the JointState has {len(vel)} joints whose speeds differ by more "
                        f"than {AGREEMENT:.0%} ({listing}): say which joints are the driven "
                        f"wheel(s) (wheel_joint / --joint NAME[,NAME])")
            return (_group(vel, eff, range(len(vel))),)
        index = self._index
        if len(index) == 1:                     # one group (a single wheel): no generator
            return (_group(vel, eff, index[0]),)
        return tuple(_group(vel, eff, ix) for ix in index)


def _group(vel, eff, ix) -> tuple:
    if len(ix) == 1:
        i = ix[0]
        w = vel[i]
        return w, (eff[i] * w if eff is not None else math.nan)
    w = sum(vel[i] for i in ix) / len(ix)
    if eff is None:
        return w, math.nan
    return w, sum(eff[i] * vel[i] for i in ix)
