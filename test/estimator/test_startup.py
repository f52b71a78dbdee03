"""Issue 22, start-up: the node subscribes first and loses no input from the moment its
subscription exists, even while it imports modules, declares parameters, opens the log and
solves the model (docs/node.md, "Start-up: subscribed first, nothing lost")."""
import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

rclpy = pytest.importorskip('rclpy')
from geometry_msgs.msg import TwistStamped, WrenchStamped  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from helpers.logs import log_counts  # noqa: E402
from helpers.rig import joint_state, twist, wrench  # noqa: E402
from tire_traction.estimator.node import TractionEstimator  # noqa: E402

HELPERS = Path(__file__).resolve().parents[1] / 'helpers'
INPUTS = ('/wheel_speed', '/ground_speed', '/drawbar_force')


def _logged_stamps(run_dir):
    """{topic: [header stamp ns, ...]} of the inputs in a node's MCAP log, read with the
    mcap library (not the package's reader) and rclpy's deserializer."""
    from rclpy.serialization import deserialize_message
    types = {'/wheel_speed': JointState, '/ground_speed': TwistStamped,
             '/drawbar_force': WrenchStamped}
    out = {t: [] for t in INPUTS}
    for f in sorted(Path(run_dir).glob('*.mcap')):
        with open(f, 'rb') as fh:
            for _s, ch, m in make_reader(fh).iter_messages():
                if ch.topic in types:
                    st = deserialize_message(m.data, types[ch.topic]).header.stamp
                    out[ch.topic].append(st.sec * 1_000_000_000 + st.nanosec)
    return out


def test_feeder_started_with_the_node_loses_nothing_after_the_match(ros_env, tmp_path):
    """The node and a plain rclpy feeder process started at the same instant (what a launch
    file does with a node and its sensor drivers): the feeder waits until its publishers see
    the node's subscriptions (``get_subscription_count``), then publishes N = 300 messages
    per topic at 200 Hz; the node's MCAP log holds all of them."""
    n = 300
    logs = tmp_path / 'logs'
    node = subprocess.Popen(
        [sys.executable, '-m', 'tire_traction.estimator', '--ros-args', '-p', f'log_dir:={logs}',
         '-p', 'qos_reliability:=reliable', '-p', 'qos_depth:=1000'],
        env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    feeder = subprocess.Popen([sys.executable, str(HELPERS / 'matched_feeder.py'), str(n), '200'],
                              env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True)
    try:
        fout, ferr = feeder.communicate(timeout=120)
        assert feeder.returncode == 0, ferr
        sent = json.loads(fout)['stamps']
        assert all(len(sent[t]) == n for t in INPUTS)
        end = time.monotonic() + 30
        while time.monotonic() < end:        # metadata.yaml is rewritten every second
            run, counts = log_counts(logs)
            if all(counts.get(t, 0) >= n for t in INPUTS):
                break
            time.sleep(0.2)
    finally:
        node.send_signal(signal.SIGINT)
        out = node.communicate(timeout=60)[0].decode(errors='replace')
    assert node.returncode == 0, out[-3000:]
    run, _ = log_counts(logs)
    got = _logged_stamps(run)
    for t in INPUTS:
        assert sorted(got[t]) == sorted(sent[t]), (t, len(got[t]), n, out[-2000:])
    assert 'input(s) taken while starting' in out, out[-2000:]


def _early_feeder(ros, n):
    """A publisher thread that starts publishing n triples (1 kHz) the moment its
    publishers match the estimator's subscriptions; returns (thread, sent stamps)."""
    pub_node = ros.node('early_feeder')
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=n,
                     reliability=ReliabilityPolicy.RELIABLE)
    pw = pub_node.create_publisher(JointState, '/wheel_speed', qos)
    pg = pub_node.create_publisher(TwistStamped, '/ground_speed', qos)
    pf = pub_node.create_publisher(WrenchStamped, '/drawbar_force', qos)
    sent = []

    def feed():
        end = time.monotonic() + 30
        while not all(p.get_subscription_count() for p in (pw, pg, pf)):
            if time.monotonic() > end:
                return
            time.sleep(0.0005)
        for i in range(n):
            t = 100_000_000_000 + i * 10_000_000
            pw.publish(joint_state(t, 2.0))
            pg.publish(twist(t, 1.4))
            pf.publish(wrench(t, 1000.0 + i))
            sent.append(t)
            time.sleep(0.001)

    th = threading.Thread(target=feed)
    th.start()
    return th, sent


def test_inputs_published_while_the_node_is_built_reach_log_and_core(ros, tmp_path):
    """In one process, deterministically: a publisher thread starts publishing the moment its
    publishers match the node's subscriptions, i.e. while the constructor is still declaring
    parameters, opening the log and solving the model.  Every message is in the log (in
    arrival order, with the receipt times the core got) and counted by the core; some were
    taken by the start-up intake, so the hand-over to the live callbacks was exercised."""
    n = 400
    th, sent = _early_feeder(ros, n)
    est = ros.add(TractionEstimator(context=ros.context, parameter_overrides=[
        Parameter('log_dir', value=str(tmp_path / 'logs')),
        Parameter('qos_reliability', value='reliable'), Parameter('qos_depth', value=n)]))
    th.join(timeout=60)
    assert len(sent) == n
    assert ros.spin_until(lambda: all(est.core.input_stats(k).count == n
                                      for k in ('wheel_speed', 'ground_speed', 'drawbar_force')),
                          20.0), [est.core.input_stats(k).count for k in ('wheel_speed',)]
    taken = est._taken_at_start
    path = est.log_path
    est.destroy_node()
    assert 0 < taken, 'nothing was published while the node was built: the test did not test'
    got = _logged_stamps(path)
    for t in INPUTS:
        assert got[t] == sent, t            # all of them, in order


def test_start_up_queue_is_bounded_and_what_it_dropped_is_counted(ros, tmp_path, monkeypatch):
    """With the start-up queue limited to 5 inputs (``INTAKE_LIMIT``), the inputs beyond it
    while the node is built are dropped and counted; everything else reaches log and core
    (count in the core + dropped = sent), and the log holds exactly what the core counted."""
    import tire_traction.estimator.node as node_module
    monkeypatch.setattr(node_module, 'INTAKE_LIMIT', 5)
    n = 300
    th, sent = _early_feeder(ros, n)
    est = ros.add(TractionEstimator(context=ros.context, parameter_overrides=[
        Parameter('log_dir', value=str(tmp_path / 'logs')),
        Parameter('qos_reliability', value='reliable'), Parameter('qos_depth', value=n)]))
    th.join(timeout=60)
    keys = ('wheel_speed', 'ground_speed', 'drawbar_force')
    dropped = est._dropped_at_start
    assert dropped > 0, 'the queue never reached its limit: the test did not test'
    assert ros.spin_until(lambda: sum(est.core.input_stats(k).count for k in keys) + dropped
                          == 3 * n, 20.0)
    counted = {k: est.core.input_stats(k).count for k in keys}
    path = est.log_path
    est.destroy_node()
    got = _logged_stamps(path)
    assert {t: len(got[t]) for t in INPUTS} == {'/' + k: counted[k] for k in keys}
    for t in INPUTS:                     # the kept ones: the first arrivals and then the rest
        assert got[t] == sorted(got[t]) and set(got[t]) <= set(sent)
