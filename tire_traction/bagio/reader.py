"""Streaming reader for rosbag2 directories (mcap or sqlite3 storage) and bare ``.mcap`` /
``.db3`` files, in log-time order.

rosbags/mcap-like: small error classes, a context-manager reader, integer nanoseconds.
Storage only: topics, types as recorded, raw CDR bytes with their log times.  Decoding the
signals is :mod:`tire_traction.signals`; reading a run is :mod:`tire_traction.analysis.runs`.

What the reader accepts (docs/replay.md, "What the reader accepts")
--------------------------------------------------------------------
* **Formats.** A rosbag2 directory (``metadata.yaml`` versions 1 to 9, Dashing to Kilted) with
  MCAP or sqlite3 storage files, or one bare ``.mcap`` / ``.db3`` file (``.zstd`` too).  The
  storage is told by each file's magic bytes, not by its name or by the metadata.
* **Order.** Messages come in log-time order (equal log times: file order), as rosbag2 plays
  them: an MCAP file's chunks are merged by log time (through the chunk index of its summary,
  or, without a summary, through the chunk headers found by one pass over the file), opening
  a chunk only when it may hold the next message, so memory holds the chunks that overlap in
  time, never the file; a sqlite3 file is read ``ORDER BY timestamp, id`` (rosbag2's
  ``timestamp_idx`` makes that an index walk; without the index sqlite sorts in its temporary
  files, not in memory); several storage files are merged the same way by their first log
  time.  Messages stored outside chunks (an unchunked MCAP) are read in file order; if their
  log times go backwards a warning says how many.
* **Split bags.** Every file ``metadata.yaml`` lists, plus every storage file in the directory
  it does not list (with a warning); without ``metadata.yaml`` (recorder killed) every
  storage file in the directory (with a warning).  Paths of metadata version 3 and older are
  prefixed with the bag folder's name (rosbag2 resolves them from the parent folder); a path
  that does not resolve is looked up by its file name in the bag directory.  An empty storage
  file of a split bag (killed right after a split) is skipped with a warning.
* **Compression.** rosbag2's ``compression_mode`` in any case (``FILE`` / ``MESSAGE`` as
  rosbag2 writes it, ``file`` as rosbags does) with ``compression_format: zstd``:
  a file-compressed storage file (``*.mcap.zstd``, ``*.db3.zstd``, recognised by its zstd
  magic whatever the metadata says) is decompressed, streaming, to a temporary file
  (``$TMPDIR``) removed by :meth:`BagReader.close`; a message-compressed message (its data
  starts with the zstd magic, which CDR data never does) is decompressed as it is read;
  :attr:`BagReader.compression` says which.  Another format or mode raises
  :class:`~.errors.UnsupportedCompression` naming it.  MCAP chunk compression (zstd, lz4) is
  the storage's own and always read.
* **Damaged vs complete.** ``truncated`` is True only when a file is damaged: an MCAP without
  its footer and closing magic (writer killed), a record cut by the end of the file or
  unreadable, a chunk whose CRC or compression fails (that chunk is skipped, the rest read),
  a sqlite3 file that fails mid-read, a zstd file cut short.  A complete MCAP without summary
  (streaming writers, allowed by the MCAP spec) or with a summary but no Statistics record is
  not truncated.  Damaged input is read up to the damage, with a warning saying what was read.
* **Read-only.** sqlite3 files are opened ``mode=ro&immutable=1``: nothing (no ``-wal``,
  ``-shm``, journal) is ever written next to the bag, and a read-only file system works, WAL
  mode (rosbag2's ``resilient`` preset) included.  A non-empty ``-wal`` file left by a
  recorder that did not close the database holds committed messages not yet in the main file:
  the database and its log are then copied to a temporary directory and read there (warning).
* **Errors** are :mod:`.errors` classes, one line naming the file, the cause and what to do;
  each carries ``warnings`` (what the reader had noticed before failing).

Example::

    with open_bag('bags/plowing_u650') as bag:
        for m in bag.messages(['/drawbar_force']):
            ...   # RawMessage(topic, msgtype, log_time_ns, data), in log-time order
"""

import collections
import heapq
import itertools
import operator
import re
import shutil
import sqlite3
import struct
import tempfile
import weakref
from dataclasses import dataclass
from functools import partial
from operator import attrgetter
from pathlib import Path
from typing import Callable, Dict, Iterable, Iterator, List, NamedTuple, Optional

from .errors import (BagError, BagNotFound, BagUnreadable, EmptyBag, NotABag, TopicMissing,
                     TopicTypeMismatch, UnsupportedCompression, format_topics)

__all__ = ['TopicInfo', 'RawMessage', 'BagReader', 'open_bag']

_MCAP_MAGIC = b'\x89MCAP0\r\n'
_SQLITE_MAGIC = b'SQLite format 3\x00'
_ZSTD_MAGIC = b'\x28\xb5\x2f\xfd'
_STORAGE_SUFFIXES = ('.mcap', '.db3')
_COMPRESSED_SUFFIX = '.zstd'
_RECORD_HEAD = struct.Struct('<BQ')         # MCAP record: opcode, length
#: messages per list of :meth:`BagReader.message_lists` where a bag is not read chunk by chunk
_LIST = 4096


# ----------------------------------------------------------------------------- records
@dataclass(frozen=True)
class TopicInfo:
    """A topic of the bag: name, ROS type, message count (None if unknown)."""

    name: str
    msgtype: str
    count: Optional[int] = None
    serialization_format: str = 'cdr'


class RawMessage(NamedTuple):
    """One serialized message as stored: topic, type, log time [ns], CDR bytes."""

    topic: str
    msgtype: str
    log_time_ns: int
    data: bytes


# ----------------------------------------------------------------------------- ordering
def _merge(sources) -> Iterator[RawMessage]:
    """The messages of several sources in log-time order.

    ``sources``: ``(start_ns, rank, open)``; ``open()`` returns an iterable of RawMessage in
    log-time order whose first log time is >= ``start_ns``.  A source is opened only when it
    may hold the next message (its start is not after the oldest pending one), so memory holds
    the sources that overlap in time.  Equal log times: the lower ``(start_ns, rank)`` first;
    within a source, its own order.
    """
    sources = sorted(sources, key=lambda s: (s[0], s[1]))
    heap: list = []
    i, n = 0, len(sources)
    try:
        while True:
            while i < n and (not heap or sources[i][0] <= heap[0][0]):
                _, rank, opener = sources[i]
                i += 1
                it = iter(opener())
                m = next(it, None)
                if m is not None:
                    heapq.heappush(heap, (m.log_time_ns, rank, m, it))
            if not heap:
                return
            if len(heap) == 1:
                # one source open: straight through until the next one may start
                t, rank, m, it = heap[0]
                limit = sources[i][0] if i < n else None
                while limit is None or t < limit:
                    yield m
                    m = next(it, None)
                    if m is None:
                        break
                    t = m.log_time_ns
                if m is None:
                    heap.clear()
                else:
                    heap[0] = (t, rank, m, it)
                continue
            _, rank, m, it = heap[0]
            yield m
            m = next(it, None)
            if m is None:
                heapq.heappop(heap)
            else:
                heapq.heapreplace(heap, (m.log_time_ns, rank, m, it))
    finally:
        for entry in heap:
            close = getattr(entry[3], 'close', None)
            if close is not None:
                close()


# ----------------------------------------------------------------------------- metadata
class _MetadataError(ValueError):
    """metadata.yaml does not hold what rosbag2 writes there (the message names the field)."""


def _field(node, key: str, where: str, kind, default=None):
    """``node[key]`` checked to be a ``kind`` (None or missing: ``default``)."""
    value = node.get(key) if isinstance(node, dict) else None
    if value is None:
        return default
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, (int, str)):
            raise _MetadataError(f'{where}{key}: {value!r} is not an integer')
        try:
            return int(value)
        except ValueError:
            raise _MetadataError(f'{where}{key}: {value!r} is not an integer') from None
    if not isinstance(value, kind):
        names = {list: 'a list', dict: 'a mapping', str: 'a string'}
        raise _MetadataError(f'{where}{key}: {value!r} is not {names.get(kind, kind.__name__)}')
    return value


def _parse_metadata(text: str) -> dict:
    """The fields of a metadata.yaml this reader uses, or :class:`_MetadataError` naming the
    field (and the line of a YAML error)."""
    import yaml
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' line {mark.line + 1}' if mark is not None else ''
        problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
        raise _MetadataError(f'malformed YAML{where}: {problem}') from None
    info = doc.get('rosbag2_bagfile_information') if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        raise _MetadataError("no 'rosbag2_bagfile_information' mapping at the top level")
    w = 'rosbag2_bagfile_information.'
    topics = {}
    for i, t in enumerate(_field(info, 'topics_with_message_count', w, list, [])):
        at = f'{w}topics_with_message_count[{i}].'
        tm = _field(t, 'topic_metadata', at, dict)
        if not isinstance(t, dict) or tm is None:
            raise _MetadataError(f'{at}topic_metadata: missing')
        name = _field(tm, 'name', f'{at}topic_metadata.', str)
        typ = _field(tm, 'type', f'{at}topic_metadata.', str)
        if not name or not typ:
            raise _MetadataError(f'{at}topic_metadata.{"type" if name else "name"}: missing')
        fmt = _field(tm, 'serialization_format', f'{at}topic_metadata.', str, '') or 'cdr'
        topics[name] = TopicInfo(name, typ, _field(t, 'message_count', at, int, 0), fmt)
    files = _field(info, 'relative_file_paths', w, list, [])
    for i, f in enumerate(files):
        if not isinstance(f, str):
            raise _MetadataError(f'{w}relative_file_paths[{i}]: {f!r} is not a file name')
    return {
        'version': _field(info, 'version', w, int, 0),
        'storage': _field(info, 'storage_identifier', w, str, ''),
        'files': list(files),
        'count': _field(info, 'message_count', w, int, 0),
        'topics': topics,
        'compression_mode': _field(info, 'compression_mode', w, str, ''),
        'compression_format': _field(info, 'compression_format', w, str, ''),
    }


def _read_metadata(path: Path):
    """Parse metadata.yaml; return (info dict or None, warning or None).  A metadata.yaml
    that cannot be used is a warning naming the file and the field (the storage files found
    in the directory are read instead)."""
    meta = path / 'metadata.yaml'
    if not meta.exists():
        return None, f'{path}: metadata.yaml missing; reading the storage files found in it'
    try:
        raw = meta.read_bytes()
        return _parse_metadata(raw.decode('utf-8')), None
    except OSError as exc:
        why = f'cannot be read ({exc.strerror or exc})'
    except UnicodeDecodeError as exc:
        line = raw.count(b'\n', 0, exc.start) + 1
        why = (f'not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}, line '
               f'{line})')
    except _MetadataError as exc:
        why = str(exc)
    return None, f'{meta}: unreadable: {why}; reading the storage files found in it'


def _natural_key(path: Path):
    """``bag_2`` before ``bag_10``: digit runs compared as numbers."""
    return [int(s) if s.isdigit() else s for s in re.split(r'(\d+)', path.name)]


def _is_storage_name(name: str) -> bool:
    if name.endswith(_COMPRESSED_SUFFIX):
        name = name[:-len(_COMPRESSED_SUFFIX)]
    return name.endswith(_STORAGE_SUFFIXES)


def _uncompressed_name(path: Path) -> Path:
    return path.with_name(path.name[:-len(_COMPRESSED_SUFFIX)]) \
        if path.name.endswith(_COMPRESSED_SUFFIX) else path


def _sniff(path: Path) -> str:
    try:
        with open(path, 'rb') as f:
            head = f.read(16)
    except OSError as exc:
        raise BagUnreadable(f'{path}: cannot open ({exc})') from exc
    if head.startswith(_MCAP_MAGIC):
        return 'mcap'
    if head.startswith(_SQLITE_MAGIC):
        return 'sqlite3'
    if head.startswith(_ZSTD_MAGIC):
        return 'zstd'
    if not head:
        raise EmptyBag(f'{path}: file is empty')
    raise NotABag(f'{path}: not an MCAP, rosbag2 sqlite3 or zstd-compressed storage file '
                  f'(unknown magic {head[:8]!r})')


# ----------------------------------------------------------------------------- MCAP
class _ChunkRef(NamedTuple):
    start: int              #: message_start_time [ns]
    end: int                #: message_end_time [ns]
    offset: int             #: of the chunk record in the file
    ids: Optional[frozenset]  #: channel ids in the chunk (None: unknown)


class _McapFile:
    """One MCAP file: its channels, counts, chunks (from the summary's chunk index, or from
    one pass over the file when it has no usable summary) and messages in log-time order."""

    def __init__(self, path: Path, label: str, damage: Callable[[str], None],
                 warn: Callable[[str], None]):
        self.path = path
        self.label = label
        self._damage = damage
        self._warn = warn
        self.size = path.stat().st_size
        self.channels: Dict[int, tuple] = {}      # id -> (topic, msgtype, encoding)
        self.counts: Optional[Dict[int, int]] = None
        self.chunks: List[_ChunkRef] = []
        self.loose = False                        # messages outside chunks
        self.end_offset = self.size               # nothing is read beyond (damage)
        self.start_ns: Optional[int] = None
        self.truncated = False
        self.disordered = 0                       # loose messages read out of log-time order
        self._schemas: Dict[int, str] = {}
        with open(path, 'rb') as f:
            summary = self._summary(f)
            if summary is None:
                self._scan(f)

    # discovery ------------------------------------------------------------------------
    def _summary(self, f):
        """The summary when it tells everything needed (channels with their schemas, and the
        chunk index or no chunks at all); None otherwise (then the file is scanned)."""
        from mcap.reader import SeekingReader
        if self.size < 2 * len(_MCAP_MAGIC):
            return None
        f.seek(-len(_MCAP_MAGIC), 2)
        if f.read(len(_MCAP_MAGIC)) != _MCAP_MAGIC:
            return None                           # no closing magic: cut; the scan says where
        try:
            f.seek(0)
            summary = SeekingReader(f).get_summary()
        except Exception:
            return None
        if summary is None or not summary.channels:
            return None
        if any(ch.schema_id and ch.schema_id not in summary.schemas
               for ch in summary.channels.values()):
            return None
        st = summary.statistics
        if not summary.chunk_indexes and (st is None or st.chunk_count):
            return None                           # chunked (or unknown) without a chunk index
        for sid, sc in summary.schemas.items():
            self._schemas[sid] = sc.name
        for ch in summary.channels.values():
            self._add_channel(ch)
        self.chunks = [_ChunkRef(ci.message_start_time, ci.message_end_time,
                                 ci.chunk_start_offset,
                                 frozenset(ci.message_index_offsets)
                                 if ci.message_index_offsets else None)
                       for ci in summary.chunk_indexes]
        self.loose = not summary.chunk_indexes
        if st is not None:
            self.counts = dict(st.channel_message_counts)
            if st.message_count:
                self.start_ns = st.message_start_time
        if self.start_ns is None and self.chunks:
            self.start_ns = min(c.start for c in self.chunks)
        return summary

    def _add_channel(self, ch):
        self.channels[ch.id] = (ch.topic, self._schemas.get(ch.schema_id, '') if ch.schema_id
                                else '', ch.message_encoding)

    def _scan(self, f):
        """One pass over the records: schemas, channels, counts, chunk headers; stops at the
        footer or at the first damage (then the file is truncated)."""
        from mcap.data_stream import ReadDataStream
        from mcap.opcode import Opcode
        from mcap.records import Channel, Chunk, Message, Schema
        from mcap.stream_reader import breakup_chunk
        counts: Dict[int, int] = {}
        chunks: List[_ChunkRef] = []
        size = self.size
        pos = len(_MCAP_MAGIC)
        f.seek(pos)
        in_data = True
        cause = None
        n_loose = 0
        last = -1
        bad_chunks = 0
        while True:
            head = f.read(9)
            if len(head) < 9:
                cause = 'it ends before its footer' if not head else 'it ends inside a record'
                break
            op, length = _RECORD_HEAD.unpack(head)
            end = pos + 9 + length
            if end > size:
                cause = f'it ends inside a record (opcode 0x{op:02x}, {length} bytes)'
                break
            if op == Opcode.FOOTER:
                f.seek(end)
                if f.read(len(_MCAP_MAGIC)) != _MCAP_MAGIC:
                    cause = 'no closing magic after its footer'
                break
            try:
                if in_data and op == Opcode.CHUNK:
                    try:
                        chunk = Chunk.read(ReadDataStream(f))
                        recs = breakup_chunk(chunk, validate_crc=True)
                    except Exception as exc:
                        bad_chunks += 1
                        self._damaged_chunk(pos, exc)
                        recs = ()
                    ids = set()
                    for r in recs:
                        if isinstance(r, Message):
                            counts[r.channel_id] = counts.get(r.channel_id, 0) + 1
                            ids.add(r.channel_id)
                        elif isinstance(r, Schema):
                            self._schemas[r.id] = r.name
                        elif isinstance(r, Channel):
                            self._add_channel(r)
                    if ids:
                        chunks.append(_ChunkRef(chunk.message_start_time, chunk.message_end_time,
                                                pos, frozenset(ids)))
                elif in_data and op == Opcode.MESSAGE:
                    m = Message.read(ReadDataStream(f), length)
                    counts[m.channel_id] = counts.get(m.channel_id, 0) + 1
                    n_loose += 1
                    if self.start_ns is None or m.log_time < self.start_ns:
                        self.start_ns = m.log_time
                    last = max(last, m.log_time)
                elif in_data and op == Opcode.SCHEMA:
                    s = Schema.read(ReadDataStream(f))
                    self._schemas[s.id] = s.name
                elif in_data and op == Opcode.CHANNEL:
                    self._add_channel(Channel.read(ReadDataStream(f)))
                elif op == Opcode.DATA_END:
                    in_data = False
            except Exception as exc:
                cause = f'a damaged record at byte {pos} ({type(exc).__name__})'
                break
            pos = end
            f.seek(pos)
        self.chunks = chunks
        self.loose = n_loose > 0
        self.counts = counts
        if chunks:
            first = min(c.start for c in chunks)
            self.start_ns = first if self.start_ns is None else min(first, self.start_ns)
        n = sum(counts.values())
        if cause is not None:
            self.truncated = True
            self.end_offset = pos
            if not self.channels:
                raise BagUnreadable(
                    f'{self.path}: truncated or damaged MCAP with nothing readable ({cause}; no '
                    f'channel record before the damage; {size} bytes); a crash-safe logger '
                    'must write small chunks or no chunks and flush')
            if in_data:
                self._damage(f'{self.label}: damaged or truncated MCAP ({cause}): read {n} '
                             f'messages, {pos} of {size} bytes, before the damage; the rest is '
                             'lost')
            else:
                self._damage(f'{self.label}: truncated MCAP ({cause}, in its summary '
                             f'section): all {n} messages of its data section were read')

    def _damaged_chunk(self, offset: int, exc: Exception):
        self.truncated = True
        self._damage(f'{self.label}: damaged chunk at byte {offset} ({type(exc).__name__}: '
                     f'{str(exc)[:80]}); its messages are skipped, the rest is read')

    # messages -------------------------------------------------------------------------
    def topics(self) -> Dict[str, TopicInfo]:
        out: Dict[str, TopicInfo] = {}
        for cid, (topic, msgtype, enc) in self.channels.items():
            n = None if self.counts is None else self.counts.get(cid, 0)
            old = out.get(topic)
            if old is not None and n is not None and old.count is not None:
                n += old.count
            out[topic] = TopicInfo(topic, msgtype, n, enc)
        return out

    @property
    def readable_bytes(self) -> int:
        return self.end_offset

    def _ids(self, wanted) -> frozenset:
        return frozenset(cid for cid, (topic, _, _) in self.channels.items()
                         if wanted is None or topic in wanted)

    def _sources(self, f, ids) -> list:
        """``(start, rank, open)`` of the chunks holding ``ids`` and of the loose messages,
        for :func:`_merge`."""
        sources = []
        for rank, c in enumerate(sorted(self.chunks, key=attrgetter('offset'))):
            if c.ids is None or c.ids & ids:
                sources.append((c.start, rank, partial(self._chunk_messages, f, c, ids)))
        if self.loose:
            sources.append((-1, -1, partial(self._loose_messages, ids)))
        return sources

    def messages(self, wanted) -> Iterator[RawMessage]:
        ids = self._ids(wanted)
        if not ids:
            return
        with open(self.path, 'rb') as f:
            sources = self._sources(f, ids)
            if len(sources) == 1:
                yield from sources[0][2]()
            else:
                yield from _merge(sources)

    def message_lists(self, wanted) -> Iterator[tuple]:
        """What :meth:`messages` yields, in its order, as ``(topics, log times, data)``
        lists.  When the chunk index says the chunks follow each other in time (no loose
        messages; each chunk, taken in the merge's order, ends before the next begins, or
        at the same log time and before it in the file), one list per chunk read straight
        through, each chunk checked to hold only log times within its index entry; from a
        chunk that does not (an index that lies), and for any other file, the merge's
        messages in lists of :data:`_LIST`."""
        ids = self._ids(wanted)
        if not ids:
            return
        with open(self.path, 'rb') as f:
            sources = sorted(self._sources(f, ids), key=lambda s: (s[0], s[1]))
            refs = {rank: c for rank, c in enumerate(sorted(self.chunks,
                                                            key=attrgetter('offset')))}
            straight = not self.loose and all(
                refs[a[1]].end < b[0] or (refs[a[1]].end == b[0] and a[1] < b[1])
                for a, b in zip(sources, sources[1:]))
            k = 0
            while straight and k < len(sources):
                start, rank, _ = sources[k]
                c = refs[rank]
                split = self._chunk_split(f, c, ids)
                times = split[1]
                if times and (times[0] < c.start or times[-1] > c.end):
                    pre = self._raw(split)
                    sources[k] = (start, rank, lambda pre=pre: pre)
                    break
                if times:
                    ch = self.channels
                    topic = {cid: ch[cid][0] for cid in set(split[0])}
                    yield [topic[cid] for cid in split[0]], times, split[2]
                k += 1
            else:
                if straight:
                    return
            rest = sources[k:]
            it = iter(rest[0][2]() if len(rest) == 1 else _merge(rest))
            while True:
                b = list(itertools.islice(it, _LIST))
                if not b:
                    return
                yield [m.topic for m in b], [m.log_time_ns for m in b], [m.data for m in b]

    def _chunk_split(self, f, c: _ChunkRef, ids) -> tuple:
        """``(channel ids, log times, data)`` of the chunk's messages on the channels ``ids``,
        sorted by log time (stable: file order among equal ones); a chunk that fails (read,
        decompression, CRC, records) is skipped and said.  The records are split by
        :func:`.mcap_records.chunk_messages` (mcap's ``breakup_chunk`` for a chunk it leaves
        to it)."""
        from mcap.data_stream import ReadDataStream
        from mcap.records import Chunk, Message
        from mcap.stream_reader import breakup_chunk

        from .mcap_records import chunk_messages
        try:
            f.seek(c.offset + 9)
            chunk = Chunk.read(ReadDataStream(f))
            split = chunk_messages(chunk, ids)
            if split is None:
                recs = breakup_chunk(chunk, validate_crc=True)
        except Exception as exc:
            self._damaged_chunk(c.offset, exc)
            return [], [], []
        if split is None:
            ms = [r for r in recs if type(r) is Message and r.channel_id in ids]
            split = ([r.channel_id for r in ms], [r.log_time for r in ms],
                     [r.data for r in ms])
        cids, times, datas = split
        if any(map(operator.gt, times, itertools.islice(times, 1, None))):
            order = sorted(range(len(times)), key=times.__getitem__)    # stable
            cids = [cids[i] for i in order]
            times = [times[i] for i in order]
            datas = [datas[i] for i in order]
        return cids, times, datas

    def _raw(self, split) -> List[RawMessage]:
        ch = self.channels
        name = {cid: ch[cid][:2] for cid in set(split[0])}
        new = tuple.__new__
        return [new(RawMessage, name[cid] + (lt, d)) for cid, lt, d in zip(*split)]

    def _chunk_messages(self, f, c: _ChunkRef, ids) -> List[RawMessage]:
        """The chunk's messages (:meth:`_chunk_split`) as RawMessage."""
        return self._raw(self._chunk_split(f, c, ids))

    def _loose_messages(self, ids) -> Iterator[RawMessage]:
        """Messages outside chunks, in file order, up to the damage if any."""
        from mcap.data_stream import ReadDataStream
        from mcap.opcode import Opcode
        from mcap.records import Message
        ch = self.channels
        stop = self.end_offset
        last = -1
        with open(self.path, 'rb') as f:
            pos = len(_MCAP_MAGIC)
            f.seek(pos)
            while pos + 9 <= stop:
                op, length = _RECORD_HEAD.unpack(f.read(9))
                end = pos + 9 + length
                if end > stop or op == Opcode.DATA_END or op == Opcode.FOOTER:
                    break
                if op == Opcode.MESSAGE:
                    m = Message.read(ReadDataStream(f), length)
                    if m.channel_id in ids:
                        if m.log_time < last:
                            self.disordered += 1
                        else:
                            last = m.log_time
                        c = ch[m.channel_id]
                        yield RawMessage(c[0], c[1], m.log_time, m.data)
                pos = end
                f.seek(pos)


# ----------------------------------------------------------------------------- sqlite3
def _sqlite_uri(path: Path, immutable: bool = True) -> str:
    return path.resolve().as_uri() + ('?mode=ro&immutable=1' if immutable else '')


class _SqliteFile:
    """One rosbag2 sqlite3 file, opened read-only and immutable (or, with a leftover
    write-ahead log, a temporary copy of it and its log)."""

    def __init__(self, path: Path, label: str, damage, warn, tmpdir: Callable[[], Path]):
        self.path = path
        self.label = label
        self._damage = damage
        self.truncated = False
        self.disordered = 0
        self.size = path.stat().st_size
        self._uri = _sqlite_uri(path)
        wal = path.with_name(path.name + '-wal')
        if wal.is_file() and wal.stat().st_size > 0:
            d = Path(tempfile.mkdtemp(prefix='wal_', dir=tmpdir()))
            copy = d / path.name
            shutil.copyfile(path, copy)
            shutil.copyfile(wal, d / wal.name)
            self._uri = _sqlite_uri(copy, immutable=False)
            warn(f'{label}: write-ahead log {wal.name} ({wal.stat().st_size} bytes) left by a '
                 'recorder that did not close the database: read from a temporary copy with '
                 'the log applied (nothing is written next to the bag)')
        try:
            con = self._connect()
            try:
                self._topics = {tid: (name, ty, ser or 'cdr') for tid, name, ty, ser in
                                con.execute('SELECT id, name, type, serialization_format '
                                            'FROM topics')}
                stats = con.execute('SELECT topic_id, COUNT(*), MIN(timestamp) FROM messages '
                                    'GROUP BY topic_id').fetchall()
            finally:
                con.close()
        except sqlite3.Error as exc:
            raise BagUnreadable(f'{path}: not a readable rosbag2 sqlite3 file ({exc})') from exc
        self.counts = {tid: n for tid, n, _ in stats}
        starts = [t for _, _, t in stats if t is not None]
        self.start_ns = int(min(starts)) if starts else None
        self.readable_bytes = self.size

    def _connect(self):
        return sqlite3.connect(self._uri, uri=True)

    def topics(self) -> Dict[str, TopicInfo]:
        out: Dict[str, TopicInfo] = {}
        for tid, (name, ty, ser) in self._topics.items():
            n = self.counts.get(tid, 0)
            old = out.get(name)
            out[name] = TopicInfo(name, ty, n + (old.count if old else 0), ser)
        return out

    def messages(self, wanted) -> Iterator[RawMessage]:
        tmap = {tid: v for tid, v in self._topics.items() if wanted is None or v[0] in wanted}
        if not tmap:
            return
        try:
            con = self._connect()
        except sqlite3.Error as exc:
            raise BagUnreadable(f'{self.path}: {exc}') from exc
        n = 0
        try:
            q = ('SELECT topic_id, timestamp, data FROM messages WHERE topic_id IN (%s) '
                 'ORDER BY timestamp, id' % ','.join('?' * len(tmap)))
            try:
                for tid, ts, data in con.execute(q, list(tmap)):
                    name, ty, _ = tmap[tid]
                    n += 1
                    yield RawMessage(name, ty, int(ts), bytes(data))
            except sqlite3.Error as exc:
                self.truncated = True
                self._damage(f'{self.label}: damaged sqlite3 storage ({exc}); read {n} '
                             'messages before the damage')
        finally:
            con.close()


# ----------------------------------------------------------------------------- reader
class BagReader:
    """Context-manager reader of a rosbag2 directory or a bare ``.mcap``/``.db3`` file.

    Attributes after :meth:`open`: ``storage`` ('mcap' or 'sqlite3'), ``files`` (the storage
    files: those metadata.yaml lists, in its order, then the others in name order),
    ``topics`` {name: TopicInfo}, ``message_count`` (None if unknown), ``compression`` ('' or
    'zstd file' / 'zstd message': the rosbag2 compression undone while reading, whatever
    metadata.yaml says), ``warnings`` (list of str, grows while reading), ``truncated`` (bool:
    a file is damaged), ``messages_read``, ``bytes_read``, ``bytes_total``.
    """

    def __init__(self, path):
        self.path = Path(path)
        self.storage = ''
        self.files: List[Path] = []
        self.topics: Dict[str, TopicInfo] = {}
        self.message_count: Optional[int] = None
        self.compression = ''
        self.warnings: List[str] = []
        self.truncated = False
        self.messages_read = 0
        self.bytes_read = 0
        self.bytes_total = 0
        self._meta = None
        self._counts: Dict[str, int] = {}
        self._storage_files: list = []
        self._tmp: Optional[Path] = None
        self._cleanup = None
        self._zstd = None
        self._open = False

    # context manager -------------------------------------------------------
    def __enter__(self):
        self.open()
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def close(self):
        """Forget the files and remove the temporary ones (decompressed files, WAL copies)."""
        self._open = False
        self._storage_files = []
        if self._cleanup is not None:
            self._cleanup()
            self._cleanup = None
            self._tmp = None

    def _warn(self, msg: str):
        if msg not in self.warnings:
            self.warnings.append(msg)

    def _damaged(self, msg: str):
        self.truncated = True
        self._warn(msg)

    def _fail(self, exc: BagError) -> BagError:
        """``exc`` with the warnings noticed so far (they explain it)."""
        if not exc.warnings:
            exc.warnings = tuple(self.warnings)
        return exc

    def _tmpdir(self) -> Path:
        if self._tmp is None:
            self._tmp = Path(tempfile.mkdtemp(prefix='tire_traction_bag_'))
            self._cleanup = weakref.finalize(self, shutil.rmtree, str(self._tmp), True)
        return self._tmp

    def open(self):
        """Locate the storage files and the topic list; raise a BagError if impossible."""
        try:
            self._do_open()
        except BagError as exc:
            self.close()
            raise self._fail(exc) from None
        except BaseException:
            self.close()
            raise
        self._open = True
        return self

    def _do_open(self):
        p = self.path
        if not p.exists():
            raise BagNotFound(f'{p}: no such file or directory')
        if p.is_dir():
            self._meta, warn = _read_metadata(p)
            if warn:
                self._warn(warn)
            files = self._locate(p)
        else:
            files = [p]
        self._check_compression()
        prepared = []
        for f in files:
            try:
                kind = _sniff(f)
            except EmptyBag:
                if len(files) == 1:
                    raise
                self._warn(f'{f.name}: empty storage file (recorder stopped right after a '
                           'split?): skipped')
                continue
            real = f
            if kind == 'zstd':
                real = self._decompress_file(f)
                kind = _sniff(real)
                if kind == 'zstd':
                    raise BagUnreadable(f'{f}: compressed twice; not a rosbag2 storage file')
            prepared.append((f, real, kind))
        if not prepared:
            raise EmptyBag(f'{p}: every storage file is empty')
        kinds = {k for _, _, k in prepared}
        if len(kinds) != 1:
            raise BagUnreadable(f'{p}: mixed storage files {sorted(kinds)}')
        self.storage = kinds.pop()
        self.files = [f for f, _, _ in prepared]
        self.bytes_total = sum(f.stat().st_size for f in self.files)
        for f, real, kind in prepared:
            if kind == 'mcap':
                sf = _McapFile(real, f.name, self._damaged, self._warn)
            else:
                sf = _SqliteFile(real, f.name, self._damaged, self._warn, self._tmpdir)
            self._storage_files.append(sf)
        self._collect_topics()
        if self._meta and self._meta['topics']:
            for name, ti in self._meta['topics'].items():
                mine = self.topics.get(name)
                if mine is None:
                    self._warn(f'metadata.yaml lists topic {name} that is not in the storage '
                               'files')
                elif mine.count is not None and ti.count != mine.count:
                    self._warn(f'metadata.yaml says {ti.count} messages on {name}, the storage '
                               f'index says {mine.count}')

    def _locate(self, p: Path) -> List[Path]:
        """The storage files of the bag directory ``p``: those metadata.yaml lists (resolved
        as rosbag2 does, old versions included) and those it does not list."""
        present = sorted((f for f in p.iterdir() if f.is_file() and _is_storage_name(f.name)),
                         key=_natural_key)
        # a file and its .zstd both present: compression of it was interrupted (the
        # uncompressed one is complete, the .zstd may be cut)
        names = {f.name for f in present}
        for f in list(present):
            if f.name.endswith(_COMPRESSED_SUFFIX) and _uncompressed_name(f).name in names:
                present.remove(f)
                self._warn(f'{f.name}: its uncompressed {_uncompressed_name(f).name} is there '
                           'too (compression interrupted): reading that one')
        meta = self._meta
        if not (meta and meta['files']):
            if not present:
                raise NotABag(f'{p}: not a rosbag2 directory (no metadata.yaml, no .mcap or .db3 '
                              'file)')
            return present
        listed: List[Path] = []
        missing = []
        for rel in meta['files']:
            f = self._resolve(p, rel, meta['version'])
            if f is None:
                missing.append(rel)
            elif f.resolve() not in {x.resolve() for x in listed}:
                listed.append(f)
        if missing:
            raise BagUnreadable(
                f'{p}: metadata.yaml lists missing file(s) {", ".join(missing)} (storage files '
                f'there: {", ".join(f.name for f in present) or "none"}); restore them, or move '
                'metadata.yaml away to read the files that are there')
        seen = {f.resolve() for f in listed}
        extra = [f for f in present if f.resolve() not in seen]
        for f in extra:
            self._warn(f'{f.name} is in {p} but not listed in metadata.yaml: read too')
        return listed + extra

    def _resolve(self, p: Path, rel: str, version: int) -> Optional[Path]:
        """The file ``rel`` of metadata.yaml names: rosbag2's rule for ``version`` first, then
        by file name; a listed ``X.zstd`` whose uncompressed ``X`` is there is read as ``X``
        (compression interrupted, or decompressed by hand), a listed ``X`` found only as
        ``X.zstd`` as that."""
        r = Path(rel)
        cands = []
        if version and version < 4:
            cands.append(p.parent / r)        # rosbag2 <= v3: prefixed with the folder name
        cands += [p / r, p / r.name]          # (v4 compressed bags were written like v3)
        for c in cands:
            if c.name.endswith(_COMPRESSED_SUFFIX):
                u = _uncompressed_name(c)
                if u.is_file():
                    self._warn(f'metadata.yaml lists {rel}; reading {u.name}, its uncompressed '
                               'version, which is there too')
                    return u
                if c.is_file():
                    return c
            elif c.is_file():
                return c
            elif c.with_name(c.name + _COMPRESSED_SUFFIX).is_file():
                z = c.with_name(c.name + _COMPRESSED_SUFFIX)
                self._warn(f'metadata.yaml lists {rel}; reading {z.name}, which is there')
                return z
        return None

    def _check_compression(self):
        meta = self._meta
        if not meta:
            return
        raw = meta['compression_mode'].strip()
        mode = raw.upper()
        fmt = meta['compression_format'].strip().lower()
        if mode in ('', 'NONE'):
            return
        if mode not in ('FILE', 'MESSAGE'):
            raise UnsupportedCompression(
                f'{self.path}: metadata.yaml: compression_mode {raw!r} is not a rosbag2 '
                'compression mode (NONE, FILE or MESSAGE)')
        if fmt != 'zstd':
            raise UnsupportedCompression(
                f'{self.path}: rosbag2 {mode} compression in format {fmt!r} is not supported '
                '(zstd only); decompress the bag first (ros2 bag convert)')

    def _decompress_file(self, src: Path) -> Path:
        """``src`` (zstd) decompressed, streaming, into the temporary directory."""
        import zstandard
        dst = Path(tempfile.mkdtemp(prefix='zstd_', dir=self._tmpdir())) / \
            _uncompressed_name(src).name
        dctx = zstandard.ZstdDecompressor()
        obj = dctx.decompressobj()
        pending = False                                 # a frame begun, not ended
        try:
            with open(src, 'rb') as fi, open(dst, 'wb') as fo:
                for block in iter(partial(fi.read, 1 << 20), b''):
                    while block:
                        fo.write(obj.decompress(block))
                        if obj.eof:                     # the next frame, if any
                            block, obj, pending = obj.unused_data, dctx.decompressobj(), False
                        else:
                            block, pending = b'', True
        except zstandard.ZstdError as exc:
            raise BagUnreadable(f'{src}: damaged zstd file ({exc}); decompress it by hand '
                                '(zstd -d) to see how much is left') from exc
        except OSError as exc:
            raise BagUnreadable(f'{src}: cannot decompress to {dst.parent} ({exc}); set TMPDIR '
                                'to a directory with room for the uncompressed file') from exc
        if pending:
            if dst.stat().st_size == 0:
                raise BagUnreadable(f'{src}: zstd file cut short before any complete block '
                                    '(compression interrupted): nothing to read')
            self._damaged(f'{src.name}: zstd file cut short (compression interrupted): '
                          'reading what it holds')
        if not self.compression:
            self.compression = 'zstd file'
        return dst

    def _collect_topics(self):
        topics: Dict[str, TopicInfo] = {}
        counts_known = True
        for sf in self._storage_files:
            for name, ti in sf.topics().items():
                old = topics.get(name)
                if old is None:
                    topics[name] = ti
                    continue
                if old.msgtype != ti.msgtype:
                    self._warn(f'topic {name}: type {ti.msgtype} in {sf.label}, {old.msgtype} '
                               'in an earlier file; using the first')
                n = None if old.count is None or ti.count is None else old.count + ti.count
                topics[name] = TopicInfo(name, old.msgtype, n, old.serialization_format)
            if sf.counts is None:
                counts_known = False
        self.topics = topics
        self.message_count = (sum(sum(sf.counts.values()) for sf in self._storage_files)
                              if counts_known else None)

    @property
    def topic_types(self) -> Dict[str, str]:
        """{topic: message type}."""
        return {t.name: t.msgtype for t in self.topics.values()}

    def require(self, topic: str, expected: Iterable[str], match=None) -> str:
        """Check that ``topic`` exists with one of the ``expected`` types; return its type.

        ``match(found, expected) -> bool`` compares type names (default: equal strings).
        """
        expected = tuple(expected)
        info = self.topics.get(topic)
        if info is None:
            raise self._fail(TopicMissing(topic, expected, self.topic_types))
        ok = (match(info.msgtype, expected) if match is not None
              else info.msgtype in expected)
        if not ok:
            raise self._fail(TopicTypeMismatch(topic, expected, info.msgtype, self.topic_types))
        if info.count == 0:
            raise self._fail(EmptyBag(f'topic {topic} ({info.msgtype}) has no messages; '
                                      f'{format_topics(self.topic_types)}'))
        if info.serialization_format != 'cdr':
            raise self._fail(BagUnreadable(
                f'topic {topic}: serialization {info.serialization_format!r} is not supported '
                '(cdr only)'))
        return info.msgtype

    # iteration -------------------------------------------------------------
    def messages(self, topics: Optional[Iterable[str]] = None) -> Iterator[RawMessage]:
        """Yield RawMessage in log-time order (equal log times: storage order), decompressed
        when the bag is message-compressed."""
        wanted = self._start_read(topics)
        files = self._storage_files
        counts = self._counts
        sources = [(-1 if sf.start_ns is None else sf.start_ns, rank,
                    partial(sf.messages, wanted)) for rank, sf in enumerate(files)]
        it = sources[0][2]() if len(sources) == 1 else _merge(sources)
        n = 0
        bad: Dict[str, int] = {}
        z = _ZSTD_MAGIC
        try:
            for m in it:
                if m.data[:4] == z:
                    m = self._decompress_message(m, bad)
                    if m is None:
                        continue
                n += 1
                counts[m.topic] = counts.get(m.topic, 0) + 1
                yield m
        except BagError as exc:
            raise self._fail(exc) from None
        finally:
            self.messages_read = n
        self._end_read(wanted, bad)

    def message_lists(self, topics: Optional[Iterable[str]] = None) -> Iterator[tuple]:
        """The messages of :meth:`messages` (same order, same decompression, counts and
        warnings) as ``(topics, log times [ns], data)`` lists: for one MCAP storage file, a
        list per chunk where its chunks follow each other in time (``_McapFile``'s
        ``message_lists``); for other bags, lists of :data:`_LIST` messages.  For readers
        of whole chunks at a time: no RawMessage per message."""
        files = self._storage_files
        if len(files) != 1 or not isinstance(files[0], _McapFile):
            it = self.messages(topics)
            while True:
                b = list(itertools.islice(it, _LIST))
                if not b:
                    return
                yield [m.topic for m in b], [m.log_time_ns for m in b], [m.data for m in b]
        wanted = self._start_read(topics)
        counts = self._counts
        n = 0
        bad: Dict[str, int] = {}
        z = _ZSTD_MAGIC
        compressed = operator.methodcaller('startswith', z)
        try:
            for tops, times, datas in files[0].message_lists(wanted):
                if any(map(compressed, datas)):
                    ms = [RawMessage(t, '', lt, d) for t, lt, d in zip(tops, times, datas)]
                    ms = [m if m.data[:4] != z else self._decompress_message(m, bad)
                          for m in ms]
                    ms = [m for m in ms if m is not None]
                    tops, times, datas = ([m.topic for m in ms], [m.log_time_ns for m in ms],
                                          [m.data for m in ms])
                n += len(tops)
                for t, k in collections.Counter(tops).items():
                    counts[t] = counts.get(t, 0) + k
                if tops:
                    yield tops, times, datas
        except BagError as exc:
            raise self._fail(exc) from None
        finally:
            self.messages_read = n
        self._end_read(wanted, bad)

    def _start_read(self, topics) -> Optional[set]:
        if not self._open:
            raise BagError('reader is not open (use it as a context manager)')
        self.messages_read = 0
        self._counts = {}
        for sf in self._storage_files:
            sf.disordered = 0
        return set(topics) if topics is not None else None

    def _end_read(self, wanted, bad: Dict[str, int]) -> None:
        files = self._storage_files
        self.bytes_read = sum(sf.readable_bytes for sf in files)
        for topic, k in bad.items():
            self._warn(f'{topic}: {k} message(s) whose zstd data could not be decompressed '
                       '(damaged): skipped')
        for sf in files:
            if sf.disordered:
                self._warn(f'{sf.label}: {sf.disordered} message(s) outside chunks stored out of '
                           'log-time order: read in file order (no chunk index to sort by)')
        self._check_counts(wanted)

    def _decompress_message(self, m: RawMessage, bad: Dict[str, int]) -> Optional[RawMessage]:
        import zstandard
        if self._zstd is None:
            self._zstd = zstandard.ZstdDecompressor()
            if not self.compression:
                self.compression = 'zstd message'
        try:
            try:
                data = self._zstd.decompress(m.data)
            except zstandard.ZstdError:         # no content size in the frame header
                obj = self._zstd.decompressobj()
                data = obj.decompress(m.data)
                if not obj.eof:
                    raise zstandard.ZstdError('frame cut short') from None
        except zstandard.ZstdError:
            bad[m.topic] = bad.get(m.topic, 0) + 1
            return None
        return m._replace(data=data)

    def _check_counts(self, wanted):
        if self._meta and self._meta['topics'] and not self.truncated:
            for name, ti in self._meta['topics'].items():
                if wanted is not None and name not in wanted:
                    continue
                got = self._counts.get(name, 0)
                if ti.count != got:
                    self._warn(f'metadata.yaml says {ti.count} messages on {name}, {got} were '
                               'read')


def open_bag(path) -> BagReader:
    """Open a bag for reading (use as ``with open_bag(p) as bag:``)."""
    return BagReader(path)
