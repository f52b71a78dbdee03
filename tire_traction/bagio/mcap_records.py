"""The MCAP file layer of the logger (:class:`~tire_traction.bagio.writer.BagWriter`): a chunked
MCAP writer whose per-message work is batched ``struct`` packing, everything else mcap's
public record classes.

Why not ``mcap.writer.Writer``: its ``add_message`` costs ~3 us of the writer thread's CPU per
message (a ``Message`` dataclass, six ``BytesIO`` writes and a seek in a ``RecordBuilder``, a
tuple in a ``MessageIndex``), and the writer thread holds the GIL the node needs (bench
``logger_rate`` measures both; bench/README.md "Where the time goes").  Here, per message:

* the Message record (opcode, length, channel, sequence 0, log time, publish time) is one
  precompiled :data:`MESSAGE_HEADER` ``struct.pack`` followed by the CDR bytes;
* its MessageIndex entry is two integers appended to a list, packed per chunk and channel
  with one ``struct`` + ``array`` (:func:`message_index_record`).

Both are byte-for-byte what ``mcap.records.Message(...).write(RecordBuilder())`` and
``mcap.records.MessageIndex(...)`` write: ``test/bagio/test_mcap_records.py`` checks it against
the pinned mcap version, and checks that mcap's readers (``make_reader``, ``NonSeekingReader``,
``StreamReader(validate_crcs=True)``) and rosbags' ``Reader`` read the files back.  Everything
that is not per message (Header, Schema, Channel, Chunk, ChunkIndex, DataEnd, Statistics,
SummaryOffset, Footer) is written by the public ``mcap.records`` classes into
``mcap.data_stream.RecordBuilder``; compression is ``zstandard`` / ``lz4.frame`` called
directly, CRCs ``zlib.crc32``.  No private attribute of any library is touched.

File layout: magic, Header, then in the data section Schema and Channel records (outside chunks,
written when registered, so a file cut at any flush has every channel before its messages),
Chunks each followed by their MessageIndex records; :meth:`RecordWriter.finish` adds DataEnd
(with the data-section CRC), the summary (schemas, channels, statistics, chunk indexes), the
summary offsets, the Footer (with the summary CRC) and the closing magic.

:class:`LibraryWriter` has the same interface on ``mcap.writer.Writer``'s public API
(``add_message``, ``flush``, ``finish``): the measured alternative (``BagWriter(encoder='mcap')``).

Not thread-safe: one thread writes (the BagWriter's writer thread, under its lock).

Reading: :func:`chunk_messages` splits a chunk's records (what the reader,
:mod:`tire_traction.bagio.reader`, does for every chunk it reads) with one precompiled
``struct`` per record instead of mcap's ``breakup_chunk`` (a ``ReadDataStream``, a
``Message`` dataclass and five reads per message); decompression and CRC check are mcap's own
(``get_chunk_data_stream``), and any chunk that is not a plain run of well-formed Message
records is left to ``breakup_chunk``, so what is read, and every error, stays mcap's.
"""

from __future__ import annotations

import collections
import struct
import sys
import zlib
from array import array
from typing import IO, Dict, List, Optional

from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, McapRecord, Schema,
                          Statistics, SummaryOffset)

__all__ = ['MAGIC', 'MESSAGE_HEADER', 'MESSAGE_INDEX_HEADER', 'COMPRESSIONS', 'message_record',
           'message_index_record', 'record_bytes', 'RecordWriter', 'LibraryWriter',
           'chunk_messages']

MAGIC = b'\x89MCAP0\r\n'
#: Message record up to its data: opcode, record length, channel id, sequence, log time,
#: publish time
MESSAGE_HEADER = struct.Struct('<BQHIQQ')
#: MessageIndex record up to its entries: opcode, record length, channel id, entries length
MESSAGE_INDEX_HEADER = struct.Struct('<BQHI')
_OP_MESSAGE = int(Opcode.MESSAGE)
_OP_MESSAGE_INDEX = int(Opcode.MESSAGE_INDEX)
_MSG_FIXED = MESSAGE_HEADER.size - 9        # 22: the record's fields before the data
#: Message record up to its log time (what the reader needs of it): opcode, record length,
#: channel id, sequence, log time
_MESSAGE_PREFIX = struct.Struct('<BQHIQ')
#: the other records a chunk may hold (breakup_chunk parses them; the reader skips them)
_IN_CHUNK_DEFINITIONS = {int(Opcode.SCHEMA): Schema, int(Opcode.CHANNEL): Channel}
COMPRESSIONS = ('zstd', 'lz4', 'none')


def record_bytes(record: McapRecord) -> bytes:
    """One record as mcap writes it (``record.write`` into a fresh ``RecordBuilder``)."""
    rb = RecordBuilder()
    record.write(rb)
    return rb.end()


def message_record(channel_id: int, log_time: int, data: bytes, publish_time: int,
                   sequence: int = 0) -> bytes:
    """A Message record (what :meth:`RecordWriter.add_messages` packs per message)."""
    return MESSAGE_HEADER.pack(_OP_MESSAGE, _MSG_FIXED + len(data), channel_id, sequence,
                               log_time, publish_time) + data


def message_index_record(channel_id: int, flat: List[int]) -> bytes:
    """A MessageIndex record from ``flat = [log_time, offset, log_time, offset, ...]``."""
    n = 8 * len(flat)
    a = array('Q', flat)
    if sys.byteorder != 'little':   # pragma: no cover
        a.byteswap()
    return MESSAGE_INDEX_HEADER.pack(_OP_MESSAGE_INDEX, 6 + n, channel_id, n) + a.tobytes()


def chunk_messages(chunk: Chunk, wanted=None):
    """The Message records of ``chunk`` (an ``mcap.records.Chunk``) as three lists in file
    order, ``(channel ids, log times [ns], data)``, of the channels in ``wanted`` (a set of
    ids; None: every channel) -- what ``breakup_chunk(chunk, validate_crc=True)`` gives, its
    Message records' fields.  Decompression and the CRC check are mcap's
    (``get_chunk_data_stream``: the same exceptions for a damaged chunk).  None when the
    chunk holds anything but well-formed Message records (a Schema, Channel or unknown
    record, a record cut by the chunk's end, a Message shorter than its fixed fields): the
    caller then uses ``breakup_chunk``, which decides what such a chunk holds."""
    from mcap.stream_reader import get_chunk_data_stream
    stream, n = get_chunk_data_stream(chunk, validate_crc=True)
    buf = stream.read(n) if n else b''
    unpack = _MESSAGE_PREFIX.unpack_from
    fixed = _MESSAGE_PREFIX.size               # 23
    op_message = _OP_MESSAGE
    ids: List[int] = []
    times: List[int] = []
    datas: List[bytes] = []
    pos = 0
    while pos < n:
        if pos + fixed > n:
            return None
        op, length, cid, _, log_time = unpack(buf, pos)
        end = pos + 9 + length
        if end > n:
            return None
        if op == op_message and length >= _MSG_FIXED:
            if wanted is None or cid in wanted:
                ids.append(cid)
                times.append(log_time)
                datas.append(buf[pos + 31:end])
        elif op in _IN_CHUNK_DEFINITIONS:
            if not _definition_fits(op, buf[pos + 9:end]):
                return None
        else:
            return None
        pos = end
    return ids, times, datas


def _definition_fits(op: int, body: bytes) -> bool:
    """Whether a Schema / Channel record body parses (mcap's ``Schema.read`` /
    ``Channel.read``) to exactly its length: then ``breakup_chunk``, which reads it
    unbounded, reads the same bytes and goes on where this split goes on."""
    from io import BytesIO

    from mcap.data_stream import ReadDataStream
    stream = ReadDataStream(BytesIO(body))
    try:
        _IN_CHUNK_DEFINITIONS[op].read(stream)
    except Exception:
        return False
    return stream.count == len(body)


def _compressor(name: str):
    """``(name in the Chunk record, compress function)``."""
    if name == 'zstd':
        import zstandard
        return 'zstd', zstandard.ZstdCompressor().compress    # level 3, as mcap's Writer
    if name == 'lz4':
        import lz4.frame
        return 'lz4', lz4.frame.compress
    if name in ('none', ''):
        return '', None
    raise ValueError(f'compression {name!r}: one of {", ".join(COMPRESSIONS)}')


class _Counts:
    """What has been written so far (the chunk in progress included): the Statistics."""

    def _init_counts(self) -> None:
        self.message_count = 0
        self.channel_message_counts: Dict[int, int] = collections.defaultdict(int)
        self.message_start_time = 0
        self.message_end_time = 0
        self.schema_count = 0
        self.channel_count = 0
        self.chunk_count = 0

    def _count(self, flat: list, lo: int, hi: int) -> None:
        if self.message_count == 0:
            self.message_start_time, self.message_end_time = lo, hi
        else:
            if lo < self.message_start_time:
                self.message_start_time = lo
            if hi > self.message_end_time:
                self.message_end_time = hi
        cc = self.channel_message_counts
        for ch, c in collections.Counter(flat[0::4]).items():
            cc[ch] += c
        self.message_count += len(flat) >> 2


class RecordWriter(_Counts):
    """A chunked MCAP file on ``stream`` (a binary file object: ``write`` and ``flush`` are
    all it needs; the position is counted here, never asked with ``tell``).

    :param compression: 'zstd', 'lz4' or 'none', per chunk.
    :param chunk_size: a chunk is closed when its uncompressed records pass this many bytes
        (checked after each :meth:`add_messages` batch), and by every :meth:`flush`.

    Statistics of what was written so far (the chunk in progress included):
    ``message_count``, ``channel_message_counts`` (channel id -> count),
    ``message_start_time``, ``message_end_time`` (log times, ns), ``chunk_count``,
    ``schema_count``, ``channel_count``; ``position``: bytes handed to the stream.
    """

    def __init__(self, stream: IO[bytes], *, compression: str = 'zstd',
                 chunk_size: int = 256 * 1024):
        self._stream = stream
        self._comp_name, self._compress = _compressor(compression)
        self.chunk_size = int(chunk_size)
        self.position = 0
        self._crc = 0                            # data-section CRC (everything before DataEnd)
        self._schemas: Dict[int, Schema] = {}
        self._channels: Dict[int, Channel] = {}
        self._chunk_indexes: List[ChunkIndex] = []
        self._finished = False
        self._init_counts()
        self._new_chunk()

    def _new_chunk(self) -> None:
        self._parts: List[bytes] = []
        self._size = 0
        self._n = 0
        self._lo = 0
        self._hi = 0
        self._index: Dict[int, List[int]] = {}   # channel -> [log_time, offset, ...]

    def _write(self, b: bytes) -> None:
        self._stream.write(b)
        self.position += len(b)
        self._crc = zlib.crc32(b, self._crc)

    # -- the file ---------------------------------------------------------------------------
    def start(self, profile: str = '', library: str = 'tire_traction') -> None:
        """Magic and Header."""
        self._write(MAGIC + record_bytes(Header(profile=profile, library=library)))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """A Schema record (ids from 1); returns its id."""
        sid = len(self._schemas) + 1
        s = self._schemas[sid] = Schema(id=sid, data=bytes(data), encoding=encoding, name=name)
        self.schema_count += 1
        self._write(record_bytes(s))
        return sid

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: Optional[Dict[str, str]] = None) -> int:
        """A Channel record (ids from 1); returns its id."""
        cid = len(self._channels) + 1
        c = self._channels[cid] = Channel(id=cid, topic=topic, message_encoding=message_encoding,
                                          metadata=dict(metadata or {}), schema_id=schema_id)
        self.channel_count += 1
        self._write(record_bytes(c))
        return cid

    def add_messages(self, flat: list) -> None:
        """Append Message records given flat as ``[channel, data, log_time, publish_time, ...]``
        (``data`` bytes, times integer ns) to the chunk in progress; close the chunk when it
        has passed ``chunk_size``."""
        k = len(flat) >> 2
        if not k:
            return
        lts = flat[2::4]
        lo, hi = min(lts), max(lts)
        self._count(flat, lo, hi)
        if self._n:
            if self._lo < lo:
                lo = self._lo
            if self._hi > hi:
                hi = self._hi
        app = self._parts.append
        pack = MESSAGE_HEADER.pack
        idx = self._index
        off = self._size
        it = iter(flat)
        for ch, data, lt, pt in zip(it, it, it, it):
            n = len(data)
            r = idx.get(ch)
            if r is None:
                r = idx[ch] = []
            r.append(lt)
            r.append(off)
            app(pack(_OP_MESSAGE, 22 + n, ch, 0, lt, pt))
            app(data)
            off += 31 + n
        self._n += k
        self._size = off
        self._lo, self._hi = lo, hi
        if off > self.chunk_size:
            self._close_chunk()

    def _close_chunk(self) -> None:
        """The chunk in progress: Chunk record, its MessageIndex records, a ChunkIndex."""
        if not self._n:
            return
        data = b''.join(self._parts)
        packed = self._compress(data) if self._compress is not None else data
        chunk = Chunk(compression=self._comp_name, data=packed, message_start_time=self._lo,
                      message_end_time=self._hi, uncompressed_crc=zlib.crc32(data),
                      uncompressed_size=len(data))
        rec = record_bytes(chunk)
        start = self.position
        mi_start = start + len(rec)
        offsets: Dict[int, int] = {}
        mis = []
        at = mi_start
        for ch, flat in self._index.items():
            b = message_index_record(ch, flat)
            offsets[ch] = at
            at += len(b)
            mis.append(b)
        index = ChunkIndex(message_start_time=self._lo, message_end_time=self._hi,
                           chunk_start_offset=start, chunk_length=len(rec),
                           message_index_offsets=offsets, message_index_length=at - mi_start,
                           compression=self._comp_name, compressed_size=len(packed),
                           uncompressed_size=len(data))
        self._new_chunk()      # (before writing: a failed write does not write it twice)
        self._write(rec)
        self._write(b''.join(mis))
        self._chunk_indexes.append(index)
        self.chunk_count += 1

    def flush(self) -> None:
        """Close the chunk in progress (if it has messages) and flush the stream: everything
        added so far is then with the OS (``kill -9`` keeps it; no fsync)."""
        self._close_chunk()
        self._stream.flush()

    def finish(self) -> None:
        """Close the chunk in progress; write DataEnd, the summary, the summary offsets, the
        Footer and the closing magic; flush the stream (not closed)."""
        if self._finished:
            return
        self._close_chunk()
        self._write(record_bytes(DataEnd(data_section_crc=self._crc)))
        summary_start = self.position
        rb = RecordBuilder()
        offsets = []
        stats = Statistics(
            message_count=self.message_count, schema_count=self.schema_count,
            channel_count=self.channel_count, attachment_count=0, metadata_count=0,
            chunk_count=self.chunk_count, message_start_time=self.message_start_time,
            message_end_time=self.message_end_time,
            channel_message_counts=dict(self.channel_message_counts))
        for opcode, records in ((Opcode.SCHEMA, list(self._schemas.values())),
                                (Opcode.CHANNEL, list(self._channels.values())),
                                (Opcode.STATISTICS, [stats]),
                                (Opcode.CHUNK_INDEX, self._chunk_indexes)):
            if not records:
                continue
            g0 = rb.count
            for r in records:
                r.write(rb)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + g0,
                                         group_length=rb.count - g0))
        summary_offset_start = summary_start + rb.count
        for o in offsets:
            o.write(rb)
        summary = rb.end()
        # the summary CRC covers the summary and the Footer up to (not including) the CRC
        footer = record_bytes(Footer(summary_start=summary_start,
                                     summary_offset_start=summary_offset_start, summary_crc=0))
        crc = zlib.crc32(footer[:-4], zlib.crc32(summary))
        footer = record_bytes(Footer(summary_start=summary_start,
                                     summary_offset_start=summary_offset_start, summary_crc=crc))
        self._write(summary + footer + MAGIC)
        self._stream.flush()
        self._finished = True


class LibraryWriter(_Counts):
    """:class:`RecordWriter`'s interface on ``mcap.writer.Writer``'s public API: one
    ``add_message`` per message, ``flush()`` (closes the chunk, flushes the stream),
    ``finish()``; the statistics are counted here (the library keeps its own privately)."""

    def __init__(self, stream: IO[bytes], *, compression: str = 'zstd',
                 chunk_size: int = 256 * 1024):
        from mcap.writer import CompressionType, Writer
        comp = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                'none': CompressionType.NONE, '': CompressionType.NONE}.get(compression)
        if comp is None:
            raise ValueError(f'compression {compression!r}: one of {", ".join(COMPRESSIONS)}')
        self._stream = stream
        self._w = Writer(stream, chunk_size=int(chunk_size), compression=comp)
        self._init_counts()

    def start(self, profile: str = '', library: str = 'tire_traction') -> None:
        self._w.start(profile=profile, library=library)

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        self.schema_count += 1
        return self._w.register_schema(name=name, encoding=encoding, data=bytes(data))

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: Optional[Dict[str, str]] = None) -> int:
        self.channel_count += 1
        return self._w.register_channel(topic=topic, message_encoding=message_encoding,
                                        schema_id=schema_id, metadata=dict(metadata or {}))

    def add_messages(self, flat: list) -> None:
        if len(flat) < 4:
            return
        lts = flat[2::4]
        self._count(flat, min(lts), max(lts))
        add = self._w.add_message
        it = iter(flat)
        for ch, data, lt, pt in zip(it, it, it, it):
            add(ch, lt, data, pt)

    def flush(self) -> None:
        self._w.flush()

    def finish(self) -> None:
        self._w.finish()
        self._stream.flush()
