"""The GNSS fast paths (signals.cdr ``nav_sat_fix``, ``header_horizontal_speed``) and their
decoders (``FixDecoder``, the ground ``ScalarDecoder`` of a TwistWithCovarianceStamped)
against messages serialized by others: the rosbags serializer (little and big endian) and
rclpy's ``serialize_message`` (trailing padding), with receivers' messages written by hand.

The rule, as for the JointState reader (test_decode.py): on plain little-endian CDR the
struct path never declines and gives exactly the fields of a full deserializer; a message
cut anywhere is declined by the struct path (never another exception, never a value read
past the end), and the decoder then raises SignalError as the library does.
"""
import math
import random

import numpy as np
import pytest

from tire_traction.errors import SignalError
from tire_traction.signals import (NAV_SAT_FIX, TWIST_WITH_COVARIANCE_STAMPED, Signal,
                                   make_decoder)
from tire_traction.signals.cdr import header_horizontal_speed, nav_sat_fix
from tire_traction.signals.decode import Fix, FixDecoder, ScalarDecoder

_SPECIALS = [0.0, -0.0, 1.5, -2.25e-308, 5e-324, 1.7976931348623157e308, math.inf,
             -math.inf, math.nan]


@pytest.fixture(scope='module')
def store():
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


def _same(a, b):
    return a == b or (a != a and b != b)


def _same_seq(a, b):
    return len(a) == len(b) and all(map(_same, a, b))


def _header(store, sec, nsec, frame):
    T = store.types
    return T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
        sec=sec, nanosec=nsec), frame_id=frame)


def _fix_msg(store, sec, nsec, frame, status, service, lat, lon, alt, cov, cov_type):
    T = store.types
    return T[NAV_SAT_FIX](
        header=_header(store, sec, nsec, frame),
        status=T['sensor_msgs/msg/NavSatStatus'](status=status, service=service),
        latitude=lat, longitude=lon, altitude=alt,
        position_covariance=np.array(cov, dtype=float), position_covariance_type=cov_type)


def _vel_msg(store, sec, nsec, frame, lin, ang, cov):
    T = store.types
    v3 = T['geometry_msgs/msg/Vector3']
    return T[TWIST_WITH_COVARIANCE_STAMPED](
        header=_header(store, sec, nsec, frame),
        twist=T['geometry_msgs/msg/TwistWithCovariance'](
            twist=T['geometry_msgs/msg/Twist'](linear=v3(x=lin[0], y=lin[1], z=lin[2]),
                                               angular=v3(x=ang[0], y=ang[1], z=ang[2])),
            covariance=np.array(cov, dtype=float)))


def _ser(store, msg, msgtype, little_endian=True):
    return bytes(store.serialize_cdr(msg, msgtype, little_endian=little_endian))


def _fix_fields(m):
    """The Fix a full deserializer's message gives (the expected value)."""
    return Fix(int(m.header.stamp.sec) * 10**9 + int(m.header.stamp.nanosec),
               int(m.status.status), float(m.latitude), float(m.longitude), float(m.altitude),
               tuple(float(x) for x in m.position_covariance), int(m.position_covariance_type))


def _assert_fix(got, want):
    assert (got.stamp_ns, got.status, got.covariance_type) == \
        (want.stamp_ns, want.status, want.covariance_type)
    assert _same_seq((got.latitude, got.longitude, got.altitude),
                     (want.latitude, want.longitude, want.altitude))
    assert _same_seq(got.covariance, want.covariance) and len(got.covariance) == 9


def _random_messages(store, rng, n):
    """``n`` (NavSatFix, TwistWithCovarianceStamped) pairs: frame ids of 0..40 characters
    (every alignment of what follows; longer than the fields before them), stamps over the
    whole int32/uint32 range, every int8 status and uint8 covariance type, special
    floats."""
    def val():
        return rng.choice(_SPECIALS) if rng.random() < 0.2 else rng.uniform(-1e4, 1e4)
    out = []
    for i in range(n):
        frame = ('gnss_antenna_link/' * 3)[:i % 41]
        sec, nsec = rng.randrange(-2**31, 2**31), rng.randrange(0, 2**32)
        fix = _fix_msg(store, sec, nsec, frame, rng.randrange(-128, 128),
                       rng.randrange(0, 2**16), val(), val(), val(),
                       [val() for _ in range(9)], rng.randrange(0, 256))
        vel = _vel_msg(store, sec, nsec, frame, (val(), val(), val()),
                       (val(), val(), val()), [val() for _ in range(36)])
        out.append((fix, vel))
    return out


def test_receiver_messages_by_hand(store):
    """What u-blox / NMEA drivers publish, the expected fields written by hand: a NavSatFix
    (frame 'gps', RTK fix, diagonal covariance known) and an ENU velocity of 3 m/s east and
    4 m/s north, 0.5 m/s up: 5 m/s horizontal, whatever the vertical speed and angular
    rates."""
    raw = _ser(store, _fix_msg(store, 1_700_000_000, 250_000_000, 'gps', 2, 1, 52.2297,
                               21.0122, 110.5, [0.0004, 0, 0, 0, 0.0004, 0, 0, 0, 0.0025], 2),
               NAV_SAT_FIX)
    want = Fix(1_700_000_000_250_000_000, 2, 52.2297, 21.0122, 110.5,
               (0.0004, 0.0, 0.0, 0.0, 0.0004, 0.0, 0.0, 0.0, 0.0025), 2)
    assert FixDecoder()(raw) == want
    assert make_decoder(Signal.POSITION, NAV_SAT_FIX)(raw) == want
    assert nav_sat_fix(raw) == tuple(want)
    # no fix (status -1), covariance unknown
    raw = _ser(store, _fix_msg(store, 7, 999_999_999, 'gps', -1, 1, 0.0, 0.0, 0.0,
                               [0.0] * 9, 0), NAV_SAT_FIX)
    assert nav_sat_fix(raw) == (7_999_999_999, -1, 0.0, 0.0, 0.0, (0.0,) * 9, 0)
    for frame in ('', 'gps', 'gnss_link', 'ublox_gps_antenna'):
        raw = _ser(store, _vel_msg(store, 3, 5, frame, (3.0, 4.0, 0.5), (0.1, -0.2, 9.0),
                                   [0.01 * k for k in range(36)]),
                   TWIST_WITH_COVARIANCE_STAMPED)
        assert header_horizontal_speed(raw) == (3_000_000_005, 5.0)
        assert ScalarDecoder(Signal.GROUND, TWIST_WITH_COVARIANCE_STAMPED)(raw) == \
            (3_000_000_005, 5.0)
        # west and south: a speed, not a velocity
        raw = _ser(store, _vel_msg(store, 3, 5, frame, (-0.6, -0.8, 0.0), (0.0, 0.0, 0.0),
                                   [0.0] * 36), TWIST_WITH_COVARIANCE_STAMPED)
        assert header_horizontal_speed(raw) == (3_000_000_005, 1.0)


def test_fast_paths_equal_rosbags_and_never_decline(store):
    """Random messages: the struct paths give exactly rosbags' deserialized fields (the
    horizontal speed = hypot(x, y) of ``twist.twist.linear``) and never decline plain
    little-endian CDR; the decoders give the same."""
    rng = random.Random(20261218)
    fix_dec = make_decoder(Signal.POSITION, NAV_SAT_FIX)
    vel_dec = make_decoder(Signal.GROUND, TWIST_WITH_COVARIANCE_STAMPED)
    for fix, vel in _random_messages(store, rng, 300):
        raw = _ser(store, fix, NAV_SAT_FIX)
        want = _fix_fields(store.deserialize_cdr(raw, NAV_SAT_FIX))
        r = nav_sat_fix(raw)
        assert r is not None, fix.header.frame_id
        _assert_fix(Fix(*r[:5], tuple(r[5]), r[6]), want)
        assert isinstance(r[6], int) and isinstance(r[1], int)
        _assert_fix(fix_dec(raw), want)
        raw = _ser(store, vel, TWIST_WITH_COVARIANCE_STAMPED)
        back = store.deserialize_cdr(raw, TWIST_WITH_COVARIANCE_STAMPED)
        lin = back.twist.twist.linear
        stamp = back.header.stamp.sec * 10**9 + back.header.stamp.nanosec
        r = header_horizontal_speed(raw)
        assert r is not None, vel.header.frame_id
        assert r[0] == stamp and _same(r[1], math.hypot(lin.x, lin.y))
        got = vel_dec(raw)
        assert got[0] == stamp and _same(got[1], math.hypot(lin.x, lin.y))


def test_cut_messages_are_declined_at_every_length(store):
    """Each message cut at every length: the struct path declines (None, no exception) and
    the decoder raises SignalError, as the library does on the same bytes; the whole message
    is read.  Frame ids of 0..8 characters (every alignment of the fields after them) and
    of 24 and 40."""
    rng = random.Random(7)
    fix_dec, vel_dec = FixDecoder(), ScalarDecoder(Signal.GROUND, TWIST_WITH_COVARIANCE_STAMPED)
    msgs = _random_messages(store, rng, 41)
    for fix, vel in msgs[:9] + [msgs[24], msgs[40]]:
        for msg, msgtype, fast, dec in ((fix, NAV_SAT_FIX, nav_sat_fix, fix_dec),
                                        (vel, TWIST_WITH_COVARIANCE_STAMPED,
                                         header_horizontal_speed, vel_dec)):
            raw = _ser(store, msg, msgtype)
            assert fast(raw) is not None
            for k in range(len(raw)):
                cut = raw[:k]
                assert fast(cut) is None, (msgtype, k, len(raw))
                with pytest.raises(SignalError):
                    dec(cut)


def test_big_endian_and_other_encapsulations_take_the_library_path(store):
    """Big-endian CDR (00 00) and an unknown encapsulation byte are declined by the struct
    paths; the decoders give the library's fields (big-endian) or a SignalError."""
    rng = random.Random(11)
    for fix, vel in _random_messages(store, rng, 17):
        want = _fix_fields(fix)
        be = _ser(store, fix, NAV_SAT_FIX, little_endian=False)
        assert be[:2] == b'\x00\x00' and nav_sat_fix(be) is None
        _assert_fix(FixDecoder()(be), want)
        lin = vel.twist.twist.linear
        be = _ser(store, vel, TWIST_WITH_COVARIANCE_STAMPED, little_endian=False)
        assert header_horizontal_speed(be) is None
        got = ScalarDecoder(Signal.GROUND, TWIST_WITH_COVARIANCE_STAMPED)(be)
        assert got[0] == want.stamp_ns and _same(got[1], math.hypot(lin.x, lin.y))
        for raw, fast in ((_ser(store, fix, NAV_SAT_FIX), nav_sat_fix),
                          (_ser(store, vel, TWIST_WITH_COVARIANCE_STAMPED),
                           header_horizontal_speed)):
            assert fast(raw) is not None
            assert fast(b'\x01' + raw[1:]) is None          # not 00 xx
            assert fast(raw[:1] + b'\x03' + raw[2:]) is None  # 00 03: PL_CDR_LE


def test_rclpy_serialized_gnss_messages():
    """Messages serialized by rclpy (trailing padding bytes): the struct paths take them and
    agree with rclpy's deserialize_message field for field."""
    pytest.importorskip('rclpy')
    from geometry_msgs.msg import TwistWithCovarianceStamped
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import NavSatFix
    rng = random.Random(5)
    for i in range(40):
        f = NavSatFix()
        f.header.stamp.sec, f.header.stamp.nanosec = rng.randrange(0, 2**31), rng.randrange(10**9)
        f.header.frame_id = 'gps_link'[:i % 9]
        f.status.status, f.status.service = rng.randrange(-128, 128), rng.randrange(2**16)
        f.latitude, f.longitude = rng.uniform(-90, 90), rng.uniform(-180, 180)
        f.altitude = rng.uniform(-100, 5000)
        f.position_covariance = [rng.uniform(0, 10) for _ in range(9)]
        f.position_covariance_type = rng.randrange(256)
        raw = serialize_message(f)
        back = deserialize_message(raw, NavSatFix)
        r = nav_sat_fix(raw)
        assert r is not None
        _assert_fix(Fix(*r[:5], tuple(r[5]), r[6]), _fix_fields(back))
        v = TwistWithCovarianceStamped()
        v.header = f.header
        v.twist.twist.linear.x, v.twist.twist.linear.y = rng.uniform(-9, 9), rng.uniform(-9, 9)
        v.twist.twist.linear.z = rng.uniform(-9, 9)
        v.twist.covariance = [rng.uniform(0, 1) for _ in range(36)]
        raw = serialize_message(v)
        back = deserialize_message(raw, TwistWithCovarianceStamped)
        assert header_horizontal_speed(raw) == (
            back.header.stamp.sec * 10**9 + back.header.stamp.nanosec,
            math.hypot(back.twist.twist.linear.x, back.twist.twist.linear.y))


def test_position_decoder_refuses_other_types():
    for t in ('geometry_msgs/msg/TwistStamped', 'sensor_msgs/msg/JointState', 'NavSatFixx'):
        with pytest.raises(SignalError, match='position cannot come from'):
            FixDecoder(t)
    assert FixDecoder('sensor_msgs/NavSatFix').msgtype == NAV_SAT_FIX
    with pytest.raises(SignalError, match='ground cannot come from'):
        ScalarDecoder(Signal.GROUND, NAV_SAT_FIX)
