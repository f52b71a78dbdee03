"""GNSS inputs as receivers publish them (bags written with the rosbags Writer,
test/helpers/gnss_run.py): TwistWithCovarianceStamped velocity read as the horizontal speed,
NavSatFix position paired to each estimate by the pairing rule, no-fix messages counted and
ignored, the position carried by ``tire-traction estimate``'s log and JSON."""
import math

import numpy as np
import pytest

from helpers.gnss_run import write_gnss_run
from tire_traction.bagio import BagReader
from tire_traction.cli import estimate
from tire_traction.signals import library_decoder

NS = '/tire_traction_estimator/'


def _read(out, topic):
    res = []
    with BagReader(out) as bag:
        types = bag.topic_types
        if topic not in types:
            return res
        dec = library_decoder(types[topic])
        for m in bag.messages([topic]):
            msg = dec(m.data)
            res.append((msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec, msg))
    return res


def _params(tmp_path, extra=''):
    """A params file; ``extra`` lines replace the defaults they name (a params file with a
    key twice is refused)."""
    base = {'ground_speed_topic': '/fix_velocity', 'position_topic': '/fix',
            'wheel_joint': 'wheel'}
    given = {line.split(':')[0].strip() for line in extra.splitlines()}
    p = tmp_path / 'p.yaml'
    p.write_text('/**:\n  ros__parameters:\n'
                 + ''.join(f'    {k}: {v}\n' for k, v in base.items() if k not in given)
                 + extra)
    return str(p)


def _estimate(tmp_path, bag, name, params):
    out = tmp_path / name
    assert estimate.main([str(bag), '--out', str(out), '--params', params, '--quiet']) == 0
    return out


@pytest.mark.parametrize('heading', [270.0, 0.0, 225.0])
def test_gnss_velocity_any_heading_gives_the_slip_of_driving_east(tmp_path, heading):
    """ENU velocity: the horizontal speed sqrt(x^2 + y^2), so driving west (x < 0), north
    (x = 0) or south-west gives the slip of driving east -- and the slip the wheel and the
    speed were made with (1 - v / (omega r))."""
    p = _params(tmp_path)
    east, _ = write_gnss_run(tmp_path / 'east', heading_deg=90.0)
    other, _ = write_gnss_run(tmp_path / 'other', heading_deg=heading)
    se = _read(_estimate(tmp_path, east, 'oe', p), NS + 'slip')
    so = _read(_estimate(tmp_path, other, 'oo', p), NS + 'slip')
    assert len(se) == len(so) > 100
    for (ta, a), (tb, b) in zip(se, so):
        assert ta == tb
        assert b.vector.x == pytest.approx(a.vector.x, abs=1e-12)
        assert b.vector.z == pytest.approx(1.6, abs=1e-9)       # the horizontal speed
    assert np.median([m.vector.x for _, m in se]) == pytest.approx(0.15, abs=0.002)


def test_body_frame_twist_keeps_linear_x(tmp_path):
    """TwistStamped (body frame, e.g. a radar) keeps linear.x: the same slip as the GNSS
    velocity of the same motion."""
    p = _params(tmp_path)
    a, _ = write_gnss_run(tmp_path / 'a', heading_deg=270.0)
    b, _ = write_gnss_run(tmp_path / 'b', velocity='twist')
    sa = _read(_estimate(tmp_path, a, 'oa', p), NS + 'slip')
    sb = _read(_estimate(tmp_path, b, 'ob', p), NS + 'slip')
    assert [m.vector.x for _, m in sa] == pytest.approx([m.vector.x for _, m in sb], abs=1e-12)


def test_position_is_interpolated_at_each_estimate_and_no_fix_is_ignored(tmp_path):
    """Fixes stamped 40 ms after the velocity: each ~/position is the linear interpolation
    of the two fixes around the estimate's stamp (computed here with numpy), carries the
    interpolated covariance and the nearest fix's status; the fixes with status -1 (lat = lon
    = 0) never move a position and are counted."""
    bad = set(range(30, 35))
    bag, fixes = write_gnss_run(tmp_path / 'run', fix_offset_s=0.04, no_fix=bad)
    out = _estimate(tmp_path, bag, 'o', _params(tmp_path))
    slips = {t for t, _ in _read(out, NS + 'slip')}
    pos = _read(out, NS + 'position')
    assert len(pos) > 100 and {t for t, _ in pos} <= slips
    good = [f for i, f in enumerate(fixes) if i not in bad]
    ft = np.array([f[0] for f in good], dtype=float)
    lat = np.array([f[1] for f in good])
    lon = np.array([f[2] for f in good])
    for t, m in pos:
        j = np.searchsorted(ft, t)
        assert 0 < j < ft.size and ft[j] - ft[j - 1] <= 1e9      # the 1-s span
        assert m.latitude == pytest.approx(np.interp(t, ft, lat), abs=1e-11)
        assert m.longitude == pytest.approx(np.interp(t, ft, lon), abs=1e-11)
        assert m.status.status == 2 and m.position_covariance_type == 2
        assert abs(m.latitude) > 40                            # never the no-fix 0, 0
    # the covariance: interpolated between (1 + i) and (1 + i + 1) times the base
    t, m = pos[50]
    assert m.position_covariance[0] > 4e-4 and m.position_covariance[8] > 2.5e-3
    # across the no-fix hole (0.6 s): interpolated over the 1-s span, none missing
    assert len(pos) == len(slips) - 1         # the last estimate has no fix after it
    # counted: /diagnostics 'input position'
    diag = _read(out, '/diagnostics')
    vals = {}
    for _, d in diag:
        for s in d.status:
            if s.name.endswith('input position'):
                vals = {kv.key: kv.value for kv in s.values}
                assert s.level in (0, 1)
    # (the last report is at 11 s of the 12-s run: every no-fix message was before it)
    assert vals['no_fix'] == str(len(bad)) and 100 <= int(vals['received']) <= len(fixes)


def test_without_position_topic_estimate_is_unchanged(tmp_path):
    """A bag without the position topic: no ~/position channel, the other outputs as
    without the feature (position_topic '' gives the same messages)."""
    bag, _ = write_gnss_run(tmp_path / 'run')
    a = _estimate(tmp_path, bag, 'a', _params(tmp_path, '    position_topic: /nothing\n'))
    b = _estimate(tmp_path, bag, 'b', _params(tmp_path, "    position_topic: ''\n"))
    with BagReader(a) as ra, BagReader(b) as rb:
        assert NS + 'position' not in ra.topic_types
        assert ra.topic_types == rb.topic_types
        ma = [(m.topic, bytes(m.data)) for m in ra.messages(
            [t for t in ra.topic_types if t.startswith(NS)])]
        mb = [(m.topic, bytes(m.data)) for m in rb.messages(
            [t for t in rb.topic_types if t.startswith(NS)])]
    assert ma == mb and len(ma) > 500
    assert math.isfinite(len(ma))


def test_offline_commands_take_the_topics_from_the_params_file(tmp_path, capsys):
    """replay / calibrate read ground_speed_topic (and the others, wheel_joint) from
    --params as the node does; a flag overrides the file; TwistWithCovarianceStamped is a
    ground speed (it was refused)."""
    from tire_traction.cli import calibrate, replay
    root = __import__('pathlib').Path(__file__).resolve().parents[2]
    bag, cfg = str(root / 'bags' / 'field_zones'), str(root / 'config' / 'field_zones.yaml')
    assert replay.main([bag, '--params', cfg, '--quiet']) == 0
    assert replay.main([bag, '--quiet', '--ground-speed-topic', '/fix_velocity',
                        '--joint', 'rear_left_wheel_joint']) == 0
    capsys.readouterr()
    assert replay.main([bag, '--params', cfg, '--quiet', '--ground-speed-topic', '/nope']) == 2
    assert '/nope' in capsys.readouterr().err
    assert replay.main([bag, '--quiet']) == 2                  # the default /ground_speed
    assert '/ground_speed' in capsys.readouterr().err
    out = tmp_path / 'c.yaml'
    assert calibrate.main([bag, '--params', cfg, '--out', str(out)]) == 0
    assert 'soil' in out.read_text()


def test_a_bag_written_by_the_mcap_ros2_writer(tmp_path):
    """The same inputs serialised by mcap_ros2's writer (another CDR encoder) into a bare
    .mcap file: NavSatFix and TwistWithCovarianceStamped decode to the same slip and
    positions as the rosbags-written bag (driving north-west)."""
    from mcap_ros2.writer import Writer
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    src, _ = write_gnss_run(tmp_path / 'src', heading_deg=315.0, fix_offset_s=0.04)
    store = get_typestore(Stores.ROS2_JAZZY)

    def plain(x):
        if hasattr(x, '__dataclass_fields__'):
            return {k: plain(getattr(x, k)) for k in x.__dataclass_fields__
                    if k != '__msgtype__'}
        if isinstance(x, np.ndarray):
            return x.tolist()
        return x
    out = tmp_path / 'other.mcap'
    with open(out, 'wb') as f, AnyReader([src]) as r:
        w = Writer(f)
        schemas = {c.topic: w.register_msgdef(c.msgtype, store.generate_msgdef(
            c.msgtype, ros_version=2)[0]) for c in r.connections}
        for c, t, raw in r.messages():
            w.write_message(c.topic, schemas[c.topic], plain(r.deserialize(raw, c.msgtype)),
                            log_time=t, publish_time=t)
        w.finish()
    p = _params(tmp_path)
    a = _estimate(tmp_path, src, 'oa', p)
    b = _estimate(tmp_path, out, 'ob', p)
    for topic in (NS + 'slip', NS + 'position'):
        ra, rb = _read(a, topic), _read(b, topic)
        assert len(ra) == len(rb) > 100
        for (ta, ma), (tb, mb) in zip(ra, rb):
            assert ta == tb
            if topic.endswith('slip'):
                assert (ma.vector.x, ma.vector.z) == (mb.vector.x, mb.vector.z)
                assert mb.vector.z == pytest.approx(1.6, abs=1e-9)
            else:
                assert (ma.latitude, ma.longitude) == (mb.latitude, mb.longitude)
