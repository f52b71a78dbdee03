"""bagio.reader on damaged MCAP files, through the public reader only (``BagReader``:
``messages()``, ``truncated``, ``warnings``): what is read is exactly the messages stored
before the damage (topic, log time and bytes, in storage order), never a count in a range,
and the damage is flagged.

Three kinds of damage, each with its own code path in a reader:

* an unchunked file cut mid-record (a crash-safe logger killed): no summary;
* a chunked file cut in the middle of a chunk, with several whole chunks before the cut
  (what test_reader's rosbags bag cannot give: rosbags writes one chunk): no summary;
* a closed file (summary and footer intact) with one chunk damaged in the middle: the
  summary says nothing is wrong, only reading finds the damage.
"""

import pytest

from tire_traction import bagio
from tire_traction.bagio import BagReader

from helpers.bags import JS, T0, TW, WR, make_msg, store

TOPICS = (('/wheel_speed', JS, 2.5), ('/ground_speed', TW, 1.8), ('/drawbar_force', WR, 3000.0))


def _write(path, n, chunked, chunk_size=4096, log_time=None):
    """An MCAP (ros2 profile) with n messages per topic, 10 ms apart, every log time distinct
    (or ``log_time(i, k)``); returns [(topic, type, log_time_ns, bytes)] in storage order."""
    from mcap.writer import CompressionType, Writer
    st = store()
    written = []
    with open(path, 'wb') as f:
        w = Writer(f, use_chunking=chunked, chunk_size=chunk_size,
                   compression=CompressionType.ZSTD if chunked else CompressionType.NONE)
        w.start(profile='ros2', library='test_damage')
        ids = {}
        for topic, ty, _ in TOPICS:
            sid = w.register_schema(ty, 'ros2msg', st.generate_msgdef(ty, ros_version=2)[0]
                                    .encode())
            ids[topic] = w.register_channel(topic, 'cdr', sid)
        for i in range(n):
            for k, (topic, ty, val) in enumerate(TOPICS):
                t = T0 + i * 10_000_000 + k * 1000
                lt = t if log_time is None else log_time(i, k)
                data = bytes(st.serialize_cdr(make_msg(st, ty, t, val + i), ty))
                w.add_message(ids[topic], lt, data, lt)
                written.append((topic, ty, lt, data))
        w.finish()
    return written


def _read(path):
    with BagReader(path) as bag:
        got = [(m.topic, m.msgtype, m.log_time_ns, m.data) for m in bag.messages()]
        return got, bag


def _chunks(path):
    """(start offset, end offset, last log time) of every chunk, in file order."""
    from mcap.reader import make_reader
    with open(path, 'rb') as f:
        s = make_reader(f).get_summary()
    return sorted((c.chunk_start_offset, c.chunk_start_offset + c.chunk_length,
                   c.message_end_time) for c in s.chunk_indexes)


@pytest.mark.parametrize('chunked', [False, True])
def test_intact_file_is_not_flagged(tmp_path, chunked):
    f = tmp_path / 'ok.mcap'
    written = _write(f, 300, chunked)
    got, bag = _read(f)
    assert got == written
    assert not bag.truncated and not bag.warnings
    if chunked:
        assert len(_chunks(f)) >= 5                     # the fixture really has many chunks


def test_cut_unchunked_file_reads_exactly_the_records_before_the_cut(tmp_path):
    full = tmp_path / 'full.mcap'
    written = _write(full, 400, chunked=False)
    data = full.read_bytes()
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[: int(len(data) * 0.6) + 7])   # mid-record, no summary, no footer
    got, bag = _read(cut)
    assert bag.truncated
    assert 0 < len(got) < len(written)
    assert got == written[:len(got)]                    # an exact prefix, content included
    # and nothing readable was lost: the next message's record does not fit before the cut
    assert len(got) >= 0.59 * len(written) - 1
    w = ' '.join(bag.warnings)
    assert 'truncated' in w and f'read {len(got)} messages' in w


def test_cut_chunked_file_reads_every_whole_chunk_before_the_cut(tmp_path):
    full = tmp_path / 'full.mcap'
    written = _write(full, 600, chunked=True)
    chunks = _chunks(full)
    assert len(chunks) >= 8
    data = full.read_bytes()
    # cut in the middle of the 5th chunk: the first four are whole
    start, end, _ = chunks[4]
    d = tmp_path / 'run'
    d.mkdir()
    (d / 'run_0.mcap').write_bytes(data[: (start + end) // 2])
    got, bag = _read(d)                                  # a directory without metadata.yaml
    last = chunks[3][2]
    expected = [m for m in written if m[2] <= last]
    assert 0 < len(expected) < len(written)
    assert got == expected
    assert bag.truncated
    assert any('truncated' in w for w in bag.warnings)
    assert any(f'read {len(got)} messages' in w for w in bag.warnings)


def test_damaged_chunk_in_a_closed_file_is_flagged_truncated(tmp_path):
    """The summary and footer are intact (the topic list and counts look healthy); bytes in
    the middle of the 4th chunk are garbage (its CRC fails).  Its messages cannot be read;
    the bag is flagged and the warning says so; every other chunk is read, exactly (the
    reader's rule: "that chunk is skipped, the rest read")."""
    f = tmp_path / 'damaged.mcap'
    written = _write(f, 600, chunked=True)
    chunks = _chunks(f)
    data = bytearray(f.read_bytes())
    start, end, _ = chunks[3]
    mid = (start + end) // 2
    data[mid:mid + 16] = b'\xff' * 16
    f.write_bytes(bytes(data))
    got, bag = _read(f)
    before = [m for m in written if m[2] <= chunks[2][2]]
    after = [m for m in written if m[2] > chunks[3][2]]
    assert before and after
    assert got == before + after
    assert bag.truncated
    w = ' '.join(bag.warnings)
    assert 'damaged' in w


def test_nothing_readable_is_a_clear_error(tmp_path):
    f = tmp_path / 'one_chunk.mcap'
    _write(f, 300, chunked=True, chunk_size=1 << 24)    # one chunk, like rosbags writes
    (start, end, _), = _chunks(f)
    data = f.read_bytes()
    f.write_bytes(data[: (start + end) // 2])           # cut inside the only chunk
    with pytest.raises(bagio.BagUnreadable, match='nothing readable'):
        with BagReader(f) as bag:
            list(bag.messages())


def test_damaged_chunk_in_a_cut_file_is_skipped_or_ends_the_read(tmp_path):
    """No summary (cut in the 7th chunk) and the 3rd chunk damaged: found by the pass over
    the file, not by the summary.  The damaged chunk is skipped, every whole chunk before
    the cut is read, exactly; the bag is flagged."""
    full = tmp_path / 'full.mcap'
    written = _write(full, 600, chunked=True)
    chunks = _chunks(full)
    data = bytearray(full.read_bytes())
    start, end, _ = chunks[2]
    data[(start + end) // 2:(start + end) // 2 + 16] = b'\xff' * 16
    cut_at = (chunks[6][0] + chunks[6][1]) // 2
    f = tmp_path / 'cut_damaged.mcap'
    f.write_bytes(bytes(data[:cut_at]))
    got, bag = _read(f)
    before = [m for m in written if m[2] <= chunks[1][2]]
    between = [m for m in written if chunks[2][2] < m[2] <= chunks[5][2]]
    assert before and between
    assert got == before + between
    assert bag.truncated and any('damaged' in w for w in bag.warnings)


def test_metadata_counts_checked_after_reading(tmp_path):
    """A healthy bag whose metadata.yaml lies about one topic's count: after reading, the
    warning says how many were read; reading only another topic says nothing of it."""
    import yaml
    d = tmp_path / 'bag'
    d.mkdir()
    written = _write(d / 'bag_0.mcap', 50, chunked=True)
    counts = {t: sum(1 for m in written if m[0] == t) for t, _, _ in TOPICS}
    meta = {'rosbag2_bagfile_information': {
        'version': 9, 'storage_identifier': 'mcap', 'relative_file_paths': ['bag_0.mcap'],
        'message_count': len(written) + 7, 'compression_mode': '', 'compression_format': '',
        'topics_with_message_count': [
            {'topic_metadata': {'name': t, 'type': ty, 'serialization_format': 'cdr',
                                'offered_qos_profiles': ''},
             'message_count': counts[t] + (7 if t == '/drawbar_force' else 0)}
            for t, ty, _ in TOPICS] + [
            {'topic_metadata': {'name': '/extra', 'type': TW, 'serialization_format': 'cdr',
                                'offered_qos_profiles': ''}, 'message_count': 5}]}}
    (d / 'metadata.yaml').write_text(yaml.safe_dump(meta))
    with BagReader(d) as bag:
        got = [m.topic for m in bag.messages()]
        assert len(got) == len(written) and not bag.truncated
        after_all = [w for w in bag.warnings if 'were read' in w]
    assert after_all == [f'metadata.yaml says {counts["/drawbar_force"] + 7} messages on '
                         f'/drawbar_force, {counts["/drawbar_force"]} were read',
                         'metadata.yaml says 5 messages on /extra, 0 were read']
    with BagReader(d) as bag:                   # only what was asked for is checked
        assert len(list(bag.messages(['/wheel_speed']))) == counts['/wheel_speed']
        assert not [w for w in bag.warnings if 'were read' in w]
    with BagReader(d) as bag:
        assert len(list(bag.messages(['/drawbar_force']))) == counts['/drawbar_force']
        assert [w for w in bag.warnings if 'were read' in w] == after_all[:1]


def test_loose_messages_out_of_log_time_order_are_counted(tmp_path):
    """Unchunked (crash-safe) file whose log times go back three times: all read, in file
    order, with a warning giving the count."""
    back = {(10, 0), (20, 1), (30, 2)}

    def lt(i, k):
        t = T0 + i * 10_000_000 + k * 1000
        return t - 50_000_000 if (i, k) in back else t
    f = tmp_path / 'loose.mcap'
    written = _write(f, 40, chunked=False, log_time=lt)
    got, bag = _read(f)
    assert got == written
    assert any('3 message(s) outside chunks stored out of' in w for w in bag.warnings), \
        bag.warnings
