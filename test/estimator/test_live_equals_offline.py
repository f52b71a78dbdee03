"""One estimation core, two paths: the same inputs fed to the live node over DDS (a plain
rclpy publisher in another process, publishing the bag's recorded bytes) and to
``tire-traction estimate`` give the same output messages, one by one: same topics, same
stamps, same values.  The run is written with the rosbags Writer (test/helpers/
synthetic_run.py): three sensors at 50 / 20 / 100 Hz, out of phase, with torque."""
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip('rclpy')
from helpers.synthetic_run import write_run
from helpers.logs import log_counts
from tire_traction.bagio import BagReader
from tire_traction.cli import estimate
from tire_traction.signals import library_decoder

HELPERS = Path(__file__).resolve().parents[1] / 'helpers'
NS = '/tire_traction_estimator/'
INPUTS = ('/wheel_speed', '/ground_speed', '/drawbar_force')


def _outputs(run_dir):
    """{output topic: [(stamp_ns, values...)]} of a log, sorted by stamp."""
    out = {}
    with BagReader(run_dir) as bag:
        types = bag.topic_types
        topics = [t for t in types if t.startswith(NS)]
        for m in bag.messages(topics):
            msg = library_decoder(types[m.topic])(m.data)
            st = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            if hasattr(msg, 'vector'):
                vals = (msg.vector.x, msg.vector.y, msg.vector.z)
            else:
                f, t = msg.wrench.force, msg.wrench.torque
                vals = (f.x, f.y, f.z, t.x, t.y, t.z)
            out.setdefault(m.topic, []).append((st,) + vals)
    return {k: sorted(v) for k, v in out.items()}


def test_live_node_over_dds_equals_estimate(ros_env, tmp_path):
    bag = write_run(tmp_path / 'run', seconds=12.0)
    # offline
    off = tmp_path / 'offline'
    assert estimate.main([str(bag), '--out', str(off), '--quiet']) == 0
    offline = _outputs(off)
    assert len(offline[NS + 'slip']) >= 230 and len(offline[NS + 'measured_efficiency']) >= 230
    # live: the node in one process, a plain rclpy publisher in another
    logs = tmp_path / 'logs'
    node = subprocess.Popen(
        [sys.executable, '-m', 'tire_traction.estimator', '--ros-args',
         '-p', f'log_dir:={logs}', '-p', 'qos_reliability:=reliable', '-p', 'qos_depth:=5000'],
        env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        pub = subprocess.run([sys.executable, str(HELPERS / 'bag_publisher.py'), str(bag),
                              '2000', '--follow', NS + 'slip'],
                             env=ros_env, capture_output=True, text=True, timeout=120)
        assert pub.returncode == 0, pub.stderr
        sent = json.loads(pub.stdout)
        end = time.monotonic() + 30
        while time.monotonic() < end:        # metadata.yaml is rewritten every second
            run, counts = log_counts(logs)
            if all(counts.get(t, -1) >= sent[t] for t in INPUTS):
                break
            time.sleep(0.2)
        assert all(counts.get(t, -1) == sent[t] for t in INPUTS), (counts, sent)
    finally:
        node.send_signal(signal.SIGINT)
        out = node.communicate(timeout=30)[0].decode(errors='replace')
    assert node.returncode == 0, out[-3000:]
    run, _ = log_counts(logs)
    live = _outputs(run)
    assert set(live) == set(offline)
    for topic in offline:
        assert len(live[topic]) == len(offline[topic]), topic
        for a, b in zip(live[topic], offline[topic]):
            assert a == b, (topic, a, b)          # same stamp, same values, bit for bit
