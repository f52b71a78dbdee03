"""The estimator node, in-process (rclpy executors, no launch) and as a second process."""
import math
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

rclpy = pytest.importorskip('rclpy')
from geometry_msgs.msg import TwistStamped, Vector3Stamped, WrenchStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402

from tire_traction import params as tparams  # noqa: E402
from tire_traction.estimator import TractionEstimator  # noqa: E402
from tire_traction.slip import slip_ratio  # noqa: E402
from tire_traction.traction import TractionModel  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
NS = '/tire_traction_estimator/'
OUTPUTS = {'slip': Vector3Stamped, 'predicted_net_traction': WrenchStamped,
           'predicted_efficiency': Vector3Stamped, 'measured_net_traction': WrenchStamped,
           'measured_efficiency': Vector3Stamped}
R = 0.79


def _stamp(msg, t_ns):
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(t_ns), 1_000_000_000)
    return msg


def joint_state(t_ns, omega, torque=None, names=('rear_left_wheel_joint',)):
    m = _stamp(JointState(), t_ns)
    m.name = list(names)
    m.velocity = [float(omega)] * len(names)
    if torque is not None:
        m.effort = [float(torque)] * len(names)
    return m


def twist(t_ns, v):
    m = _stamp(TwistStamped(), t_ns)
    m.twist.linear.x = float(v)
    return m


def wrench(t_ns, f):
    m = _stamp(WrenchStamped(), t_ns)
    m.wrench.force.x = float(f)
    return m


class Rig:
    """Estimator + a test node publishing its inputs and collecting its outputs."""

    def __init__(self, ros, tmp_path, wheel_type=JointState, ground_type=TwistStamped, **params):
        overrides = {'log_dir': str(tmp_path / 'logs'), 'qos_reliability': 'reliable',
                     'qos_depth': 200}
        overrides.update(params)
        self.ros = ros
        self.est = ros.add(TractionEstimator(
            context=ros.context,
            parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()]))
        self.node = ros.node('rig')
        qos = QoSProfile(depth=200)
        self.pw = self.node.create_publisher(wheel_type, '/wheel_speed', qos)
        self.pg = self.node.create_publisher(ground_type, '/ground_speed', qos)
        self.pf = self.node.create_publisher(WrenchStamped, '/drawbar_force', qos)
        self.got = {k: [] for k in OUTPUTS}
        for k, typ in OUTPUTS.items():
            self.node.create_subscription(typ, NS + k, self.got[k].append, qos)
        self.diag = []
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self.diag.append, 10)
        assert ros.spin_until(self._connected, 10.0), 'no discovery between rig and estimator'

    def _connected(self):
        return (all(p.get_subscription_count() >= 1 for p in (self.pw, self.pg, self.pf))
                and all(self.node.count_publishers(NS + k) >= 1 for k in OUTPUTS))

    def pairs(self):
        return self.est._pairs

    def send(self, t_ns, omega, v, f=None, torque=None, wait=True):
        n0 = self.pairs()
        if self.pw.msg_type is JointState:
            self.pw.publish(joint_state(t_ns, omega, torque))
        else:
            self.pw.publish(twist(t_ns, omega))
        if self.pg.msg_type is Odometry:
            o = _stamp(Odometry(), t_ns)
            o.twist.twist.linear.x = float(v)
            self.pg.publish(o)
        else:
            self.pg.publish(twist(t_ns, v))
        if f is not None:
            self.pf.publish(wrench(t_ns, f))
        if wait:
            assert self.ros.spin_until(lambda: self.pairs() > n0, 5.0)

    def wait_outputs(self, key, n, timeout=5.0):
        assert self.ros.spin_until(lambda: len(self.got[key]) >= n, timeout), \
            f'{key}: got {len(self.got[key])} of {n}'

    def latest_diag(self, name):
        for arr in reversed(self.diag):
            for st in arr.status:
                if st.name.endswith(name):
                    return st
        return None


def _model(**changes):
    p = tparams.defaults()
    p.update(changes)
    return TractionModel.from_parameters(tparams.validate(p))


def _first_prediction_is_the_models(rig):
    """Send one wheel/ground pair (wheel 2.0 rad/s, ground 1.4 m/s) and check the first published
    prediction is the default model's for that slip; returns the slip."""
    rig.send(1_000_000_000, 2.0, 1.4)
    rig.wait_outputs('predicted_net_traction', 1)
    s = slip_ratio(2.0, 1.4, R)[0]
    assert rig.got['predicted_net_traction'][0].wrench.force.x == _model().predict_one(s)[0]
    return s


def _type_name(cls):
    return f'{cls.__module__.split(".")[0]}/msg/{cls.__name__}'


def _stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def test_predictions_equal_pure_model(ros, tmp_path):
    rig = Rig(ros, tmp_path)
    model = _model()
    cases = [(2.0, 1.40, 4100.0, 5200.0), (2.2, 1.60, 3900.0, 5100.0), (1.9, 1.10, 5000.0, 6000.0)]
    t0 = 1_700_000_000_000_000_000
    for i, (w, v, f, tq) in enumerate(cases):
        rig.send(t0 + i * 20_000_000, w, v, f, tq)
    for k in OUTPUTS:
        rig.wait_outputs(k, len(cases))
    for i, (w, v, f, tq) in enumerate(cases):
        s, status = slip_ratio(w, v, R)
        t = t0 + i * 20_000_000
        sl = rig.got['slip'][i]
        assert _stamp_ns(sl) == t
        assert sl.vector.x == s and sl.vector.y == pytest.approx(w * R) and sl.vector.z == v
        # the node evaluates the model's float path predict_one (== net_traction/efficiency
        # to ~1e-12: math.expm1 vs numpy's, one summation order)
        net, eff = model.predict_one(s)
        assert rig.got['predicted_net_traction'][i].wrench.force.x == net
        assert rig.got['predicted_efficiency'][i].vector.x == eff
        assert net == pytest.approx(float(model.net_traction(s)), rel=1e-12)
        assert eff == pytest.approx(float(model.efficiency(s)), rel=1e-12)
        assert _stamp_ns(rig.got['predicted_net_traction'][i]) == t
        mnt = rig.got['measured_net_traction'][i]
        assert mnt.wrench.force.x == f and _stamp_ns(mnt) == t
        assert rig.got['measured_efficiency'][i].vector.x == pytest.approx(f * v / (tq * w), rel=1e-12)


def test_twist_wheel_odometry_ground_and_joint_name(ros, tmp_path):
    rig = Rig(ros, tmp_path, wheel_type=TwistStamped, ground_type=Odometry,
              wheel_speed_type='twist', ground_speed_type='odometry')
    model = _model()
    rig.send(5_000_000_000, 1.8, 1.5, 3000.0)       # wheel-based speed 1.8 m/s
    rig.wait_outputs('predicted_net_traction', 1)
    s, _ = slip_ratio(1.8, 1.5, R, wheel_is_linear=True)
    assert rig.got['slip'][0].vector.x == s
    assert rig.got['predicted_net_traction'][0].wrench.force.x == model.predict_one(s)[0]
    rig.wait_outputs('measured_net_traction', 1)
    assert not rig.got['measured_efficiency']      # no torque in a TwistStamped


def test_named_joint_and_sensor_data_qos(ros, tmp_path):
    # default (best-effort, depth 5) input QoS; one triple at a time
    rig = Rig(ros, tmp_path, wheel_joint='right', qos_reliability='best_effort', qos_depth=5)
    m = joint_state(1_000_000_000, 0.0, names=('left', 'right'))
    m.velocity = [9.0, 2.0]
    rig.pw.publish(m)
    rig.pg.publish(twist(1_000_000_000, 1.3))
    rig.wait_outputs('slip', 1)
    assert rig.got['slip'][0].vector.x == slip_ratio(2.0, 1.3, R)[0]


def test_stamp_alignment_not_arrival_order(ros, tmp_path):
    rig = Rig(ros, tmp_path, sync_tolerance_s=0.005)
    t = 2_000_000_000
    # wheel samples first, then the ground samples in reverse order, then the forces
    for i in range(3):
        rig.pw.publish(joint_state(t + i * 100_000_000, 2.0 + 0.1 * i))
    ros.spin_for(0.1)
    for i in reversed(range(3)):
        rig.pg.publish(twist(t + i * 100_000_000 + 1_000_000, 1.5))   # 1 ms off: within tol
    rig.wait_outputs('slip', 3)
    for i in reversed(range(3)):
        rig.pf.publish(wrench(t + i * 100_000_000, 1000.0 * i))
    rig.wait_outputs('measured_net_traction', 3)
    by_stamp = {_stamp_ns(m): m.vector.x for m in rig.got['slip']}
    for i in range(3):
        assert by_stamp[t + i * 100_000_000] == slip_ratio(2.0 + 0.1 * i, 1.5, R)[0]
    forces = {_stamp_ns(m): m.wrench.force.x for m in rig.got['measured_net_traction']}
    assert forces == {t + i * 100_000_000: 1000.0 * i for i in range(3)}


def test_smoothing_window(ros, tmp_path):
    rig = Rig(ros, tmp_path, smoothing_window=2)
    rig.send(1_000_000_000, 2.0, 1.4)
    rig.send(1_100_000_000, 2.0, 1.2)
    rig.wait_outputs('slip', 2)
    s1, s2 = slip_ratio(2.0, 1.4, R)[0], slip_ratio(2.0, 1.2, R)[0]
    assert rig.got['slip'][1].vector.x == pytest.approx((s1 + s2) / 2, rel=1e-12)


def test_live_parameter_change_valid_and_invalid(ros, tmp_path):
    rig = Rig(ros, tmp_path)
    s = _first_prediction_is_the_models(rig)

    # valid: re-solved, used from the next message on (through the parameter service)
    from rcl_interfaces.srv import SetParameters
    cli = rig.node.create_client(SetParameters, NS + 'set_parameters')
    assert ros.spin_until(cli.service_is_ready, 5.0)
    fut = cli.call_async(SetParameters.Request(
        parameters=[Parameter('soil.cohesion_kpa', value=18.0).to_parameter_msg()]))
    assert ros.spin_until(fut.done, 5.0)
    assert fut.result().results[0].successful
    rig.send(1_100_000_000, 2.0, 1.4)
    rig.wait_outputs('predicted_net_traction', 2)
    new = _model(**{'soil.cohesion_kpa': 18.0}).predict_one(s)[0]
    assert rig.got['predicted_net_traction'][1].wrench.force.x == new != \
        rig.got['predicted_net_traction'][0].wrench.force.x

    # invalid combination (validate) and out of the declared range: rejected with the reason
    r = rig.est.set_parameters([Parameter('tyre.deflection_m', value=0.5)])[0]
    assert not r.successful and 'deflection' in r.reason
    r = rig.est.set_parameters([Parameter('soil.friction_angle_deg', value=90.0)])[0]
    assert not r.successful and 'friction_angle' in r.reason
    r = rig.est.set_parameters([Parameter('model.deformation', value='banana')])[0]
    assert not r.successful and 'model.deformation' in r.reason
    # no geometry solution (ModelError from the solve), if this set has none
    r = rig.est.set_parameters([Parameter('model.sinkage_unit', value='m')])[0]
    assert not r.successful and r.reason
    # an integer for a double parameter is taken as a double
    r = rig.est.set_parameters([Parameter('soil.cohesion_kpa', value=18)])[0]
    assert r.successful
    assert rig.est.get_parameter('tyre.deflection_m').value == tparams.defaults()['tyre.deflection_m']
    rig.send(1_200_000_000, 2.0, 1.4)
    rig.wait_outputs('predicted_net_traction', 3)
    assert rig.got['predicted_net_traction'][2].wrench.force.x == new
    # read-only node parameter
    assert not rig.est.set_parameters([Parameter('wheel_speed_topic', value='/x')])[0].successful
    # a valid change of the rolling radius
    assert rig.est.set_parameters([Parameter('rolling_radius_m', value=0.8)])[0].successful
    rig.send(1_300_000_000, 2.0, 1.4)
    rig.wait_outputs('slip', 4)
    assert rig.got['slip'][3].vector.x == slip_ratio(2.0, 1.4, 0.8)[0]


def test_all_model_parameters_declared_with_descriptors(ros, tmp_path):
    rig = Rig(ros, tmp_path)
    for name, spec in tparams.PARAMETERS.items():
        assert rig.est.has_parameter(name)
        d = rig.est.describe_parameter(name)
        assert spec.description.split()[0] in d.description
        if spec.type is float:
            assert d.floating_point_range
            if spec.unit and spec.unit != '-':
                assert spec.unit in d.description


def test_undefined_slip_gives_no_prediction(ros, tmp_path):
    rig = Rig(ros, tmp_path)
    t = 3_000_000_000
    rig.send(t, 0.0, 0.0, 1000.0)                 # standstill
    rig.send(t + 1 * 10**8, 2.0, 1.9, 1000.0)     # skid (ground faster than wheel)
    rig.send(t + 2 * 10**8, -2.0, -1.5, 1000.0)   # reversing
    rig.send(t + 3 * 10**8, 2.0, 1.4, 1000.0)     # ok
    rig.wait_outputs('predicted_net_traction', 1)
    ros.spin_for(0.2)
    assert [_stamp_ns(m) for m in rig.got['slip']] == [t + 3 * 10**8]
    assert len(rig.got['predicted_net_traction']) == 1
    assert len(rig.got['predicted_efficiency']) == 1
    counts = rig.est._status_counts
    assert counts['STANDSTILL'] == counts['SKID'] == counts['REVERSING'] == 1


def test_nan_input_dropped_counted_warned(ros, tmp_path):
    rig = Rig(ros, tmp_path)
    rig.pw.publish(joint_state(1_000_000_000, float('nan')))
    rig.pg.publish(twist(1_000_000_000, 1.4))
    rig.pf.publish(wrench(1_000_000_000, float('inf')))
    assert ros.spin_until(lambda: rig.est._in_w.dropped_nonfinite == 1
                          and rig.est._in_f.dropped_nonfinite == 1 and rig.est._in_g.count == 1, 5.0)
    diag = rig.est.diagnostics()
    st = {s.name.split(': ')[1]: s for s in diag.status}
    assert st['input wheel_speed'].level == DiagnosticStatus.WARN
    assert st['input drawbar_force'].level == DiagnosticStatus.WARN
    assert st['input ground_speed'].level == DiagnosticStatus.OK
    kv = {k.key: k.value for k in st['input wheel_speed'].values}
    assert kv['dropped_nonfinite'] == '1'
    rig.send(1_100_000_000, 2.0, 1.4, 1000.0)
    rig.wait_outputs('measured_net_traction', 1)
    for k in OUTPUTS:
        for m in rig.got[k]:
            vals = [m.vector.x] if hasattr(m, 'vector') else [m.wrench.force.x]
            assert all(math.isfinite(x) for x in vals)


def test_stale_input_diagnostics_and_resume(ros, tmp_path):
    rig = Rig(ros, tmp_path, stale_timeout_s=0.3, diagnostics_period_s=0.1)
    t = [10_000_000_000]

    def tick(ground=True):
        t[0] += 20_000_000
        rig.pw.publish(joint_state(t[0], 2.0))
        if ground:
            rig.pg.publish(twist(t[0], 1.4))
        rig.pf.publish(wrench(t[0], 1000.0))
        ros.spin_for(0.02)

    for _ in range(10):
        tick()
    assert ros.spin_until(lambda: (rig.latest_diag('input ground_speed') or DiagnosticStatus()).level
                          == DiagnosticStatus.OK and rig.got['slip'], 3.0)
    n = len(rig.got['predicted_net_traction'])
    end = time.monotonic() + 5.0
    while time.monotonic() < end:            # ground speed stops, the others go on
        tick(ground=False)
        st = rig.latest_diag('input ground_speed')
        if st is not None and st.level == DiagnosticStatus.STALE:
            break
    assert rig.latest_diag('input ground_speed').level == DiagnosticStatus.STALE
    assert rig.latest_diag('input wheel_speed').level == DiagnosticStatus.OK
    ros.spin_for(0.05)
    assert len(rig.got['predicted_net_traction']) == n   # predictions stopped
    for _ in range(5):                                   # ground speed is back
        tick()
    rig.wait_outputs('predicted_net_traction', n + 3)
    assert ros.spin_until(lambda: rig.latest_diag('input ground_speed').level == DiagnosticStatus.OK, 3.0)


def test_sim_time_follows_clock(ros, tmp_path):
    from rosgraph_msgs.msg import Clock
    rig = Rig(ros, tmp_path, use_sim_time=True)
    pc = rig.node.create_publisher(Clock, '/clock', 10)
    c = Clock()
    c.clock.sec = 12345
    assert ros.spin_until(lambda: pc.get_subscription_count() >= 1, 5.0)
    pc.publish(c)
    assert ros.spin_until(lambda: rig.est.get_clock().now().nanoseconds == 12345 * 10**9, 5.0)
    rig.send(12345 * 10**9, 2.0, 1.4)
    rig.wait_outputs('slip', 1)
    path = rig.est.log_path
    rig.est.destroy_node()
    ros.nodes.remove(rig.est)
    from tire_traction.bagio.reader import BagReader
    with BagReader(path) as bag:
        times = {m.topic: m.log_time_ns for m in bag.messages(['/wheel_speed', NS + 'slip'])}
    assert times == {'/wheel_speed': 12345 * 10**9, NS + 'slip': 12345 * 10**9}


def test_log_contents_equal_published(ros, tmp_path):
    from rclpy.serialization import deserialize_message
    rig = Rig(ros, tmp_path)
    sent = {'/wheel_speed': [], '/ground_speed': [], '/drawbar_force': []}
    for i in range(20):
        t = 1_000_000_000 + i * 20_000_000
        msgs = (joint_state(t, 2.0 + 0.01 * i, 5000.0), twist(t, 1.4), wrench(t, 4000.0 + i))
        for topic, m in zip(sent, msgs):
            sent[topic].append(m)
        rig.send(t, 2.0 + 0.01 * i, 1.4, 4000.0 + i, 5000.0)
    for k in OUTPUTS:
        rig.wait_outputs(k, 20)
    path = rig.est.log_path
    rig.est.destroy_node()
    ros.nodes.remove(rig.est)
    from tire_traction.bagio.reader import BagReader
    got = {}
    with BagReader(path) as bag:
        types = bag.topic_types
        for m in bag.messages():
            got.setdefault(m.topic, []).append(m.data)
        assert not bag.warnings and not bag.truncated
    in_types = {'/wheel_speed': JointState, '/ground_speed': TwistStamped,
                '/drawbar_force': WrenchStamped}
    for topic, msgs in sent.items():
        assert types[topic] == _type_name(in_types[topic])
        assert [deserialize_message(b, in_types[topic]) for b in got[topic]] == msgs
    for k, typ in OUTPUTS.items():
        assert types[NS + k] == f'geometry_msgs/msg/{typ.__name__}'
        logged = [deserialize_message(b, typ) for b in got[NS + k]]
        assert logged == rig.got[k]


def test_unwritable_log_dir_estimation_goes_on(ros, tmp_path):
    blocker = tmp_path / 'not_a_dir'
    blocker.write_text('x')
    rig = Rig(ros, tmp_path, log_dir=str(blocker / 'logs'))
    rig.send(1_000_000_000, 2.0, 1.4, 1000.0)
    rig.wait_outputs('predicted_net_traction', 1)
    st = {s.name.split(': ')[1]: s for s in rig.est.diagnostics().status}
    assert st['logging'].level == DiagnosticStatus.ERROR
    assert 'logging stopped' in st['logging'].message and 'not_a_dir' in st['logging'].message


def test_disk_full_midway_estimation_goes_on(ros, tmp_path):
    rig = Rig(ros, tmp_path)
    rig.send(1_000_000_000, 2.0, 1.4)

    class Full:
        def write(self, b):
            raise OSError(28, 'No space left on device')
        flush = tell = lambda self, *a: (_ for _ in ()).throw(OSError(28, 'No space left on device'))

        def close(self):
            pass
    w = rig.est._writer
    w._writer._Writer__stream = Full()
    w.flush()
    rig.send(1_100_000_000, 2.0, 1.4)
    rig.wait_outputs('predicted_net_traction', 2)
    st = {s.name.split(': ')[1]: s for s in rig.est.diagnostics().status}
    assert st['logging'].level == DiagnosticStatus.ERROR and 'No space' in st['logging'].message


def _env():
    env = dict(os.environ)
    env['PYTHONPATH'] = str(REPO) + os.pathsep + env.get('PYTHONPATH', '')
    env['PYTHONUNBUFFERED'] = '1'
    return env


def _spawn_estimator(tmp_path, *extra):
    return subprocess.Popen(
        [sys.executable, '-m', 'tire_traction.estimator', '--ros-args',
         '-p', f'log_dir:={tmp_path / "logs"}', '-p', 'qos_reliability:=reliable',
         '-p', 'qos_depth:=500', '-p', 'log_flush_period_s:=0.2', *extra],
        env=_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, cwd=str(tmp_path))


def test_help_exits_zero():
    r = subprocess.run([sys.executable, '-m', 'tire_traction.estimator', '--help'],
                       env=_env(), capture_output=True, text=True, timeout=30)
    assert r.returncode == 0 and 'usage' in r.stdout.lower() and 'params-file' in r.stdout


class _Listener:
    def __init__(self, ros):
        self.node = ros.node('listener')
        qos = QoSProfile(depth=500)
        self.pw = self.node.create_publisher(JointState, '/wheel_speed', qos)
        self.pg = self.node.create_publisher(TwistStamped, '/ground_speed', qos)
        self.pf = self.node.create_publisher(WrenchStamped, '/drawbar_force', qos)
        self.slip = []
        self.node.create_subscription(Vector3Stamped, NS + 'slip', self.slip.append, qos)


def test_second_process_over_dds(ros, tmp_path):
    lis = _Listener(ros)
    proc = _spawn_estimator(tmp_path, '-p', 'executor:=single')
    try:
        assert ros.spin_until(lambda: lis.pw.get_subscription_count() >= 1
                              and lis.pg.get_subscription_count() >= 1
                              and lis.node.count_publishers(NS + 'slip') >= 1, 20.0)
        base = random.randrange(1, 10**6) * 10**9      # stamps of this test only
        stamps = [base + i * 100_000_000 for i in range(5)]
        for t in stamps:
            lis.pw.publish(joint_state(t, 2.0))
            lis.pg.publish(twist(t, 1.4))
            ros.spin_for(0.005)
        mine = lambda: [m for m in lis.slip if _stamp_ns(m) in stamps]  # noqa: E731
        assert ros.spin_until(lambda: len({_stamp_ns(m) for m in mine()}) >= 5, 10.0)
        assert all(m.vector.x == slip_ratio(2.0, 1.4, R)[0] for m in mine())
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            out = proc.communicate(timeout=10)[0].decode()
        except subprocess.TimeoutExpired:
            proc.kill()
            out = proc.communicate()[0].decode()
    assert proc.returncode == 0, out
    logs = list((tmp_path / 'logs').iterdir())
    assert len(logs) == 1
    import yaml
    meta = yaml.safe_load((logs[0] / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['custom_data']['tire_traction.closed'] == 'true'
    counts = {t['topic_metadata']['name']: t['message_count'] for t in meta['topics_with_message_count']}
    assert counts['/wheel_speed'] == 5 and counts[NS + 'slip'] == 5


def test_kill9_log_readable_up_to_one_second_before(ros, tmp_path):
    lis = _Listener(ros)
    proc = _spawn_estimator(tmp_path)
    try:
        assert ros.spin_until(lambda: lis.pw.get_subscription_count() >= 1
                              and lis.node.count_publishers(NS + 'slip') >= 1, 20.0)
        sent = []          # (monotonic time, stamp)
        t = 1_000_000_000
        end = time.monotonic() + 2.0
        while time.monotonic() < end:
            t += 10_000_000
            lis.pw.publish(joint_state(t, 2.0))
            lis.pg.publish(twist(t, 1.4))
            lis.pf.publish(wrench(t, 1000.0))
            sent.append((time.monotonic(), t))
            ros.spin_for(0.01)
        ros.spin_for(0.05)
        kill_time = time.monotonic()
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate()
    logs = list((tmp_path / 'logs').iterdir())
    assert len(logs) == 1 and (logs[0] / 'metadata.yaml').exists()
    from tire_traction.bagio.reader import BagReader
    with BagReader(logs[0]) as bag:
        stamps = []
        from rclpy.serialization import deserialize_message
        for m in bag.messages(['/wheel_speed']):
            stamps.append(_stamp_ns(deserialize_message(m.data, JointState)))
    needed = [s for (mt, s) in sent if mt <= kill_time - 1.0]
    assert needed and stamps, 'nothing logged'
    assert stamps[:len(needed)] == needed


# ------------------------------------------------------------------ raw CDR decoders
def _rand_name(rng):
    alphabet = 'abcdefghijklmnopqrstuvwxyz_0123456789/'
    return ''.join(rng.choice(alphabet) for _ in range(rng.randrange(0, 23)))


def _expected_wheel(msg, joint):
    """What the node takes from a JointState: (stamp, velocity[i], effort[i] or None) or ()."""
    names = list(msg.name)
    i = 0
    if joint:
        if joint not in names:
            return ()
        i = names.index(joint)
    if i >= len(msg.velocity):
        return ()
    return (_stamp_ns(msg), msg.velocity[i], msg.effort[i] if i < len(msg.effort) else None)


def _same(a, b):
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def test_cdr_decoders_equal_deserialize_message():
    """The node's raw CDR decoders give exactly deserialize_message's fields, or fall back
    (None), on random messages: frame_id and joint names of every length (so every
    alignment), sequences of 0..4 elements, truncated buffers, odd encapsulations."""
    from rclpy.serialization import deserialize_message, serialize_message
    from tire_traction.estimator import (JointStateDecoder, decode_header_double,
                                         decode_odometry, decode_twist_wheel)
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

    fast_hits = 0
    shared = JointStateDecoder('rear')      # one decoder over all messages: cache hits/misses
    for k in range(600):
        # JointState, with a named joint, the first joint, or a missing one
        js = stamp(JointState())
        names = [_rand_name(rng) for _ in range(rng.randrange(0, 5))]
        if rng.random() < 0.5:
            names.insert(rng.randrange(0, len(names) + 1), 'rear')
        js.name = names
        js.position = [val() for _ in range(rng.randrange(0, 5))]
        js.velocity = [val() for _ in range(rng.randrange(0, 5))]
        js.effort = [val() for _ in range(rng.randrange(0, 5))]
        raw = serialize_message(js)
        back = deserialize_message(raw, JointState)
        for joint in ('', rng.choice(names) if names else 'x', 'not_there'):
            dec = JointStateDecoder(joint)
            for _ in range(2):             # second call: from the cached name index
                got = dec(raw)
                assert got is not None, (joint, js)
                exp = _expected_wheel(back, joint)
                assert len(got) == len(exp) and all(map(_same, got, exp)), (joint, got, exp)
            fast_hits += 1
        got, exp = shared(raw), _expected_wheel(back, 'rear')
        assert len(got) == len(exp) and all(map(_same, got, exp)), (got, exp)
        if k % 7 == 0:                      # the same names again: cached index
            got = shared(raw)
            assert len(got) == len(exp) and all(map(_same, got, exp)), (got, exp)
        # TwistStamped (wheel and ground), WrenchStamped, Odometry
        tw = stamp(TwistStamped())
        tw.twist.linear.x, tw.twist.angular.z = val(), val()
        raw = serialize_message(tw)
        got = decode_header_double(raw)
        assert got[0] == _stamp_ns(tw) and _same(got[1], deserialize_message(raw, TwistStamped).twist.linear.x)
        assert decode_twist_wheel(raw)[2] is None and _same(decode_twist_wheel(raw)[1], got[1])
        wr = stamp(WrenchStamped())
        wr.wrench.force.x, wr.wrench.torque.z = val(), val()
        raw = serialize_message(wr)
        got = decode_header_double(raw)
        assert got[0] == _stamp_ns(wr) and _same(got[1], deserialize_message(raw, WrenchStamped).wrench.force.x)
        od = stamp(Odometry())
        od.child_frame_id = _rand_name(rng)
        od.pose.pose.position.x = val()
        od.pose.covariance = [val() for _ in range(36)]
        od.twist.twist.linear.x = val()
        od.twist.twist.linear.y = val()
        od.twist.covariance = [val() for _ in range(36)]
        raw = serialize_message(od)
        got = decode_odometry(raw)
        assert got[0] == _stamp_ns(od) and _same(got[1], deserialize_message(raw, Odometry).twist.twist.linear.x)
        # truncated: either the fields deserialize_message gives, or None (-> fallback)
        for typ, dec, m in ((JointState, JointStateDecoder(''), js),
                            (TwistStamped, decode_header_double, tw),
                            (WrenchStamped, decode_header_double, wr),
                            (Odometry, decode_odometry, od)):
            full = serialize_message(m)
            cut = full[:rng.randrange(0, len(full))]
            got = dec(cut)
            try:
                ref = deserialize_message(cut, typ)
            except Exception:
                ref = None
            if got is not None:
                assert ref is not None, (typ, len(cut), len(full))
                if typ is JointState:
                    exp = _expected_wheel(ref, '')
                else:
                    x = (ref.twist.twist.linear.x if typ is Odometry else
                         ref.twist.linear.x if typ is TwistStamped else ref.wrench.force.x)
                    exp = (_stamp_ns(ref), x)
                assert len(got) == len(exp) and all(map(_same, got, exp)), (typ, got, exp)
        # another encapsulation (big endian header byte): always the fallback
        assert decode_header_double(b'\x00\x00' + serialize_message(tw)[2:]) is None
    assert fast_hits == 1800


def test_joint_decoder_unusual_names_fall_back():
    from rclpy.serialization import serialize_message
    from tire_traction.estimator import JointStateDecoder
    js = joint_state(1_000_000_000, 2.0, names=('wheel_\u00e9', 'rear'))
    raw = serialize_message(js)
    assert JointStateDecoder('rear')(raw) is None           # non-ASCII name: deserializer
    assert JointStateDecoder('')(raw)[1] == 2.0             # first joint: names not read
    js = joint_state(1_000_000_000, 2.0, names=('a', 'rear'))
    assert JointStateDecoder('rear')(serialize_message(js))[1:] == (2.0, None)


def test_model_kind_live_change_to_brixius(ros, tmp_path):
    from tire_traction.baselines import BrixiusModel
    rig = Rig(ros, tmp_path)
    s = _first_prediction_is_the_models(rig)
    r = rig.est.set_parameters([Parameter('model.kind', value='brixius')])[0]
    assert r.successful, r.reason
    rig.send(1_100_000_000, 2.0, 1.4)
    rig.wait_outputs('predicted_efficiency', 2)
    p = tparams.validate(tparams.defaults())
    net, eff = BrixiusModel.from_parameters(p).predict_one(s)
    assert rig.got['predicted_net_traction'][1].wrench.force.x == net
    assert rig.got['predicted_efficiency'][1].vector.x == eff
    assert net != rig.got['predicted_net_traction'][0].wrench.force.x
    st = {s.name.split(': ')[1]: s for s in rig.est.diagnostics().status}['model']
    vals = {kv.key: kv.value for kv in st.values}
    assert st.level == DiagnosticStatus.OK and vals['kind'] == 'brixius'
    assert 'contact_length' not in vals                     # the baselines have no patch
    # and back: the semi-empirical model again, with its contact geometry
    assert rig.est.set_parameters([Parameter('model.kind', value='semi_empirical')])[0].successful
    rig.send(1_200_000_000, 2.0, 1.4)
    rig.wait_outputs('predicted_net_traction', 3)
    assert rig.got['predicted_net_traction'][2].wrench.force.x == _model().predict_one(s)[0]
    st = {s.name.split(': ')[1]: s for s in rig.est.diagnostics().status}['model']
    assert 'contact_length' in {kv.key for kv in st.values}


def test_fallback_decoding_in_the_node(ros, tmp_path):
    """Messages the fast decoders do not take (non-ASCII joint names, a buffer cut short)
    go through deserialize_message: same outputs, and decode_errors only for the broken one."""
    from rclpy.serialization import serialize_message
    rig = Rig(ros, tmp_path, wheel_joint='rear')
    t = 2_000_000_000
    rig.pw.publish(joint_state(t, 2.0, 5000.0, names=('wheel_\u00e9', 'rear')))
    rig.pg.publish(twist(t, 1.4))
    assert ros.spin_until(lambda: rig.pairs() >= 1, 5.0)
    rig.wait_outputs('slip', 1)
    assert rig.got['slip'][0].vector.x == slip_ratio(2.0, 1.4, R)[0]
    broken = serialize_message(joint_state(t + 10**7, 2.0))[:30]
    rig.pw.publish(broken)
    rig.pg.publish(serialize_message(twist(t + 10**7, 1.4))[:20])
    assert ros.spin_until(lambda: rig.est._in_w.decode_errors >= 1
                          and rig.est._in_g.decode_errors >= 1, 5.0)
    assert rig.est._in_w.count == 2 and rig.est._in_w.decode_errors == 1 and rig.pairs() == 1


def test_log_time_is_system_time_then_sim_time_when_switched_live(ros, tmp_path):
    """Without sim time the receive (log) time is the system clock (what the ROS_TIME node
    clock reads); ``use_sim_time`` set live switches it to /clock."""
    from rosgraph_msgs.msg import Clock
    rig = Rig(ros, tmp_path)
    t0 = time.time_ns()
    rig.send(1_000_000_000, 2.0, 1.4)
    t1 = time.time_ns()
    assert rig.est.set_parameters([Parameter('use_sim_time', value=True)])[0].successful
    pc = rig.node.create_publisher(Clock, '/clock', 10)
    c = Clock()
    c.clock.sec = 777
    assert ros.spin_until(lambda: pc.get_subscription_count() >= 1, 5.0)
    pc.publish(c)
    assert ros.spin_until(lambda: rig.est.get_clock().now().nanoseconds == 777 * 10**9, 5.0)
    rig.send(1_100_000_000, 2.0, 1.4)
    path = rig.est.log_path
    rig.est.destroy_node()
    ros.nodes.remove(rig.est)
    from tire_traction.bagio.reader import BagReader
    with BagReader(path) as bag:
        times = [m.log_time_ns for m in bag.messages(['/wheel_speed'])]
    assert len(times) == 2 and t0 <= times[0] <= t1 and times[1] == 777 * 10**9
