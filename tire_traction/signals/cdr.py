"""The fast path: the fields the signals need, read straight from CDR bytes with ``struct``.

Building the full Python message was two thirds of the node's callback time, for the one or
two fields it needs.  These functions follow XCDR1 little endian (what rmw_fastrtps writes and
rosbag2 records): a 4-byte encapsulation header ``00 01 xx xx``, then the payload, each
primitive aligned to its size relative to the payload start (offset 4); a string is a uint32
length (including the NUL) and the bytes; a sequence a uint32 count and the elements (the
8-alignment of doubles only when the count is > 0).  Trailing bytes after the last field
(rclpy's serializer leaves some) are ignored.

Anything unexpected (another encapsulation, a buffer shorter than the message, a count past
the end, a joint name that is not plain ASCII) returns ``None``: the caller then uses the
library decoder (:mod:`tire_traction.signals.decode`), so the values are always those of a
full deserializer (test/signals/test_decode.py checks both against rclpy, rosbags and
mcap_ros2 serializations).

The same module packs the node's outputs (``Header + n float64``) into CDR bytes.
"""
from __future__ import annotations

import math
import struct
from typing import Optional

__all__ = ["header_double", "header_horizontal_speed", "nav_sat_fix", "odometry_speed",
           "JointStateReader", "stamped_packer", "MISSING"]

_HDR = struct.Struct("<iII")       # header.stamp.sec, .nanosec, frame_id length (at offset 4)
_U32 = struct.Struct("<I")
_F64 = struct.Struct("<d")
_XY = struct.Struct("<2d")
_I8 = struct.Struct("<b")
_FIX = struct.Struct("<12d")

#: returned by :class:`JointStateReader` for a well-formed message that lacks what is asked
#: (a joint not in ``name``, fewer velocities than names): see ``JointStateReader.problem``
MISSING = ()


def header_double(buf, n_doubles: int = 6) -> Optional[tuple]:
    """(stamp [ns], first double) of ``Header + n doubles`` (TwistStamped: twist.linear.x,
    WrenchStamped: wrench.force.x), or None (not plain little-endian CDR)."""
    if len(buf) < 16 or buf[0] != 0 or buf[1] != 1:
        return None
    sec, nsec, n = _HDR.unpack_from(buf, 4)
    p = 16 + n
    p += (4 - p) & 7                               # 8-align relative to the payload
    if p + 8 * n_doubles > len(buf):
        return None
    return sec * 1_000_000_000 + nsec, _F64.unpack_from(buf, p)[0]


def header_horizontal_speed(buf) -> Optional[tuple]:
    """(stamp [ns], sqrt(x^2 + y^2) [m/s]) of ``twist.twist.linear`` of a
    geometry_msgs/TwistWithCovarianceStamped (Header, 6 doubles, 36 doubles of covariance),
    or None (not plain little-endian CDR)."""
    if len(buf) < 16 or buf[0] != 0 or buf[1] != 1:
        return None
    sec, nsec, n = _HDR.unpack_from(buf, 4)
    p = 16 + n
    p += (4 - p) & 7
    if p + 8 * 42 > len(buf):
        return None
    x, y = _XY.unpack_from(buf, p)
    return sec * 1_000_000_000 + nsec, math.hypot(x, y)


def nav_sat_fix(buf) -> Optional[tuple]:
    """(stamp [ns], status, latitude [deg], longitude [deg], altitude [m], covariance (9
    doubles, ENU [m^2]), covariance type) of a sensor_msgs/NavSatFix, or None (not plain
    little-endian CDR)."""
    if len(buf) < 16 or buf[0] != 0 or buf[1] != 1:
        return None
    sec, nsec, n = _HDR.unpack_from(buf, 4)
    p = 16 + n                                     # status.status (int8)
    if p + 4 > len(buf):
        return None
    status = _I8.unpack_from(buf, p)[0]
    p += 1
    p += (4 - p) & 1                               # status.service (uint16), 2-aligned
    p += 2
    p += (4 - p) & 7
    if p + 8 * 12 + 1 > len(buf):
        return None
    v = _FIX.unpack_from(buf, p)
    return (sec * 1_000_000_000 + nsec, status, v[0], v[1], v[2], v[3:12],
            buf[p + 96])


def odometry_speed(buf) -> Optional[tuple]:
    """(stamp [ns], twist.twist.linear.x [m/s]) of nav_msgs/Odometry, or None."""
    if len(buf) < 16 or buf[0] != 0 or buf[1] != 1:
        return None
    sec, nsec, n = _HDR.unpack_from(buf, 4)
    p = 16 + n
    p += (-p) & 3                                  # child_frame_id length
    if p + 4 > len(buf):
        return None
    p += 4 + _U32.unpack_from(buf, p)[0]
    p += (4 - p) & 7
    # pose.pose (7 doubles), pose.covariance (36), twist.twist.linear.x ...; 85 doubles in all
    if p + 8 * 85 > len(buf):
        return None
    return sec * 1_000_000_000 + nsec, _F64.unpack_from(buf, p + 8 * 43)[0]


class JointStateReader:
    """``(stamp [ns], names, velocity, effort)`` of a JointState, for the selected joints.

    ``joints`` empty: every joint of the message, in its order.  Otherwise those joints, in
    the order given (``names`` is then ``joints``).  ``velocity`` is a tuple of floats [rad/s];
    ``effort`` a tuple of floats [N m], or None when the message has no effort for some
    selected joint (effort shorter than the joint's index).  Returns None to fall back (not
    plain CDR, unusual names), or :data:`MISSING` when the message lacks a selected joint or
    its velocity; the reason is then in :attr:`problem`.

    The joint indices are cached with the bytes of the name sequence they were found in (and
    their offset, which fixes the alignment): a message with the same names is not parsed
    again.
    """

    __slots__ = ("joints", "_jb", "_c_start", "_c_bytes", "_c_end", "_c_idx", "_c_names",
                 "problem")

    def __init__(self, joints=()):
        self.joints = tuple(joints)
        self._jb = tuple(j.encode() + b"\x00" for j in self.joints)
        self._c_start = -1
        self._c_bytes = b""
        self._c_end = 0
        self._c_idx: tuple = ()
        self._c_names: tuple = ()
        self.problem = ""

    def _names(self, buf, p: int) -> Optional[tuple]:
        """(end of the name sequence, indices of the selected joints, names) or None."""
        end = len(buf)
        if p + 4 > end:
            return None
        k = _U32.unpack_from(buf, p)[0]
        p += 4
        if k > (end - p) // 4:
            return None
        raw = []
        for _ in range(k):
            p += (-p) & 3
            if p + 4 > end:
                return None
            n = _U32.unpack_from(buf, p)[0]
            s = p + 4
            p = s + n
            if p > end:
                return None
            name = bytes(buf[s:p])
            # only plain names take the fast path: NUL-terminated ASCII without inner NUL
            if n == 0 or name[-1] != 0 or not name.isascii() or name.find(0) != n - 1:
                return None
            raw.append(name)
        names = tuple(b[:-1].decode() for b in raw)
        if not self._jb:
            return p, tuple(range(k)), names
        idx = tuple(raw.index(jb) if jb in raw else -1 for jb in self._jb)
        return p, idx, names

    def __call__(self, buf):
        if type(buf) is not bytes:
            buf = bytes(buf)
        if len(buf) < 16 or buf[0] != 0 or buf[1] != 1:
            return None
        sec, nsec, n = _HDR.unpack_from(buf, 4)
        p = 16 + n
        p += (-p) & 3
        if p == self._c_start and buf.startswith(self._c_bytes, p):
            p, idx, names = self._c_end, self._c_idx, self._c_names
        else:
            r = self._names(buf, p)
            if r is None:
                return None
            self._c_start, self._c_bytes = p, bytes(buf[p:r[0]])
            self._c_end, self._c_idx, self._c_names = r
            p, idx, names = r
        end = len(buf)
        # position, velocity, effort: sequence<double> each
        p += (-p) & 3
        if p + 4 > end:
            return None
        k = _U32.unpack_from(buf, p)[0]
        p += 4
        if k:
            p += (4 - p) & 7
            p += 8 * k
        p += (-p) & 3
        if p + 4 > end:
            return None
        nv = _U32.unpack_from(buf, p)[0]
        p += 4
        vel = p
        if nv:
            p += (4 - p) & 7
            vel = p
            p += 8 * nv
        p += (-p) & 3
        if p + 4 > end:
            return None
        ne = _U32.unpack_from(buf, p)[0]
        p += 4
        eff = p
        if ne:
            p += (4 - p) & 7
            eff = p
            p += 8 * ne
        if p > end:
            return None
        stamp = sec * 1_000_000_000 + nsec
        if len(idx) == 1:                      # the usual case: one selected joint
            i = idx[0]
            if i < 0 or i >= nv:
                self.problem = self._why(idx, names, nv)
                return MISSING
            v = (_F64.unpack_from(buf, vel + 8 * i)[0],)
            if i >= ne:
                return stamp, self.joints or names, v, None
            return stamp, self.joints or names, v, (_F64.unpack_from(buf, eff + 8 * i)[0],)
        if not idx or min(idx) < 0 or max(idx) >= nv:
            self.problem = self._why(idx, names, nv)
            return MISSING
        v = tuple(_F64.unpack_from(buf, vel + 8 * i)[0] for i in idx)
        if max(idx) >= ne:
            return stamp, self.joints or names, v, None
        return stamp, self.joints or names, v, tuple(_F64.unpack_from(buf, eff + 8 * i)[0]
                                                     for i in idx)

    def _why(self, idx, names, nv) -> str:
        if not names:
            return "JointState with no joint"
        missing = [j for j, i in zip(self.joints, idx) if i < 0]
        if missing:
            return (f"joint{'s' if len(missing) > 1 else ''} {', '.join(map(repr, missing))} "
                    f"not in the JointState (its joints: {', '.join(names)})")
        return f"JointState has {nv} velocit{'y' if nv == 1 else 'ies'} for {len(names)} joints"


def stamped_packer(frame_id: str, n_doubles: int, n_values: Optional[int] = None):
    """CDR (little endian, XCDR1) packer for ``Header + n float64`` messages:
    ``packer(stamp_ns, *values) -> bytes`` with the stamp in integer nanoseconds and
    ``n_values`` values (default: all ``n_doubles``), the remaining doubles zero.  One Python
    call per message: this is the node's output path, four messages per input triple.

    Vector3Stamped is header + 3 doubles, WrenchStamped header + 6 doubles; alignment of the
    doubles is 8 relative to the payload start (after the 4-byte encapsulation header).
    """
    if n_values is None:
        n_values = n_doubles
    if not 0 < n_values <= n_doubles:
        raise ValueError(f"n_values {n_values} not in 1..{n_doubles}")
    fb = frame_id.encode() + b"\x00"
    off = 4 + 4 + 4 + len(fb)
    pad = (-off) % 8
    st = struct.Struct("<4siII%ds%dx%dd" % (len(fb), pad, n_doubles))
    enc = b"\x00\x01\x00\x00"
    n = len(fb)
    pack = st.pack
    zeros = (0.0,) * (n_doubles - n_values)
    g = 1_000_000_000
    if n_values == 1 and not zeros:
        def packer_ns(stamp_ns, a):
            return pack(enc, stamp_ns // g, stamp_ns % g, n, fb, a)
    elif n_values == 1:
        def packer_ns(stamp_ns, a):
            return pack(enc, stamp_ns // g, stamp_ns % g, n, fb, a, *zeros)
    else:
        def packer_ns(stamp_ns, *values):
            return pack(enc, stamp_ns // g, stamp_ns % g, n, fb, *values, *zeros)
    return packer_ns
