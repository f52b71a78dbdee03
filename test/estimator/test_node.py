"""The estimator node, in-process (rclpy executors, no launch) and as a second process."""
import math
import os
import random
import signal
import subprocess
import sys
import time

import pytest

rclpy = pytest.importorskip('rclpy')
from geometry_msgs.msg import TwistStamped, Vector3Stamped, WrenchStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402

from helpers.rig import (NS, OUTPUTS, R, REPO, Rig, first_prediction_is_the_models,  # noqa: E402
                         joint_state, model, stamp_ns, twist, type_name, wrench)
from tire_traction import config as tparams  # noqa: E402
from tire_traction.analysis.slip import slip_ratio  # noqa: E402

def test_predictions_equal_pure_model(ros, tmp_path):
    rig = Rig(ros, tmp_path)
    m = model()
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
        assert stamp_ns(sl) == t
        assert sl.vector.x == s and sl.vector.y == pytest.approx(w * R) and sl.vector.z == v
        # the node evaluates the model's float path predict_one (== net_traction/efficiency
        # to ~1e-12: math.expm1 vs numpy's, one summation order)
        net, eff = m.predict_one(s)
        assert rig.got['predicted_net_traction'][i].wrench.force.x == net
        assert rig.got['predicted_efficiency'][i].vector.x == eff
        assert net == pytest.approx(float(m.net_traction(s)), rel=1e-12)
        assert eff == pytest.approx(float(m.efficiency(s)), rel=1e-12)
        assert stamp_ns(rig.got['predicted_net_traction'][i]) == t
        mnt = rig.got['measured_net_traction'][i]
        assert mnt.wrench.force.x == f and stamp_ns(mnt) == t
        assert rig.got['measured_efficiency'][i].vector.x == \
            pytest.approx(f * v / (tq * w), rel=1e-12)


def test_twist_wheel_odometry_ground_and_joint_name(ros, tmp_path):
    rig = Rig(ros, tmp_path, wheel_type=TwistStamped, ground_type=Odometry,
              wheel_speed_type='twist', ground_speed_type='odometry')
    m = model()
    rig.send(5_000_000_000, 1.8, 1.5, 3000.0)       # wheel-based speed 1.8 m/s
    rig.wait_outputs('predicted_net_traction', 1)
    s, _ = slip_ratio(1.8, 1.5, R, wheel_is_linear=True)
    assert rig.got['slip'][0].vector.x == s
    assert rig.got['predicted_net_traction'][0].wrench.force.x == m.predict_one(s)[0]
    rig.wait_outputs('measured_net_traction', 1)
    assert not rig.got['measured_efficiency']      # no torque in a TwistStamped


def test_named_joint_and_sensor_data_qos(ros, tmp_path):
    # default (best-effort, depth 5) input QoS; one triple at a time
    rig = Rig(ros, tmp_path, wheel_joint='right', qos_reliability='best_effort', qos_depth=5)
    m = joint_state(1_000_000_000, 0.0, names=('left', 'right'))
    m.velocity = [9.0, 2.0]

    def publish():        # best effort right after discovery: resent until heard (the core
        rig.pw.publish(m)  # drops a repeated stamp as a duplicate, so resending is harmless)
        rig.pg.publish(twist(1_000_000_000, 1.3))
    publish()
    assert ros.spin_until(lambda: rig.got['slip'], 5.0, resend=publish)
    assert rig.got['slip'][0].vector.x == slip_ratio(2.0, 1.3, R)[0]


def expected_at(stamps, values, t, tol=20_000_000, span=100_000_000):
    """The documented pairing rule (docs/node.md "Alignment"), written out independently of
    the core: exact stamp; else linear interpolation between the bracketing samples when they
    are at most ``span`` apart; else the nearer one within ``tol``; else None."""
    pts = sorted(zip(stamps, values))
    before = [p for p in pts if p[0] <= t]
    after = [p for p in pts if p[0] >= t]
    if before and before[-1][0] == t:
        return before[-1][1]
    if before and after:
        (ta, va), (tb, vb) = before[-1], after[0]
        if tb - ta <= span:
            return va + (vb - va) * (t - ta) / (tb - ta)
        if t - ta <= tb - t and t - ta <= tol:
            return va
        if tb - t <= tol:
            return vb
        return None
    if after and after[0][0] - t <= tol:
        return after[0][1]
    return None


def test_stamp_alignment_not_arrival_order(ros, tmp_path):
    """Every wheel, ground and force sample has its own value, and the three topics are
    interleaved at random (each topic in stamp order, as from three sensors with different
    latencies): each output must be what the stamps give (wheel speed and force at the
    ground stamp by the documented rule), so pairing by arrival order, or ignoring the
    interpolation, gives different numbers."""
    rig = Rig(ros, tmp_path)
    rng = random.Random(17)
    t0 = 2_000_000_000
    wheel = [(t0 + i * 20_000_000, 2.0 + 0.05 * i) for i in range(16)]            # 50 Hz
    ground = [(t0 + 7_000_000 + i * 50_000_000, 1.30 + 0.02 * i) for i in range(6)]  # 20 Hz
    force = [(t0 + i * 4_000_000, 1000.0 + 37.0 * i) for i in range(80)]           # 250 Hz
    queues = [[(rig.pw, joint_state(t, w)) for t, w in wheel],
              [(rig.pg, twist(t, v)) for t, v in ground],
              [(rig.pf, wrench(t, f)) for t, f in force]]
    # the ground topic first, then the others interleaved at random
    for pub, m in queues.pop(1):
        pub.publish(m)
    while queues:
        q = rng.choice(queues)
        pub, m = q.pop(0)
        pub.publish(m)
        if not q:
            queues.remove(q)
    rig.wait_outputs('slip', len(ground))
    rig.wait_outputs('measured_net_traction', len(ground))
    got = {stamp_ns(m): m.vector.x for m in rig.got['slip']}
    assert sorted(got) == [t for t, _ in ground]          # outputs at the ground stamps
    wt, wv = zip(*wheel)
    ft, fv = zip(*force)
    for t, v in ground:
        omega = expected_at(wt, wv, t)
        assert got[t] == pytest.approx(slip_ratio(omega, v, R)[0], rel=1e-12, abs=1e-15)
    forces = {stamp_ns(m): m.wrench.force.x for m in rig.got['measured_net_traction']}
    for t, _ in ground:
        assert forces[t] == pytest.approx(expected_at(ft, fv, t), rel=1e-12)
    st = rig.stats('wheel_speed')
    assert st.used >= 2 * len(ground) - 2 and st.count == len(wheel)


def test_smoothing_window(ros, tmp_path):
    rig = Rig(ros, tmp_path, smoothing_window=2)
    rig.send(1_000_000_000, 2.0, 1.4)
    rig.send(1_100_000_000, 2.0, 1.2)
    rig.wait_outputs('slip', 2)
    s1, s2 = slip_ratio(2.0, 1.4, R)[0], slip_ratio(2.0, 1.2, R)[0]
    assert rig.got['slip'][1].vector.x == pytest.approx((s1 + s2) / 2, rel=1e-12)


def test_live_parameter_change_valid_and_invalid(ros, tmp_path):
    rig = Rig(ros, tmp_path)
    s = first_prediction_is_the_models(rig)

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
    new = model(**{'soil.cohesion_kpa': 18.0}).predict_one(s)[0]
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
    assert rig.est.get_parameter('tyre.deflection_m').value == \
        tparams.defaults()['tyre.deflection_m']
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
        if spec.type == 'double':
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
    # a second valid sample as a sentinel: the outputs are reliable and in order, so once
    # its outputs are in, any output of the three undefined samples would be in too
    rig.send(t + 4 * 10**8, 2.0, 1.4, 1000.0)
    rig.wait_outputs('predicted_net_traction', 2)
    rig.wait_outputs('predicted_efficiency', 2)
    assert [stamp_ns(m) for m in rig.got['slip']] == [t + 3 * 10**8, t + 4 * 10**8]
    assert [stamp_ns(m) for m in rig.got['predicted_net_traction']] == [t + 3 * 10**8,
                                                                       t + 4 * 10**8]
    assert len(rig.got['predicted_efficiency']) == 2
    counts = rig.est.core.status_counts
    assert counts['STANDSTILL'] == counts['SKID'] == counts['REVERSING'] == 1


def test_nan_input_dropped_counted_warned(ros, tmp_path):
    rig = Rig(ros, tmp_path)
    rig.pw.publish(joint_state(1_000_000_000, float('nan')))
    rig.pg.publish(twist(1_000_000_000, 1.4))
    rig.pf.publish(wrench(1_000_000_000, float('inf')))
    assert ros.spin_until(lambda: rig.stats('wheel_speed').dropped_nonfinite == 1
                          and rig.stats('drawbar_force').dropped_nonfinite == 1
                          and rig.stats('ground_speed').count == 1, 5.0)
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
    """The ground speed stops while the wheel speed and the force go on.  The wheel speed is
    the slip reference here, so outputs *could* go on without ground samples (holding the
    last ground speed would give them): the ground input goes STALE, no output is made at a
    stamp the pairing rule has no ground value for, and the outputs resume with it."""
    rig = Rig(ros, tmp_path, stale_timeout_s=0.3, diagnostics_period_s=0.1,
              slip_reference='wheel')
    t = [10_000_000_000]
    wheel_t, ground_t = [], []
    m0 = time.monotonic_ns()

    def tick(ground=True):
        # stamped as a sensor stamps, by its clock (20 ms apart at least): on a slow machine
        # the ticks take longer than 20 ms, and stamps 20 ms apart would fall behind the
        # receipt times -- the wheel input's (receipt - stamp) growing past the ground's
        # frozen one by more than the sync tolerance is a stamp-skew WARN, not OK
        t[0] = max(t[0] + 20_000_000, 10_000_000_000 + time.monotonic_ns() - m0)
        rig.pw.publish(joint_state(t[0], 2.0))
        wheel_t.append(t[0])
        if ground:
            rig.pg.publish(twist(t[0], 1.4))
            ground_t.append(t[0])
        rig.pf.publish(wrench(t[0], 1000.0))
        ros.spin_for(0.02)                   # the sensors' pace, not a wait for a result

    for _ in range(10):
        tick()
    assert ros.spin_until(lambda: (rig.latest_diag('input ground_speed')
                                   or DiagnosticStatus()).level
                          == DiagnosticStatus.OK and rig.got['slip'], 3.0)
    n_before = len(wheel_t)
    end = time.monotonic() + 5.0
    while time.monotonic() < end:            # ground speed stops, the others go on
        tick(ground=False)
        st = rig.latest_diag('input ground_speed')
        if st is not None and st.level == DiagnosticStatus.STALE:
            break
    assert rig.latest_diag('input ground_speed').level == DiagnosticStatus.STALE
    assert rig.latest_diag('input wheel_speed').level == DiagnosticStatus.OK
    stale = wheel_t[n_before:]
    for _ in range(5):                                   # ground speed is back
        tick()
    last = t[0]
    # outputs are reliable and published in stamp order: once the one at the last stamp is
    # in, every earlier one is
    assert ros.spin_until(lambda: any(stamp_ns(m) == last
                                      for m in rig.got['predicted_net_traction']), 5.0)
    made = {stamp_ns(m) for m in rig.got['predicted_net_traction']}
    assert made <= set(wheel_t)
    ga, gb = ground_t[9], ground_t[10]                   # the ground samples around the gap
    tol = 20_000_000                                     # sync_tolerance_s
    no_value = [s for s in stale if ga + tol < s < gb - tol]
    assert len(no_value) >= 5, (len(stale), no_value)
    assert not made & set(no_value), 'outputs made without a ground speed (predictions ' \
        'did not stop)'
    assert set(wheel_t[-5:]) <= made                     # and they resumed
    assert set(wheel_t[:10]) <= made
    assert ros.spin_until(
        lambda: rig.latest_diag('input ground_speed').level == DiagnosticStatus.OK, 3.0)


def test_sim_time_follows_clock(ros, tmp_path):
    from rosgraph_msgs.msg import Clock
    rig = Rig(ros, tmp_path, use_sim_time=True)
    pc = rig.node.create_publisher(Clock, '/clock', 10)
    c = Clock()
    c.clock.sec = 12345
    assert ros.spin_until(lambda: pc.get_subscription_count() >= 1, 5.0)
    pc.publish(c)         # /clock is best effort in rclpy: resent until the node's clock has it
    assert ros.spin_until(lambda: rig.est.get_clock().now().nanoseconds == 12345 * 10**9, 5.0,
                          resend=lambda: pc.publish(c))
    rig.send(12345 * 10**9, 2.0, 1.4)
    rig.wait_outputs('slip', 1)
    path = rig.est.log_path
    rig.est.destroy_node()
    ros.nodes.remove(rig.est)
    from tire_traction.bagio import BagReader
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
    from tire_traction.bagio import BagReader
    got = {}
    with BagReader(path) as bag:
        types = bag.topic_types
        for m in bag.messages():
            got.setdefault(m.topic, []).append(m.data)
        assert not bag.warnings and not bag.truncated
    in_types = {'/wheel_speed': JointState, '/ground_speed': TwistStamped,
                '/drawbar_force': WrenchStamped}
    for topic, msgs in sent.items():
        assert types[topic] == type_name(in_types[topic])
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


def test_disk_full_midway_estimation_goes_on(ros, tmp_path, monkeypatch):
    """The log's disk fills up midway (the node's BagWriter opens its files through
    ``BagWriter.default_opener``, the writer's public fault-injection seam): logging stops
    with the reason in /diagnostics, estimation goes on."""
    from helpers.disk import Disk
    from tire_traction.bagio.writer import BagWriter
    disk = Disk()
    monkeypatch.setattr(BagWriter, 'default_opener', disk)
    rig = Rig(ros, tmp_path)
    assert os.path.dirname(disk.opened[0][0]) == rig.est.log_path    # the node's log
    rig.send(1_000_000_000, 2.0, 1.4)
    rig.wait_outputs('predicted_net_traction', 1)
    assert rig.est.log_error is None
    disk.full = True
    rig.send(1_100_000_000, 2.0, 1.4)
    rig.wait_outputs('predicted_net_traction', 2)
    # the writer thread's next scheduled flush meets the full disk
    assert ros.spin_until(lambda: rig.est.log_error is not None, 5.0)
    rig.send(1_200_000_000, 2.0, 1.4)
    rig.wait_outputs('predicted_net_traction', 3)
    st = {s.name.split(': ')[1]: s for s in rig.est.diagnostics().status}
    assert st['logging'].level == DiagnosticStatus.ERROR and 'No space' in st['logging'].message


def _env():
    env = dict(os.environ)
    env['PYTHONUNBUFFERED'] = '1'
    # the package from this tree, installed or not (the subprocess runs in tmp_path)
    env['PYTHONPATH'] = str(REPO) + os.pathsep + env.get('PYTHONPATH', '')
    return env


def _stop(proc, timeout=30.0):
    """SIGINT to a node that is up (it answered over DDS), then its exit code and output.

    A process that died before the signal is reported as such (its output says why), not
    as a failed shutdown; the wait is bounded, generously (a loaded 2-core machine)."""
    if proc.poll() is not None:
        out = proc.communicate()[0].decode(errors='replace')
        return proc.returncode, f'(exited before SIGINT)\n{out}'
    proc.send_signal(signal.SIGINT)
    try:
        out = proc.communicate(timeout=timeout)[0].decode(errors='replace')
    except subprocess.TimeoutExpired:
        proc.kill()
        out = proc.communicate()[0].decode(errors='replace')
        return proc.returncode, f'(no exit {timeout:g} s after SIGINT: killed)\n{out}'
    return proc.returncode, out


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
                              and lis.node.count_publishers(NS + 'slip') >= 1, 60.0)
        base = random.randrange(1, 10**6) * 10**9      # stamps of this test only
        sent = []

        def pair():
            t = base + len(sent) * 100_000_000
            lis.pw.publish(joint_state(t, 2.0))
            lis.pg.publish(twist(t, 1.4))
            sent.append(t)
        # warm-up: our input writers have matched the estimator's readers (reliable: nothing
        # is lost from here on), but its slip writer may not have matched our reader yet (a
        # slip published before that is never delivered to us): pairs until a slip is back
        pair()
        assert ros.spin_until(lambda: lis.slip, 10.0, resend=pair)
        stamps = []
        for _ in range(5):
            pair()
            stamps.append(sent[-1])
            ros.spin_for(0.005)                         # a sensor's pace
        mine = lambda: [m for m in lis.slip if stamp_ns(m) in stamps]
        assert ros.spin_until(lambda: len({stamp_ns(m) for m in mine()}) >= 5, 10.0)
        assert all(m.vector.x == slip_ratio(2.0, 1.4, R)[0] for m in lis.slip)
    finally:
        rc, out = _stop(proc)
    assert rc == 0, out
    logs = list((tmp_path / 'logs').iterdir())
    assert len(logs) == 1
    import yaml
    meta = yaml.safe_load((logs[0] / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['custom_data']['tire_traction.closed'] == 'true'
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in meta['topics_with_message_count']}
    # every pair sent (warm-up included) was received, logged and gave one slip
    assert counts['/wheel_speed'] == len(sent) and counts[NS + 'slip'] == len(sent)


def test_kill9_log_readable_up_to_one_second_before(ros, tmp_path):
    lis = _Listener(ros)
    proc = _spawn_estimator(tmp_path)
    try:
        assert ros.spin_until(lambda: lis.pw.get_subscription_count() >= 1
                              and lis.node.count_publishers(NS + 'slip') >= 1, 60.0)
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
    from tire_traction.bagio import BagReader
    with BagReader(logs[0]) as bag:
        stamps = []
        from rclpy.serialization import deserialize_message
        for m in bag.messages(['/wheel_speed']):
            stamps.append(stamp_ns(deserialize_message(m.data, JointState)))
    needed = [s for (mt, s) in sent if mt <= kill_time - 1.0]
    assert needed and stamps, 'nothing logged'
    assert stamps[:len(needed)] == needed


def test_model_kind_live_change_to_brixius(ros, tmp_path):
    rig = Rig(ros, tmp_path)
    s = first_prediction_is_the_models(rig)
    r = rig.est.set_parameters([Parameter('model.kind', value='brixius')])[0]
    assert r.successful, r.reason
    rig.send(1_100_000_000, 2.0, 1.4)
    rig.wait_outputs('predicted_efficiency', 2)
    p = tparams.validate(tparams.defaults())
    net, eff = tparams.build_model(p, 'brixius').predict_one(s)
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
    assert rig.got['predicted_net_traction'][2].wrench.force.x == model().predict_one(s)[0]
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
    assert ros.spin_until(lambda: rig.stats('wheel_speed').decode_errors >= 1
                          and rig.stats('ground_speed').decode_errors >= 1, 5.0)
    w = rig.stats('wheel_speed')
    assert w.count == 2 and w.decode_errors == 1 and rig.pairs() == 1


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
    pc.publish(c)         # /clock is best effort in rclpy: resent until the node's clock has it
    assert ros.spin_until(lambda: rig.est.get_clock().now().nanoseconds == 777 * 10**9, 5.0,
                          resend=lambda: pc.publish(c))
    rig.send(1_100_000_000, 2.0, 1.4)
    path = rig.est.log_path
    rig.est.destroy_node()
    ros.nodes.remove(rig.est)
    from tire_traction.bagio import BagReader
    with BagReader(path) as bag:
        times = [m.log_time_ns for m in bag.messages(['/wheel_speed'])]
    # (the reader yields log-time order: the sim-time message, 777 s, comes first)
    assert len(times) == 2 and sorted(times) == [777 * 10**9, max(times)]
    assert t0 <= max(times) <= t1
