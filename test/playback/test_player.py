"""tire_traction.play: a bag's messages on their topics, recorded timing, /clock, no loss."""
import subprocess
import sys
import time

import pytest

pytest.importorskip('rclpy')
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

from tire_traction.bagio.writer import BagWriter

from helpers.dds import play_env



def _bag(tmp_path, n=100, dt_ns=10_000_000):
    sent = {'/ground_speed': [], '/drawbar_force': []}
    with BagWriter(path=str(tmp_path / 'bag')) as w:
        cg = w.add_topic('/ground_speed', 'geometry_msgs/msg/TwistStamped')
        cf = w.add_topic('/drawbar_force', 'geometry_msgs/msg/WrenchStamped')
        for i in range(n):
            t = 5_000_000_000 + i * dt_ns
            g = TwistStamped()
            g.header.stamp.sec, g.header.stamp.nanosec = divmod(t, 10**9)
            g.twist.linear.x = i * 0.01
            f = WrenchStamped()
            f.header.stamp = g.header.stamp
            f.wrench.force.x = float(i)
            for ch, topic, m in ((cg, '/ground_speed', g), (cf, '/drawbar_force', f)):
                b = serialize_message(m)
                w.write(ch, b, t)
                sent[topic].append(b)
    return str(tmp_path / 'bag'), sent


def _env():
    return play_env()


def test_help_exits_zero():
    r = subprocess.run([sys.executable, '-m', 'tire_traction.cli.play', '--help'], env=_env(),
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 0 and '--rate' in r.stdout


def test_not_a_bag_exits_2(tmp_path, ros_env):
    r = subprocess.run([sys.executable, '-m', 'tire_traction.cli.play', str(tmp_path / 'nope')],
                       env=_env(), capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and 'error' in r.stderr


def _play_into(ros, tmp_path, *args, n=100):
    bag, sent = _bag(tmp_path, n=n)
    node = ros.node('sink')
    got = {k: [] for k in sent}
    qos = QoSProfile(depth=1000)
    for topic, typ in (('/ground_speed', TwistStamped), ('/drawbar_force', WrenchStamped)):
        node.create_subscription(typ, topic, got[topic].append, qos, raw=True)
    clocks = []
    node.create_subscription(Clock, '/clock', clocks.append, 100)
    p = subprocess.Popen([sys.executable, '-m', 'tire_traction.cli.play', bag,
                          '--wait-subscribers', '1', *args], env=_env(),
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    t0 = time.monotonic()
    try:
        ros.spin_until(lambda: p.poll() is not None, 30.0)
        ros.spin_until(lambda: all(len(v) >= n for v in got.values()), 3.0)
    finally:
        if p.poll() is None:
            p.kill()
        out = p.communicate()[0]
    assert p.returncode == 0, out
    return sent, got, clocks, time.monotonic() - t0


def test_play_rate_all_messages_same_bytes(ros, tmp_path):
    sent, got, clocks, dt = _play_into(ros, tmp_path, '--rate', '2', '--clock')
    for topic in sent:
        assert got[topic] == sent[topic]
    assert dt >= 0.99 / 2   # 1 s of bag at rate 2
    assert clocks and clocks[-1].clock.sec * 10**9 + clocks[-1].clock.nanosec >= 5_900_000_000


def test_play_max_rate_no_loss(ros, tmp_path):
    sent, got, clocks, dt = _play_into(ros, tmp_path, '--rate', 'max', n=2000)
    for topic in sent:
        assert len(got[topic]) == len(sent[topic]) and got[topic] == sent[topic]
