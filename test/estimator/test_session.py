"""One session object wires the node and ``tire-traction estimate`` (estimator/session.py):
topic names as rcl resolves them, the outputs per mode and feature, the emitters (log
before publish; outputs enabled live), the /diagnostics bytes, and, end to end, the node's
log and the offline log with the same channels for the same parameters."""
import numpy as np
import pytest

from tire_traction.config import defaults
from tire_traction.estimator.outputs import Status, diagnostic_array_packer
from tire_traction.estimator.session import LogChannels, Session, input_topics, resolve_name

S = 1_000_000_000
NODE = 'tire_traction_estimator'
#: the tractor's parameters (as config/mfwd_tractor.yaml)
VEHICLE = {'vehicle.kind': 'tractor', 'vehicle.wheelbase_m': 2.5, 'vehicle.hitch_height_m': 0.45,
           'vehicle.front_lead': 0.02, 'axle.front.static_load_kn': 18.0,
           'axle.front.driven': True, 'axle.front.joints': ['front_left', 'front_right'],
           'axle.front.rolling_radius_m': 0.6, 'axle.rear.static_load_kn': 26.0,
           'axle.rear.joints': ['rear_left', 'rear_right'], 'axle.rear.rolling_radius_m': 0.79}
STATUSES = [Status('model', 2, 'rejected: soil.n = 0 (ü)', [('a', '1'), ('bb', 'xxxxx')]),
            Status('x', 0, '', []), Status('logging', 3, 'abc', [('k', ''), ('path', '/p/q')])]


def _rosbags_diagnostics(stamp_ns, statuses, prefix):
    """The same DiagnosticArray serialized by rosbags (an independent serializer)."""
    from rosbags.typesys import Stores, get_typestore
    st = get_typestore(Stores.ROS2_JAZZY)
    T = st.types
    msg = T['diagnostic_msgs/msg/DiagnosticArray'](
        header=T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
            sec=stamp_ns // S, nanosec=stamp_ns % S), frame_id=''),
        status=[T['diagnostic_msgs/msg/DiagnosticStatus'](
            level=s.level, name=f'{prefix}: {s.name}', message=s.message, hardware_id=prefix,
            values=[T['diagnostic_msgs/msg/KeyValue'](key=k, value=v) for k, v in s.values])
            for s in statuses])
    return bytes(st.serialize_cdr(msg, 'diagnostic_msgs/msg/DiagnosticArray'))


@pytest.mark.parametrize('statuses', [STATUSES, [], STATUSES[1:2], STATUSES[::-1]])
def test_diagnostics_bytes_are_what_rosbags_serializes(statuses):
    stamp = 1_700_000_123 * S + 456_789_001
    got = Session(defaults(), namespace='t1').diagnostics_cdr(statuses, stamp)
    assert got == _rosbags_diagnostics(stamp, statuses, f'/t1/{NODE}')
    assert diagnostic_array_packer('/n', '/n')(stamp, statuses) == \
        _rosbags_diagnostics(stamp, statuses, '/n')


def test_diagnostics_bytes_read_back_by_rclpy():
    pytest.importorskip('rclpy')
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message
    arr = deserialize_message(diagnostic_array_packer('/a/b', '/a/b')(5 * S + 7, STATUSES),
                              DiagnosticArray)
    assert (arr.header.stamp.sec, arr.header.stamp.nanosec) == (5, 7)
    assert [(s.level, s.name, s.message, s.hardware_id, [(v.key, v.value) for v in s.values])
            for s in arr.status] == [
        (bytes([s.level]), f'/a/b: {s.name}', s.message, '/a/b', list(s.values))
        for s in STATUSES]


@pytest.mark.parametrize('name', ['~/slip', '~/axle/front/slip', 'wheel_speed', '/abs/topic',
                                  'fix'])
@pytest.mark.parametrize('namespace', ['', '/', 't1', '/t1', '/a/b'])
def test_resolve_name_is_rcl_expansion(name, namespace):
    pytest.importorskip('rclpy')
    from rclpy.expand_topic_name import expand_topic_name
    ns = '/' + namespace.strip('/')
    assert resolve_name(name, namespace) == expand_topic_name(name, NODE, ns)


def _names(session):
    return {k: (t.name, t.msgtype) for k, t in session.outputs.items()}


def test_outputs_per_mode_and_feature_written_out():
    v3, wr = 'geometry_msgs/msg/Vector3Stamped', 'geometry_msgs/msg/WrenchStamped'
    base = {'slip': v3, 'predicted_net_traction': wr, 'predicted_efficiency': v3,
            'measured_net_traction': wr, 'measured_efficiency': v3}
    p = {**defaults(), 'position_topic': ''}
    assert _names(Session(p, namespace='t1')) == {
        k: (f'/t1/{NODE}/{k}', t) for k, t in base.items()}
    # the default position_topic 'fix': the GNSS input and ~/position
    s = Session(defaults())
    assert s.inputs['position'].name == '/fix'
    assert s.inputs['position'].msgtype == 'sensor_msgs/msg/NavSatFix'
    assert _names(s)['position'] == (f'/{NODE}/position', 'sensor_msgs/msg/NavSatFix')
    tractor = {**base, 'predicted_drawbar_pull': wr, 'predicted_tractive_efficiency': v3,
               'measured_tractive_efficiency': v3, 'axle/front/slip': v3,
               'axle/front/predicted_net_traction': wr, 'axle/rear/slip': v3,
               'axle/rear/predicted_net_traction': wr}
    s = Session({**p, **VEHICLE, 'identify.enabled': True})
    assert {n for n, _ in _names(s).values()} == \
        {f'/{NODE}/{k}' for k in tractor} | {f'/{NODE}/soil_estimate'}
    assert _names(s)['soil_estimate'][1] == 'sensor_msgs/msg/JointState'
    # enabled later (a live parameter change): only what is new is added
    assert s.enable({'identify.enabled': True, 'advice.enabled': True}) == ['optimal_slip']
    assert s.enable({'advice.enabled': True}) == []


def test_input_topics_resolved_with_the_resolver_given():
    seen = []

    def resolve(n):
        seen.append(n)
        return '/remapped/' + n
    got = input_topics({'ground_speed_type': 'odometry', 'wheel_speed_topic': 'w'}, resolve)
    assert {k: (t.name, t.msgtype) for k, t in got.items()} == {
        'wheel_speed': ('/remapped/w', 'sensor_msgs/msg/JointState'),
        'ground_speed': ('/remapped/ground_speed', 'nav_msgs/msg/Odometry'),
        'drawbar_force': ('/remapped/drawbar_force', 'geometry_msgs/msg/WrenchStamped'),
        'position': ('/remapped/fix', 'sensor_msgs/msg/NavSatFix')}
    assert seen == ['w', 'ground_speed', 'drawbar_force', 'fix']


class _Writer:
    """Records what a log gets: channels and writes."""

    def __init__(self):
        self.topics, self.calls = [], []

    def add_topic(self, topic, msgtype, qos=None):
        self.topics.append((topic, msgtype, qos))
        return len(self.topics) - 1

    def write(self, ch, data, t):
        self.calls.append(('log', self.topics[ch][0], data, t))


def test_emitters_log_before_publish_and_late_outputs_once_enabled():
    s = Session({**defaults(), 'position_topic': ''}, namespace='t1')
    w = _Writer()
    ch = s.open_log(w, input_qos='in', output_qos='out')
    assert [t[0] for t in w.topics] == (
        ['/t1/wheel_speed', '/t1/ground_speed', '/t1/drawbar_force']
        + [f'/t1/{NODE}/{k}' for k in ('slip', 'predicted_net_traction',
                                       'predicted_efficiency', 'measured_net_traction',
                                       'measured_efficiency')] + ['/diagnostics'])
    assert [t[2] for t in w.topics] == ['in'] * 3 + ['out'] * 5 + [None]
    publish = {k: (lambda b, _k=k: w.calls.append(('pub', _k, b))) for k in s.outputs}
    offline = s.emitters(publish, w.write, ch)
    assert set(offline) == set(s.outputs)
    emit = s.emitters(publish, w.write, ch, live=True)
    assert set(emit) == set(s.outputs) | {'soil_estimate', 'optimal_slip'}
    emit['predicted_net_traction'](3 * S, 4 * S, 1234.5)
    emit['slip'](3 * S, 4 * S, 0.25, 2.0, 1.5)
    (_, topic, b1, t1), (_, key, b2) = w.calls[:2]
    assert (w.calls[0][0], topic, t1, w.calls[1][0], key) == (
        'log', f'/t1/{NODE}/predicted_net_traction', 4 * S, 'pub', 'predicted_net_traction')
    assert b1 == b2
    # the CDR: rosbags reads back the stamp and the values
    from helpers.cdr import decode
    m = decode('geometry_msgs/msg/WrenchStamped', b1)
    assert (m.header.stamp.sec, m.wrench.force.x, m.wrench.force.y) == (3, 1234.5, 0.0)
    m = decode('geometry_msgs/msg/Vector3Stamped', w.calls[2][2])
    assert (m.vector.x, m.vector.y, m.vector.z) == (0.25, 2.0, 1.5)
    # an output not enabled yet: packed, neither logged nor published
    n = len(w.calls)
    emit['optimal_slip'](5 * S, 6 * S, 0.12, 0.7, 0.65)
    assert len(w.calls) == n
    # enabled live: the node adds its publisher and its channel; the same emitter uses them
    assert s.enable({'advice.enabled': True}) == ['optimal_slip']
    s.log_output(w, ch, 'optimal_slip', 'out')
    publish['optimal_slip'] = lambda b: w.calls.append(('pub', 'optimal_slip', b))
    emit['optimal_slip'](5 * S, 6 * S, 0.12, 0.7, 0.65)
    assert [c[:2] for c in w.calls[n:]] == [('log', f'/t1/{NODE}/optimal_slip'),
                                            ('pub', 'optimal_slip')]
    m = decode('geometry_msgs/msg/Vector3Stamped', w.calls[n][2])
    assert (m.header.stamp.sec, m.vector.x, m.vector.z) == (5, 0.12, 0.65)


def test_emitters_without_log_or_channel_only_publish():
    s = Session({**defaults(), 'position_topic': ''})
    got = []
    emit = s.emitters({'slip': got.append}, None, LogChannels())
    emit['slip'](S, S, 0.1, 1.0, 0.9)
    emit['measured_net_traction'](S, S, 10.0)
    assert len(got) == 1


# ------------------------------------------------------------------ node and offline
def _write_tractor_bag(path, ns):
    """One message on each of the tractor's inputs and the GNSS fix in namespace ``ns``,
    written with the rosbags Writer."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from helpers.bags import store
    from helpers.cdr import joint_state, twist, wrench
    st = store()
    T = st.types
    fix = T['sensor_msgs/msg/NavSatFix'](
        header=T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
            sec=10, nanosec=0), frame_id='gnss'),
        status=T['sensor_msgs/msg/NavSatStatus'](status=0, service=1), latitude=48.0,
        longitude=11.0, altitude=500.0, position_covariance=np.zeros(9),
        position_covariance_type=0)
    msgs = [(f'/{ns}/wheel_speed', 'sensor_msgs/msg/JointState',
             joint_state(10 * S, 2.0, names=('front_left', 'front_right', 'rear_left',
                                             'rear_right'))),
            (f'/{ns}/ground_speed', 'geometry_msgs/msg/TwistStamped', twist(10 * S, 1.5)),
            (f'/{ns}/drawbar_force', 'geometry_msgs/msg/WrenchStamped', wrench(10 * S, 9e3)),
            (f'/{ns}/fix', 'sensor_msgs/msg/NavSatFix',
             bytes(st.serialize_cdr(fix, 'sensor_msgs/msg/NavSatFix')))]
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        for i, (topic, ty, data) in enumerate(msgs):
            w.write(w.add_connection(topic, ty, typestore=st), 10 * S + i, data)
    return path


def _channels(run_dir):
    """[(topic, schema name)] of a log's MCAP channels in id order (read with mcap)."""
    from pathlib import Path

    from mcap.reader import make_reader
    out = []
    for f in sorted(Path(run_dir).glob('*.mcap')):
        with open(f, 'rb') as fh:
            summ = make_reader(fh).get_summary()
        out += [(c.topic, summ.schemas[c.schema_id].name)
                for _, c in sorted(summ.channels.items())]
    return out


def test_node_and_estimate_log_the_same_channels_for_the_same_parameters(ros, tmp_path):
    """Tractor mode, identification and advice on, a GNSS input, namespace /t1: the live
    node's log and ``estimate_bag``'s log have the same channels (topics, types, order), the
    node publishes on exactly the logged output topics, and its diagnostics carry its
    fully qualified name."""
    from rclpy.parameter import Parameter

    from tire_traction.estimator.node import TractionEstimator
    from tire_traction.estimator.offline import estimate_bag
    from tire_traction.estimator.outputs import OUTPUTS
    features = {'identify.enabled': True, 'advice.enabled': True}
    bag = _write_tractor_bag(tmp_path / 'bag', 't1')
    off = tmp_path / 'offline'
    estimate_bag(bag, {**defaults(), **VEHICLE, **features}, off, namespace='t1')
    est = ros.add(TractionEstimator(
        context=ros.context, namespace='/t1', parameter_overrides=[
            Parameter(k, value=v) for k, v in {**VEHICLE, **features,
                                                'log_dir': str(tmp_path / 'logs')}.items()]))
    pubs = {p.topic_name: p.msg_type for p in est.publishers}
    statuses = est.diagnostics().status
    est.close_log()
    live = _channels(est.log_path)
    assert live == _channels(off)
    outs = [(t, ty) for t, ty in live if t.startswith(f'/t1/{NODE}/')]
    # every output (tractor mode, all features on), in OUTPUTS order
    assert [t for t, _ in outs] == [f'/t1/{NODE}/{o.topic[2:]}' for o in OUTPUTS.values()]
    for topic, ty in outs + [('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray')]:
        cls = pubs[topic]
        assert f'{cls.__module__.split(".")[0]}/msg/{cls.__name__}' == ty
    assert live[:4] == [('/t1/wheel_speed', 'sensor_msgs/msg/JointState'),
                        ('/t1/ground_speed', 'geometry_msgs/msg/TwistStamped'),
                        ('/t1/drawbar_force', 'geometry_msgs/msg/WrenchStamped'),
                        ('/t1/fix', 'sensor_msgs/msg/NavSatFix')]
    assert statuses and all(s.name.startswith(f'/t1/{NODE}: ') and s.hardware_id == f'/t1/{NODE}'
                            for s in statuses)


class _Log:
    def __init__(self, ok=True, error=None, dropped=0):
        self.ok, self.error, self.dropped = ok, error, dropped
        self.path, self.message_count, self.pending = '/logs/run_1', 42, 3


@pytest.mark.parametrize('writer, level, message', [
    (None, 0, 'logging disabled (log_enabled is false)'),
    (_Log(), 0, 'logging'),
    (_Log(dropped=7), 1, '7 log record(s) dropped: disk slower than the input'),
    (_Log(ok=False, error='No space left on device', dropped=7), 2,
     'logging stopped: No space left on device'),
    (_Log(ok=False), 2, 'logging stopped')])
def test_log_status_levels_and_values(writer, level, message):
    from tire_traction.estimator.session import log_status
    st = log_status(writer)
    assert (st.name, st.level, st.message) == ('logging', level, message)
    want = [('path', ''), ('messages', 0), ('queued', 0), ('dropped', 0)] if writer is None \
        else [('path', '/logs/run_1'), ('messages', 42), ('queued', 3),
              ('dropped', writer.dropped)]
    if writer is not None and writer.error:
        want.append(('error', writer.error))
    assert st.values == want
