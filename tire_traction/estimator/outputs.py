"""The estimator's outputs: their topics, message types and CDR packing, ROS-free.

The live node publishes them (and logs the bytes it publishes); ``tire-traction estimate``
writes the same bytes to its MCAP log.  Both build their emitters here, so an output has one
encoding whichever path produced it.

Each output is ``emit(stamp_ns, receipt_ns, *values)``: ``stamp_ns`` is the header stamp (the
input stamp the output is computed at), ``receipt_ns`` the log time (when the input that
completed it was received), ``values`` the numbers of :data:`OUTPUTS` in order.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Callable, Dict, Optional, Sequence

from ..signals import JOINT_STATE, NAV_SAT_FIX, VECTOR3_STAMPED, WRENCH_STAMPED, stamped_packer

__all__ = ["OutputSpec", "OUTPUTS", "LEVEL_OK", "LEVEL_WARN", "LEVEL_ERROR", "LEVEL_STALE",
           "Status", "make_packers", "make_emitters", "outputs_for", "joint_state_packer",
           "nav_sat_fix_packer", "diagnostic_array_packer"]

LEVEL_OK, LEVEL_WARN, LEVEL_ERROR, LEVEL_STALE = 0, 1, 2, 3


@dataclass(frozen=True)
class OutputSpec:
    """One output topic: name relative to the node (``~/``), type, what the values are."""

    key: str
    topic: str              #: e.g. '~/slip'
    msgtype: str
    fields: tuple           #: the message fields the values go to, in order
    description: str
    tractor_only: bool = False   #: published only with ``vehicle.kind: tractor``
    #: '' = always; 'identify' / 'advice': only with ``identify.enabled`` / ``advice.enabled``
    #: (docs/identification.md)
    feature: str = ""


OUTPUTS: Dict[str, OutputSpec] = {o.key: o for o in (
    OutputSpec("slip", "~/slip", VECTOR3_STAMPED, ("vector.x", "vector.y", "vector.z"),
               "x = slip ratio 0..1 (smoothed), y = wheel speed omega r [m/s], "
               "z = ground speed [m/s]"),
    OutputSpec("predicted_net_traction", "~/predicted_net_traction", WRENCH_STAMPED,
               ("wrench.force.x",), "force.x = model net traction [N]"),
    OutputSpec("predicted_efficiency", "~/predicted_efficiency", VECTOR3_STAMPED,
               ("vector.x",), "x = model tractive efficiency 0..1"),
    OutputSpec("measured_net_traction", "~/measured_net_traction", WRENCH_STAMPED,
               ("wrench.force.x",), "force.x = drawbar force at the slip stamp [N]"),
    OutputSpec("measured_efficiency", "~/measured_efficiency", VECTOR3_STAMPED,
               ("vector.x",), "x = F v / (T omega), with JointState effort = axle torque "
               "(single-wheel mode only)"),
    # tractor mode (vehicle.kind: tractor, docs/tractor.md)
    OutputSpec("predicted_drawbar_pull", "~/predicted_drawbar_pull", WRENCH_STAMPED,
               ("wrench.force.x",), "force.x = the tractor's predicted drawbar pull P [N]",
               True),
    OutputSpec("predicted_tractive_efficiency", "~/predicted_tractive_efficiency",
               VECTOR3_STAMPED, ("vector.x",),
               "x = the tractor's predicted tractive efficiency P / sum(GT/(1 - s)) 0..1", True),
    OutputSpec("measured_tractive_efficiency", "~/measured_tractive_efficiency",
               VECTOR3_STAMPED, ("vector.x",),
               "x = F v / sum over the driven axles' wheels of T omega (needs effort)", True),
    OutputSpec("axle_front_slip", "~/axle/front/slip", VECTOR3_STAMPED,
               ("vector.x", "vector.y", "vector.z"),
               "x = front slip (measured wheels, else from the lead), y = front omega r "
               "[m/s], z = ground speed [m/s]", True),
    OutputSpec("axle_front_predicted_net_traction", "~/axle/front/predicted_net_traction",
               WRENCH_STAMPED, ("wrench.force.x", "wrench.force.y", "wrench.force.z"),
               "force.x = front axle net traction [N] (undriven: -motion resistance), "
               "force.y = 0, force.z = dynamic front axle load [N]", True),
    OutputSpec("axle_rear_slip", "~/axle/rear/slip", VECTOR3_STAMPED,
               ("vector.x", "vector.y", "vector.z"),
               "x = rear slip, y = rear omega r [m/s], z = ground speed [m/s]", True),
    OutputSpec("axle_rear_predicted_net_traction", "~/axle/rear/predicted_net_traction",
               WRENCH_STAMPED, ("wrench.force.x", "wrench.force.y", "wrench.force.z"),
               "force.x = rear axle net traction [N], force.y = 0, force.z = dynamic rear "
               "axle load [N]", True),
    # online soil identification and slip advice (docs/identification.md)
    OutputSpec("soil_estimate", "~/soil_estimate", JOINT_STATE,
               ("name", "position", "velocity", "effort"),
               "one entry per identified parameter: position = estimate, velocity = 95 % "
               "low, effort = 95 % high (paper units; NaN: undetermined); then 'determined', "
               "'applied' (1/0) and 'passes' (used) with position = velocity = effort",
               feature="identify"),
    OutputSpec("optimal_slip", "~/optimal_slip", VECTOR3_STAMPED,
               ("vector.x", "vector.y", "vector.z"),
               "x = slip of best tractive efficiency s* 0..1, y = TE(s*), z = TE at the "
               "averaged current slip (the tractor's TE in tractor mode)", feature="advice"),
    # GNSS position (position_topic; docs/field.md)
    OutputSpec("position", "~/position", NAV_SAT_FIX,
               ("status.status", "latitude", "longitude", "altitude", "position_covariance",
                "position_covariance_type"),
               "the GNSS fix at the estimate's stamp (one per ~/slip with a position): "
               "latitude, longitude [deg], altitude [m] and covariance [m^2] interpolated; "
               "status and covariance type of the nearest fix", feature="position"),
)}


def outputs_for(tractor: bool, features: Optional[Sequence[str]] = None
                ) -> Dict[str, OutputSpec]:
    """The outputs a node publishes: the single-wheel ones, plus the tractor ones in
    tractor mode (``vehicle.kind: tractor``).  ``features``: keep only the outputs of these
    optional features ('identify', 'advice'; None = all of them)."""
    return {k: o for k, o in OUTPUTS.items() if (tractor or not o.tractor_only)
            and (features is None or not o.feature or o.feature in features)}


@dataclass
class Status:
    """One diagnostic status, ROS-free (the node makes a ``DiagnosticStatus`` of it)."""

    name: str
    level: int
    message: str
    values: list            #: [(key, value as str)]


class _Cdr(bytearray):
    """A CDR (little endian, XCDR1) message being written: the 4-byte encapsulation header,
    then fields aligned relative to the payload after it."""

    def __init__(self, stamp_ns: int, frame_id: bytes):
        super().__init__(b"\x00\x01\x00\x00")
        sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
        self += struct.pack("<iII", sec, nsec, len(frame_id))
        self += frame_id

    def align(self, n: int) -> None:
        self.extend(b"\x00" * ((-(len(self) - 4)) % n))

    def u32(self, n: int) -> None:
        self.align(4)
        self += struct.pack("<I", n)

    def string(self, text) -> None:
        b = str(text).encode() + b"\x00"
        self.u32(len(b))
        self += b


def joint_state_packer(frame_id: str = "") -> Callable:
    """CDR (little endian, XCDR1) packer of ``sensor_msgs/msg/JointState``:
    ``pack(stamp_ns, names, position, velocity, effort) -> bytes`` (what rclpy's
    ``serialize_message`` gives; alignment relative to the payload after the 4-byte
    encapsulation header: 4 for lengths and strings, 8 for doubles)."""
    fb = frame_id.encode() + b"\x00"

    def pack(stamp_ns: int, names: Sequence[str], position: Sequence[float],
             velocity: Sequence[float], effort: Sequence[float]) -> bytes:
        out = _Cdr(stamp_ns, fb)
        out.u32(len(names))
        for nm in names:
            out.string(nm)
        for arr in (position, velocity, effort):
            out.u32(len(arr))
            if len(arr):
                out.align(8)
                out += struct.pack("<%dd" % len(arr), *map(float, arr))
        return bytes(out)
    return pack


def diagnostic_array_packer(prefix: str, hardware_id: str) -> Callable:
    """CDR (little endian, XCDR1) packer of ``diagnostic_msgs/msg/DiagnosticArray``:
    ``pack(stamp_ns, statuses) -> bytes`` for :class:`Status` entries, each named
    ``prefix: name`` with ``hardware_id`` (header frame_id ''; the byte ``level``
    unaligned, lengths and strings aligned to 4 relative to the payload)."""
    def pack(stamp_ns: int, statuses: Sequence[Status]) -> bytes:
        out = _Cdr(stamp_ns, b"\x00")
        out.u32(len(statuses))
        for s in statuses:
            out.append(int(s.level))
            out.string(f"{prefix}: {s.name}")
            out.string(s.message)
            out.string(hardware_id)
            out.u32(len(s.values))
            for k, v in s.values:
                out.string(k)
                out.string(v)
        return bytes(out)
    return pack


def nav_sat_fix_packer(frame_id: str = "") -> Callable:
    """CDR (little endian, XCDR1) packer of ``sensor_msgs/msg/NavSatFix``:
    ``pack(stamp_ns, status, latitude, longitude, altitude, covariance (9), covariance_type)
    -> bytes`` (``status.service`` 0; alignment relative to the payload: 2 for the uint16,
    8 for the doubles)."""
    fb = frame_id.encode() + b"\x00"
    off = 4 + 4 + 4 + 4 + len(fb) + 1          # byte offset after status.status
    pad1 = (off - 4) % 2                       # (alignment relative to the payload)
    off += pad1 + 2
    pad2 = (4 - off) % 8
    st = struct.Struct("<4siII%dsb%dxH%dx12dB" % (len(fb), pad1, pad2))
    enc = b"\x00\x01\x00\x00"
    g = 1_000_000_000

    def pack(stamp_ns, status, lat, lon, alt, cov, ctype):
        return st.pack(enc, stamp_ns // g, stamp_ns % g, len(fb), fb, int(status), 0,
                       lat, lon, alt, *cov, int(ctype))
    return pack


def make_packers(frame_id: str = "") -> Dict[str, Callable]:
    """``{key: pack(stamp_ns, *values) -> CDR bytes}`` for every output."""
    out = {}
    for key, spec in OUTPUTS.items():
        if spec.msgtype == NAV_SAT_FIX:
            out[key] = nav_sat_fix_packer(frame_id)
        elif spec.msgtype == JOINT_STATE:
            out[key] = joint_state_packer(frame_id)
        else:
            out[key] = stamped_packer(frame_id, 6 if spec.msgtype == WRENCH_STAMPED else 3,
                                      len(spec.fields))
    return out


def make_emitters(packers: Dict[str, Callable], publish: Dict[str, Callable],
                  log: Optional[Callable] = None,
                  channels: Optional[Dict[str, int]] = None) -> Dict[str, Callable]:
    """``{key: emit(stamp_ns, receipt_ns, *values)}``: pack, log (``log(channel, bytes,
    receipt_ns)``, before publishing, so an interrupt never leaves a published message
    unlogged), publish (``publish[key](bytes)``, may be absent).  One-value outputs get an
    emitter without ``*values`` (four emitters run per input triple in the node)."""
    out = {}
    for key, pack in packers.items():
        pub = publish.get(key)
        ch = (channels or {}).get(key, -1)
        lg = log if log is not None and ch >= 0 else None
        one = len(OUTPUTS[key].fields) == 1 if key in OUTPUTS else False
        out[key] = _emitter(pack, pub, lg, ch, one)
    return out


def _emitter(pack, pub, log, ch, one):
    if one:                 # (no *values packing: most outputs carry one value)
        def emit(stamp_ns, receipt_ns, a):
            b = pack(stamp_ns, a)
            if log is not None:
                log(ch, b, receipt_ns)
            if pub is not None:
                pub(b)
        return emit

    def emit(stamp_ns, receipt_ns, *values):
        b = pack(stamp_ns, *values)
        if log is not None:
            log(ch, b, receipt_ns)
        if pub is not None:
            pub(b)
    return emit
