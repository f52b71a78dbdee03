"""The one decode path (tire_traction.signals) against messages serialized by others: rclpy's
``serialize_message`` (trailing padding), the rosbags serializer, mcap_ros2's encoder; random
messages of every alignment, truncated buffers, big-endian CDR, unusual joint names."""
import math
import random

import numpy as np
import pytest

from tire_traction.config.node import DEFAULT_ROLLING_RADIUS_M as R   # [m] (JointState: unused)
from tire_traction.errors import SignalError
from tire_traction.signals import (JOINT_STATE, ODOMETRY, TWIST_STAMPED, WRENCH_STAMPED,
                                   Signal, WheelGroups, make_decoder, normalize_type,
                                   type_matches)
from tire_traction.signals.cdr import MISSING, JointStateReader, header_double, odometry_speed


def _same(a, b):
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def _same_seq(a, b):
    return a is b is None or (a is not None and b is not None and len(a) == len(b)
                              and all(map(_same, a, b)))


def _rand_name(rng):
    alphabet = 'abcdefghijklmnopqrstuvwxyz_0123456789/'
    return ''.join(rng.choice(alphabet) for _ in range(rng.randrange(0, 23)))


# --------------------------------------------------------------------------- rosbags
@pytest.fixture(scope='module')
def store():
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


def _rb_header(store, t, frame=''):
    T = store.types
    return T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
        sec=int(t // 10**9), nanosec=int(t % 10**9)), frame_id=frame)


def _rb_joint_state(store, t, names, vel, eff=(), pos=(), frame=''):
    return bytes(store.serialize_cdr(store.types[JOINT_STATE](
        header=_rb_header(store, t, frame), name=list(names),
        position=np.array(pos, dtype=float), velocity=np.array(vel, dtype=float),
        effort=np.array(eff, dtype=float)), JOINT_STATE))


def _rb_vec(store, x=0.0):
    return store.types['geometry_msgs/msg/Vector3'](x=float(x), y=0.0, z=0.0)


def _rb_twist(store, t, v, frame=''):
    T = store.types
    return bytes(store.serialize_cdr(T[TWIST_STAMPED](
        header=_rb_header(store, t, frame), twist=T['geometry_msgs/msg/Twist'](
            linear=_rb_vec(store, v), angular=_rb_vec(store))), TWIST_STAMPED))


def _rb_wrench(store, t, f, frame=''):
    T = store.types
    return bytes(store.serialize_cdr(T[WRENCH_STAMPED](
        header=_rb_header(store, t, frame), wrench=T['geometry_msgs/msg/Wrench'](
            force=_rb_vec(store, f), torque=_rb_vec(store))), WRENCH_STAMPED))


def test_rosbags_serialized_messages(store):
    t = 1_700_000_000_123_456_789
    r = make_decoder(Signal.WHEEL, JOINT_STATE, ('b',))(
        _rb_joint_state(store, t, ('a', 'b'), (1.0, 2.5), (10.0, 20.0), frame='base_link'))
    assert r.stamp_ns == t and r.velocity == (2.5,) and r.effort == (20.0,)
    assert make_decoder(Signal.GROUND, TWIST_STAMPED)(_rb_twist(store, t, 1.8, 'radar')) == (t, 1.8)
    assert make_decoder(Signal.FORCE, WRENCH_STAMPED)(_rb_wrench(store, t, -3.5)) == (t, -3.5)


def test_mcap_ros2_encoded_messages():
    """mcap_ros2's own encoder (the Foxglove writer) with a dynamic message definition."""
    from mcap_ros2._dynamic import serialize_dynamic
    from rosbags.typesys import Stores, get_typestore
    text, _ = get_typestore(Stores.ROS2_JAZZY).generate_msgdef(JOINT_STATE, ros_version=2)
    enc = serialize_dynamic(JOINT_STATE, text)[JOINT_STATE]
    buf = enc({'header': {'stamp': {'sec': 5, 'nanosec': 7}, 'frame_id': 'x'},
               'name': ['left', 'right'], 'position': [], 'velocity': [3.0, 3.01],
               'effort': [1.0, 2.0]})
    r = make_decoder(Signal.WHEEL, JOINT_STATE)(buf)
    assert r.stamp_ns == 5_000_000_007 and r.names == ('left', 'right')
    assert r.velocity == (3.0, 3.01) and r.effort == (1.0, 2.0)


def test_trailing_padding_of_rclpy_serializer_is_accepted():
    """rclpy's serialize_message leaves trailing bytes after a JointState; rosbags'
    deserializer rejects such a buffer, the decode path must not."""
    rclpy = pytest.importorskip('rclpy')
    del rclpy
    from rclpy.serialization import serialize_message
    from rosbags.typesys import Stores, get_typestore
    from sensor_msgs.msg import JointState
    m = JointState()
    m.name = ['ab', 'c']
    m.velocity = [1.0, 1.005]
    raw = serialize_message(m)
    with pytest.raises(Exception):      # the library the bag reader used before
        get_typestore(Stores.ROS2_JAZZY).deserialize_cdr(raw, JOINT_STATE)
    r = make_decoder(Signal.WHEEL, JOINT_STATE)(raw)
    assert r.velocity == (1.0, 1.005)
    # and the library fallback takes it too (not only the struct fast path)
    from tire_traction.signals.decode import library_decoder
    assert list(library_decoder(JOINT_STATE)(raw).velocity) == [1.0, 1.005]


def test_big_endian_cdr_goes_through_the_library_decoder(store):
    """XCDR1 big endian (encapsulation 00 00): the struct path declines, mcap_ros2 decodes."""
    from mcap_ros2._dynamic import serialize_dynamic
    text, _ = store.generate_msgdef(WRENCH_STAMPED, ros_version=2)
    enc = serialize_dynamic(WRENCH_STAMPED, text)[WRENCH_STAMPED]
    le = enc({'header': {'stamp': {'sec': 1, 'nanosec': 2}, 'frame_id': 'f'},
              'wrench': {'force': {'x': 123.5, 'y': 0, 'z': 0},
                         'torque': {'x': 0, 'y': 0, 'z': 0}}})
    assert header_double(le) == (1_000_000_002, 123.5)
    # a big-endian buffer, encoded by hand: encapsulation 00 00, big-endian fields
    import struct
    fid = b'f\x00'
    body = struct.pack('>iII', 1, 2, len(fid)) + fid
    body += b'\x00' * ((-(len(body)) % 8))
    body += struct.pack('>6d', 123.5, 0, 0, 0, 0, 0)
    be = b'\x00\x00\x00\x00' + body
    assert header_double(be) is None
    assert make_decoder(Signal.FORCE, WRENCH_STAMPED)(be) == (1_000_000_002, 123.5)


def test_type_name_spellings():
    for name in ('sensor_msgs/msg/JointState', 'sensor_msgs/JointState',
                 'sensor_msgs::msg::JointState', 'sensor_msgs::msg::dds_::JointState_'):
        assert normalize_type(name) == JOINT_STATE
        assert type_matches(name, (JOINT_STATE, TWIST_STAMPED))
    assert not type_matches('geometry_msgs/TwistStamped', (JOINT_STATE,))
    # a wheel decoder accepts the ROS 1 spelling
    assert make_decoder(Signal.WHEEL, 'sensor_msgs/JointState').msgtype == JOINT_STATE
    with pytest.raises(SignalError, match='accepted'):
        make_decoder(Signal.FORCE, TWIST_STAMPED)


def test_the_signals_layer_speaks_the_one_vocabulary():
    """SIGNAL_TYPES and make_decoder are keyed by the Signal enum (issue 22): the message
    types of every signal but TORQUE (which rides on the wheel's JointState), the error text
    by the signal's name, and a bare string refused rather than guessed."""
    from tire_traction.signals import NAV_SAT_FIX, SIGNAL_TYPES, TWIST_WITH_COVARIANCE_STAMPED
    assert SIGNAL_TYPES == {Signal.WHEEL: (JOINT_STATE, TWIST_STAMPED),
                            Signal.GROUND: (TWIST_STAMPED, ODOMETRY,
                                            TWIST_WITH_COVARIANCE_STAMPED),
                            Signal.FORCE: (WRENCH_STAMPED,),
                            Signal.POSITION: (NAV_SAT_FIX,)}
    with pytest.raises(SignalError, match=r'^force cannot come from .*TwistStamped'):
        make_decoder(Signal.FORCE, TWIST_STAMPED)
    for wrong in ('ground', 1, Signal.TORQUE):
        with pytest.raises(SignalError, match='takes Signal.GROUND or Signal.FORCE'):
            make_decoder(wrong, TWIST_STAMPED)


def test_joint_selection_and_reasons(store):
    t = 10**9
    buf = _rb_joint_state(store, t, ('rear_left_wheel_joint', 'rear_right_wheel_joint'),
                          (2.0, 2.01))
    with pytest.raises(SignalError) as e:
        make_decoder(Signal.WHEEL, JOINT_STATE, ('rear_left_wheel',))(buf)
    assert "'rear_left_wheel'" in str(e.value) and 'rear_left_wheel_joint' in str(e.value)
    r = make_decoder(Signal.WHEEL, JOINT_STATE, ('rear_right_wheel_joint',))(buf)
    assert r.velocity == (2.01,) and r.effort is None
    # fewer velocities than names
    short = _rb_joint_state(store, t, ('a', 'b'), (2.0,))
    with pytest.raises(SignalError, match='^JointState has 1 velocity for 2 joints$'):
        make_decoder(Signal.WHEEL, JOINT_STATE, ('b',))(short)
    with pytest.raises(SignalError, match='^JointState has 1 velocity for 2 joints$'):
        make_decoder(Signal.WHEEL, JOINT_STATE, ('a', 'b'))(short)
    none = _rb_joint_state(store, t, ('a', 'b'), ())
    with pytest.raises(SignalError, match='^JointState has 0 velocities for 2 joints$'):
        make_decoder(Signal.WHEEL, JOINT_STATE)(none)


def test_wheel_groups_mean_agreement_and_power(store):
    t = 10**9
    both = _rb_joint_state(store, t, ('l', 'r'), (2.0, 2.01), (100.0, 200.0))
    r = make_decoder(Signal.WHEEL, JOINT_STATE)(both)
    (w, p), = WheelGroups(rolling_radius=R).split(r)         # no joint selected: they agree
    assert w == pytest.approx(2.005) and p == pytest.approx(100 * 2.0 + 200 * 2.01)
    apart = make_decoder(Signal.WHEEL, JOINT_STATE)(
        _rb_joint_state(store, t, ('front_l', 'rear_l'), (2.0, 2.5)))
    with pytest.raises(SignalError) as e:
        WheelGroups(rolling_radius=R).split(apart)
    assert 'front_l' in str(e.value) and 'rear_l' in str(e.value) and 'wheel_joint' in str(e.value)
    g = WheelGroups((('rear_l',), ('front_l',)), rolling_radius=R)
    r = make_decoder(Signal.WHEEL, JOINT_STATE, g.joints)(
        _rb_joint_state(store, t, ('front_l', 'rear_l'), (2.0, 2.5)))
    (wr, pr), (wf, pf) = g.split(r)
    assert (wr, wf) == (2.5, 2.0) and math.isnan(pr) and math.isnan(pf)


def test_one_reader_over_a_stream_of_reordered_and_renamed_joints(store):
    """One decoder over a stream (its name cache in use), the case the cache must not get
    wrong: the same frame id (so the names start at the same offset) and names of equal
    lengths, reordered or one renamed from message to message, with and without effort.
    Each message decodes to what rosbags' deserializer gives for it (the expected fields
    computed from that, not from the fast path), the selected joint's own velocity."""
    rng = random.Random(21)
    pool = ['rear_left', 'rear_rite', 'front_lft', 'frontrght']      # all 9 bytes
    t = 1_700_000_000_000_000_000
    for joints in [('rear_left',), ('rear_rite', 'rear_left'), ()]:
        dec = make_decoder(Signal.WHEEL, JOINT_STATE, joints)
        rd = JointStateReader(joints)
        fast = 0
        for i in range(200):
            names = rng.sample(pool, rng.randint(2, 4))
            if rng.random() < 0.8:                          # mostly: the selection is there
                for j in joints:
                    if j not in names:
                        names[rng.randrange(len(names))] = j
                names = list(dict.fromkeys(names))
            vel = [float(10 * i + k) for k in range(len(names))]
            eff = [] if rng.random() < 0.3 else [float(-10 * i - k) for k in range(len(names))]
            buf = _rb_joint_state(store, t + i, names, vel, eff, frame='base_link')
            exp = _expected_js(store.deserialize_cdr(buf, JOINT_STATE), joints)
            if exp is SignalError:
                with pytest.raises(SignalError):
                    dec(buf)
                assert rd(buf) is MISSING
                continue
            r = dec(buf)
            assert (r.stamp_ns, r.names, r.velocity, r.effort) == exp, (i, names, joints)
            fr = rd(buf)
            assert fr == exp, (i, names, joints)
            fast += 1
        assert fast > 100


# --------------------------------------------------------------------------- rclpy
def _expected_js(msg, joints):
    """What the decode path gives for a JointState: (stamp, names, velocity, effort) or a
    SignalError (missing joint, too few velocities)."""
    names = list(msg.name)
    if joints:
        if any(j not in names for j in joints):
            return SignalError
        idx = [names.index(j) for j in joints]
    else:
        if not names:
            return SignalError
        idx = list(range(len(names)))
    if max(idx) >= len(msg.velocity):
        return SignalError
    vel = tuple(msg.velocity[i] for i in idx)
    eff = None if max(idx) >= len(msg.effort) else tuple(msg.effort[i] for i in idx)
    st = msg.header.stamp
    return (st.sec * 10**9 + st.nanosec, tuple(joints) or tuple(names), vel, eff)


def test_decoders_equal_rclpy_deserialize_message():
    """On random messages serialized by rclpy (frame_id and joint names of every length, so
    every alignment; sequences of 0..4 elements; special floats; truncated buffers), the
    decode path gives exactly the fields of rclpy's deserialize_message, or a SignalError
    where the message lacks what is asked; the struct fast path either agrees or declines."""
    pytest.importorskip('rclpy')
    from geometry_msgs.msg import TwistStamped, WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState
    rng = random.Random(20261214)
    specials = [0.0, -0.0, 1.5, -2.25e-308, 5e-324, 1.7976931348623157e308, math.inf,
                -math.inf, math.nan]

    def val():
        return rng.choice(specials) if rng.random() < 0.2 else rng.uniform(-1e4, 1e4)

    def stamp(m):
        m.header.stamp.sec = rng.randrange(-2**31, 2**31)
        m.header.stamp.nanosec = rng.randrange(0, 2**32)
        m.header.frame_id = _rand_name(rng)
        return m

    fast = 0
    shared = make_decoder(Signal.WHEEL, JOINT_STATE, ('rear',))   # one decoder: cache hits/misses
    for _ in range(500):
        js = stamp(JointState())
        names = [_rand_name(rng) for _ in range(rng.randrange(0, 5))]
        names = list(dict.fromkeys(n for n in names if n))
        if rng.random() < 0.5:
            names.insert(rng.randrange(0, len(names) + 1), 'rear')
        js.name = names
        js.position = [val() for _ in range(rng.randrange(0, 5))]
        js.velocity = [val() for _ in range(rng.randrange(0, 5))]
        js.effort = [val() for _ in range(rng.randrange(0, 5))]
        raw = serialize_message(js)
        back = deserialize_message(raw, JointState)
        choices = [(), (rng.choice(names),) if names else ('x',), ('not_there',),
                   tuple(names[:2])]
        for joints in choices:
            dec = make_decoder(Signal.WHEEL, JOINT_STATE, joints)
            exp = _expected_js(back, joints)
            for _ in range(2):                        # second call: cached name index
                if exp is SignalError:
                    with pytest.raises(SignalError):
                        dec(raw)
                else:
                    r = dec(raw)
                    assert (r.stamp_ns, r.names) == exp[:2]
                    assert _same_seq(r.velocity, exp[2]) and _same_seq(r.effort, exp[3])
            fr = JointStateReader(joints)(raw)
            # plain little-endian CDR with ASCII names: the struct path must not decline,
            # and gives the same fields (MISSING where the decoder raises)
            assert fr is not None, (names, joints)
            if exp is SignalError:
                assert fr is MISSING
            else:
                assert fr[:2] == exp[:2] and _same_seq(fr[2], exp[2]) \
                    and _same_seq(fr[3], exp[3])
                fast += 1
        exp = _expected_js(back, ('rear',))
        if exp is not SignalError:
            r = shared(raw)
            assert _same_seq(r.velocity, exp[2]) and _same_seq(r.effort, exp[3])
        tw = stamp(TwistStamped())
        tw.twist.linear.x, tw.twist.angular.z = val(), val()
        raw = serialize_message(tw)
        ref = deserialize_message(raw, TwistStamped)
        got = make_decoder(Signal.GROUND, TWIST_STAMPED)(raw)
        assert got[0] == ref.header.stamp.sec * 10**9 + ref.header.stamp.nanosec
        assert _same(got[1], ref.twist.linear.x)
        w = make_decoder(Signal.WHEEL, TWIST_STAMPED)(raw)
        assert w.linear and _same(w.velocity[0], ref.twist.linear.x) and w.effort is None
        wr = stamp(WrenchStamped())
        wr.wrench.force.x, wr.wrench.torque.z = val(), val()
        raw = serialize_message(wr)
        assert _same(make_decoder(Signal.FORCE, WRENCH_STAMPED)(raw)[1],
                     deserialize_message(raw, WrenchStamped).wrench.force.x)
        od = stamp(Odometry())
        od.child_frame_id = _rand_name(rng)
        od.pose.covariance = [val() for _ in range(36)]
        od.twist.twist.linear.x = val()
        od.twist.covariance = [val() for _ in range(36)]
        raw = serialize_message(od)
        assert _same(make_decoder(Signal.GROUND, ODOMETRY)(raw)[1],
                     deserialize_message(raw, Odometry).twist.twist.linear.x)
        assert _same(odometry_speed(raw)[1], od.twist.twist.linear.x)
        assert odometry_speed(raw)[0] == od.header.stamp.sec * 10**9 + od.header.stamp.nanosec
        assert header_double(serialize_message(tw))[0] == got[0]
        # a JointState cut anywhere: the fields deserialize_message gives, or a SignalError
        # (never another exception: the struct path checks every length it reads)
        full = serialize_message(js)
        cut = full[:rng.randrange(0, len(full))]
        try:
            ref = deserialize_message(cut, JointState)
        except Exception:
            ref = None
        for joints in ((), ('rear',)):
            try:
                got_js = make_decoder(Signal.WHEEL, JOINT_STATE, joints)(cut)
            except SignalError:
                continue
            assert ref is not None, (len(cut), len(full))
            want = _expected_js(ref, joints)
            assert want is not SignalError and got_js.stamp_ns == want[0]
            assert _same_seq(got_js.velocity, want[2]) and _same_seq(got_js.effort, want[3])
        # truncated: the fields deserialize_message gives, or a SignalError
        for typ, sig, mt, m in ((TwistStamped, Signal.GROUND, TWIST_STAMPED, tw),
                                (WrenchStamped, Signal.FORCE, WRENCH_STAMPED, wr),
                                (Odometry, Signal.GROUND, ODOMETRY, od)):
            full = serialize_message(m)
            cut = full[:rng.randrange(0, len(full))]
            try:
                ref = deserialize_message(cut, typ)
            except Exception:
                ref = None
            try:
                got = make_decoder(sig, mt)(cut)
            except SignalError:
                got = None
            if got is not None:
                assert ref is not None, (typ, len(cut), len(full))
                x = (ref.twist.twist.linear.x if typ is Odometry else
                     ref.twist.linear.x if typ is TwistStamped else ref.wrench.force.x)
                assert _same(got[1], x)
    assert fast > 300, fast      # the fast path did most of the work


def test_non_ascii_joint_names_fall_back_to_the_library():
    pytest.importorskip('rclpy')
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    m = JointState()
    m.name = ['wheel_\u00e9', 'rear']
    m.velocity = [9.0, 2.0]
    raw = serialize_message(m)
    assert JointStateReader(('rear',))(raw) is None          # not the fast path
    assert make_decoder(Signal.WHEEL, JOINT_STATE, ('rear',))(raw).velocity == (2.0,)


@pytest.mark.parametrize('frame', ['', 'b', 'base_link', 'a_frame_of_seventeen'])
def test_stamped_packer_reads_back_with_rosbags(store, frame):
    """The outputs' packer (integer ns stamp; all values, or the first values and the rest
    zero) against the rosbags deserializer: every frame-id length (all alignments of the
    doubles)."""
    from tire_traction.signals import stamped_packer
    t = 1_797_000_123_456_789_012
    v3 = stamped_packer(frame, 3)(t, 0.25, -1.5, 3.0)
    m = store.deserialize_cdr(v3, 'geometry_msgs/msg/Vector3Stamped')
    assert (m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id) == \
        (*divmod(t, 10**9), frame)
    assert (m.vector.x, m.vector.y, m.vector.z) == (0.25, -1.5, 3.0)
    assert stamped_packer(frame, 3, 3)(t, 0.25, -1.5, 3.0) == v3
    one = store.deserialize_cdr(stamped_packer(frame, 3, 1)(t, 7.5),
                                'geometry_msgs/msg/Vector3Stamped')
    assert (one.vector.x, one.vector.y, one.vector.z) == (7.5, 0.0, 0.0)
    w = store.deserialize_cdr(stamped_packer(frame, 6, 1)(t, -2.0),
                              'geometry_msgs/msg/WrenchStamped')
    assert w.wrench.force.x == -2.0 and w.wrench.torque.z == 0.0
    assert w.header.stamp.nanosec == t % 10**9
    with pytest.raises(ValueError):
        stamped_packer(frame, 3, 4)


def test_wheel_groups_and_readings_by_hand(store):
    """WheelGroups.split against the rules written out: a TwistStamped wheel speed is
    omega r (omega = v / r, no power, its own stamp); one selected joint's power is T omega;
    no joint selected: speeds exactly 1 % apart still agree, more do not; one group unless
    several are given; a reading is angular unless said otherwise."""
    from tire_traction.signals import WheelReading
    t = 1_700_000_000_123_456_789
    w = make_decoder(Signal.WHEEL, TWIST_STAMPED)(_rb_twist(store, t, 1.58, 'radar'))
    assert (w.stamp_ns, w.names, w.velocity, w.effort, w.linear) == (t, (), (1.58,), None,
                                                                     True)
    (om, pw), = WheelGroups(rolling_radius=0.5).split(w)
    assert om == 1.58 / 0.5 and math.isnan(pw)
    one = make_decoder(Signal.WHEEL, JOINT_STATE, ('r',))(
        _rb_joint_state(store, t, ('l', 'r'), (2.0, 2.5), (300.0, 400.0)))
    assert WheelGroups((('r',),), rolling_radius=R).split(one) == ((2.5, 400.0 * 2.5),)
    assert WheelReading(t, ('a',), (2.0,), (10.0,)).linear is False
    assert WheelGroups(rolling_radius=R).split(
        WheelReading(t, ('a',), (2.0,), (10.0,))) == ((2.0, 20.0),)
    # exactly 1 % apart (100 - 99 == 0.01 * 100 in floats): they agree; a bit more: refused
    edge = make_decoder(Signal.WHEEL, JOINT_STATE)(_rb_joint_state(store, t, ('l', 'r'),
                                                              (99.0, 100.0)))
    (om, pw), = WheelGroups(rolling_radius=R).split(edge)
    assert om == 99.5 and math.isnan(pw)
    apart = make_decoder(Signal.WHEEL, JOINT_STATE)(_rb_joint_state(store, t, ('l', 'r'),
                                                               (98.99, 100.0)))
    with pytest.raises(SignalError, match='differ by more than 1%'):
        WheelGroups(rolling_radius=R).split(apart)
    assert [WheelGroups(g, rolling_radius=R).n_groups
            for g in ((), (('a',),), (('a',), ('b', 'c')))] == [1, 1, 2]


def test_library_path_joint_state_reasons(store):
    """The library fallback (non-ASCII names: the struct path declines) gives the same
    answers and reasons as the fast path: the selected joints in the order asked, their
    effort; one missing joint or several (plural), a JointState without joints."""
    t = 5 * 10**9 + 7
    buf = _rb_joint_state(store, t, ('höger', 'vänster'), (2.0, 2.5), (30.0, 40.0))
    assert JointStateReader(('vänster',))(buf) is None                  # declined
    r = make_decoder(Signal.WHEEL, JOINT_STATE, ('vänster', 'höger'))(buf)
    assert (r.stamp_ns, r.names, r.velocity, r.effort) == (t, ('vänster', 'höger'),
                                                           (2.5, 2.0), (40.0, 30.0))
    r = make_decoder(Signal.WHEEL, JOINT_STATE)(buf)                          # every joint
    assert (r.names, r.velocity, r.effort) == (('höger', 'vänster'), (2.0, 2.5), (30.0, 40.0))
    with pytest.raises(SignalError) as e:
        make_decoder(Signal.WHEEL, JOINT_STATE, ('x', 'y'))(buf)
    assert str(e.value).startswith("joints 'x', 'y' not in the JointState (its joints: "
                                   "höger, vänster)")
    with pytest.raises(SignalError) as e:
        make_decoder(Signal.WHEEL, JOINT_STATE, ('x', 'höger'))(buf)
    assert str(e.value).startswith("joint 'x' not in the JointState")
    empty = _rb_joint_state(store, t, (), ())
    with pytest.raises(SignalError, match='JointState with no joint'):
        make_decoder(Signal.WHEEL, JOINT_STATE)(empty)
