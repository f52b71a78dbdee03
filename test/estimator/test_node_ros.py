"""The node as a ROS node on a real tractor (issue 13): namespaces, QoS that does not match,
clock jumps with use_sim_time, refusals counted whoever refuses, unsynchronised sensors in
separate processes.  Publishers are plain rclpy nodes; where a real user's process would be
separate, so is the test's."""
import signal
import subprocess
import sys
from pathlib import Path

import pytest

rclpy = pytest.importorskip('rclpy')
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import TwistStamped, Vector3Stamped  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from helpers.rig import NS, Rig, joint_state, twist  # noqa: E402
from tire_traction.analysis.slip import slip_ratio  # noqa: E402

HELPERS = Path(__file__).resolve().parents[1] / 'helpers'
S = 1_000_000_000


def _status(est):
    return {s.name.split(': ', 1)[1]: s for s in est.diagnostics().status}


def _kv(st):
    return {k.key: k.value for k in st.values}


# ------------------------------------------------------------------ namespaces
def test_two_tractors_in_two_namespaces_do_not_mix(ros_env, ros, tmp_path):
    """Two node processes started with -r __ns:=/tractor1 and /tractor2: each takes only its
    own namespace's inputs, publishes in its namespace, and names its /diagnostics statuses
    with its fully qualified name."""
    procs = []
    for ns in ('tractor1', 'tractor2'):
        procs.append(subprocess.Popen(
            [sys.executable, '-m', 'tire_traction.estimator', '--ros-args', '-r',
             f'__ns:=/{ns}', '-p', f'log_dir:={tmp_path / ns}', '-p', 'qos_reliability:=reliable',
             '-p', 'diagnostics_period_s:=0.2'],
            env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT))
    try:
        node = ros.node('two_tractors')
        q = QoSProfile(depth=50)
        pubs, got, diag = {}, {}, []
        for ns in ('tractor1', 'tractor2'):
            pubs[ns] = (node.create_publisher(JointState, f'/{ns}/wheel_speed', q),
                        node.create_publisher(TwistStamped, f'/{ns}/ground_speed', q))
            got[ns] = []
            node.create_subscription(Vector3Stamped, f'/{ns}/tire_traction_estimator/slip',
                                     got[ns].append, q)
        node.create_subscription(DiagnosticArray, '/diagnostics', diag.append, 50)
        assert ros.spin_until(lambda: all(p.get_subscription_count() >= 1
                                          for pp in pubs.values() for p in pp)
                              and all(node.count_publishers(
                                  f"/{ns}/tire_traction_estimator/slip") for ns in pubs), 40.0)
        speeds = {'tractor1': (2.0, 1.4), 'tractor2': (2.0, 1.0)}

        def send():
            for ns, (w, v) in speeds.items():
                t = 5 * S
                pubs[ns][0].publish(joint_state(t, w))
                pubs[ns][1].publish(twist(t, v))
        send()
        assert ros.spin_until(lambda: all(got.values()), 30.0, resend=send)
        for ns, (w, v) in speeds.items():
            assert {m.vector.x for m in got[ns]} == {slip_ratio(w, v, 0.79)[0]}, ns
        names = lambda: {s.name for a in diag for s in a.status}
        assert ros.spin_until(lambda: {'/tractor1/tire_traction_estimator: input wheel_speed',
                                       '/tractor2/tire_traction_estimator: input wheel_speed'}
                              <= names(), 30.0), sorted(names())
    finally:
        for p in procs:
            p.send_signal(signal.SIGINT)
        for p in procs:
            out = p.communicate(timeout=30)[0].decode(errors='replace')
            assert p.returncode == 0, out[-2000:]


# ------------------------------------------------------------------ QoS
def test_incompatible_qos_publisher_is_counted_in_diagnostics(ros, tmp_path):
    """A best-effort publisher and a node asking for reliable inputs never match: the node
    counts the incompatible-QoS events of that input and /diagnostics names the policy."""
    rig = Rig(ros, tmp_path, qos_reliability='reliable')
    be = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    rig.node.create_publisher(JointState, '/wheel_speed', be)
    stats = rig.est.core.input_stats('wheel_speed')
    assert ros.spin_until(lambda: stats.incompatible_qos.get('reliability', 0) >= 1, 30.0)
    st = _status(rig.est)['input wheel_speed']
    assert 'incompatible' in st.message and 'reliability' in st.message
    assert int(_kv(st)['incompatible_qos']) >= 1
    assert _kv(st)['incompatible_qos_policy'] == 'reliability'


# ------------------------------------------------------------------ refusals
def test_rejected_changes_count_rclpy_refusals_too(ros, tmp_path):
    rig = Rig(ros, tmp_path)
    refusals = [
        ('soil.n', 7.0),                     # outside the declared range: rclpy refuses
        ('soil.n', 'high'),                  # wrong type: rclpy refuses
        ('wheel_speed_topic', '/x'),         # read-only: rclpy refuses
        ('tyre.deflection_m', 0.5),          # the node's own validation refuses
    ]
    for name, value in refusals:
        r = rig.est.set_parameters([Parameter(name, value=value)])[0]
        assert not r.successful, name
    assert rig.est.core.rejected_changes == len(refusals)
    kv = _kv(_status(rig.est)['model'])
    assert kv['rejected_changes'] == str(len(refusals))
    assert 'deflection' in kv['last_rejection']
    # through the parameter service, as ros2 param set does
    from rcl_interfaces.srv import SetParameters
    cli = rig.node.create_client(SetParameters, NS + 'set_parameters')
    assert ros.spin_until(cli.service_is_ready, 20.0)
    fut = cli.call_async(SetParameters.Request(
        parameters=[Parameter('soil.k', value=-1.0).to_parameter_msg()]))
    assert ros.spin_until(fut.done, 20.0) and not fut.result().results[0].successful
    assert rig.est.core.rejected_changes == len(refusals) + 1


# ------------------------------------------------------------------ clock jumps
def test_clock_jump_back_with_sim_time(ros, tmp_path):
    """use_sim_time and a /clock that restarts (a bag played in a loop): the jump is
    counted, /diagnostics says so, and no output pairs samples from both sides of it."""
    from rosgraph_msgs.msg import Clock
    rig = Rig(ros, tmp_path, use_sim_time=True, diagnostics_period_s=0.1)
    pc = rig.node.create_publisher(Clock, '/clock', QoSProfile(depth=10))
    assert ros.spin_until(lambda: pc.get_subscription_count() >= 1, 20.0)

    def clock(t):
        c = Clock()
        c.clock.sec, c.clock.nanosec = divmod(t, S)
        pc.publish(c)
        assert ros.spin_until(lambda: rig.est.get_clock().now().nanoseconds == t, 20.0,
                              resend=lambda: pc.publish(c))
    # first loop: omega 2.0, slip 0.0625
    clock(100 * S)
    for i in range(20):
        t = 100 * S + i * 50_000_000
        rig.pw.publish(joint_state(t, 2.0))
        rig.pg.publish(twist(t, 2.0 * 0.79 * 0.9375))
    rig.wait_outputs('slip', 20)
    # the clock restarts; the second loop: omega 3.0, slip 0.25, the wheel 5 ms after the
    # radar.  A first-loop wheel sample at the radar's very stamp would give -0.125 (skid:
    # no output) and the second loop would come up short.
    clock(100 * S - 60 * S)
    clock(100 * S)
    n1 = len(rig.got['slip'])
    for i in range(20):
        t = 100 * S + i * 50_000_000
        rig.pw.publish(joint_state(t + 5_000_000, 3.0))
        rig.pg.publish(twist(t, 3.0 * 0.79 * 0.75))
    rig.wait_outputs('slip', n1 + 19)
    after = rig.got['slip'][n1:]
    assert all(abs(m.vector.x - 0.25) < 1e-9 for m in after), [m.vector.x for m in after]
    assert rig.est.core.clock_jumps >= 1
    assert ros.spin_until(lambda: rig.latest_diag('slip') is not None
                          and int(_kv(rig.latest_diag('slip'))['clock_jumps']) >= 1, 5.0)


# ------------------------------------------------------------------ unsynchronised sensors
def _sensor(env, topic_kind, rate, offset_ms, late_ms=0.0, seconds=120.0):
    code = f'''
import random, sys, time, rclpy
from rclpy.qos import qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions
rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
n = rclpy.create_node("sensor_{topic_kind}")
kind = "{topic_kind}"
if kind == "wheel":
    from sensor_msgs.msg import JointState as T
    m = T(); m.name = ["rear_left_wheel_joint"]
elif kind == "ground":
    from geometry_msgs.msg import TwistStamped as T
    m = T()
else:
    from geometry_msgs.msg import WrenchStamped as T
    m = T()
p = n.create_publisher(T, {{"wheel": "wheel_speed", "ground": "ground_speed",
                           "force": "drawbar_force"}}[kind], qos_profile_sensor_data)
rng = random.Random(1)
end = time.monotonic() + {seconds}
nxt = time.monotonic() + {offset_ms} / 1000.0
while time.monotonic() < end:
    t = time.time_ns() - int({late_ms} * 1e6) + int(rng.uniform(-2e6, 2e6))
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(t, 1000000000)
    if kind == "wheel":
        m.velocity = [2.0]
    elif kind == "ground":
        m.twist.linear.x = 1.4
    else:
        m.wrench.force.x = 3000.0
    p.publish(m)
    nxt += 1.0 / {rate}
    time.sleep(max(0.0, nxt - time.monotonic()))
n.destroy_node(); rclpy.try_shutdown()
'''
    return subprocess.Popen([sys.executable, '-c', code], env=env)


def test_unsynchronised_sensors_in_three_processes(ros_env, ros, tmp_path):
    """Wheel 100 Hz, radar 20 Hz, load cell 250 Hz, each its own process and clock phase
    with ±2 ms stamp jitter, the radar stamping 150 ms late: outputs come at the radar rate,
    unused wheel and force samples are counted, and /diagnostics warns about the radar."""
    from rclpy.qos import qos_profile_sensor_data
    del qos_profile_sensor_data
    rig_node = ros.node('sync_listener')
    diag, slips = [], []
    rig_node.create_subscription(DiagnosticArray, '/diagnostics', diag.append, 50)
    rig_node.create_subscription(Vector3Stamped, NS + 'slip', slips.append, QoSProfile(depth=500))
    from tire_traction.estimator.node import TractionEstimator
    est = ros.add(TractionEstimator(context=ros.context, parameter_overrides=[
        Parameter('log_dir', value=str(tmp_path / 'logs')),
        Parameter('diagnostics_period_s', value=0.5), Parameter('qos_depth', value=50)]))
    sensors = [_sensor(ros_env, 'wheel', 100, 0), _sensor(ros_env, 'ground', 20, 3.7, 150.0),
               _sensor(ros_env, 'force', 250, 1.1)]
    try:
        def radar_warned():
            for a in reversed(diag):
                for s in a.status:
                    if s.name.endswith('input ground_speed'):
                        return s.level == DiagnosticStatus.WARN and 'later than' in s.message
            return False
        assert ros.spin_until(radar_warned, 60.0), [
            (s.name, s.message) for a in diag[-1:] for s in a.status]
        w = est.core.input_stats('wheel_speed')
        f = est.core.input_stats('drawbar_force')
        g = est.core.input_stats('ground_speed')
        assert ros.spin_until(lambda: w.unused > 50 and f.unused > 150, 60.0), \
            (w.count, w.used, w.unused, f.count, f.used, f.unused)
        assert g.used > 0 and len(slips) <= g.count
        st = _status(est)
        assert st['input wheel_speed'].level == DiagnosticStatus.OK
        assert 0.13 < float(_kv(st['input ground_speed'])['latency_median_s']) < 0.3
    finally:
        for p in sensors:
            p.terminate()
        for p in sensors:
            p.wait(timeout=10)
