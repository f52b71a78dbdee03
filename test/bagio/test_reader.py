"""bagio.reader: round trips (mcap dir, sqlite3 dir, bare .mcap), stamps and log times, and
the damaged-input cases (missing topic, wrong type, empty, truncated, not a bag,
metadata.yaml missing or lying).

The reader is storage only (topics, types, raw CDR bytes, log times): the values are decoded
here by the one decode path (``tire_traction.signals.make_decoder``), and the type dispatch of
a run (TwistStamped / Odometry, joint selection, effort, skipped messages, zero stamps) is read
through ``tire_traction.analysis.runs.read_run``, which replaced ``read_signals``."""
import shutil

import pytest
import yaml

from tire_traction import bagio
from tire_traction.analysis.runs import RunTopics, read_run
from tire_traction.bagio import reader as R
from tire_traction.errors import TireTractionError
from tire_traction.signals import SIGNAL_TYPES, Signal, make_decoder, type_matches

from helpers.bags import JS, OD, T0, TOPICS, TW, WR, make_msg, simple_streams, store, write_bag

SIGNAL_OF = {t: Signal[s.upper()] for s, t in TOPICS.items()}   # helpers' keys: signal names


# ----------------------------------------------------------------------------- helpers
def collect(path):
    """Every message of the three signal topics, in storage order, and the reader."""
    with R.open_bag(path) as bag:
        out = list(bag.messages(TOPICS.values()))
        return out, bag


def decode(raw, joints=()):
    """A RawMessage through the one decode path: a WheelReading for the wheel speed, else
    (stamp_ns, value)."""
    return make_decoder(SIGNAL_OF[raw.topic], raw.msgtype, joints)(raw.data)


def require_all(bag):
    """The three topics checked as a run reader checks them; {signal: recorded type}."""
    return {sig: bag.require(t, SIGNAL_TYPES[Signal[sig.upper()]], type_matches)
            for sig, t in TOPICS.items()}


# ----------------------------------------------------------------------------- round trips
@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_round_trip(tmp_path, storage):
    p = write_bag(tmp_path / 'b', simple_streams(), storage=storage)
    msgs, bag = collect(p)
    assert bag.storage == storage
    assert bag.topics['/wheel_speed'].msgtype == JS
    assert bag.message_count == 50 + 25 + 50
    by = {k: [m for m in msgs if m.topic == t] for k, t in TOPICS.items()}
    assert [len(v) for v in by.values()] == [50, 25, 50]
    assert all(isinstance(m.data, bytes) and isinstance(m.log_time_ns, int) for m in msgs)
    assert all(isinstance(decode(m)[0], int) for m in msgs)          # header stamps [ns]
    assert by['force'][3].msgtype == WR
    assert decode(by['force'][3]) == (T0 + 3 * 20_000_000, 3003.0)
    assert by['force'][3].log_time_ns == T0 + 3 * 20_000_000 + 2_000_000
    w = decode(by['wheel'][0])
    assert w.velocity == (2.5,) and not w.linear and w.names == ('wheel_joint',)
    assert w.effort is None                                       # no effort recorded
    assert decode(by['ground'][0])[1] == 1.8
    assert not bag.warnings and not bag.truncated


def test_bare_mcap_and_metadata_missing(tmp_path):
    p = write_bag(tmp_path / 'b', simple_streams())
    mcap = next(p.glob('*.mcap'))
    msgs, bag = collect(mcap)
    assert len(msgs) == 125 and not bag.warnings
    (p / 'metadata.yaml').unlink()
    msgs, bag = collect(p)
    assert len(msgs) == 125
    assert any('metadata.yaml missing' in w for w in bag.warnings)


def test_metadata_lying_about_counts(tmp_path):
    p = write_bag(tmp_path / 'b', simple_streams())
    meta = yaml.safe_load((p / 'metadata.yaml').read_text())
    for t in meta['rosbag2_bagfile_information']['topics_with_message_count']:
        t['message_count'] = 9999
    (p / 'metadata.yaml').write_text(yaml.safe_dump(meta))
    msgs, bag = collect(p)
    assert len(msgs) == 125
    assert any('metadata.yaml says 9999' in w for w in bag.warnings)


def test_metadata_garbage_still_reads(tmp_path):
    p = write_bag(tmp_path / 'b', simple_streams())
    (p / 'metadata.yaml').write_text('{{{ not yaml')
    msgs, bag = collect(p)
    assert len(msgs) == 125 and any('unreadable' in w for w in bag.warnings)


def test_dispatch_odometry_twist_wheel_effort_joint(tmp_path):
    st = simple_streams(wheel=TW, ground=OD)
    p = write_bag(tmp_path / 'a', st)
    msgs, bag = collect(p)
    assert require_all(bag) == {'wheel': TW, 'ground': OD, 'force': WR}
    w = decode(next(m for m in msgs if m.topic == '/wheel_speed'))
    assert w.linear and w.velocity == (2.5,) and w.effort is None     # omega r [m/s]
    assert decode(next(m for m in msgs if m.topic == '/ground_speed'))[1] == 1.8
    run = read_run(p, rolling_radius_m=0.5, progress=False)
    assert run['info'].wheel_type == TW and run['info'].ground_type == OD
    assert run['wheel'][1].tolist() == [2.5 / 0.5] * 50        # omega = (omega r) / r [rad/s]
    assert run['ground'][1].tolist() == [1.8] * 25 and run['torque'][1].size == 0
    # JointState with effort and a joint chosen by name
    st = simple_streams(effort=400.0)
    p = write_bag(tmp_path / 'b', st, extra_joint=True, joint='rear_left')
    w = decode(next(m for m in collect(p)[0] if m.topic == '/wheel_speed'), ('rear_left',))
    assert w.velocity == (2.5,) and w.effort == (400.0,)
    run = read_run(p, RunTopics.make(joints='rear_left'), progress=False)
    assert run['wheel'][1].tolist() == [2.5] * 50
    assert run['torque'][1].tolist() == [400.0] * 50               # axle torque [N m]
    assert not run['info'].skipped
    # no joint given: every joint, whose speeds must agree within 1 % -- other_joint
    # (0 rad/s) and rear_left (2.5 rad/s) do not, so each wheel message is skipped with the
    # reason and the run has no usable wheel speed (this replaced "the first joint")
    w = decode(next(m for m in collect(p)[0] if m.topic == '/wheel_speed'))
    assert w.names == ('other_joint', 'rear_left') and w.velocity == (0.0, 2.5)
    with pytest.raises(bagio.EmptyBag) as ei:
        read_run(p, progress=False)
    e = str(ei.value)
    assert '/wheel_speed' in e and '50 skipped' in e and 'differ by more than 1%' in e
    assert 'other_joint' in e and 'rear_left' in e
    # a joint that is not in the message: every wheel message skipped and counted
    with pytest.raises(bagio.EmptyBag) as ei:
        read_run(p, RunTopics.make(joints='nope'), progress=False)
    assert '50 skipped' in str(ei.value) and "'nope' not in the JointState" in str(ei.value)
    assert any('/wheel_speed: 50 message(s) without a usable value skipped' in x
               for x in ei.value.warnings)


def test_zero_stamp_falls_back_to_log_time(tmp_path):
    st = simple_streams()
    st['/drawbar_force'] = (WR, [(0, 100.0), (0, 200.0)])
    p = write_bag(tmp_path / 'b', st)
    f = [m for m in collect(p)[0] if m.topic == '/drawbar_force']
    assert decode(f[0]) == (0, 100.0)                   # the header stamp as recorded
    assert f[0].log_time_ns == T0 + 2_000_000
    run = read_run(p, progress=False)                   # a run uses the log time instead
    assert run['force'][0].tolist() == [f[0].log_time_ns, f[1].log_time_ns]
    assert run['force'][0][0] == T0 + 2_000_000 and run['force'][1].tolist() == [100.0, 200.0]


# ----------------------------------------------------------------------------- errors
def test_missing_topic_message_names_everything(tmp_path):
    st = simple_streams()
    del st['/drawbar_force']
    p = write_bag(tmp_path / 'b', st)
    with R.open_bag(p) as bag:
        with pytest.raises(bagio.TopicMissing) as ei:
            require_all(bag)
    for err in (ei.value, pytest.raises(bagio.TopicMissing, read_run, p).value):
        msg = str(err)
        assert '/drawbar_force' in msg and WR in msg and \
            '/wheel_speed (sensor_msgs/msg/JointState)' in msg
        assert isinstance(err, bagio.BagError) and isinstance(err, TireTractionError)


def test_wrong_type(tmp_path):
    st = simple_streams()
    st['/drawbar_force'] = (TW, [(T0, 1.0)])
    p = write_bag(tmp_path / 'b', st)
    with R.open_bag(p) as bag:
        with pytest.raises(bagio.TopicTypeMismatch) as ei:
            require_all(bag)
    for e in (ei.value, pytest.raises(bagio.TopicTypeMismatch, read_run, p).value):
        assert e.topic == '/drawbar_force' and e.found == TW and e.expected == (WR,)
        assert '/ground_speed' in e.available and WR in str(e) and TW in str(e)


def test_empty_topic_and_empty_bag(tmp_path):
    st = simple_streams()
    st['/drawbar_force'] = (WR, [])
    p = write_bag(tmp_path / 'b', st)
    with R.open_bag(p) as bag:
        with pytest.raises(bagio.EmptyBag, match='/drawbar_force'):
            require_all(bag)
    with pytest.raises(bagio.EmptyBag, match='/drawbar_force'):
        read_run(p)
    (tmp_path / 'e.mcap').write_bytes(b'')
    with pytest.raises(bagio.EmptyBag):
        R.open_bag(tmp_path / 'e.mcap').open()


def test_require_compares_type_names_exactly_unless_told(tmp_path):
    p = write_bag(tmp_path / 'b', simple_streams())
    ros1_style = ('sensor_msgs/JointState',)
    with R.open_bag(p) as bag:
        assert bag.require('/wheel_speed', (JS,)) == JS
        with pytest.raises(bagio.TopicTypeMismatch):
            bag.require('/wheel_speed', ros1_style)
        assert bag.require('/wheel_speed', ros1_style, type_matches) == JS   # recorded name
        assert bag.require('/wheel_speed', ros1_style, lambda found, exp: True) == JS


def test_not_a_bag(tmp_path):
    with pytest.raises(bagio.BagNotFound):
        R.open_bag(tmp_path / 'nope').open()
    (tmp_path / 'd').mkdir()
    (tmp_path / 'd' / 'x.txt').write_text('hi')
    with pytest.raises(bagio.NotABag, match='not a rosbag2 directory'):
        R.open_bag(tmp_path / 'd').open()
    (tmp_path / 'f.mcap').write_text('hello world, not mcap')
    with pytest.raises(bagio.NotABag, match='magic'):
        R.open_bag(tmp_path / 'f.mcap').open()


def test_metadata_lists_missing_file(tmp_path):
    p = write_bag(tmp_path / 'b', simple_streams())
    next(p.glob('*.mcap')).unlink()
    with pytest.raises(bagio.BagUnreadable, match='missing file'):
        R.open_bag(p).open()


def _unchunked_mcap(path, n):
    """A raw mcap (not chunked, like a crash-safe logger) with n messages per signal."""
    from mcap.writer import Writer
    st = store()
    with open(path, 'wb') as f:
        w = Writer(f, use_chunking=False)
        w.start(profile='ros2', library='test')
        ids = {}
        for topic, ty in (('/wheel_speed', JS), ('/ground_speed', TW), ('/drawbar_force', WR)):
            text, _ = st.generate_msgdef(ty, ros_version=2)
            sid = w.register_schema(ty, 'ros2msg', text.encode())
            ids[topic] = (w.register_channel(topic, 'cdr', sid), ty)
        for i in range(n):
            t = T0 + i * 10_000_000
            for cid, ty in ids.values():
                val = {JS: 2.5, TW: 1.8, WR: 3000.0}[ty]
                w.add_message(cid, t + 1000, st.serialize_cdr(make_msg(st, ty, t, val), ty),
                              t + 1000)
        w.finish()


def test_truncated_mcap_reads_up_to_damage(tmp_path):
    full = tmp_path / 'full.mcap'
    _unchunked_mcap(full, 400)
    data = full.read_bytes()
    cut = tmp_path / 'run'
    cut.mkdir()
    (cut / 'run_0.mcap').write_bytes(data[: int(len(data) * 0.6) + 7])   # mid-record, no footer
    msgs, bag = collect(cut)
    assert bag.truncated
    n = len(msgs)
    assert 0.55 * 1200 < n < 0.62 * 1200
    w = ' '.join(bag.warnings)
    assert 'truncated' in w and f'read {n} messages' in w
    # the same file with a metadata.yaml from a healthy bag lying about counts
    p = write_bag(tmp_path / 'b', simple_streams())
    shutil.copy(p / 'metadata.yaml', cut / 'metadata.yaml')
    meta = yaml.safe_load((cut / 'metadata.yaml').read_text())
    meta['rosbag2_bagfile_information']['relative_file_paths'] = ['run_0.mcap']
    (cut / 'metadata.yaml').write_text(yaml.safe_dump(meta))
    msgs2, bag2 = collect(cut)
    assert len(msgs2) == n and bag2.truncated


def test_truncated_chunked_rosbags_mcap(tmp_path):
    p = write_bag(tmp_path / 'b', simple_streams(n=3000))
    f = next(p.glob('*.mcap'))
    data = f.read_bytes()
    f.write_bytes(data[: len(data) // 2])
    (p / 'metadata.yaml').unlink()
    try:
        msgs, bag = collect(p)
    except bagio.BagUnreadable:
        return   # a single big chunk cut in half: nothing readable, clear error
    assert bag.truncated and any('truncated' in w for w in bag.warnings)


def test_garbage_after_header_is_unreadable(tmp_path):
    f = tmp_path / 'x.mcap'
    f.write_bytes(b'\x89MCAP0\r\n' + b'\xff' * 100)
    with pytest.raises(bagio.BagError):
        with R.open_bag(f) as bag:
            list(bag.messages())
    with pytest.raises(bagio.BagError):
        read_run(f)


def test_streaming_memory_is_flat(tmp_path):
    """Iterating (and decoding) a 50 k-message bag keeps no messages: peak traced memory
    stays small."""
    import tracemalloc
    p = write_bag(tmp_path / 'b', simple_streams(n=20000))
    with R.open_bag(p) as bag:
        decoders = {t: make_decoder(SIGNAL_OF[t], bag.topics[t].msgtype) for t in TOPICS.values()}
        it = (decoders[m.topic](m.data) for m in bag.messages(TOPICS.values()))
        for _ in range(1000):
            next(it)
        tracemalloc.start()
        count = 0
        for _ in it:
            count += 1
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert count > 40000
    assert peak < 8_000_000, peak   # far below the bag's ~6 MB of messages held as objects


# ----------------------------------------------------------------------------- issue 12
# bags written by independent writers (helpers.variants: rosbags, mcap Writer, sqlite3 by
# hand, zstandard); replay's scores on each are test_variants.py, here the reader's own
# behaviour: order, memory, truncated flag, read-only, compression, files, warnings on errors.
import os  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

from helpers import variants as V  # noqa: E402


def _run(seconds=40.0):
    return V.bundled_run(seconds)


def _log_times(path, topics=None):
    with R.open_bag(path) as bag:
        return [(m.log_time_ns, m.topic, m.data) for m in bag.messages(topics)], bag


ORDER_CASES = {
    'mcap one channel per 10 s chunk': V.mcap_dir(channel_chunks_s=10.0),
    'same, no summary': V.mcap_dir(channel_chunks_s=10.0, summary=False),
    'mcap jittered log times': V.mcap_dir(chunk_size=8192),
    'sqlite3 two recordings merged': V.sqlite_dir(order='merged'),
    'sqlite3 shuffled rows, no index': V.sqlite_dir(order='shuffled', index=False),
    'split, no metadata.yaml': V.split(12, metadata=False),
    'split, listed out of order': V.split_listed_out_of_order,
    'split sqlite3 FILE-compressed': V.split(3, 'sqlite3', compress='FILE'),
}


@pytest.mark.parametrize('case', list(ORDER_CASES))
def test_messages_come_in_log_time_order(tmp_path, case):
    run = _run()
    if 'jittered' in case:
        run = V.jittered(run)
    got, bag = _log_times(ORDER_CASES[case](run, tmp_path / 'b'))
    times = [t for t, _, _ in got]
    assert times == sorted(times)
    assert sorted(got) == sorted((m.log_time_ns, m.topic, m.data) for m in run.messages)
    assert not bag.truncated


def test_equal_log_times_keep_storage_order(tmp_path):
    run = _run(5.0)
    t = run.start_ns
    same = run.replace(m._replace(log_time_ns=t) for m in run.messages)
    for build in (V.mcap_dir(chunk_size=4096), V.sqlite_dir()):
        got, _ = _log_times(build(same, tmp_path / str(id(build))))
        assert [d for _, _, d in got] == [m.data for m in same.messages]


def test_log_time_merge_keeps_memory_flat(tmp_path):
    """Chunks holding one channel each (20 s per chunk): the merge holds the few chunks that
    overlap in time, not the file (~8 MB of messages as objects)."""
    import tracemalloc
    run = V.short_run()
    p = V.mcap_dir(channel_chunks_s=20.0)(run, tmp_path / 'b')
    with R.open_bag(p) as bag:
        it = bag.messages()
        next(it)
        tracemalloc.start()
        n = 1 + sum(1 for _ in it)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert n == len(run.messages) > 20000
    assert peak < 3_000_000, peak


@pytest.mark.parametrize('kw', [{'summary': False}, {'statistics': False},
                                {'chunk_index': False}, {'chunking': False, 'summary': False}],
                         ids=['no summary', 'no statistics', 'no chunk index',
                              'unchunked, no summary'])
def test_complete_mcap_is_not_truncated(tmp_path, kw):
    run = _run(20.0)
    f = V.write_mcap(run, tmp_path / 'x.mcap', **kw)
    got, bag = _log_times(f)
    assert len(got) == len(run.messages)
    assert not bag.truncated and not bag.warnings
    n = None if kw == {'statistics': False} else len(run.messages)
    assert bag.message_count == n


@pytest.mark.parametrize('kw', [{}, {'summary': False}, {'chunking': False}],
                         ids=['summary', 'no summary', 'unchunked'])
def test_cut_mcap_is_truncated_and_read_up_to_the_cut(tmp_path, kw):
    run = _run(20.0)
    f = V.write_mcap(run, tmp_path / 'x.mcap', chunk_size=16384, **kw)
    data = f.read_bytes()
    f.write_bytes(data[:int(len(data) * 0.7)])
    got, bag = _log_times(f)
    assert bag.truncated
    assert 0.5 * len(run.messages) < len(got) < 0.75 * len(run.messages)
    assert any('truncated' in w and f'read {len(got)} messages' in w for w in bag.warnings)
    # cut in the summary section only: every message read, still not a complete file
    f = V.write_mcap(run, tmp_path / 'y.mcap', **kw)
    data = f.read_bytes()
    f.write_bytes(data[:-30])
    got, bag = _log_times(f)
    assert bag.truncated and len(got) == len(run.messages)


def test_damaged_chunk_is_skipped_and_said(tmp_path):
    run = _run(20.0)
    f = V.write_mcap(run, tmp_path / 'x.mcap', chunk_size=16384)
    from mcap.reader import make_reader
    with open(f, 'rb') as fh:
        ci = make_reader(fh).get_summary().chunk_indexes
    victim = ci[len(ci) // 2]
    data = bytearray(f.read_bytes())
    mid = victim.chunk_start_offset + victim.chunk_length // 2
    data[mid:mid + 64] = bytes(64)                   # bit rot inside one chunk
    f.write_bytes(bytes(data))
    got, bag = _log_times(f)
    assert bag.truncated
    assert any(f'damaged chunk at byte {victim.chunk_start_offset}' in w for w in bag.warnings)
    assert 0.8 * len(run.messages) < len(got) < len(run.messages)
    times = [t for t, _, _ in got]
    assert times == sorted(times) and times[-1] == run.messages[-1].log_time_ns


@pytest.mark.parametrize('wal', [False, True], ids=['rollback journal', 'WAL (resilient)'])
def test_sqlite3_on_a_read_only_file_system(wal):
    """A read-only copy (directory 0555, file 0444; as root the reader runs as nobody, for
    whom that is read-only): the reader opens it immutable and reads everything."""
    run = _run(10.0)
    top = Path(tempfile.mkdtemp(prefix='tt_ro_'))
    try:
        os.chmod(top, 0o755)
        bag = V.sqlite_dir(wal=wal)(run, top / 'bag')
        for f in bag.iterdir():
            os.chmod(f, 0o444)
        os.chmod(bag, 0o555)
        # imports first (the interpreter may live where nobody cannot read), then as nobody
        code = ('import os, sys, sqlite3, yaml, mcap.reader\n'
                'from tire_traction.bagio import open_bag\n'
                'if os.geteuid() == 0:\n'
                '    os.setgid(65534); os.setuid(65534)\n'
                'with open_bag(sys.argv[1]) as b:\n'
                '    n = sum(1 for _ in b.messages())\n'
                'print(n, b.warnings, b.truncated)')
        env = dict(os.environ, PYTHONPATH=str(V.REPO))
        r = subprocess.run([sys.executable, '-c', code, str(bag)], capture_output=True,
                           text=True, env=env, timeout=60)
        assert r.returncode == 0, r.stderr
        assert r.stdout.split()[0] == str(len(run.messages)) and '[] False' in r.stdout
    finally:
        for d in (top / 'bag', top):
            if d.exists():
                os.chmod(d, 0o755)
        shutil.rmtree(top)


def test_sqlite3_reading_writes_nothing_next_to_the_bag(tmp_path):
    run = _run(10.0)
    for wal in (False, True):
        bag = V.sqlite_dir(wal=wal)(run, tmp_path / f'b{wal}')
        before = {f.name: f.stat().st_mtime_ns for f in bag.iterdir()}
        got, _ = _log_times(bag)
        assert len(got) == len(run.messages)
        assert {f.name: f.stat().st_mtime_ns for f in bag.iterdir()} == before


def test_sqlite3_wal_left_by_a_killed_recorder_is_read_from_a_copy(tmp_path):
    run = _run(10.0)
    bag = V.sqlite_dir(leave_wal=True)(run, tmp_path / 'b')
    wal = next(bag.glob('*-wal'))
    assert wal.stat().st_size > 0                  # every row is still in the log
    before = {f.name: (f.stat().st_size, f.stat().st_mtime_ns) for f in bag.iterdir()}
    got, bag_r = _log_times(bag)
    assert len(got) == len(run.messages)
    assert any('write-ahead log' in w and wal.name in w for w in bag_r.warnings)
    assert {f.name: (f.stat().st_size, f.stat().st_mtime_ns) for f in bag.iterdir()} == before


def test_file_compression_is_undone_in_a_temporary_file_removed_on_close(tmp_path):
    run = _run(10.0)
    bag = V.file_compressed('mcap')(run, tmp_path / 'b')
    assert [f.name for f in bag.iterdir() if f.suffix == '.zstd'] == ['b_0.mcap.zstd']
    with R.open_bag(bag) as b:
        assert b.compression == 'zstd file' and b.storage == 'mcap'
        tmp = b._tmp
        assert tmp.is_dir()
        got = [(m.topic, m.data) for m in b.messages()]
    assert got == [(m.topic, m.data) for m in run.messages]
    assert not tmp.exists()
    assert sorted(f.name for f in bag.iterdir()) == ['b_0.mcap.zstd', 'metadata.yaml']


def test_message_compression_is_undone_per_message(tmp_path):
    run = _run(10.0)
    for storage in ('mcap', 'sqlite3'):
        bag = V.message_compressed(storage)(run, tmp_path / storage)
        with R.open_bag(bag) as b:
            got = [(m.topic, m.data) for m in b.messages()]
            assert b.compression == 'zstd message' and not b.warnings
        assert got == [(m.topic, m.data) for m in run.messages]
    # metadata.yaml lost: the data still tells (zstd frames are never CDR)
    (tmp_path / 'mcap' / 'metadata.yaml').unlink()
    with R.open_bag(tmp_path / 'mcap') as b:
        assert [m.data for m in b.messages()] == [m.data for m in run.messages]
        assert b.compression == 'zstd message'


def test_compression_modes_in_any_case_and_unknown_ones_refused(tmp_path):
    run = _run(5.0)
    bag = V.mcap_dir()(run, tmp_path / 'b')
    meta = bag / 'metadata.yaml'
    text = meta.read_text()
    for mode, fmt, ok in (('MESSAGE', 'zstd', True), ('message', 'ZSTD', True),
                          ('None', '', True), ('FILE', 'lz4', False),
                          ('CHUNKED', 'zstd', False)):
        meta.write_text(text.replace("compression_mode: ''", f'compression_mode: {mode}')
                        .replace("compression_format: ''", f"compression_format: '{fmt}'"))
        if ok:
            with R.open_bag(bag) as b:
                assert sum(1 for _ in b.messages()) == len(run.messages)
            continue
        with pytest.raises(bagio.UnsupportedCompression) as ei:
            R.open_bag(bag).open()
        assert str(bag) in str(ei.value) and (fmt if fmt == 'lz4' else mode) in str(ei.value)


def test_interrupted_file_compression(tmp_path):
    run = _run(60.0)
    bag = tmp_path / 'b'
    bag.mkdir()
    f = V.write_mcap(run, bag / 'b_0.mcap', compression='', chunk_size=65536)
    z = V.zstd_file(V.write_mcap(run, tmp_path / 'c.mcap', compression='', chunk_size=65536))
    (bag / 'b_0.mcap.zstd').write_bytes(z.read_bytes()[:z.stat().st_size // 2])  # killed
    got, b = _log_times(bag)
    assert len(got) == len(run.messages) and not b.truncated
    assert any('compression interrupted' in w for w in b.warnings)
    f.unlink()                                              # only the cut .zstd is left
    got, b = _log_times(bag)
    assert b.truncated and 0 < len(got) < len(run.messages)
    assert any('zstd file cut short' in w for w in b.warnings)


def test_split_files_found_listed_unlisted_and_old_paths(tmp_path):
    run = _run(20.0)
    bag = V.split(12, metadata=False)(run, tmp_path / 'b')
    with R.open_bag(bag) as b:
        assert [f.name for f in b.files] == [f'b_{k}.mcap' for k in range(12)]
        assert b.message_count == len(run.messages)
    bag = V.split_unlisted(run, tmp_path / 'u')
    with R.open_bag(bag) as b:
        assert sum(1 for _ in b.messages()) == len(run.messages)
        assert any('u_3.db3 is in' in w and 'not listed in metadata.yaml' in w
                   for w in b.warnings)
    # metadata v3: paths prefixed with the folder name -- also after the folder is renamed
    bag = V.metadata_version(3, 'sqlite3')(run, tmp_path / 'old')
    assert 'old/old_0.db3' in (bag / 'metadata.yaml').read_text()
    renamed = bag.rename(tmp_path / 'renamed')
    for p in (tmp_path / 'renamed',):
        got, b = _log_times(p)
        assert len(got) == len(run.messages) and not b.warnings
    assert renamed.exists()


def test_empty_file_of_a_split_bag_is_skipped(tmp_path):
    run = _run(10.0)
    bag = V.split(3, metadata=False)(run, tmp_path / 'b')
    (bag / 'b_3.mcap').write_bytes(b'')
    got, b = _log_times(bag)
    assert len(got) == len(run.messages)
    assert any('b_3.mcap: empty storage file' in w for w in b.warnings)


def test_errors_carry_the_warnings_that_explain_them(tmp_path):
    run = _run(5.0)
    no_force = run.replace(m for m in run.messages if m.topic != '/drawbar_force')
    bag = V.split(2, metadata=False)(no_force, tmp_path / 'b')
    with R.open_bag(bag) as b:
        with pytest.raises(bagio.TopicMissing) as ei:
            require_all(b)
    assert any('metadata.yaml missing' in w for w in ei.value.warnings)
    with pytest.raises(bagio.TopicMissing) as ei:
        read_run(bag, progress=False)
    assert any('metadata.yaml missing' in w for w in ei.value.warnings)
    (bag / 'b_0.mcap').unlink()
    V.write_metadata(bag, [('b_0.mcap', no_force)], 'mcap')
    with pytest.raises(bagio.BagUnreadable) as ei:
        R.open_bag(bag).open()
    assert 'b_0.mcap' in str(ei.value) and 'b_1.mcap' in str(ei.value)   # what is there


def test_listed_zstd_with_its_uncompressed_file_is_read_once(tmp_path):
    run = _run(10.0)
    bag = V.file_compressed('mcap')(run, tmp_path / 'b')
    import zstandard
    with open(bag / 'b_0.mcap.zstd', 'rb') as fi, open(bag / 'b_0.mcap', 'wb') as fo:
        zstandard.ZstdDecompressor().copy_stream(fi, fo)      # `zstd -d` keeps both
    got, b = _log_times(bag)
    assert len(got) == len(run.messages) and b.compression == ''     # nothing to undo
    assert [f.name for f in b.files] == ['b_0.mcap']
    assert any('reading b_0.mcap, its uncompressed version' in w for w in b.warnings)


def test_unchunked_messages_out_of_order_are_read_in_file_order_and_said(tmp_path):
    run = V.jittered(_run(10.0))                  # stored in the order of the original times
    for summary in (True, False):
        f = V.write_mcap(run, tmp_path / f'u{summary}.mcap', chunking=False, summary=summary)
        got, b = _log_times(f)
        assert [t for t, _, _ in got] == [m.log_time_ns for m in run.messages]
        assert not b.truncated
        assert any('out of log-time order: read in file order' in w for w in b.warnings)


# ----------------------------------------------------------------------------- issue 23
# message_lists (what estimate / map read): the same messages as messages(), in the same
# order, with the same bookkeeping, on every kind of bag above.
def _state(bag):
    return (bag.messages_read, bag.bytes_read, bag.truncated, list(bag.warnings),
            bag.compression)


def _both(path, topics=None):
    """(messages(), its reader state) and (message_lists() flattened, its state), each on
    a freshly opened reader."""
    with R.open_bag(path) as bag:
        a = [(m.topic, m.log_time_ns, m.data) for m in bag.messages(topics)]
        sa = _state(bag)
    with R.open_bag(path) as bag:
        lists = list(bag.message_lists(topics))
        b = [x for tops, times, datas in lists for x in zip(tops, times, datas)]
        sb = _state(bag)
    return a, sa, b, sb, lists


def _damaged(run, p):
    f = V.write_mcap(run, p.with_suffix('.mcap'), chunk_size=16384)
    from mcap.reader import make_reader
    with open(f, 'rb') as fh:
        ci = make_reader(fh).get_summary().chunk_indexes
    data = bytearray(f.read_bytes())
    mid = ci[len(ci) // 2].chunk_start_offset + ci[len(ci) // 2].chunk_length // 2
    data[mid:mid + 64] = bytes(64)
    f.write_bytes(bytes(data))
    return f


def _cut(run, p):
    f = V.write_mcap(run, p.with_suffix('.mcap'), chunk_size=16384, summary=False)
    f.write_bytes(f.read_bytes()[:int(f.stat().st_size * 0.7)])
    return f


LIST_CASES = dict(ORDER_CASES, **{
    'mcap small chunks (in time order)': V.mcap_dir(chunk_size=8192),
    'mcap lz4, no summary': lambda run, p: V.write_mcap(run, p.with_suffix('.mcap'),
                                                         compression='lz4', summary=False),
    'unchunked': lambda run, p: V.write_mcap(run, p.with_suffix('.mcap'), chunking=False),
    'damaged chunk': _damaged,
    'cut, no summary': _cut,
    'message-compressed mcap': V.message_compressed('mcap'),
    'rosbags mcap': V.write_rosbags,
})


@pytest.mark.parametrize('case', list(LIST_CASES))
def test_message_lists_are_the_messages_in_their_order(tmp_path, case):
    run = _run(30.0)
    if 'jittered' in case:
        run = V.jittered(run)
    path = LIST_CASES[case](run, tmp_path / 'b')
    for topics in (None, ['/drawbar_force', '/wheel_speed']):
        a, sa, b, sb, lists = _both(path, topics)
        assert b == a and sb == sa
        assert len(a) > 1000 and all(len(t) == len(lt) == len(d) > 0 for t, lt, d in lists)


def test_message_lists_read_chunk_by_chunk_where_chunks_follow_in_time(tmp_path):
    """Small chunks in time order: one list per chunk (the straight read), the counts the
    metadata says."""
    run = _run(30.0)
    path = V.mcap_dir(chunk_size=8192)(run, tmp_path / 'b')
    from mcap.reader import make_reader
    f = next(path.glob('*.mcap'))
    with open(f, 'rb') as fh:
        ci = make_reader(fh).get_summary().chunk_indexes
    a, _, b, _, lists = _both(path)
    assert len(lists) == len(ci) > 10 and b == a


def test_message_lists_with_a_chunk_index_that_lies(tmp_path):
    """A chunk holding log times outside its index entry (an index that lies): from that
    chunk on the lists are the merge's, so the order is still messages()' order."""
    import dataclasses  # noqa: F401  (the refs are NamedTuples: _replace)
    run = _run(30.0)
    f = V.write_mcap(run, tmp_path / 'x.mcap', chunk_size=8192)
    with R.open_bag(f) as bag:
        want = [(m.topic, m.log_time_ns, m.data) for m in bag.messages()]
    for k in (0, 5, -1):
        with R.open_bag(f) as bag:
            sf = bag._storage_files[0]
            refs = sorted(sf.chunks, key=lambda c: c.offset)
            c = refs[k]
            lie = c._replace(end=c.start + (c.end - c.start) // 2)     # ends too early
            sf.chunks = [lie if x is c else x for x in sf.chunks]
            got = [x for t, lt, d in bag.message_lists() for x in zip(t, lt, d)]
            with R.open_bag(f) as ref:
                ref._storage_files[0].chunks = list(sf.chunks)
                want_lie = [(m.topic, m.log_time_ns, m.data) for m in ref.messages()]
        assert got == want_lie
        assert sorted(got) == sorted(want)
