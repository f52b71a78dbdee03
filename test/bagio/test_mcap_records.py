"""Contract tests of tire_traction.bagio.mcap_records against the pinned mcap (requirements.txt:
mcap==1.6.0) and rosbags: our Message / MessageIndex bytes are mcap's, and every reader reads
our files back message for message, whole or cut at any flush."""
import io
import os
import shutil
import zlib
from importlib import metadata
from pathlib import Path

import pytest
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader, make_reader
from mcap.records import Chunk, DataEnd, Footer, Message, MessageIndex, SummaryOffset
from mcap.stream_reader import StreamReader

from tire_traction.bagio.mcap_records import (LibraryWriter, RecordWriter, message_index_record,
                                              message_record, record_bytes)

WT = 'geometry_msgs/msg/WrenchStamped'
JS = 'sensor_msgs/msg/JointState'


def test_pinned_versions():
    """The versions these contracts were written against (a new one: re-run them, re-pin)."""
    assert metadata.version('mcap') == '1.6.0'


@pytest.mark.parametrize('channel, log_time, publish_time, data', [
    (1, 0, 0, b''),
    (3, 1_700_000_000_123_456_789, 1_700_000_000_000_000_001, b'\x00\x01\x00\x00abc'),
    (65535, 2**64 - 1, 2**63, bytes(range(256)) * 40),
])
def test_message_record_is_mcaps(channel, log_time, publish_time, data):
    assert message_record(channel, log_time, data, publish_time) == record_bytes(Message(
        channel_id=channel, log_time=log_time, data=data, publish_time=publish_time, sequence=0))


@pytest.mark.parametrize('records', [[], [(5, 0)], [(2**64 - 1, 2**40), (1, 2), (7, 31)]])
def test_message_index_record_is_mcaps(records):
    flat = [x for pair in records for x in pair]
    assert message_index_record(9, flat) == record_bytes(MessageIndex(channel_id=9,
                                                                      records=records))


# ------------------------------------------------------------------ files written by us
def _messages(n, n_channels=3):
    """(channel, data, log_time, publish_time): sizes vary, log times not in order."""
    out = []
    for i in range(n):
        ch = 1 + i % n_channels
        lt = 1_000_000_000 + i * 1000 + (5000 if i % 7 == 3 else 0)   # some out of order
        out.append((ch, bytes([i % 251]) * (i % 97) + i.to_bytes(4, 'little'), lt, lt + 17))
    return out


def _flat(msgs):
    return [x for m in msgs for x in m]


def _write(f, msgs, *, layer=RecordWriter, batches=1, flush_each=False, **kw):
    """Write msgs with ``layer`` to the stream f in ``batches``; return the stream position
    after each flush (flush_each) and the layer."""
    w = layer(f, **kw)
    w.start(profile='ros2', library='test')
    sids = [w.register_schema(name=WT, encoding='ros2msg', data=b'float64 x'),
            w.register_schema(name=JS, encoding='ros2msg', data=b'float64[] velocity')]
    for k in range(3):
        assert w.register_channel(topic=f'/t{k}', message_encoding='cdr', schema_id=sids[k % 2],
                                  metadata={'offered_qos_profiles': f'q{k}'}) == k + 1
    cuts = []
    step = max(1, -(-len(msgs) // batches))
    for a in range(0, len(msgs), step):
        w.add_messages(_flat(msgs[a:a + step]))
        if flush_each:
            w.flush()
            cuts.append(f.tell())
            if hasattr(f, 'fileno'):     # flushed: the bytes are with the OS, not in a buffer
                assert os.fstat(f.fileno()).st_size == f.tell() == getattr(w, 'position', f.tell())
    return w, cuts


def _as_tuples(it):
    return [(c.id, m.data, m.log_time, m.publish_time) for _s, c, m in it]


@pytest.mark.parametrize('compression', ['zstd', 'lz4', 'none'])
def test_file_reads_back_with_mcaps_readers(tmp_path, compression):
    msgs = _messages(5000)
    p = tmp_path / 'x.mcap'
    with open(p, 'wb') as f:
        w, _ = _write(f, msgs, batches=7, compression=compression, chunk_size=16 * 1024)
        w.finish()
        assert f.tell() == w.position
    by_time = sorted(msgs, key=lambda m: m[2])
    with open(p, 'rb') as f:
        r = make_reader(f)
        h = r.get_header()
        assert (h.profile, h.library) == ('ros2', 'test')
        s = r.get_summary()
        assert [(x.id, x.name, x.encoding, x.data) for x in s.schemas.values()] == [
            (1, WT, 'ros2msg', b'float64 x'), (2, JS, 'ros2msg', b'float64[] velocity')]
        assert [(c.id, c.topic, c.schema_id, c.message_encoding, c.metadata)
                for c in s.channels.values()] == [
            (k + 1, f'/t{k}', 1 + k % 2, 'cdr', {'offered_qos_profiles': f'q{k}'})
            for k in range(3)]
        st = s.statistics
        assert (st.message_count, st.schema_count, st.channel_count, st.chunk_count) == (
            5000, 2, 3, len(s.chunk_indexes))
        assert st.channel_message_counts == {1: 1667, 2: 1667, 3: 1666}
        assert (st.message_start_time, st.message_end_time) == (by_time[0][2], by_time[-1][2])
        assert len(s.chunk_indexes) > 5
        assert all(ci.compression == ('' if compression == 'none' else compression)
                   for ci in s.chunk_indexes)
        got = _as_tuples(r.iter_messages(log_time_order=True))
        assert sorted(got, key=lambda m: (m[2], msgs.index(m))) == got   # in log-time order
        assert sorted(got) == sorted(msgs)
        assert _as_tuples(r.iter_messages(log_time_order=False)) == msgs
    with open(p, 'rb') as f:
        assert _as_tuples(NonSeekingReader(f).iter_messages(log_time_order=False)) == msgs
    with open(p, 'rb') as f:
        recs = list(StreamReader(f, validate_crcs=True).records)
    assert [(m.channel_id, m.data, m.log_time, m.publish_time)
            for m in recs if isinstance(m, Message)] == msgs
    data_end = [r for r in recs if isinstance(r, DataEnd)]
    assert len(data_end) == 1 and data_end[0].data_section_crc != 0   # (so it was checked)


def test_chunks_and_indexes_are_mcaps_bytes(tmp_path):
    """A chunk's uncompressed records are mcap's Message records; after each chunk, its
    MessageIndex records (mcap's bytes, at the offsets its ChunkIndex states)."""
    msgs = _messages(900)
    p = tmp_path / 'x.mcap'
    with open(p, 'wb') as f:
        w, _ = _write(f, msgs, batches=30, compression='none', chunk_size=8 * 1024)
        w.finish()
    raw = p.read_bytes()
    with open(p, 'rb') as f:
        chunks = [r for r in StreamReader(f, emit_chunks=True).records if isinstance(r, Chunk)]
    with open(p, 'rb') as f:
        cis = make_reader(f).get_summary().chunk_indexes
    assert len(chunks) == len(cis) > 3
    i = 0
    for chunk, ci in zip(chunks, cis):
        expect, index, off = [], {}, 0
        while off < len(chunk.data):
            ch, data, lt, pt = msgs[i]
            b = record_bytes(Message(channel_id=ch, log_time=lt, data=data, publish_time=pt,
                                     sequence=0))
            index.setdefault(ch, []).append((lt, off))
            expect.append(b)
            off += len(b)
            i += 1
        assert chunk.data == b''.join(expect)
        assert chunk.uncompressed_crc == zlib.crc32(chunk.data)
        assert (chunk.message_start_time, chunk.message_end_time) == (
            min(t for r in index.values() for t, _ in r), max(t for r in index.values()
                                                               for t, _ in r))
        assert set(ci.message_index_offsets) == set(index)
        for ch, records in index.items():
            b = record_bytes(MessageIndex(channel_id=ch, records=records))
            at = ci.message_index_offsets[ch]
            assert raw[at:at + len(b)] == b
        assert ci.message_index_length == sum(
            len(record_bytes(MessageIndex(channel_id=ch, records=r))) for ch, r in index.items())
        assert raw[ci.chunk_start_offset] == 0x06 and ci.chunk_length == 9 + int.from_bytes(
            raw[ci.chunk_start_offset + 1:ci.chunk_start_offset + 9], 'little')
    assert i == len(msgs)


def test_summary_crc_and_footer(tmp_path):
    p = tmp_path / 'x.mcap'
    with open(p, 'wb') as f:
        w, _ = _write(f, _messages(100))
        w.finish()
    raw = p.read_bytes()
    assert raw.startswith(b'\x89MCAP0\r\n') and raw.endswith(b'\x89MCAP0\r\n')
    footer = raw[-8 - 29:-8]
    assert footer[0] == 0x02
    summary_start = int.from_bytes(footer[9:17], 'little')
    summary_offset_start = int.from_bytes(footer[17:25], 'little')
    crc = int.from_bytes(footer[25:29], 'little')
    assert summary_start < summary_offset_start < len(raw) - 8 - 29
    # the spec: CRC of the summary section and the footer up to its summary_crc field
    assert crc == zlib.crc32(raw[summary_start:-8 - 4])
    assert record_bytes(Footer(summary_start=summary_start,
                               summary_offset_start=summary_offset_start,
                               summary_crc=crc)) == footer
    # the summary offsets: one per group, each pointing at records of its opcode
    recs = list(StreamReader(io.BytesIO(raw[summary_offset_start:]), skip_magic=True).records)
    offsets = [r for r in recs if isinstance(r, SummaryOffset)]
    assert [o.group_opcode for o in offsets] == [0x03, 0x04, 0x0B, 0x08]
    assert offsets[0].group_start == summary_start
    for a, b in zip(offsets, offsets[1:] + [None]):
        end = b.group_start if b else summary_offset_start
        assert a.group_start + a.group_length == end and raw[a.group_start] == a.group_opcode


def test_empty_file(tmp_path):
    p = tmp_path / 'x.mcap'
    with open(p, 'wb') as f:
        w, _ = _write(f, [])
        w.flush()
        w.finish()
    with open(p, 'rb') as f:
        r = make_reader(f)
        s = r.get_summary()
        assert s.statistics.message_count == 0 and not s.chunk_indexes and len(s.channels) == 3
        assert list(r.iter_messages()) == []
    with open(p, 'rb') as f:
        assert list(StreamReader(f, validate_crcs=True).records)


@pytest.mark.parametrize('layer', [RecordWriter, LibraryWriter])
def test_cut_at_any_flush_reads_back_up_to_that_flush(tmp_path, layer):
    """What kill -9 leaves: the file up to the last flush (no summary, no footer)."""
    msgs = _messages(1200)
    p = tmp_path / 'x.mcap'
    with open(p, 'wb') as f:
        w, cuts = _write(f, msgs, layer=layer, batches=6, flush_each=True, chunk_size=4096)
        w.finish()
    raw = p.read_bytes()
    assert len(cuts) == 6
    for k, cut in enumerate(cuts):
        upto = msgs[:200 * (k + 1)]
        bio = io.BytesIO(raw[:cut])
        got = []
        with pytest.raises(EndOfFile):     # at a record boundary: nothing half-written
            for rec in StreamReader(bio, validate_crcs=True).records:
                if isinstance(rec, Message):
                    got.append((rec.channel_id, rec.data, rec.log_time, rec.publish_time))
        assert got == upto and bio.tell() == cut
        got = []
        with pytest.raises(EndOfFile):
            for _s, c, m in NonSeekingReader(io.BytesIO(raw[:cut])).iter_messages(
                    log_time_order=False):
                got.append((c.id, m.data, m.log_time, m.publish_time))
        assert got == upto


def test_library_writer_statistics_equal_ours(tmp_path):
    """LibraryWriter (mcap's Writer, public API) counts what RecordWriter counts, and its file
    reads back the same."""
    msgs = _messages(3000)
    out = {}
    for layer in (RecordWriter, LibraryWriter):
        p = tmp_path / f'{layer.__name__}.mcap'
        with open(p, 'wb') as f:
            w, _ = _write(f, msgs, layer=layer, batches=4, flush_each=True)
            stats = (w.message_count, dict(w.channel_message_counts), w.message_start_time,
                     w.message_end_time)
            w.finish()
        with open(p, 'rb') as f:
            r = make_reader(f)
            st = r.get_summary().statistics
            assert stats == (st.message_count, st.channel_message_counts,
                             st.message_start_time, st.message_end_time)
            out[layer] = (stats, _as_tuples(r.iter_messages(log_time_order=False)))
    assert out[RecordWriter] == out[LibraryWriter]
    assert out[RecordWriter][1] == msgs


# ------------------------------------------------------------------ the rosbag2 directory
@pytest.mark.parametrize('encoder', ['fast', 'mcap'])
def test_bagwriter_directory_reads_with_rosbags(tmp_path, encoder):
    """rosbags' Reader (metadata.yaml + the .mcap, summary and message indexes): every message,
    its topic, type, log time and bytes; the counts of metadata.yaml."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    from tire_traction.bagio.writer import BagWriter
    store = get_typestore(Stores.ROS2_JAZZY)
    W = store.types[WT]
    V3 = store.types['geometry_msgs/msg/Vector3']
    H = store.types['std_msgs/msg/Header']
    T = store.types['builtin_interfaces/msg/Time']

    def wrench(i):
        return bytes(store.serialize_cdr(W(header=H(stamp=T(sec=i, nanosec=0), frame_id='f'),
                                           wrench=store.types['geometry_msgs/msg/Wrench'](
                                               force=V3(x=float(i), y=0.0, z=0.0),
                                               torque=V3(x=0.0, y=0.0, z=0.0))), WT))
    written = []
    with BagWriter(path=str(tmp_path / 'bag'), chunk_size=8 * 1024, encoder=encoder) as w:
        chs = [w.add_topic('/a', WT), w.add_topic('/b', WT)]
        for i in range(3000):
            ch = chs[i % 2]
            data = wrench(i)
            t = 1_000 + i * 10 + (25 if i % 5 == 0 else 0)
            assert w.write(ch, data, t)
            written.append(('/a' if i % 2 == 0 else '/b', t, data))
            if i % 700 == 0:
                w.flush()
    assert w.error is None
    with Reader(tmp_path / 'bag') as r:
        assert r.message_count == 3000
        assert {c.topic: (c.msgtype, c.msgcount) for c in r.connections} == {
            '/a': (WT, 1500), '/b': (WT, 1500)}
        got = [(c.topic, t, bytes(raw)) for c, t, raw in r.messages()]
        xs = [store.deserialize_cdr(raw, WT).wrench.force.x for _c, _t, raw in got]
    assert sorted(got) == sorted(written)
    assert [t for _, t, _ in got] == sorted(t for _, t, _ in written)
    assert sorted(xs) == [float(i) for i in range(3000)]
    # which file layer wrote it: ours sets the data-section CRC, mcap's Writer leaves it 0
    with open(w.mcap_path, 'rb') as f:
        crc = [r.data_section_crc for r in StreamReader(f).records if isinstance(r, DataEnd)]
    assert (crc[0] != 0) == (encoder == 'fast')


def test_copy_of_open_log_reads_back_flushed(tmp_path):
    """A copy of a live log taken right after flush() (what a crash leaves) holds everything
    written before that flush, for the reader the project uses (mcap's NonSeekingReader)."""
    from tire_traction.bagio.writer import BagWriter
    w = BagWriter(path=str(tmp_path / 'bag'))
    w.open()
    ch = w.add_topic('/a', WT)
    for i in range(50):
        w.write(ch, b'\x00\x01\x00\x00' + bytes([i]) * 8, 10 + i)
    w.flush()
    shutil.copy(w.mcap_path, tmp_path / 'cut.mcap')
    w.write(ch, b'late', 99)
    w.close()
    with open(tmp_path / 'cut.mcap', 'rb') as f:
        got = []
        with pytest.raises(EndOfFile):
            for _s, _c, m in NonSeekingReader(f).iter_messages(log_time_order=False):
                got.append(m.log_time)
    assert got == list(range(10, 60))
    assert Path(w.mcap_path).stat().st_size > (tmp_path / 'cut.mcap').stat().st_size


# ------------------------------------------------------------------ chunk_messages (reading)
def _chunk(records: bytes, compression: str = 'zstd', crc: bool = True) -> Chunk:
    """A Chunk record holding ``records`` (uncompressed), compressed with mcap's libraries."""
    import lz4.frame
    import zstandard
    data = {'zstd': lambda b: zstandard.ZstdCompressor().compress(b),
            'lz4': lz4.frame.compress, '': lambda b: b}[compression](records)
    return Chunk(compression=compression, data=data, message_start_time=0,
                 message_end_time=0, uncompressed_crc=zlib.crc32(records) if crc else 0,
                 uncompressed_size=len(records))


def _mcaps_messages(chunk, wanted=None):
    """What mcap's breakup_chunk gives, as chunk_messages' three lists."""
    from mcap.stream_reader import breakup_chunk
    ms = [r for r in breakup_chunk(chunk, validate_crc=True)
          if type(r) is Message and (wanted is None or r.channel_id in wanted)]
    return [m.channel_id for m in ms], [m.log_time for m in ms], [m.data for m in ms]


def _definitions() -> bytes:
    from mcap.records import Channel, Schema
    return (record_bytes(Schema(id=1, name=JS, encoding='ros2msg', data=b'float64 x')) +
            record_bytes(Channel(id=2, topic='/wheel_speed', message_encoding='cdr',
                                 schema_id=1, metadata={'a': 'b'})))


@pytest.mark.parametrize('compression', ['zstd', 'lz4', ''])
@pytest.mark.parametrize('wanted', [None, {1, 3}, {2}, set()])
def test_chunk_messages_gives_what_breakup_chunk_gives(compression, wanted):
    """Message records of every size (empty data too) on three channels, log times out of
    order, schemas and channels among them (as rosbags writes its first chunk): the split
    equals mcap's breakup_chunk, field for field and in file order."""
    from tire_traction.bagio.mcap_records import chunk_messages
    msgs = _messages(500)
    recs = [message_record(ch, lt, data, pt, sequence=i)
            for i, (ch, data, lt, pt) in enumerate(msgs)]
    recs = _definitions() + b''.join(recs[:100]) + _definitions() + b''.join(recs[100:])
    chunk = _chunk(recs, compression)
    got = chunk_messages(chunk, wanted)
    assert got is not None
    assert got == _mcaps_messages(chunk, wanted)
    if wanted is None:
        assert len(got[0]) == 500 and got[2][0] == msgs[0][1]


def test_chunk_messages_of_an_empty_chunk():
    from tire_traction.bagio.mcap_records import chunk_messages
    assert chunk_messages(_chunk(b'')) == ([], [], [])


@pytest.mark.parametrize('tail, why', [
    (record_bytes(DataEnd(data_section_crc=7)), 'a record type a chunk does not hold'),
    (message_record(1, 5, b'abcdef', 5)[:-3], 'a Message cut by the end of the chunk'),
    (b'\x05\x03', 'a record header cut by the end'),
    (b'\x05' + (5).to_bytes(8, 'little') + b'\x01\x00\x00\x00\x00' +
     message_record(1, 5, b'abcdef' * 9, 5), 'a Message shorter than its fixed fields'),
    (b'\x04' + (40).to_bytes(8, 'little') + bytes(40) + message_record(1, 5, b'abc', 5),
     'a Channel whose fields do not fill its length'),
])
def test_chunk_messages_leaves_irregular_chunks_to_breakup_chunk(tail, why):
    """None (the reader then takes breakup_chunk's word for the chunk) for anything but a
    plain run of well-formed records."""
    from tire_traction.bagio.mcap_records import chunk_messages
    recs = b''.join(message_record(ch, lt, data, pt) for ch, data, lt, pt in _messages(20))
    assert chunk_messages(_chunk(recs + tail, crc=False)) is None, why


def test_chunk_messages_raises_as_mcap_for_a_damaged_chunk():
    """A CRC that does not match and data that does not decompress raise what
    breakup_chunk raises (the reader skips the chunk and says so)."""
    from mcap.stream_reader import CRCValidationError, breakup_chunk

    from tire_traction.bagio.mcap_records import chunk_messages
    recs = b''.join(message_record(ch, lt, data, pt) for ch, data, lt, pt in _messages(50))
    bad_crc = _chunk(recs)
    bad_crc.uncompressed_crc ^= 1
    cut = _chunk(recs)
    cut.data = cut.data[:len(cut.data) // 2]
    for chunk in (bad_crc, cut):
        with pytest.raises(Exception) as theirs:
            breakup_chunk(chunk, validate_crc=True)
        with pytest.raises(type(theirs.value)):
            chunk_messages(chunk)
    with pytest.raises(CRCValidationError):
        chunk_messages(bad_crc)
