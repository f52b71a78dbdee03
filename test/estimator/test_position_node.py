"""The live node with a GNSS receiver: a plain rclpy process publishes NavSatFix and
TwistWithCovarianceStamped (and the wheel and the load cell) built with rclpy's message
classes (test/helpers/gnss_publisher.py); the node reads the GNSS velocity as the horizontal
speed, pairs the position to each estimate, ignores and counts the no-fix messages, and its
~/position messages are those ``tire-traction estimate`` computes from the node's own log."""
import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip('rclpy')
from helpers.logs import log_counts
from tire_traction.bagio import BagReader
from tire_traction.cli import estimate
from tire_traction.signals import library_decoder

HELPERS = Path(__file__).resolve().parents[1] / 'helpers'
NS = '/tire_traction_estimator/'
INPUTS = ('/wheel_speed', '/fix_velocity', '/drawbar_force', '/fix')


def _messages(run, topic):
    with BagReader(run) as bag:
        if topic not in bag.topic_types:
            return []
        dec = library_decoder(bag.topic_types[topic])
        out = []
        for m in bag.messages([topic]):
            msg = dec(m.data)
            out.append((msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec,
                        msg, bytes(m.data)))
        return sorted(out, key=lambda x: x[0])


def test_node_pairs_gnss_position_and_reads_enu_velocity(ros_env, tmp_path):
    params = tmp_path / 'gnss.yaml'
    params.write_text('/**:\n  ros__parameters:\n    ground_speed_topic: /fix_velocity\n'
                      '    ground_speed_type: twist_covariance\n    position_topic: /fix\n'
                      '    wheel_joint: wheel\n    qos_reliability: reliable\n'
                      f'    qos_depth: 5000\n    log_dir: {tmp_path / "logs"}\n')
    node = subprocess.Popen([sys.executable, '-m', 'tire_traction.estimator', '--ros-args',
                             '--params-file', str(params)], env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        pub = subprocess.run([sys.executable, str(HELPERS / 'gnss_publisher.py'), '12',
                              '1500'], env=ros_env, capture_output=True, text=True,
                             timeout=120)
        assert pub.returncode == 0, pub.stderr
        sent = json.loads(pub.stdout)
        end = time.monotonic() + 30
        while time.monotonic() < end:
            run, counts = log_counts(tmp_path / 'logs')
            if all(counts.get(t, -1) >= sent[t] for t in INPUTS):
                break
            time.sleep(0.2)
        assert all(counts.get(t, -1) == sent[t] for t in INPUTS), (counts, sent)
        end = time.monotonic() + 15          # a /diagnostics after the last fix (1 s period)
        while time.monotonic() < end and log_counts(tmp_path / 'logs')[1].get(
                '/diagnostics', 0) < 2:
            time.sleep(0.2)
    finally:
        node.send_signal(signal.SIGINT)
        out = node.communicate(timeout=30)[0].decode(errors='replace')
    assert node.returncode == 0, out[-3000:]
    run, _ = log_counts(tmp_path / 'logs')
    slips = _messages(run, NS + 'slip')
    pos = _messages(run, NS + 'position')
    assert len(slips) >= 110 and len(pos) >= 110
    # driving west: the horizontal speed 1.6 m/s, the slip 15 % (not a negative speed)
    assert all(m.vector.z == pytest.approx(1.6) for _, m, _ in slips)
    assert sorted(m.vector.x for _, m, _ in slips)[len(slips) // 2] == \
        pytest.approx(0.15, abs=0.002)
    # every position at an estimate's stamp, never the no-fix (0, 0), on the track
    stamps = {t for t, _, _ in slips}
    for t, m, _ in pos:
        assert t in stamps and m.latitude == pytest.approx(48.05, abs=1e-9)
        e = -1.6 * (t - 1_700_000_000 * 10 ** 9) * 1e-9
        lon = 11.34 + math.degrees(e / (6_371_000.0 * math.cos(math.radians(48.05))))
        assert m.longitude == pytest.approx(lon, abs=1e-9)
        assert m.status.status == 2
    # live == offline: estimate over the node's own log gives the same ~/position bytes
    off = tmp_path / 'offline'
    assert estimate.main([str(run), '--out', str(off), '--params', str(params),
                          '--quiet']) == 0
    assert [(t, b) for t, _, b in _messages(off, NS + 'position')] == \
        [(t, b) for t, _, b in pos]
    # the no-fix messages are counted in /diagnostics
    vals = {}
    for _, d, _ in _messages(run, '/diagnostics'):
        for s in d.status:
            if s.name.endswith('input position'):
                vals = {kv.key: kv.value for kv in s.values}
    assert vals.get('no_fix') == '5', vals
