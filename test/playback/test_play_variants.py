"""tire_traction play on bags as other recorders write them (issue 12, items 1, 8, 9): what it
cannot publish is skipped and said, the rest is played, and only decodable CDR is published.

Bags by independent writers (test/helpers/variants.py: the mcap Writer, sqlite3 by hand).
"""
import subprocess
import sys
import time

import pytest

pytest.importorskip('rclpy')
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState

from helpers import variants as V
from helpers.dds import play_env

CLASSES = {'/wheel_speed': JointState, '/ground_speed': TwistStamped,
           '/drawbar_force': WrenchStamped}


def _env():
    return play_env()


def _play(bag, *args, timeout=60):
    return subprocess.Popen([sys.executable, '-m', 'tire_traction.cli.play', str(bag), *args],
                            env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _play_into(ros, bag, topics, *args):
    """Play ``bag`` into raw subscriptions of ``topics``; (received bytes per topic, exit
    code, stdout, stderr)."""
    node = ros.node('sink')
    got = {t: [] for t in topics}
    for t in topics:
        cls = CLASSES['/' + t.rsplit('/', 1)[-1]]
        node.create_subscription(cls, t, got[t].append, QoSProfile(depth=5000), raw=True)
    p = _play(bag, '--wait-subscribers', '1', '--rate', 'max', *args)
    try:
        ros.spin_until(lambda: p.poll() is not None, 60.0)
        out, err = p.communicate(timeout=10)
    finally:
        if p.poll() is None:
            p.kill()
    return got, p.returncode, out, err


def _sent(run, topics):
    return {t: [m.data for m in run.messages if m.topic == t] for t in topics}


def test_play_skips_what_it_cannot_publish_and_plays_decompressed_cdr(ros, tmp_path):
    # message-compressed (rosbag2 MESSAGE mode), type names without /msg/, and a /tf topic
    # whose package (tf2_msgs) is not installed here
    run = V.with_tf(V.bundled_run(4.0), every=20)
    bag = V.mcap_dir(type_names=V.NO_MSG)(V.compressed_messages(run), tmp_path / 'bag')
    meta = bag / 'metadata.yaml'
    meta.write_text(meta.read_text().replace("compression_mode: ''",
                                             'compression_mode: MESSAGE')
                    .replace("compression_format: ''", 'compression_format: zstd'))
    topics = list(CLASSES)
    got, rc, out, err = _play_into(ros, bag, topics)
    assert rc == 0, err
    want = _sent(run, topics)
    ros.spin_until(lambda: all(len(got[t]) >= len(want[t]) for t in topics), 5.0)
    for t in topics:
        assert got[t] == want[t], t               # the CDR, decompressed, in log-time order
    assert '/tf: not played: type tf2_msgs/msg/TFMessage is not installed here' in err
    assert 'Traceback' not in err
    assert 'not played: /tf' in out


def test_play_namespace_resolves_relative_topics(ros, tmp_path):
    run = V.namespaced(V.bundled_run(3.0), 'tractor')
    bag = V.sqlite_dir()(run, tmp_path / 'bag')
    got, rc, out, err = _play_into(ros, bag, ['/tractor/wheel_speed'], '--namespace', 'tractor',
                                   '--topics', 'wheel_speed')
    assert rc == 0, err
    want = _sent(run, ['/tractor/wheel_speed'])
    ros.spin_until(lambda: len(got['/tractor/wheel_speed']) >= len(want['/tractor/wheel_speed']),
                   5.0)
    assert got == want
    assert '/tractor/ground_speed' not in out and '/tractor/wheel_speed:' in out


def test_play_nothing_playable_and_missing_topic_exit_2(ros_env, tmp_path):
    run = V.with_tf(V.bundled_run(1.0))
    only_tf = run.replace(m for m in run.messages if m.topic == '/tf')
    bag = V.rosbags_dir()(only_tf, tmp_path / 'tf')
    p = _play(bag)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 2 and 'nothing to play' in err and 'tf2_msgs' in err
    p = _play(bag, '--topics', 'wheel_speed')
    out, err = p.communicate(timeout=60)
    assert p.returncode == 2 and 'no topic /wheel_speed' in err


def test_message_class_spellings():
    from tire_traction.playback.player import message_class
    for name in ('sensor_msgs/msg/JointState', 'sensor_msgs/JointState',
                 'sensor_msgs::msg::dds_::JointState_'):
        assert message_class(name) is JointState
    for bad, why in (('tf2_msgs/msg/TFMessage', 'not installed'),
                     ('sensor_msgs/msg/NoSuchType', 'not installed'),
                     ('JointState', 'not a ROS 2 message type name'),
                     ('', 'not a ROS 2 message type name')):
        with pytest.raises(LookupError, match=why):
            message_class(bad)


def test_rate_paces_log_time_order(ros, tmp_path):
    """--rate 4 on 4 s of bag whose chunks hold one channel each (file order is not time
    order): about 1 s of playing, and every topic's messages arrive spread over it."""
    run = V.bundled_run(4.0)
    bag = V.mcap_dir(channel_chunks_s=2.0)(run, tmp_path / 'bag')
    node = ros.node('sink')
    arrivals = {t: [] for t in CLASSES}
    for t, cls in CLASSES.items():
        node.create_subscription(cls, t, lambda m, t=t: arrivals[t].append(time.monotonic()),
                                 QoSProfile(depth=5000), raw=True)
    p = _play(bag, '--wait-subscribers', '1', '--rate', '4')
    try:
        ros.spin_until(lambda: p.poll() is not None, 60.0)
        ros.spin_until(lambda: all(len(v) >= len(_sent(run, [t])[t])
                                   for t, v in arrivals.items()), 5.0)
    finally:
        if p.poll() is None:
            p.kill()
        p.communicate()
    assert p.returncode == 0
    span = max(v[-1] for v in arrivals.values()) - min(v[0] for v in arrivals.values())
    assert 0.85 < span < 3.0, span
    for t, v in arrivals.items():                 # no topic sent in one burst
        assert v[-1] - v[0] > 0.6, (t, v[-1] - v[0])
    # log-time order: every topic starts at once (in file order /ground_speed would wait for
    # the first 2 s of /wheel_speed, 0.5 s of playing)
    firsts = [v[0] for v in arrivals.values()]
    assert max(firsts) - min(firsts) < 0.25, firsts
