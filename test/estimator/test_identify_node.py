"""The live node with ``identify.enabled``, fed the bundled run's first four passes over DDS
by a plain rclpy process (test/helpers/bag_publisher.py: the recorded bytes at 8000 msg/s,
reliable, depth 5000 on both sides): it ends with the estimate of ``calibrate --online`` on
the same bag, to the float, and every ``~/soil_estimate`` and ``~/optimal_slip`` it logged
is the one ``tire-traction estimate`` writes offline (same stamps, same values), as are its
/diagnostics statuses' words.

The bag is the bundled run's first 285 s (34 203 messages, rewritten by the rosbags Writer):
it ends 10 s after the fourth pass, before that pass's release stamp, as the whole run ends
before its ninth's, so the stop closes the last pass here too.  (The whole run, 81 494
messages, took ~24 s of CPU for the same property.)"""
import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from helpers import variants as V
from helpers.logs import log_counts

pytest.importorskip('rclpy')
from tire_traction.analysis.identification import joint_state_fields, run_online
from tire_traction.bagio import BagReader
from tire_traction.cli import estimate
from tire_traction.config import defaults

HELPERS = Path(__file__).resolve().parents[1] / 'helpers'
NS = '/tire_traction_estimator/'
INPUTS = ('/wheel_speed', '/ground_speed', '/drawbar_force')
SECONDS = 285.0          # [s] of the bundled run: its first four passes
FEATURES = {'identify.enabled': True, 'advice.enabled': True}


def _read(run_dir):
    """{topic: [(stamp_ns, fields)]} of the two new outputs, in log order (deserialized by
    rclpy), and the last /diagnostics statuses {name: (level, message)}."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    out = {'soil_estimate': [], 'optimal_slip': []}
    diag = {}
    with BagReader(run_dir) as bag:
        for m in bag.messages([NS + 'soil_estimate', NS + 'optimal_slip', '/diagnostics']):
            if m.topic == '/diagnostics':
                arr = deserialize_message(bytes(m.data), DiagnosticArray)
                for st in arr.status:
                    diag[st.name.split(': ', 1)[1]] = (st.level, st.message)
                continue
            if m.topic.endswith('soil_estimate'):
                msg = deserialize_message(bytes(m.data), JointState)
                vals = (list(msg.name), list(msg.position), list(msg.velocity),
                        list(msg.effort))
            else:
                msg = deserialize_message(bytes(m.data), Vector3Stamped)
                vals = (msg.vector.x, msg.vector.y, msg.vector.z)
            st = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            out[m.topic.rsplit('/', 1)[1]].append((st, _nan(vals)))
    return out, diag


def _nan(v):
    if isinstance(v, (list, tuple)):
        return tuple(_nan(x) for x in v)
    return 'nan' if isinstance(v, float) and math.isnan(v) else v


def test_the_node_over_dds_ends_with_the_estimate_of_calibrate_online(ros_env, tmp_path):
    short = V.bundled_run(SECONDS)
    bag = V.rosbags_dir()(short, tmp_path / 'short')
    logs = tmp_path / 'logs'
    args = [f'{k}:={str(v).lower()}' for k, v in FEATURES.items()]
    node = subprocess.Popen(
        [sys.executable, '-m', 'tire_traction.estimator', '--ros-args',
         '-p', f'log_dir:={logs}', '-p', 'qos_reliability:=reliable', '-p', 'qos_depth:=5000',
         *[x for a in args for x in ('-p', a)]],
        env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        pub = subprocess.run([sys.executable, str(HELPERS / 'bag_publisher.py'), str(bag),
                              '8000', '--follow', NS + 'slip'],
                             env=ros_env, capture_output=True, text=True,
                             timeout=120)
        assert pub.returncode == 0, pub.stderr
        sent = json.loads(pub.stdout)
        assert sum(sent.values()) == len(short.messages) == 34203
        end = time.monotonic() + 30
        while time.monotonic() < end:        # metadata.yaml is rewritten every second
            run, counts = log_counts(logs)
            if all(counts.get(t, -1) >= sent[t] for t in INPUTS):
                break
            time.sleep(0.2)
        assert all(counts.get(t, -1) == sent[t] for t in INPUTS), (counts, sent)   # none lost
    finally:
        node.send_signal(signal.SIGINT)     # stopping: the open pass is closed, published
        out = node.communicate(timeout=30)[0].decode(errors='replace')
    assert node.returncode == 0, out[-3000:]
    run, _ = log_counts(logs)
    live, diag = _read(run)
    # the final estimate: calibrate --online's, to the float
    ident, _ = run_online(bag, defaults())
    assert len(live['soil_estimate']) == len(ident.history) == 4
    assert live['soil_estimate'][-1][1] == _nan(joint_state_fields(ident.estimate))
    # every message of the two outputs: tire-traction estimate's (stamps, values)
    params = tmp_path / 'identify.yaml'
    params.write_text(yaml.safe_dump({'/**': {'ros__parameters': FEATURES}}))
    off = tmp_path / 'offline'
    assert estimate.main([str(bag), '--params', str(params), '--out', str(off),
                          '--quiet']) == 0
    offline, odiag = _read(off)
    assert len(offline['optimal_slip']) > 250            # one a second (285 s)
    for key in offline:
        assert sorted(live[key]) == sorted(offline[key]), key
    # /diagnostics (the last array of each, before the last pass is closed at the end)
    name = 'soil identification'
    assert odiag[name] == (b'\x00', 'identified from 3 pass(es), not applied (identify.apply '
                           'is false): soil.cohesion_kpa 3.836 [0, 22.84] kPa, '
                           'soil.shear_modulus_m 0.02029 [0.002, 0.04721] m')
    assert diag[name] == odiag[name]
    assert 'slip advice' in diag and 'slip advice' in odiag


def test_the_joint_state_packer_is_what_rclpy_reads():
    """~/soil_estimate's CDR (outputs.joint_state_packer) read back by rclpy's
    deserialize_message, for empty and odd-length names and sequences (alignment)."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from helpers.cdr import STORE
    from tire_traction.estimator.outputs import make_packers
    pack = make_packers('base_link')['soil_estimate']
    cases = [([], [], [], []), (['a'], [], [], [3.0]), (['abc', 'de'], [1.0, 2.0], [], []),
             (['soil.cohesion_kpa', 'soil.shear_modulus_m', 'determined', 'applied',
               'passes'], [26.67, 0.0548, 1.0, 0.0, 9.0], [math.nan, 0.02, 1.0, 0.0, 9.0],
              [46.4, 0.0896, 1.0, 0.0, 9.0])]
    for names, pos, vel, eff in cases:
        b = pack(1_400_000_680_123_456_789, names, pos, vel, eff)
        m = deserialize_message(b, JointState)
        assert (m.header.stamp.sec, m.header.stamp.nanosec) == (1_400_000_680, 123_456_789)
        assert m.header.frame_id == 'base_link' and list(m.name) == names
        assert _nan(list(m.position)) == _nan(pos) and _nan(list(m.velocity)) == _nan(vel)
        assert _nan(list(m.effort)) == _nan(eff)
        r = STORE.deserialize_cdr(b, 'sensor_msgs/msg/JointState')   # and rosbags
        assert list(r.name) == names and _nan(list(r.effort)) == _nan(eff)


def test_identify_parameters_declared_validated_and_applied_live(ros, tmp_path):
    """identify.* / advice.* are declared with descriptors (ranges, units; the parameter list
    a string array, [] by default); a change is validated on-set (rclpy's range, then the
    core's propose) and applied post-set: enabling creates the identifier, the publisher,
    the status; disabling removes them."""
    from rclpy.parameter import Parameter

    from helpers.rig import Rig, first_prediction_is_the_models
    rig = Rig(ros, tmp_path)
    est = rig.est
    d = est.describe_parameter('identify.window_s')
    assert d.floating_point_range[0].from_value == 60.0 and d.description.endswith('[s]')
    p = est.get_parameter('identify.parameters')
    assert p.type_ == Parameter.Type.STRING_ARRAY and p.value == []
    assert est.core.soil is None and 'soil_estimate' not in est._pubs
    assert not est.set_parameters([Parameter('identify.window_s', value=5.0)])[0].successful
    r = est.set_parameters([Parameter('identify.parameters', Parameter.Type.STRING_ARRAY,
                                      ['soil.cohesion'])])[0]
    assert not r.successful and 'soil.cohesion_kpa' in r.reason      # did you mean
    assert est.core.rejected_changes == 2
    r = est.set_parameters_atomically([Parameter('identify.enabled', value=True),
                                       Parameter('identify.window_s', value=900),   # an int
                                       Parameter('advice.enabled', value=True)])
    assert r.successful, r.reason
    soil = est.core.soil
    assert soil.ident is not None and soil.ident.settings.window_s == 900.0
    assert {'soil_estimate', 'optimal_slip'} <= set(est._pubs)
    assert ros.spin_until(lambda: rig.node.count_publishers(NS + 'soil_estimate') >= 1, 10.0)
    names = {s.name.split(': ', 1)[1] for s in est.diagnostics().status}
    assert {'soil identification', 'slip advice'} <= names
    first_prediction_is_the_models(rig)            # the predictions are the model's still
    assert est.set_parameters([Parameter('identify.enabled', value=False),
                               Parameter('advice.enabled', value=False)])[0].successful
    assert est.core.soil is None
    names = {s.name.split(': ', 1)[1] for s in est.diagnostics().status}
    assert not {'soil identification', 'slip advice'} & names
