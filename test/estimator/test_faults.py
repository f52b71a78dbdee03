"""Issue 6, faults and bad input: the cases of the "behaviour under faults" table
(docs/faults.md) that no other test provokes.  Cases already covered elsewhere are listed in
docs/faults.md with their test, and not repeated here."""
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

rclpy = pytest.importorskip('rclpy')
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import TwistStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from tire_traction.estimator.core import INPUTS  # noqa: E402
from helpers.rig import (OUTPUTS, R, REPO, Rig, joint_state, model, stamp,  # noqa: E402
                         stamp_ns, twist, wrench)
from tire_traction import config as tparams  # noqa: E402
from tire_traction.analysis.slip import slip_ratio  # noqa: E402
from tire_traction.errors import ConfigurationError  # noqa: E402
from tire_traction.estimator.node import TractionEstimator  # noqa: E402

S = 1_000_000_000


def _status(est):
    return {s.name.split(': ', 1)[1]: s for s in est.diagnostics().status}


def _kv(st):
    return {k.key: k.value for k in st.values}


def _all_finite(rig):
    for k in OUTPUTS:
        for m in rig.got[k]:
            vals = ([m.vector.x, m.vector.y, m.vector.z] if hasattr(m, 'vector')
                    else [m.wrench.force.x])
            assert all(math.isfinite(x) for x in vals), (k, vals)


# ------------------------------------------------------------------ NaN / inf, every field
# test_estimator::test_nan_input_dropped_counted_warned covers wheel velocity NaN and force
# +inf; these are the other fields and signs, and the TwistStamped / Odometry variants.
BAD_JOINT_STATE_FIELDS = [
    ('wheel velocity +inf', 'wheel_speed', lambda t: joint_state(t, math.inf)),
    ('wheel velocity -inf', 'wheel_speed', lambda t: joint_state(t, -math.inf)),
    ('effort NaN', 'wheel_speed', lambda t: joint_state(t, 2.0, math.nan)),
    ('effort +inf', 'wheel_speed', lambda t: joint_state(t, 2.0, math.inf)),
    ('ground speed NaN', 'ground_speed', lambda t: twist(t, math.nan)),
    ('ground speed -inf', 'ground_speed', lambda t: twist(t, -math.inf)),
    ('force NaN', 'drawbar_force', lambda t: wrench(t, math.nan)),
    ('force -inf', 'drawbar_force', lambda t: wrench(t, -math.inf)),
]


def _provoke_nonfinite(ros, rig, cases):
    pubs = {'wheel_speed': rig.pw, 'ground_speed': rig.pg, 'drawbar_force': rig.pf}
    t = 100 * S
    for what, inp, make in cases:
        t += 100_000_000
        before = {k: v.dropped_nonfinite for k, v in ((k, rig.stats(k)) for k in INPUTS)}
        pubs[inp].publish(make(t))
        assert ros.spin_until(lambda inp=inp, before=before:
                              rig.stats(inp).dropped_nonfinite == before[inp] + 1, 5.0), what
        st = _status(rig.est)
        assert st[f'input {inp}'].level == DiagnosticStatus.WARN, what
        assert 'non-finite' in st[f'input {inp}'].message
        assert _kv(st[f'input {inp}'])['dropped_nonfinite'] == str(before[inp] + 1)
        for other in INPUTS:
            if other != inp:
                assert rig.stats(other).dropped_nonfinite == before[other], what
        assert not rig.est.diagnostics().status[
            INPUTS.index(inp)].level == DiagnosticStatus.WARN   # WARN is per report
    return t


def test_nonfinite_every_joint_state_twist_wrench_field(ros, tmp_path):
    rig = Rig(ros, tmp_path)
    t = _provoke_nonfinite(ros, rig, BAD_JOINT_STATE_FIELDS)
    # nothing was paired from a dropped sample; a good set afterwards goes through
    assert rig.pairs() == 0
    rig.send(t + S, 2.0, 1.4, 1000.0, 5000.0)
    # a second good set as a sentinel: outputs are reliable and in order, so once its
    # outputs are in, any output of a dropped sample would be in too
    rig.send(t + 2 * S, 2.0, 1.4, 1000.0, 5000.0)
    for k in OUTPUTS:
        rig.wait_outputs(k, 2)
    assert all([stamp_ns(m) for m in v] == [t + S, t + 2 * S] for v in rig.got.values())
    assert rig.got['slip'][0].vector.x == slip_ratio(2.0, 1.4, R)[0]
    _all_finite(rig)


def test_nonfinite_twist_wheel_and_odometry_ground(ros, tmp_path):
    rig = Rig(ros, tmp_path, wheel_type=TwistStamped, ground_type=Odometry,
              wheel_speed_type='twist', ground_speed_type='odometry')

    def odom(t, v):
        o = stamp(Odometry(), t)
        o.twist.twist.linear.x = float(v)
        return o
    t = _provoke_nonfinite(ros, rig, [
        ('twist wheel NaN', 'wheel_speed', lambda t: twist(t, math.nan)),
        ('twist wheel +inf', 'wheel_speed', lambda t: twist(t, math.inf)),
        ('odometry ground NaN', 'ground_speed', lambda t: odom(t, math.nan)),
        ('odometry ground +inf', 'ground_speed', lambda t: odom(t, math.inf)),
    ])
    rig.send(t + S, 1.8, 1.5, 3000.0)
    rig.wait_outputs('predicted_net_traction', 1)
    _all_finite(rig)


# ------------------------------------------------------------------ stamps
def test_out_of_order_duplicate_future_stamps_counted_in_diagnostics(ros, tmp_path):
    rig = Rig(ros, tmp_path, diagnostics_period_s=0.1)
    now = rig.est.get_clock().now().nanoseconds
    t0 = now - 10 * S
    future = now + 3600 * S
    pubs = (rig.pw, rig.pg, rig.pf)
    makers = (lambda t: joint_state(t, 2.0), lambda t: twist(t, 1.4), lambda t: wrench(t, 1000.0))
    # per input: t0+2, t0+1 (out of order), t0+2 again (duplicate), future, t0+3 (in order)
    seq = [t0 + 2 * S, t0 + 1 * S, t0 + 2 * S, future, t0 + 3 * S]
    for k, t in enumerate(seq, 1):      # one at a time: arrival order = this order
        for pub, mk in zip(pubs, makers):
            pub.publish(mk(t))
        assert ros.spin_until(
            lambda k=k: all(i.count == k for i in (rig.stats(n) for n in INPUTS)), 5.0)
    for name, inp in ((k, rig.stats(k)) for k in INPUTS):
        assert (inp.out_of_order, inp.duplicates, inp.future) == (1, 1, 1), name
    # handled by stamp: every distinct stamp gave one slip, with its own stamp (the duplicate
    # is dropped; the out-of-order and the future one are processed)
    # the four distinct stamps, and no more: each triple is paired as it comes (same stamp
    # on all three), the outputs are reliable and in that order, so once the outputs of the
    # last triple (t0+3) are in, those of every earlier one are
    last = seq[-1]
    assert ros.spin_until(lambda: any(stamp_ns(m) == last for m in rig.got['slip'])
                          and any(stamp_ns(m) == last for m in rig.got['measured_net_traction']),
                          5.0)
    assert sorted(stamp_ns(m) for m in rig.got['slip']) == sorted({*seq})
    assert sorted(stamp_ns(m) for m in rig.got['measured_net_traction']) == sorted({*seq})
    # and the published /diagnostics carries the counts

    def published_counts():
        st = rig.latest_diag('input drawbar_force')
        return st is not None and _kv(st)['out_of_order'] == '1' and _kv(st)['duplicates'] == '1' \
            and _kv(st)['future_stamps'] == '1'
    assert ros.spin_until(published_counts, 3.0)
    for name in ('wheel_speed', 'ground_speed'):
        kv = _kv(rig.latest_diag(f'input {name}'))
        assert (kv['out_of_order'], kv['duplicates'], kv['future_stamps']) == ('1', '1', '1')
    # a later, correct stamp after the future one is not out of order
    for pub, mk in zip(pubs, makers):
        pub.publish(mk(t0 + 4 * S))
    assert ros.spin_until(
        lambda: all(i.count == len(seq) + 1 for i in (rig.stats(k) for k in INPUTS)), 5.0)
    assert all(i.out_of_order == 1 for i in (rig.stats(k) for k in INPUTS))


# ------------------------------------------------------------------ invalid live parameters
@pytest.mark.parametrize('value', [0.0, -1.0])
def test_live_soil_n_not_positive_rejected_previous_set_runs(ros, tmp_path, value):
    # deflection >= section height, phi >= 90 deg and no geometry solution:
    # test_estimator::test_live_parameter_change_valid_and_invalid
    rig = Rig(ros, tmp_path)
    r = rig.est.set_parameters([Parameter('soil.n', value=value)])[0]
    assert not r.successful and 'soil.n' in r.reason
    assert rig.est.get_parameter('soil.n').value == tparams.defaults()['soil.n']
    rig.send(S, 2.0, 1.4)
    rig.wait_outputs('predicted_net_traction', 1)
    s = slip_ratio(2.0, 1.4, R)[0]
    assert rig.got['predicted_net_traction'][0].wrench.force.x == model().predict_one(s)[0]
    st = _status(rig.est)['model']
    assert st.level == DiagnosticStatus.OK
    if value == 0.0:        # inside the ROS descriptor's closed range: rejected by validate()
        kv = _kv(st)
        assert kv['rejected_changes'] == '1' and 'soil.n' in kv['last_rejection']


# ------------------------------------------------------------------ burst 3 x 1 kHz
def test_burst_three_topics_1khz_bounded(ros_env, tmp_path):
    bench = str(REPO / 'bench')
    if bench not in sys.path:
        sys.path.insert(0, bench)
    soak = pytest.importorskip('soak')
    # the input depth at Fast DDS's cap (5000, run_soak's default is 1000): a reliable
    # KEEP_LAST reader that falls further behind loses the oldest (a loaded machine, the
    # suite's other worker on the other core); the bound tested is the node's, not DDS's
    r = soak.run_soak(seconds=3.0, rate_hz=1000.0, log_dir=tmp_path, depth=5000)
    assert 'sent' in r, r
    assert r['sent'] >= 3 * 2000, r                      # the source really ran near 1 kHz
    assert r['sent'] == r['received'] == r['logged'], r  # every message received is logged
    assert r['log_error'] is None and r['ok'], r
    assert set(r['per_topic_received'].values()) == {r['sent'] // 3}
    # memory bounded: no growth from the middle to the end beyond noise
    assert r['rss_growth_middle_to_end_kb'] < 32 * 1024, r


# ------------------------------------------------------------------ params files
def _env():
    env = dict(os.environ)
    env['PYTHONPATH'] = str(REPO) + os.pathsep + env.get('PYTHONPATH', '')
    return env


def _run_estimator(tmp_path, *ros_args):
    return subprocess.run(
        [sys.executable, '-m', 'tire_traction.estimator', '--ros-args',
         '-p', 'log_enabled:=false', *ros_args],
        env=_env(), capture_output=True, text=True, timeout=60, cwd=str(tmp_path))


def test_node_unknown_parameter_or_malformed_file_refuses_to_start(ros_env, tmp_path):
    unknown = tmp_path / 'unknown.yaml'
    unknown.write_text('/**:\n  ros__parameters:\n    rolling_radius_m: 0.8\n'
                       '    soil:\n      cohesion_kpaa: 20.0\n')
    r = _run_estimator(tmp_path, '--params-file', str(unknown))
    assert r.returncode == 2, r.stderr
    err = [x for x in r.stderr.splitlines() if ': error: ' in x]
    assert len(err) == 1, r.stderr
    assert "'soil.cohesion_kpaa'" in err[0] and 'line 5' in err[0]
    assert 'soil.cohesion_kpa?' in err[0]

    malformed = tmp_path / 'malformed.yaml'
    malformed.write_text('/**:\n  ros__parameters:\n    soil.k: [55.0\n    soil.n: 1.3\n')
    r = _run_estimator(tmp_path, '--params-file', str(malformed))
    assert r.returncode == 2, r.stderr
    err = [x for x in r.stderr.splitlines() if ': error: ' in x]
    assert len(err) == 1 and 'malformed.yaml line 4' in err[0] and 'Traceback' not in r.stderr

    r = _run_estimator(tmp_path, '-p', 'smoothing_windw:=3')
    assert r.returncode == 2 and "'smoothing_windw'" in r.stderr and 'smoothing_window?' in r.stderr


def test_node_unknown_parameter_override_in_process(ros):
    with pytest.raises(ConfigurationError, match='tyre.load_kN'):
        TractionEstimator(context=ros.context, parameter_overrides=[
            Parameter('log_enabled', value=False), Parameter('tyre.load_kN', value=11.0)])
    with pytest.raises(ConfigurationError, match='qos_reliability'):
        TractionEstimator(context=ros.context, parameter_overrides=[
            Parameter('log_enabled', value=False), Parameter('qos_reliability', value='x')])


# ------------------------------------------------------------------ nothing overwritten
def test_node_never_reuses_a_log_dir(ros, tmp_path):
    logs = tmp_path / 'logs'
    logs.mkdir()
    (logs / 'notes.txt').write_text('keep')
    paths = []
    for _ in range(2):     # two runs within the same second: two directories
        est = TractionEstimator(context=ros.context, parameter_overrides=[
            Parameter('log_dir', value=str(logs))])
        paths.append(est.log_path)
        est.destroy_node()
    assert len(set(paths)) == 2 and all(p and Path(p).parent == logs for p in paths)
    for p in paths:
        meta = yaml.safe_load((Path(p) / 'metadata.yaml').read_text())
        assert meta['rosbag2_bagfile_information']['custom_data']['tire_traction.closed'] == 'true'
    assert (logs / 'notes.txt').read_text() == 'keep'


# ------------------------------------------------------------------ start-up refusals
NAN_FILE = '/**:\n  ros__parameters:\n    soil.k: 55.0\n    rolling_radius_m: .nan\n'
JOINTS_FILE = ('/**:\n  ros__parameters:\n    vehicle.kind: tractor\n'
               '    axle.rear.joints: rear_left\n')
OTHER_NODE_FILE = '/some_other_node:\n  ros__parameters:\n    soil.k: 55.0\n'
DUPLICATE_FILE = '/**:\n  ros__parameters:\n    soil:\n      k: 55.0\n      k: 56.0\n'
NS_FILE = '/tractor1/tire_traction_estimator:\n  ros__parameters:\n    qos_depth: 0\n'
#: (case, extra --ros-args, params file content or None, the one stderr line after
#: 'tire_traction_estimator: error: ' -- F is the params file's path)
START_UP_REFUSALS = [
    ('string for a double', ['-p', 'soil.k:=abc'], None,
     "parameter soil.k = 'abc' is a string, expected a floating-point number "
     '(-p soil.k:=abc)'),
    ('zero rolling radius', ['-p', 'rolling_radius_m:=0.0'], None,
     'parameter rolling_radius_m = 0.0 is out of range [0.001, 10] (-p rolling_radius_m:=0.0)'),
    ('fraction for an integer', ['-p', 'smoothing_window:=2.5'], None,
     'parameter smoothing_window = 2.5 is a floating-point number, expected an integer '
     '(-p smoothing_window:=2.5)'),
    ('zero QoS depth', ['-p', 'qos_depth:=0'], None,
     'parameter qos_depth = 0 is out of range [1, 5000] (-p qos_depth:=0)'),
    ('use_sim_time not a bool', ['-p', 'use_sim_time:=maybe'], None,
     "parameter use_sim_time = 'maybe' is a string, expected a bool (true or false) "
     '(-p use_sim_time:=maybe)'),
    ('model kind not a choice', ['-p', 'model.kind:=bogus'], None,
     "parameter model.kind = 'bogus' is not allowed: one of 'semi_empirical', 'constant', "
     "'elliptic', 'brixius', 'wismer_luth' (-p model.kind:=bogus)"),
    ('deformation not a choice', ['-p', 'model.deformation:=bogus'], None,
     "parameter model.deformation = 'bogus' is not allowed: one of 'constant', 'elliptic' "
     '(-p model.deformation:=bogus)'),
    ('NaN in a params file', [], NAN_FILE,
     'parameter rolling_radius_m = nan is out of range [0.001, 10] (params file F line 4)'),
    ('joints as a string', [], JOINTS_FILE,
     "parameter axle.rear.joints = 'rear_left' is a string, expected a list of strings "
     '(params file F line 4)'),
    ('no section for the node', [], OTHER_NODE_FILE,
     "params file F: no '/**' section and no 'tire_traction_estimator' or "
     "'/tire_traction_estimator' section (found: /some_other_node)"),
    ('duplicate key', [], DUPLICATE_FILE, "params file F line 5: duplicate key 'k' (first on "
                                          'line 4)'),
    # the section of the namespaced node applies (its bad value is found, with its line) ...
    ('namespaced node section', ['-r', '__ns:=/tractor1'], NS_FILE,
     'parameter qos_depth = 0 is out of range [1, 5000] (params file F line 3)'),
    # ... and is no section for the node in the root namespace
    ('section of another namespace', [], NS_FILE,
     "params file F: no '/**' section and no 'tire_traction_estimator' or "
     "'/tire_traction_estimator' section (found: /tractor1/tire_traction_estimator)"),
]


@pytest.mark.parametrize('case, args, content, expected', START_UP_REFUSALS,
                         ids=[c[0] for c in START_UP_REFUSALS])
def test_node_start_up_refusal_is_one_line_exit_2_nothing_started(ros_env, tmp_path, case,
                                                                  args, content, expected):
    """Each bad start-up input (issue 21): exit 2, exactly one line on stderr (no rclpy
    log line, no traceback) naming the parameter and where its value came from, and the
    node not started: no log directory was created."""
    extra = list(args)
    if content is not None:
        f = tmp_path / 'params.yaml'
        f.write_text(content)
        extra += ['--params-file', str(f)]
        expected = expected.replace(' F', f' {f}')
    logs = tmp_path / 'logs'
    r = subprocess.run(
        [sys.executable, '-m', 'tire_traction.estimator', '--ros-args',
         '-p', f'log_dir:={logs}', *extra],
        env=_env(), capture_output=True, text=True, timeout=60, cwd=str(tmp_path))
    assert r.returncode == 2, (case, r.stdout, r.stderr)
    assert r.stderr.splitlines() == [f'tire_traction_estimator: error: {expected}'], case
    assert not r.stdout.strip(), r.stdout
    assert not logs.exists(), case


def test_every_double_parameter_has_finite_bounds():
    """The node's NaN / inf refusal is rclpy's range check (a comparison with NaN is
    false): it holds only while every double parameter has a lower and an upper bound."""
    from tire_traction.config import IDENTIFY_PARAMETERS, NODE_PARAMETERS, VEHICLE_PARAMETERS
    for name, spec in tparams.PARAMETERS.items():
        if spec.type == 'double':
            assert math.isfinite(spec.min_value) and math.isfinite(spec.max_value), name
    for name, spec in VEHICLE_PARAMETERS.items():
        if spec.type == 'double':
            assert math.isfinite(spec.min_value) and math.isfinite(spec.max_value), name
    for name, spec in {**NODE_PARAMETERS, **IDENTIFY_PARAMETERS}.items():
        if spec.type == 'double':
            assert math.isfinite(spec.min_value) and math.isfinite(spec.max_value), name


def test_node_own_option_refusal_is_one_line(ros_env, tmp_path):
    """``estimator --executor bogus`` (the node's own argparse option): exit 2 and one line,
    not argparse's usage block."""
    r = subprocess.run([sys.executable, '-m', 'tire_traction.estimator', '--executor', 'bogus'],
                       env=_env(), capture_output=True, text=True, timeout=60, cwd=str(tmp_path))
    assert r.returncode == 2
    assert r.stderr.splitlines() == ["tire_traction_estimator: error: argument --executor: "
                                     "invalid choice: 'bogus' (choose from 'events', 'single')"]


def test_node_start_up_refusals_in_process(ros):
    """The same refusals from the constructor (``parameter_overrides``): a
    ConfigurationError naming the parameter, the node destroyed."""
    cases = [(Parameter('smoothing_window', value=2.5), 'smoothing_window'),
             (Parameter('model.kind', value='bogus'), 'model.kind'),
             (Parameter('axle.rear.joints', value='rear_left'), 'axle.rear.joints'),
             (Parameter('use_sim_time', value='maybe'), 'use_sim_time')]
    for p, name in cases:
        with pytest.raises(ConfigurationError) as e:
            TractionEstimator(context=ros.context, parameter_overrides=[
                Parameter('log_enabled', value=False), p])
        assert e.value.name == name and f'parameter {name} = ' in str(e.value)


# ------------------------------------------------------------------ bag metadata
# metadata.yaml that does not hold what rosbag2 writes: a warning naming the file and the
# field in words (not "'NoneType' object is not subscriptable"), the storage files read
BROKEN_METADATA = [
    ('section null', 'rosbag2_bagfile_information:\n',
     "no 'rosbag2_bagfile_information' mapping at the top level"),
    ('topics a mapping', 'rosbag2_bagfile_information:\n  topics_with_message_count:\n'
     '    a: 1\n', "rosbag2_bagfile_information.topics_with_message_count: {'a': 1} is not a list"),
    ('topic_metadata null', 'rosbag2_bagfile_information:\n  topics_with_message_count:\n'
     '    - topic_metadata:\n      message_count: 3\n',
     'rosbag2_bagfile_information.topics_with_message_count[0].topic_metadata: missing'),
    ('no type', 'rosbag2_bagfile_information:\n  topics_with_message_count:\n'
     '    - topic_metadata: {name: /ground_speed}\n',
     'rosbag2_bagfile_information.topics_with_message_count[0].topic_metadata.type: missing'),
    ('count not a number', 'rosbag2_bagfile_information:\n  topics_with_message_count:\n'
     '    - topic_metadata: {name: /g, type: geometry_msgs/msg/TwistStamped}\n'
     '      message_count: many\n',
     "rosbag2_bagfile_information.topics_with_message_count[0].message_count: 'many' is not "
     'an integer'),
    ('files not a list', 'rosbag2_bagfile_information:\n  relative_file_paths: 5\n',
     'rosbag2_bagfile_information.relative_file_paths: 5 is not a list'),
    ('version a list', 'rosbag2_bagfile_information:\n  version: [9]\n',
     'rosbag2_bagfile_information.version: [9] is not an integer'),
    ('malformed', 'rosbag2_bagfile_information:\n  version: 9\n   storage: [mcap\n',
     'malformed YAML line 3: '),
    ('not utf-8', b'rosbag2_bagfile_information:\n  storage_identifier: mc\xe1p\n',
     'not UTF-8 text (byte 0xe1 at offset 53, line 2)'),   # 29 + 24 bytes before it
]


@pytest.mark.parametrize('case, content, words', BROKEN_METADATA,
                         ids=[c[0] for c in BROKEN_METADATA])
def test_broken_metadata_is_named_in_words_and_the_bag_still_reads(tmp_path, case, content,
                                                                   words):
    from rclpy.serialization import serialize_message
    from tire_traction.bagio import BagReader
    from tire_traction.bagio.writer import BagWriter
    bag = tmp_path / 'bag'
    with BagWriter(path=str(bag)) as w:
        ch = w.add_topic('/ground_speed', 'geometry_msgs/msg/TwistStamped')
        for i in range(5):
            w.write(ch, serialize_message(twist(10 * S + i * S, 1.0)), 10 * S + i * S)
    meta = bag / 'metadata.yaml'
    (meta.write_bytes if isinstance(content, bytes) else meta.write_text)(content)
    with BagReader(str(bag)) as r:
        n = sum(1 for _ in r.messages(['/ground_speed']))
        warnings = list(r.warnings)
    assert n == 5
    hits = [x for x in warnings if str(meta) in x]
    assert len(hits) == 1, warnings
    assert hits[0].startswith(f'{meta}: unreadable: {words}'), hits[0]
    assert hits[0].endswith('; reading the storage files found in it'), hits[0]
    for internal in ('object is not', 'indices', 'NoneType', 'Error'):
        assert internal not in hits[0], hits[0]
