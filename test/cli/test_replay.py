"""replay: table 2 read back from bags/plowing_u650 (a round trip: the bag is built with the
replay's own segmentation), table 5 metrics against table 2's printed statistics,
JSON/CSV/plot outputs, the number of windows actually used, and the exit-2 error cases."""
import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from tire_traction.analysis.runs import read_run, stream_run
from tire_traction.cli import replay
from tire_traction.cli.common import parse_trim, strip_ros_args
from tire_traction.model.paper import TABLE2 as PAPER_TABLE2

from helpers.bags import JS, TW, WR, make_msg, run_bag, store
from helpers.runs import run_arrays

BAG = Path(__file__).resolve().parents[2] / 'bags' / 'plowing_u650'
TABLE2 = [(6, 1.8033, 0.095, 0.2179), (9, 2.3744, 0.116, 0.2684), (14, 3.1033, 0.082, 0.1891),
          (17, 3.3067, 0.121, 0.2797), (18, 3.6855, 0.116, 0.2680), (20, 4.3122, 0.175, 0.4029),
          (25, 4.6777, 0.087, 0.2003), (26, 4.7567, 0.114, 0.2636), (29, 5.8800, 0.141, 0.3249)]
assert [tuple(r) for r in PAPER_TABLE2] == TABLE2


@pytest.fixture(scope='module')
def bundled(tmp_path_factory):
    out = tmp_path_factory.mktemp('replay') / 'out.json'
    assert replay.main([str(BAG), '--json', str(out), '--quiet']) == 0
    return json.loads(out.read_text())


def test_table2_round_trip_through_the_bundled_bag(bundled):
    """A round trip, not a reproduction: tire_traction.synth.plowing builds the bag so that
    this segmentation (default options) gives back table 2's slip, mean and SE; what is
    checked is that writing, reading, aligning and segmenting lose nothing on the way."""
    pts = bundled['points']
    assert len(pts) == 9
    for p, (slip, mean_kn, se_kn, ci_kn) in zip(pts, TABLE2):
        assert abs(p['slip'] * 100 - slip) <= 0.1
        assert abs(p['measured_net_traction_n'] - mean_kn * 1000) <= 0.05
        assert abs(p['standard_error_n'] - se_kn * 1000) <= 0.5
        assert p['n'] == 9
        # the table's CI column is t(0.975, 8)*SE up to the rounding of SE
        assert abs(p['ci95_halfwidth_n'] - ci_kn * 1000) <= 1.5


def test_table5_net_traction(bundled):
    assert set(bundled['metrics']) == {'constant', 'elliptic'}
    for kind, m in bundled['metrics'].items():
        assert m['r2'] >= 0.90, (kind, m)
        assert m['mad_n'] <= 450, (kind, m)                # MAD and RMSD in N
        assert m['rmsd_n'] <= 550, (kind, m)


def test_replay_scores_equal_table2_scores_every_measure(bundled):
    """docs/replay.md: the replay's goodness of fit equals the one computed from table 2's
    printed statistics (docs/model.md, test_table5), all six measures.  The scaled measures
    (Pw95CI, MSAD, RMSSD) use the standard error of each point: scoring with another spread
    (the CI half-width, the window std) changes them, not r², MAD or RMSD."""
    from tire_traction.analysis import metrics
    from tire_traction.config import build_models, defaults
    t2 = np.array(PAPER_TABLE2)
    models = build_models(defaults(), kinds=('constant', 'elliptic'))
    for kind, m in bundled['metrics'].items():
        ref = metrics.goodness_of_fit(models[kind].net_traction(t2[:, 0] / 100),
                                      t2[:, 1] * 1e3, t2[:, 2] * 1e3, 9)
        for key, tol in (('r2', 5e-4), ('pw95ci_percent', 0.05), ('mad_n', 0.5),
                         ('rmsd_n', 0.5), ('msad', 5e-3), ('rmssd', 5e-3)):
            assert m[key] == pytest.approx(getattr(ref, key.removesuffix('_n')), abs=tol), \
                (kind, key)
    # regression pins of this code's output (docs/replay.md's table), not the paper's numbers
    # (the paper prints Pw95CI 66.7 / 55.6 % and MSAD 3.122 / 3.065: model/paper.TABLE5)
    pins = {'constant': (55.6, 2.311, 3.198), 'elliptic': (33.3, 2.760, 3.105)}
    for kind, (pw, msad, rmssd) in pins.items():
        m = bundled['metrics'][kind]
        assert (round(m['pw95ci_percent'], 1), round(m['msad'], 3), round(m['rmssd'], 3)) \
            == (pw, msad, rmssd), kind


def test_scaled_measures_follow_from_the_printed_points(bundled):
    """MSAD, RMSSD and Pw95CI recomputed by hand from the JSON's own points (prediction,
    measured mean, its SE, n_i): the report's metrics are those of the points it prints."""
    pts = bundled['points']
    d = np.array([p['measured_net_traction_n'] for p in pts])
    se = np.array([p['standard_error_n'] for p in pts])
    n = np.array([p['n'] for p in pts])
    for kind, met in bundled['metrics'].items():
        m = np.array([p['predicted_net_traction_n'][kind] for p in pts])
        z = np.abs(m - d) / se
        assert met['msad'] == pytest.approx(z.mean(), rel=1e-9)
        assert met['rmssd'] == pytest.approx(math.sqrt(np.mean(z ** 2)), rel=1e-9)
        inside = np.abs(m - d) <= stats.t.ppf(0.975, n - 1) * se
        assert met['pw95ci_percent'] == pytest.approx(100 * inside.mean())
        assert met['mad_n'] == pytest.approx(np.abs(m - d).mean(), rel=1e-9)
        assert met['rmsd_n'] == pytest.approx(math.sqrt(np.mean((m - d) ** 2)), rel=1e-9)


@pytest.mark.parametrize('windows', [4, 11])
def test_windows_option_is_the_number_of_windows_used(tmp_path, windows):
    """``--windows N``: every pass is split into N window means (counted in the JSON, not
    the configured n copied into each point), and each point's SE and CI are those of its N
    window means."""
    bag = run_bag(tmp_path)
    j = tmp_path / 'w.json'
    assert replay.main([str(bag), '--windows', str(windows), '--json', str(j), '--quiet']) == 0
    doc = json.loads(j.read_text())
    assert doc['options']['windows'] == windows
    assert len(doc['passes']) == len(doc['points']) == 2
    for p, pt in zip(doc['passes'], doc['points']):
        w = np.array(p['window_net_traction_n'])
        assert p['windows'] == w.size == len(p['window_slip']) == windows
        assert pt['n'] == windows
        assert pt['measured_net_traction_n'] == pytest.approx(w.mean(), rel=1e-12)
        se = np.std(w, ddof=1) / math.sqrt(windows)
        assert pt['standard_error_n'] == pytest.approx(se, rel=1e-9)
        assert pt['ci95_halfwidth_n'] == pytest.approx(stats.t.ppf(0.975, windows - 1) * se,
                                                       rel=1e-9)


def test_json_schema(bundled):
    p = bundled['points'][0]
    assert set(p) == {'pass', 'slip', 'measured_net_traction_n', 'standard_error_n',
                      'ci95_halfwidth_n', 'n', 'predicted_net_traction_n'}
    assert [q['pass'] for q in bundled['points']] == list(range(1, 10))
    assert set(p['predicted_net_traction_n']) == {'constant', 'elliptic'}
    for m in bundled['metrics'].values():
        assert set(m) == {'r2', 'pw95ci_percent', 'mad_n', 'rmsd_n', 'msad', 'rmssd',
                          'points', 'undefined'}
        assert m['points'] == 9 and m['undefined'] == {}
    assert 'efficiency' not in bundled          # no torque in the bundled bag
    assert len(bundled['passes']) == 9 and bundled['bag']['truncated'] is False
    assert set(bundled['bag']) == {'path', 'storage', 'messages_read', 'truncated', 'topics',
                                   'wheel_type', 'ground_type'}
    opts = bundled['options']
    assert opts['topics'] == {'wheel': '/wheel_speed', 'ground': '/ground_speed',
                              'force': '/drawbar_force'}
    assert opts['joints'] == []


def test_outputs_and_force(tmp_path, capsys):
    bag = run_bag(tmp_path)
    j, c, p = tmp_path / 'o.json', tmp_path / 'o.csv', tmp_path / 'o.png'
    assert replay.main([str(bag), '--json', str(j), '--csv', str(c), '--plot', str(p)]) == 0
    out = capsys.readouterr().out
    assert 'Pw95CI' in out and 'MSAD' in out and 'RMSSD' in out and 'constant kN' in out
    assert 'no axle torque' in out
    assert p.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    rows = c.read_text().splitlines()
    assert len(rows) == 3 and rows[0].startswith('pass,slip,measured_net_traction_n')
    doc = json.loads(j.read_text())
    assert [round(x['slip'], 6) for x in doc['points']] == [0.1, 0.2]
    for opt, path in (('--json', j), ('--csv', c), ('--plot', p)):
        assert replay.main([str(bag), opt, str(path)]) == 2
        assert 'exists' in capsys.readouterr().err
    assert replay.main([str(bag), '--json', str(j), '--force', '--models', 'constant',
                        '--ros-args', '-r', '__node:=x', '--']) == 0
    assert set(json.loads(j.read_text())['metrics']) == {'constant'}


def test_sqlite3_and_odometry_and_torque(tmp_path, capsys):
    bag = run_bag(tmp_path, storage='sqlite3', torque=True)
    j = tmp_path / 'o.json'
    assert replay.main([str(bag), '--json', str(j)]) == 0
    doc = json.loads(j.read_text())
    assert 'efficiency' in doc and len(doc['efficiency']['points']) == 2
    assert doc['efficiency']['points'][0]['measured_efficiency'] == pytest.approx(0.6, abs=0.02)
    assert 'eff. constant' in capsys.readouterr().out


def _err(capsys):
    err = capsys.readouterr().err
    lines = [x for x in err.splitlines() if 'error:' in x]
    assert len(lines) == 1, err
    return lines[0]


def test_missing_topic_exit2(tmp_path, capsys):
    bag = run_bag(tmp_path, drop=['/drawbar_force'])
    assert replay.main([str(bag)]) == 2
    e = _err(capsys)
    assert '/drawbar_force' in e and WR in e and '/wheel_speed' in e and '/ground_speed' in e


def test_wrong_type_exit2(tmp_path, capsys):
    bag = run_bag(tmp_path, **{'/drawbar_force': (TW, [(10**18, 1.0)])})
    assert replay.main([str(bag)]) == 2
    e = _err(capsys)
    assert '/drawbar_force' in e and TW in e and WR in e


def test_topic_options(tmp_path, capsys):
    bag = run_bag(tmp_path)
    assert replay.main([str(bag), '--force-topic', '/dyno']) == 2
    assert '/dyno' in _err(capsys)


def test_empty_not_a_bag_unreadable_exit2(tmp_path, capsys):
    bag = run_bag(tmp_path, **{'/drawbar_force': (WR, [])})
    assert replay.main([str(bag)]) == 2
    assert 'no messages' in _err(capsys)
    assert replay.main([str(tmp_path / 'missing')]) == 2
    assert 'no such file' in _err(capsys)
    (tmp_path / 'x.txt').write_text('hello')
    assert replay.main([str(tmp_path / 'x.txt')]) == 2
    assert 'not an MCAP' in _err(capsys)
    d = tmp_path / 'dir'
    d.mkdir()
    assert replay.main([str(d)]) == 2
    assert 'not a rosbag2 directory' in _err(capsys)


def test_truncated_scored_with_warning(tmp_path, capsys):
    # a run written unchunked, then cut like after kill -9
    from mcap.writer import Writer
    st = store()
    a = run_arrays([(30, 2500, 0.1, 1.8), (30, 4000, 0.2, 1.5)], rates=(50, 25, 20), turn_s=15)
    msgs = []
    for topic, ty, tk, vk in (('/wheel_speed', JS, 'wheel_t', 'wheel_rad_s'),
                              ('/ground_speed', TW, 'ground_t', 'ground_m_s'),
                              ('/drawbar_force', WR, 'force_t', 'force_n')):
        msgs += [(int(t), topic, ty, float(v)) for t, v in zip(a[tk], a[vk])]
    msgs.sort()
    f = tmp_path / 'k.mcap'
    with open(f, 'wb') as fh:
        w = Writer(fh, use_chunking=False)
        w.start('ros2', 'test')
        ids = {}
        for topic, ty in (('/wheel_speed', JS), ('/ground_speed', TW), ('/drawbar_force', WR)):
            sid = w.register_schema(ty, 'ros2msg', st.generate_msgdef(ty, ros_version=2)[0]
                                    .encode())
            ids[topic] = w.register_channel(topic, 'cdr', sid)
        for t, topic, ty, v in msgs:
            w.add_message(ids[topic], t, st.serialize_cdr(make_msg(st, ty, t, v), ty), t)
        w.finish()
    data = f.read_bytes()
    f.write_bytes(data[: int(len(data) * 0.9) + 3])
    j = tmp_path / 'o.json'
    assert replay.main([str(f), '--json', str(j)]) == 0
    err = capsys.readouterr().err
    assert 'truncated' in err and 'messages' in err
    doc = json.loads(j.read_text())
    assert doc['bag']['truncated'] is True and len(doc['points']) == 2


def test_too_few_samples_and_all_unusable(tmp_path, capsys):
    bag = run_bag(tmp_path, passes=[(40, 2500, 0.1, 1.8), (11, 4000, 0.2, 1.5)])
    # pass 2: 11 s - 2*5 s = 1 s = ~50 samples at 50 Hz < 60 windows... use --windows
    assert replay.main([str(bag), '--windows', '60', '--quiet']) == 0
    assert 'pass 2 skipped' in capsys.readouterr().err
    assert replay.main([str(bag), '--windows', '60', '--trim', '20']) == 2
    assert 'unusable' in _err(capsys)


def test_bad_params_and_options(tmp_path, capsys):
    bag = run_bag(tmp_path)
    pf = tmp_path / 'p.yaml'
    pf.write_text('/**:\n  ros__parameters:\n    soil.nonsense: 3\n')
    assert replay.main([str(bag), '--params', str(pf)]) == 2
    assert 'nonsense' in _err(capsys)
    assert replay.main([str(bag), '--models', 'foo']) == 2
    assert 'foo' in _err(capsys)
    assert replay.main([str(bag), '--trim', 'abc']) == 2


def test_parse_trim_and_ros_args():
    assert parse_trim('5') == (5.0, 0.0)
    assert parse_trim('2.5s') == (2.5, 0.0)
    assert parse_trim('10%') == (0.0, 0.1)
    assert strip_ros_args(['a', '--ros-args', '-p', 'x:=1', '--', 'b']) == ['a', 'b']
    assert strip_ros_args(['a', '--ros-args', '-p', 'x:=1']) == ['a']


def test_streamed_replay_equals_batch_segmentation(tmp_path):
    # the replay streams the bag; the in-memory arrays + segment_run give the same passes
    from tire_traction.analysis.segmentation import SegmentationConfig, segment_run
    bag = run_bag(tmp_path, torque=True, passes=[(30, 2500, 0.1, 1.8), (45, 4000, 0.2, 1.5),
                                             (20, 5000, 0.25, 1.4)])
    cfg = SegmentationConfig(windows=7)
    stream, info = stream_run(bag, config=cfg, progress=False)
    streamed = stream.finish()
    run = read_run(bag, progress=False)
    batch = segment_run(*run['force'], *run['ground'], *run['wheel'], *run['torque'],
                        config=cfg)
    assert info == run['info'] and len(streamed.points) == 3 and streamed.has_torque
    assert streamed.warnings == batch.warnings
    for p, q in zip(streamed.passes, batch.passes):
        assert (p.start_ns, p.end_ns, p.samples, p.slip, p.measured_net_traction_n,
                p.standard_error_n, p.efficiency) \
            == (q.start_ns, q.end_ns, q.samples, q.slip, q.measured_net_traction_n,
                q.standard_error_n, q.efficiency)
        assert p.window_force_n.tolist() == q.window_force_n.tolist()


def test_namespace_joint_and_relative_topics(tmp_path, capsys):
    """The default topics are relative (wheel_speed, ...) and resolve in --namespace as a node
    there would; absolute topic options are taken as given; --joint picks the driven wheel's
    joint(s) and, without it, every joint must agree within 1 %."""
    bag = run_bag(tmp_path, namespace='/tractor', msg_kw=dict(extra_joint=True))
    j = tmp_path / 'ns.json'
    assert replay.main([str(bag), '--namespace', 'tractor', '--joint', 'wheel_joint',
                        '--json', str(j), '--quiet']) == 0
    doc = json.loads(j.read_text())
    assert doc['options']['topics'] == {'wheel': '/tractor/wheel_speed',
                                        'ground': '/tractor/ground_speed',
                                        'force': '/tractor/drawbar_force'}
    assert doc['options']['joints'] == ['wheel_joint']
    assert [round(x['slip'], 6) for x in doc['points']] == [0.1, 0.2]
    # the same topics given absolute, without a namespace
    j2 = tmp_path / 'abs.json'
    assert replay.main([str(bag), '--wheel-topic', '/tractor/wheel_speed',
                        '--ground-speed-topic', '/tractor/ground_speed',
                        '--force-topic', '/tractor/drawbar_force', '--joint', 'wheel_joint',
                        '--json', str(j2), '--quiet']) == 0
    assert json.loads(j2.read_text())['points'] == doc['points']
    # no namespace: the relative defaults are /wheel_speed, ..., not in the bag
    assert replay.main([str(bag), '--joint', 'wheel_joint', '--quiet']) == 2
    e = _err(capsys)
    assert 'topic /wheel_speed not found' in e and '/tractor/wheel_speed' in e
    # no --joint: other_joint (0 rad/s) and wheel_joint disagree, no usable wheel speed
    assert replay.main([str(bag), '--namespace', '/tractor', '--quiet']) == 2
    e = _err(capsys)
    assert '/tractor/wheel_speed' in e and 'no usable messages' in e
    assert 'differ by more than 1%' in e
    # a joint the message does not have
    assert replay.main([str(bag), '--namespace', 'tractor', '--joint', 'front_left',
                        '--quiet']) == 2
    assert "'front_left' not in the JointState" in _err(capsys)
