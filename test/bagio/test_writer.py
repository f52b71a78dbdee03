"""tire_traction.bagio.writer: rosbag2/MCAP directories that survive kill -9 and I/O errors.

Disks that fail or stall are simulated through BagWriter's public ``opener`` (no attribute of
any library is touched): ``helpers.disk.Disk`` opens real files and makes their writes fail
(ENOSPC) or stall once told to."""
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import yaml

from helpers.disk import Disk
from tire_traction.bagio.writer import BagWriter, new_run_dir

pytest.importorskip('rclpy')
from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message

REPO = Path(__file__).resolve().parents[2]
WT = 'geometry_msgs/msg/WrenchStamped'


def _msg(i):
    m = WrenchStamped()
    m.header.stamp.sec = i
    m.wrench.force.x = float(i)
    return serialize_message(m)


def _meta(path):
    return yaml.safe_load((Path(path) / 'metadata.yaml').read_text())['rosbag2_bagfile_information']


@pytest.mark.parametrize('encoder', ['fast', 'mcap'])
def test_roundtrip_all_readers(tmp_path, encoder):
    msgs = [_msg(i) for i in range(1000)]   # (rclpy leaves CDR padding bytes uninitialised)
    with BagWriter(tmp_path, encoder=encoder) as w:
        ch = w.add_topic('/drawbar_force', WT)
        for i in range(1000):
            assert w.write(ch, msgs[i], 1_000 + i)
    assert w.error is None
    meta = _meta(w.path)
    assert meta['message_count'] == 1000 and meta['custom_data']['tire_traction.closed'] == 'true'
    assert meta['topics_with_message_count'][0]['topic_metadata']['type'] == WT
    from rosbags.highlevel import AnyReader
    with AnyReader([Path(w.path)]) as r:
        xs = [r.deserialize(raw, c.msgtype).wrench.force.x for c, t, raw in r.messages()]
    assert xs == [float(i) for i in range(1000)]
    from mcap_ros2.reader import read_ros2_messages
    assert sum(1 for _ in read_ros2_messages(w.mcap_path)) == 1000
    from mcap.reader import make_reader
    with open(w.mcap_path, 'rb') as f:
        r = make_reader(f)
        assert r.get_header().profile == 'ros2'
        s = r.get_summary()
        assert {x.encoding for x in s.schemas.values()} == {'ros2msg'}
        assert {c.message_encoding for c in s.channels.values()} == {'cdr'}
    from tire_traction.bagio.reader import BagReader
    with BagReader(w.path) as bag:
        data = [m.data for m in bag.messages()]
        assert not bag.warnings
    assert data == msgs


def test_encoder_is_a_constructor_argument_fast_by_default(tmp_path):
    """The file layer is chosen per writer (no class-level switch): 'fast' unless asked."""
    assert BagWriter(path=str(tmp_path / 'a')).encoder == 'fast'
    assert BagWriter(path=str(tmp_path / 'b'), encoder='mcap').encoder == 'mcap'
    assert not hasattr(BagWriter, 'default_encoder')
    with pytest.raises(ValueError, match="encoder 'other'"):
        BagWriter(path=str(tmp_path / 'c'), encoder='other')


def test_never_overwrites(tmp_path):
    paths = {new_run_dir(str(tmp_path)) for _ in range(3)}
    assert len(paths) == 3
    with BagWriter(path=str(tmp_path / 'x')) as w:
        assert w.ok
    with BagWriter(path=str(tmp_path / 'x')) as w2:
        assert not w2.ok and 'exist' in w2.error.lower()
    assert _meta(tmp_path / 'x')['custom_data']['tire_traction.closed'] == 'true'


def test_metadata_rewritten_while_open(tmp_path):
    t = [0.0]
    w = BagWriter(tmp_path, clock=lambda: t[0], flush_period_s=0.5, metadata_period_s=1.0)
    with w:
        ch = w.add_topic('/f', WT)
        for i in range(10):
            w.write(ch, _msg(i), i)
        t[0] = 1.5
        w.tick()
        meta = _meta(w.path)
        assert meta['message_count'] == 10
        assert meta['custom_data']['tire_traction.closed'] == 'false'
        assert not (Path(w.path) / 'metadata.yaml.tmp').exists()


def test_unwritable_dir_never_raises(tmp_path):
    f = tmp_path / 'file'
    f.write_text('x')
    errors = []
    with BagWriter(str(f / 'logs'), on_error=errors.append) as w:
        assert not w.ok and w.error and errors == [w.error]
        assert w.add_topic('/f', WT) == -1
        assert w.write(0, b'x', 1) is False


@pytest.mark.parametrize('encoder', ['fast', 'mcap'])
def test_disk_full_stops_logging(tmp_path, encoder):
    disk = Disk()
    errors = []
    with BagWriter(tmp_path, opener=disk, on_error=errors.append, encoder=encoder) as w:
        ch = w.add_topic('/f', WT)
        w.write(ch, _msg(0), 0)
        w.flush()
        assert w.ok
        disk.full = True
        w.write(ch, _msg(1), 1)
        w.flush()
        assert 'No space' in w.error and not w.ok and errors == [w.error]
        assert w.write(ch, _msg(2), 2) is False
    assert [m for p, m in disk.opened] == ['xb'] + ['w'] * (len(disk.opened) - 1)
    assert disk.opened[0][0] == w.mcap_path
    assert {os.path.basename(p) for p, _ in disk.opened[1:]} == {'metadata.yaml.tmp'}
    meta = _meta(w.path)
    assert 'No space' in meta['custom_data']['tire_traction.error']
    assert meta['message_count'] == 1          # what reached the disk before it filled


def test_disk_full_everywhere_keeps_the_last_metadata(tmp_path):
    """Every file fails (metadata.yaml too): nothing raises, on_error once, and the
    metadata.yaml last written (atomically) stays whole."""
    disk = Disk(only='')
    errors = []
    w = BagWriter(tmp_path, opener=disk, on_error=errors.append)
    with w:
        ch = w.add_topic('/f', WT)
        for i in range(5):
            w.write(ch, _msg(i), i)
        w.flush()
        disk.full = True
        w.write(ch, _msg(9), 9)
        w.flush()
        w.flush()
    assert errors == [w.error] and 'No space' in w.error
    meta = _meta(w.path)
    assert meta['message_count'] == 5 and meta['custom_data']['tire_traction.closed'] == 'false'


def _kill9_writer(tmp_path, flush_period_s, sleep_s, tick, run_s):
    """Run a BagWriter in a subprocess writing WrenchStamped i at stamp.sec = i, kill -9 it
    after ``run_s``; return (ids written >= 1 s before the kill, ids read back, reader)."""
    script = textwrap.dedent(f'''
        import sys, time
        sys.path.insert(0, {str(REPO)!r})
        from tire_traction.bagio.writer import BagWriter
        from geometry_msgs.msg import WrenchStamped
        from rclpy.serialization import serialize_message
        w = BagWriter({str(tmp_path)!r}, flush_period_s={flush_period_s})
        w.open()
        ch = w.add_topic('/f', 'geometry_msgs/msg/WrenchStamped')
        i = 0
        while True:
            m = WrenchStamped(); m.header.stamp.sec = i
            w.write(ch, serialize_message(m), time.time_ns())
            print(i, time.monotonic(), flush=True)
            i += 1
            time.sleep({sleep_s})
            if {tick}:
                w.tick()
    ''')
    p = subprocess.Popen([sys.executable, '-c', script], stdout=subprocess.PIPE, text=True)
    lines = []
    start = time.monotonic()
    try:
        while time.monotonic() - start < 15:
            lines.append(p.stdout.readline())
            if len(lines) > 2 and float(lines[-1].split()[1]) - float(lines[1].split()[1]) > run_s:
                break
        kill_t = float(lines[-1].split()[1])
        p.send_signal(signal.SIGKILL)
        p.wait(10)
    finally:
        if p.poll() is None:
            p.kill()
    written_before = [int(s.split()[0]) for s in lines if s and float(s.split()[1]) <= kill_t - 1.0]
    run = next(Path(tmp_path).iterdir())
    from tire_traction.bagio.reader import BagReader
    with BagReader(run) as bag:
        got = [deserialize_message(m.data, WrenchStamped).header.stamp.sec for m in bag.messages()]
        damaged = bag.truncated or bool(bag.warnings)
    return written_before, got, damaged


def test_kill9_keeps_all_but_the_last_flush_period(tmp_path):
    written_before, got, damaged = _kill9_writer(tmp_path, 0.2, 0.002, True, 1.5)
    assert damaged
    assert got[:len(written_before)] == written_before


def _read_all(path):
    from tire_traction.bagio.reader import BagReader
    with BagReader(path) as bag:
        return [(m.topic, m.data) for m in bag.messages()], bag


def test_threaded_close_drains_everything_counts_equal(tmp_path):
    msgs = [_msg(i) for i in range(3)]
    n = 60_000
    with BagWriter(tmp_path, chunk_size=32 * 1024) as w:
        chs = [w.add_topic(f'/t{k}', WT) for k in range(3)]
        for i in range(n):
            assert w.write(chs[i % 3], msgs[i % 3], 1_000 + i)
        assert w.message_count == n and w.dropped == 0
    assert w.error is None and w.pending == 0
    assert w.counts == {'/t0': n // 3, '/t1': n // 3, '/t2': n // 3}
    got, bag = _read_all(w.path)
    assert not bag.warnings and len(got) == n
    assert [d for _, d in got[:3]] == msgs
    meta = _meta(w.path)
    assert meta['message_count'] == n and meta['custom_data']['tire_traction.closed'] == 'true'
    assert {t['topic_metadata']['name']: t['message_count']
            for t in meta['topics_with_message_count']} == w.counts
    from mcap.reader import make_reader
    with open(w.mcap_path, 'rb') as f:
        s = make_reader(f).get_summary()
        assert s.statistics.message_count == n and len(s.chunk_indexes) > 3
        assert sum(s.statistics.channel_message_counts.values()) == n


def test_write_never_waits_for_io(tmp_path):
    """A stalled disk (every write to the file takes 0.3 s) does not slow write() down."""
    disk = Disk()
    w = BagWriter(tmp_path, flush_period_s=0.05, opener=disk)
    w.open()
    ch = w.add_topic('/f', WT)
    disk.stall_s = 0.3
    data = _msg(1)
    worst = 0.0
    t_end = time.monotonic() + 1.0
    i = 0
    while time.monotonic() < t_end:
        t0 = time.perf_counter()
        assert w.write(ch, data, i)
        worst = max(worst, time.perf_counter() - t0)
        i += 1
        time.sleep(0.0005)
    assert worst < 0.05, worst          # (a GIL switch, never the 0.3 s write)
    w.close()
    assert w.error is None
    assert len(_read_all(w.path)[0]) == i == w.message_count


def test_full_queue_waits_then_drops_and_counts(tmp_path):
    w = BagWriter(tmp_path, max_pending=100, full_wait_s=0.02)
    w.open()
    ch = w.add_topic('/f', WT)
    with w._lock:                       # the writer thread cannot drain meanwhile
        ok = [w.write(ch, _msg(i), i) for i in range(130)]
    assert ok.count(True) == 100 and w.dropped == 30 and w.message_count == 100
    assert w.ok                         # dropping is not an error: logging goes on
    assert w.write(ch, _msg(200), 200)
    w.close()
    assert len(_read_all(w.path)[0]) == 101 == _meta(w.path)['message_count']


def test_error_in_the_thread_stops_logging_and_reports(tmp_path):
    errors = []
    disk = Disk()
    w = BagWriter(tmp_path, flush_period_s=0.05, on_error=errors.append, opener=disk)
    w.open()
    ch = w.add_topic('/f', WT)
    disk.full = True
    assert w.write(ch, _msg(0), 0)
    end = time.monotonic() + 5
    while not errors and time.monotonic() < end:   # no flush(): the thread's own schedule
        time.sleep(0.01)
    assert errors and 'No space' in errors[0] and errors == [w.error] and not w.ok
    assert w.write(ch, _msg(1), 1) is False
    w.close()
    assert 'No space' in _meta(w.path)['custom_data']['tire_traction.error']


def test_metadata_template_equals_yaml(tmp_path):
    from rclpy.qos import QoSProfile
    from tire_traction.bagio import writer as W
    w = BagWriter(tmp_path, custom_data={'tire_traction.node': '/n 12'})
    w.open()
    for k in range(4):
        w.add_topic(f'/t{k}', WT, qos=QoSProfile(depth=10 + k))
    for start, counts in ((0, [0, 0, 0, 0]), (1_797_262_471_720_204_215, [1, 22, 333, 0]),
                          (5, [2**40, 7, 0, 9])):
        w._flushed_start, w._flushed_end = start, start + 12345
        w._flushed_total = sum(counts)
        for t, c in zip(w._topics.values(), counts):
            t.flushed_count = c
        text = w._metadata_text(closed=False)
        assert w._meta_tpl is not None and w._meta_tpl.pieces is not None
        assert text == W._yaml_dump({'rosbag2_bagfile_information': w._info(
            False, duration=12345, start=start, total=sum(counts), topic_counts=counts,
            file_start=start, file_duration=12345, file_total=sum(counts))})
    w.close()


def test_kill9_thread_alone_keeps_all_but_the_last_flush_period(tmp_path):
    """No tick() and no flush() from the producer: the writer thread's schedule alone keeps
    the log readable up to <= 1 s before a kill -9."""
    written_before, got, damaged = _kill9_writer(tmp_path, 0.5, 0.001, False, 2.2)
    assert damaged
    assert written_before and got[:len(written_before)] == written_before


def _wait(cond, timeout=10.0):
    end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > end:
            return False
        time.sleep(0.005)
    return True


def test_defaults_are_the_documented_ones_and_the_thread_keeps_them(tmp_path):
    """The defaults the docs state (module docstring, docs/node.md): flush every 0.5 s,
    metadata every 1 s, 1 M records / 256 MiB queued, 0.1 s wait for room, 256 KiB chunks,
    zstd, poll 10 ms.  And the writer thread's schedule with them, on a clock the test
    drives (nothing calls tick() or flush()): the chunk stays in memory until 0.5 s after the
    last flush, goes to the file at 0.5 s; metadata.yaml states the new count at 1 s, not at
    0.5 s.  A longer default period would lose more than the docs promise to kill -9."""
    t = [100.0]
    w = BagWriter(tmp_path, clock=lambda: t[0])
    assert (w.flush_period_s, w.metadata_period_s, w.full_wait_s) == (0.5, 1.0, 0.1)
    assert (w.max_pending, w.max_pending_bytes) == (1 << 20, 256 << 20)
    assert (w._chunk_size, w._compression, w._poll_s, w._fsync) == (256 * 1024, 'zstd',
                                                                      0.01, False)
    with w:
        ch = w.add_topic('/f', WT)
        size = os.path.getsize(w.mcap_path)
        w.write(ch, _msg(1), 1)
        assert _wait(lambda: w.pending == 0)               # drained into the chunk ...
        t[0] = 100.49
        time.sleep(0.1)                                    # ten polls: nothing may happen
        assert os.path.getsize(w.mcap_path) == size        # ... which is not flushed yet
        t[0] = 100.5
        assert _wait(lambda: os.path.getsize(w.mcap_path) > size)     # flushed at 0.5 s
        assert _meta(w.path)['message_count'] == 0         # metadata: not yet due
        t[0] = 100.99
        time.sleep(0.1)
        assert _meta(w.path)['message_count'] == 0
        t[0] = 101.0
        assert _wait(lambda: _meta(w.path)['message_count'] == 1)     # rewritten at 1 s


def test_byte_bound_is_on_what_is_queued_not_on_what_was_written(tmp_path):
    """max_pending_bytes bounds the bytes waiting for the thread: a writer drained between
    bursts accepts many times its byte bound in all (none dropped); a burst the thread cannot
    drain is cut at the bound (the records of ~len(msg) bytes that fit), the rest dropped."""
    m = _msg(1)
    w = BagWriter(tmp_path, max_pending_bytes=20 * len(m), full_wait_s=0.02)
    with w:
        ch = w.add_topic('/f', WT)
        for burst in range(10):
            assert all(w.write(ch, _msg(i), burst * 100 + i) for i in range(10))
            w.flush()                                   # drained: nothing is queued
        assert w.dropped == 0 and w.message_count == 100
        with w._lock:                                   # the thread cannot drain now
            ok = [w.write(ch, _msg(i), 10_000 + i) for i in range(40)]
        assert 15 <= ok.count(True) <= 20 and w.dropped == 40 - ok.count(True)
    assert len(_read_all(w.path)[0]) == 100 + ok.count(True)


def test_topics_alone_reach_the_file_at_the_first_flush(tmp_path):
    """A topic registered and nothing written yet: its schema and channel go to the file at
    the next flush (a log killed before the first message still names its topics); the poll
    is a quarter of a short flush period."""
    t = [0.0]
    w = BagWriter(tmp_path, clock=lambda: t[0], flush_period_s=0.02)
    assert w._poll_s == 0.005
    with w:
        size = os.path.getsize(w.mcap_path)
        w.add_topic('/f', WT)
        t[0] = 0.02
        assert _wait(lambda: os.path.getsize(w.mcap_path) > size)


def test_run_names_qos_entries_and_the_file_layer_by_hand(tmp_path):
    """new_run_dir: prefix_YYYYmmdd-HHMMSS, then _1, _2 for the same second (never reused);
    qos_profile_dicts: rosbag2's layout, a finite duration as sec / nsec and rclpy's
    'infinite' (2^63 - 1 ns) and 0 as rosbag2's infinite; encoder 'fast' is the struct
    layer (RecordWriter), 'mcap' the library's; pending counts what the thread has not
    taken, 0 once closed."""
    import datetime as dt

    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile
    from tire_traction.bagio.mcap_records import LibraryWriter, RecordWriter
    from tire_traction.bagio.writer import qos_profile_dicts
    when = dt.datetime(2026, 12, 18, 13, 4, 5)
    names = [Path(new_run_dir(str(tmp_path), 'run', when)).name for _ in range(3)]
    assert names == ['run_20261218-130405', 'run_20261218-130405_1', 'run_20261218-130405_2']
    q = QoSProfile(depth=7)
    q.deadline = Duration(seconds=3, nanoseconds=250)
    q.lifespan = Duration(nanoseconds=2 ** 63 - 1)
    (d,) = qos_profile_dicts(q)
    assert d['depth'] == 7 and d['deadline'] == {'sec': 3, 'nsec': 250}
    assert d['lifespan'] == {'sec': 2147483647, 'nsec': 4294967295}
    assert d['liveliness_lease_duration'] == {'sec': 2147483647, 'nsec': 4294967295}
    assert qos_profile_dicts(None) == []
    for enc, layer in (('fast', RecordWriter), ('mcap', LibraryWriter)):
        w = BagWriter(tmp_path / enc, encoder=enc)
        with w:
            assert type(w._writer) is layer
            ch = w.add_topic('/f', WT)
            with w._lock:                        # the thread cannot take them meanwhile
                for i in range(3):
                    w.write(ch, _msg(i), i)
                assert w.pending == 3
        assert w.pending == 0 and len(_read_all(w.path)[0]) == 3
