"""A recorded run rewritten the ways real recorders write bags (issue 12), each by an
independent writer -- the rosbags ``Writer``, the mcap ``Writer``, sqlite3 by hand,
``zstandard`` -- never by the project's own writer, so that the reader is tested against
what others write.

* :func:`bundled_run` -- the bundled bag's messages (read with the mcap library, not the
  project's reader), optionally its first seconds only (the short run the slow builders use).
* Writers: :func:`write_rosbags`, :func:`write_mcap`, :func:`write_sqlite`,
  :func:`write_metadata` (``metadata.yaml`` as rosbag2 writes it for versions 1-9, upper-case
  compression modes), :func:`zstd_file` (rosbag2 file compression), :func:`split_bag`.
* :data:`VARIANTS` -- name -> :class:`Variant` (builder, replay arguments, and what replay
  must do: score as the source bag, with the named warnings; or refuse with a message).  The
  next format surprise is one more entry.

Every builder is ``build(run, dst) -> path`` (``dst`` does not exist yet; the path is the bag
directory or file to read).
"""
from __future__ import annotations

import functools
import random
import shutil
import sqlite3
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, List, NamedTuple, Optional, Sequence, Tuple

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[2]
BUNDLED = REPO / 'bags' / 'plowing_u650'
S = 1_000_000_000
#: the short run: the bundled run's first passes (3 of 9), for the builders that are slow
SHORT_S = 212.0

JS = 'sensor_msgs/msg/JointState'
TF = 'tf2_msgs/msg/TFMessage'
#: offered_qos_profiles as rosbag2 Humble/Iron (metadata versions 4-8) writes them: a string
QOS_STRING = ('- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n  deadline:\n'
              '    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n    sec: 9223372036\n'
              '    nsec: 854775807\n  liveliness: 1\n  liveliness_lease_duration:\n'
              '    sec: 9223372036\n    nsec: 854775807\n  avoid_ros_namespace_conventions: '
              'false')


class Msg(NamedTuple):
    topic: str
    msgtype: str
    log_time_ns: int
    data: bytes


@dataclass(frozen=True)
class Run:
    """Messages in log-time order and the schema (encoding, text) of each type."""

    messages: Tuple[Msg, ...]
    schemas: Dict[str, Tuple[str, bytes]]

    @property
    def topics(self) -> Dict[str, str]:
        out: Dict[str, str] = {}
        for m in self.messages:
            out.setdefault(m.topic, m.msgtype)
        return out

    @property
    def start_ns(self) -> int:
        return self.messages[0].log_time_ns

    def replace(self, messages) -> 'Run':
        return Run(tuple(messages), self.schemas)

    def slices(self, n: int) -> List['Run']:
        """n consecutive slices of equal duration (as rosbag2 splits by duration)."""
        t0, t1 = self.messages[0].log_time_ns, self.messages[-1].log_time_ns + 1
        edges = [t0 + (t1 - t0) * k // n for k in range(n + 1)]
        out = [[] for _ in range(n)]
        k = 0
        for m in self.messages:
            while m.log_time_ns >= edges[k + 1]:
                k += 1
            out[k].append(m)
        return [self.replace(x) for x in out]


def store():
    from helpers.bags import store as _store
    return _store()


def msgdef(msgtype: str) -> str:
    return store().generate_msgdef(msgtype, ros_version=2)[0]


@functools.lru_cache(maxsize=None)
def bundled_run(until_s: Optional[float] = None) -> Run:
    """The bundled bag's messages (its first ``until_s`` seconds), read with mcap's reader.

    The bag is read once per process (~1 s): a prefix is cut from the whole run's messages."""
    if until_s is not None:
        whole = bundled_run()
        end = whole.start_ns + int(until_s * S)
        return Run(tuple(m for m in whole.messages if m.log_time_ns < end), dict(whole.schemas))
    from mcap.reader import make_reader
    f = next(BUNDLED.glob('*.mcap'))
    with open(f, 'rb') as fh:
        r = make_reader(fh)
        schemas = {sc.name: (sc.encoding, sc.data) for sc in r.get_summary().schemas.values()}
        msgs = [Msg(ch.topic, sc.name, m.log_time, m.data)
                for sc, ch, m in r.iter_messages(log_time_order=True)]
    return Run(tuple(msgs), schemas)


def short_run() -> Run:
    return bundled_run(SHORT_S)


# ----------------------------------------------------------------------------- writers
def write_rosbags(run: Run, path, storage='mcap', version=9, compression=None,
                  type_names: Optional[Dict[str, str]] = None) -> Path:
    """A rosbag2 directory by the rosbags ``Writer`` (versions 8 and 9; ``compression``
    'file' / 'message': rosbags' own zstd compression, written lower case)."""
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
    path = Path(path)
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    names = type_names or {}
    w = Writer(path, version=version, storage_plugin=plugin)
    if compression:
        w.set_compression(CompressionMode[compression.upper()], CompressionFormat.ZSTD)
    with w:
        conns = {}
        for topic, ty in run.topics.items():
            conns[topic] = w.add_connection(topic, names.get(ty, ty), msgdef=msgdef(ty),
                                            rihs01=store().hash_rihs01(ty))
        for m in run.messages:
            w.write(conns[m.topic], m.log_time_ns, m.data)
    return path


def write_mcap(run: Run, path, *, chunk_size=1 << 20, compression='zstd', chunking=True,
               summary=True, statistics=True, chunk_index=True,
               channel_chunks_s: Optional[float] = None,
               type_names: Optional[Dict[str, str]] = None) -> Path:
    """One ``.mcap`` file by the mcap ``Writer`` (profile ros2, ros2msg schemas, cdr).

    ``summary=False``: no summary section at all (a streaming writer: footer with
    summary_start 0); ``statistics=False``: a summary without the Statistics record;
    ``chunk_index=False``: a summary without chunk indexes; ``chunking=False``: messages
    outside chunks; ``channel_chunks_s``: one channel per chunk, each chunk ``channel_chunks_s``
    seconds of one channel (chunks written window by window, channel by channel)."""
    from mcap.writer import CompressionType, IndexType, Writer
    path = Path(path)
    names = type_names or {}
    ctype = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
             '': CompressionType.NONE}[compression]
    if not summary:
        index = IndexType.NONE
    elif chunk_index:
        index = IndexType.ALL
    else:
        index = IndexType.ALL & ~IndexType.CHUNK
    with open(path, 'wb') as f:
        w = Writer(f, chunk_size=chunk_size, compression=ctype, index_types=index,
                   repeat_channels=summary, repeat_schemas=summary, use_chunking=chunking,
                   use_statistics=summary and statistics, use_summary_offsets=summary)
        w.start(profile='ros2', library='variants (mcap Writer)')
        sids = {}
        cids = {}
        for topic, ty in run.topics.items():
            if ty not in sids:
                enc, text = run.schemas.get(ty, ('ros2msg', msgdef(ty).encode()))
                sids[ty] = w.register_schema(names.get(ty, ty), enc, text)
            cids[topic] = w.register_channel(topic, 'cdr', sids[ty])
        if channel_chunks_s is None:
            for m in run.messages:
                w.add_message(cids[m.topic], m.log_time_ns, m.data, m.log_time_ns)
        else:
            win = int(channel_chunks_s * S)
            t0 = run.start_ns
            windows: Dict[int, Dict[str, List[Msg]]] = {}
            for m in run.messages:
                windows.setdefault((m.log_time_ns - t0) // win, {}).setdefault(m.topic, []) \
                    .append(m)
            for k in sorted(windows):
                for topic in cids:
                    for m in windows[k].get(topic, ()):
                        w.add_message(cids[topic], m.log_time_ns, m.data, m.log_time_ns)
                    w.flush()                # ends the chunk: one channel per chunk
        w.finish()
    return path


_SQLITE_SCHEMAS = {
    # rosbag2 Iron..Kilted (sqlite_storage.cpp initialize())
    'jazzy': [
        'CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL)',
        ('CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, '
         'metadata TEXT NOT NULL)'),
        ('CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, '
         'serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL, '
         'type_description_hash TEXT NOT NULL)'),
        ('CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL, '
         'encoding TEXT NOT NULL, encoded_message_definition TEXT NOT NULL, '
         'type_description_hash TEXT NOT NULL)')],
    # rosbag2 Foxy / Galactic
    'foxy': [
        ('CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, '
         'serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL)')],
}
_MESSAGES_TABLE = ('CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, '
                   'timestamp INTEGER NOT NULL, data BLOB NOT NULL)')
_TIMESTAMP_INDEX = 'CREATE INDEX timestamp_idx ON messages (timestamp ASC)'


def write_sqlite(run: Run, path, *, schema='jazzy', order='time', index=True, wal=False,
                 leave_wal=False, compress_messages=False,
                 type_names: Optional[Dict[str, str]] = None, seed=0) -> Path:
    """One rosbag2 ``.db3`` by hand with the sqlite3 module.

    ``order``: rows in log-time order ('time'), 'reverse', 'merged' (two recordings merged:
    the second half's rows first) or 'shuffled'; ``index``: rosbag2's timestamp_idx;
    ``wal``: journal_mode=WAL (rosbag2's resilient preset); ``leave_wal``: the state a killed
    recorder leaves (every committed row still in the ``-wal`` file, none checkpointed);
    ``compress_messages``: each message's data zstd-compressed (rosbag2 message mode)."""
    path = Path(path)
    names = type_names or {}
    msgs = list(run.messages)
    if order == 'reverse':
        msgs.reverse()
    elif order == 'merged':
        half = len(msgs) // 2
        msgs = msgs[half:] + msgs[:half]
    elif order == 'shuffled':
        random.Random(seed).shuffle(msgs)
    if compress_messages:
        import zstandard
        cctx = zstandard.ZstdCompressor()
        msgs = [m._replace(data=cctx.compress(m.data)) for m in msgs]
    build = path.with_name(path.name + '.building') if leave_wal else path
    con = sqlite3.connect(build)
    try:
        if wal or leave_wal:
            con.execute('PRAGMA journal_mode=WAL')
            con.execute('PRAGMA synchronous=NORMAL')
        if leave_wal:
            con.execute('PRAGMA wal_autocheckpoint=0')
        for stmt in _SQLITE_SCHEMAS[schema]:
            con.execute(stmt)
        con.execute(_MESSAGES_TABLE)
        if index:
            con.execute(_TIMESTAMP_INDEX)
        ids = {}
        for k, (topic, ty) in enumerate(run.topics.items(), 1):
            ids[topic] = k
            row = [k, topic, names.get(ty, ty), 'cdr', QOS_STRING]
            if schema == 'jazzy':
                row.append('')
            con.execute(f'INSERT INTO topics VALUES ({",".join("?" * len(row))})', row)
        if schema == 'jazzy':
            con.execute("INSERT INTO schema VALUES (4, 'jazzy')")
        con.executemany('INSERT INTO messages(topic_id, timestamp, data) VALUES (?, ?, ?)',
                        ((ids[m.topic], m.log_time_ns, m.data) for m in msgs))
        con.commit()
        if leave_wal:              # a copy taken now is what kill -9 leaves on disk
            shutil.copyfile(build, path)
            shutil.copyfile(str(build) + '-wal', str(path) + '-wal')
    finally:
        con.close()
    if leave_wal:
        build.unlink()
    return path


def zstd_file(path: Path) -> Path:
    """``path`` compressed as rosbag2 file compression does (``<file>.zstd``; original
    removed)."""
    import zstandard
    dst = path.with_name(path.name + '.zstd')
    with open(path, 'rb') as fi, open(dst, 'wb') as fo:
        zstandard.ZstdCompressor().copy_stream(fi, fo)
    path.unlink()
    return dst


def write_metadata(bag: Path, files: Sequence[Tuple[str, Run]], storage: str, version=9,
                   compression_mode='', compression_format='',
                   type_names: Optional[Dict[str, str]] = None) -> Path:
    """``bag/metadata.yaml`` as rosbag2 writes it at ``version`` for ``files`` (relative
    name, run): v1-3 paths prefixed with the bag folder's name, v3+ compression fields,
    v4-8 QoS as a string, v5+ per-file info, v6+ custom_data, v7+ type hash, v8+ ros_distro,
    v9 QoS as a list."""
    names = type_names or {}
    allm = [m for _, r in files for m in r.messages]
    start = min(m.log_time_ns for m in allm)
    end = max(m.log_time_ns for m in allm)
    counts: Dict[str, int] = {}
    types: Dict[str, str] = {}
    for _, r in files:
        for m in r.messages:
            counts[m.topic] = counts.get(m.topic, 0) + 1
            types.setdefault(m.topic, m.msgtype)
    topics = []
    for topic, n in counts.items():
        tm = {'name': topic, 'type': names.get(types[topic], types[topic]),
              'serialization_format': 'cdr'}
        if version >= 9:
            tm['offered_qos_profiles'] = [{'history': 'keep_last', 'depth': 10,
                                           'reliability': 'reliable',
                                           'durability': 'volatile'}]
        elif version >= 4:
            tm['offered_qos_profiles'] = QOS_STRING
        if version >= 7:
            tm['type_description_hash'] = ''
        topics.append({'topic_metadata': tm, 'message_count': n})
    rel = [(f'{bag.name}/{name}' if version <= 3 else name) for name, _ in files]
    info = {'version': version, 'storage_identifier': storage,
            'duration': {'nanoseconds': end - start},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': len(allm), 'topics_with_message_count': topics,
            'relative_file_paths': rel}
    if version >= 3:
        info['compression_format'] = compression_format
        info['compression_mode'] = compression_mode
    if version >= 5:
        info['files'] = [{'path': name,
                          'starting_time': {'nanoseconds_since_epoch': r.start_ns},
                          'duration': {'nanoseconds': r.messages[-1].log_time_ns - r.start_ns},
                          'message_count': len(r.messages)} for name, r in files]
    if version >= 6:
        info['custom_data'] = {}
    if version >= 8:
        info['ros_distro'] = 'jazzy'
    p = bag / 'metadata.yaml'
    p.write_text(yaml.safe_dump({'rosbag2_bagfile_information': info}, sort_keys=False))
    return p


def split_bag(run: Run, dst: Path, n: int, storage='mcap', metadata=True,
              compress: Optional[str] = None, leave_last_uncompressed=False,
              version=9) -> Path:
    """A bag split into ``n`` files ``<name>_0 ... <name>_{n-1}`` as rosbag2 names them
    (MCAP by the rosbags Writer, sqlite3 by hand); ``compress='FILE'``: each file zstd
    compressed (``leave_last_uncompressed``: the last one not yet, as when the recorder is
    killed)."""
    dst.mkdir()
    files = []
    for k, part in enumerate(run.slices(n)):
        name = f'{dst.name}_{k}.{"mcap" if storage == "mcap" else "db3"}'
        if storage == 'mcap':
            tmp = write_rosbags(part, dst.parent / f'{dst.name}.part{k}')
            shutil.move(str(next(tmp.glob('*.mcap'))), str(dst / name))
            shutil.rmtree(tmp)
        else:
            write_sqlite(part, dst / name)
        if compress and not (leave_last_uncompressed and k == n - 1):
            name = zstd_file(dst / name).name
        files.append((name, part))
    if metadata:
        write_metadata(dst, files, storage, version=version,
                       compression_mode=compress or '',
                       compression_format='zstd' if compress else '')
    return dst


# ----------------------------------------------------------------------------- transforms
def _joint_state(msg, names, velocity):
    T = store().types
    return bytes(store().serialize_cdr(T[JS](
        header=msg.header, name=list(names), position=np.zeros(len(names)),
        velocity=np.array(velocity, dtype=float), effort=np.zeros(0)), JS))


_JOINTS_CACHE: Dict[tuple, Run] = {}


def with_joints(run: Run, names: Tuple[str, ...], factors: Tuple[float, ...]) -> Run:
    """Every wheel JointState rewritten with the joints ``names``, joint i at ``factors[i]``
    times the recorded speed (rosbags serializer; cached per run)."""
    key = (id(run), names, factors)
    if key not in _JOINTS_CACHE:
        _JOINTS_CACHE[key] = _with_joints(run, names, factors)
    return _JOINTS_CACHE[key]


def _with_joints(run, names, factors):
    out = []
    for m in run.messages:
        if m.msgtype == JS:
            js = store().deserialize_cdr(m.data, JS)
            v = float(js.velocity[0])
            m = m._replace(data=_joint_state(js, names, [f * v for f in factors]))
        out.append(m)
    return run.replace(out)


def with_tf(run: Run, every: int = 50) -> Run:
    """A /tf topic (tf2_msgs/msg/TFMessage, a package not installed here) added: one message
    every ``every`` messages."""
    T = store().types
    tfm = T[TF](transforms=[])
    data = bytes(store().serialize_cdr(tfm, TF))
    out = []
    for k, m in enumerate(run.messages):
        out.append(m)
        if k % every == 0:
            out.append(Msg('/tf', TF, m.log_time_ns, data))
    r = run.replace(out)
    schemas = dict(run.schemas)
    schemas[TF] = ('ros2msg', msgdef(TF).encode())
    return Run(r.messages, schemas)


def namespaced(run: Run, ns: str) -> Run:
    return run.replace(m._replace(topic=f'/{ns}{m.topic}') for m in run.messages)


def jittered(run: Run, max_ns=40_000_000, seed=0) -> Run:
    """Log times with up to ``max_ns`` of random transport latency: stored in arrival order
    of the original log times, so log times go back and forth within and across chunks."""
    rng = random.Random(seed)
    return run.replace(m._replace(log_time_ns=m.log_time_ns + rng.randrange(max_ns))
                       for m in run.messages)


def logged_late(run: Run, topic='/drawbar_force', delay_s=15.0) -> Run:
    """``topic`` logged ``delay_s`` after its stamps (a backlogged recorder), in log-time
    order."""
    d = int(delay_s * S)
    return run.replace(sorted((m._replace(log_time_ns=m.log_time_ns + d) if m.topic == topic
                               else m for m in run.messages), key=lambda m: m.log_time_ns))


def compressed_messages(run: Run) -> Run:
    import zstandard
    cctx = zstandard.ZstdCompressor()
    return run.replace(m._replace(data=cctx.compress(m.data)) for m in run.messages)


NO_MSG = {ty: ty.replace('/msg/', '/') for ty in
          ('sensor_msgs/msg/JointState', 'geometry_msgs/msg/TwistStamped',
           'geometry_msgs/msg/WrenchStamped')}
DDS = {ty: '{}::msg::dds_::{}_'.format(*ty.split('/msg/')) for ty in NO_MSG}
REAR = ('rear_left_wheel_joint', 'rear_right_wheel_joint')
FOUR = ('front_left_wheel_joint', 'front_right_wheel_joint') + REAR


# ----------------------------------------------------------------------------- builders
def _dir_with(run, dst, storage, write, version=9, name=None, **meta):
    dst.mkdir()
    name = name or f'{dst.name}_0.{"mcap" if storage == "mcap" else "db3"}'
    write(run, dst / name)
    write_metadata(dst, [(name, run)], storage, version=version, **meta)
    return dst


def mcap_dir(**kw):
    """Builder: a rosbag2 directory holding one file of :func:`write_mcap` (``kw``)."""
    names = kw.get('type_names')

    def build(run, dst):
        return _dir_with(run, dst, 'mcap', lambda r, p: write_mcap(r, p, **kw),
                         type_names=names)
    return build


def sqlite_dir(version=9, **kw):
    """Builder: a rosbag2 directory holding one file of :func:`write_sqlite` (``kw``)."""
    def build(run, dst):
        return _dir_with(run, dst, 'sqlite3', lambda r, p: write_sqlite(r, p, **kw),
                         version=version, type_names=kw.get('type_names'))
    return build


def rosbags_dir(storage='mcap', version=9, compression=None):
    return lambda run, dst: write_rosbags(run, dst, storage, version, compression)


def metadata_version(version, storage):
    """Builder: the run in ``storage`` (mcap by the mcap Writer, sqlite3 by hand) with a
    metadata.yaml of ``version``."""
    def build(run, dst):
        writer = write_mcap if storage == 'mcap' else write_sqlite
        return _dir_with(run, dst, storage, writer, version=version)
    return build


def bare_file(storage):
    def build(run, dst):
        dst.mkdir()
        f = dst / ('run.mcap' if storage == 'mcap' else 'run.db3')
        (write_mcap if storage == 'mcap' else write_sqlite)(run, f)
        return f
    return build


def transformed(transform, builder):
    return lambda run, dst: builder(transform(run), dst)


def file_compressed(storage, prefixed_v4=False):
    """Builder: rosbag2 FILE compression as rosbag2 writes it: ``<bag>_0.<ext>.zstd`` and
    ``compression_mode: FILE`` (``prefixed_v4``: version 4 with the path prefixed by the
    folder name, as rosbag2 wrote compressed v4 bags)."""
    def build(run, dst):
        dst.mkdir()
        ext = 'mcap' if storage == 'mcap' else 'db3'
        f = dst / f'{dst.name}_0.{ext}'
        (write_mcap if storage == 'mcap' else write_sqlite)(run, f)
        z = zstd_file(f)
        name = f'{dst.name}/{z.name}' if prefixed_v4 else z.name
        write_metadata(dst, [(name, run)], storage, version=4 if prefixed_v4 else 9,
                       compression_mode='FILE', compression_format='zstd')
        return dst
    return build


def message_compressed(storage):
    """Builder: rosbag2 MESSAGE compression: every message's data a zstd frame,
    ``compression_mode: MESSAGE``."""
    def build(run, dst):
        meta = {'compression_mode': 'MESSAGE', 'compression_format': 'zstd'}
        if storage == 'mcap':
            return _dir_with(compressed_messages(run), dst, 'mcap', write_mcap, **meta)
        return _dir_with(run, dst, 'sqlite3',
                         lambda r, p: write_sqlite(r, p, compress_messages=True), **meta)
    return build


def unknown_compression(run, dst):
    """A bag that says it is MESSAGE-compressed with lz4 (no such rosbag2 plugin here)."""
    return _dir_with(run, dst, 'mcap', write_mcap, compression_mode='MESSAGE',
                     compression_format='lz4')


def split(n, storage='mcap', metadata=True, **kw):
    return lambda run, dst: split_bag(run, dst, n, storage, metadata, **kw)


def split_unlisted(run, dst):
    """A split bag whose metadata.yaml (written at the previous split) does not list the
    last file."""
    split_bag(run, dst, 4, 'sqlite3', metadata=False)
    parts = run.slices(4)
    write_metadata(dst, [(f'{dst.name}_{k}.db3', parts[k]) for k in range(3)], 'sqlite3')
    return dst


def split_listed_out_of_order(run, dst):
    split_bag(run, dst, 4, 'mcap', metadata=False)
    parts = run.slices(4)
    write_metadata(dst, [(f'{dst.name}_{k}.mcap', parts[k]) for k in (2, 0, 3, 1)], 'mcap')
    return dst


@dataclass(frozen=True)
class Variant:
    """How a recorder writes the run, and what ``replay`` must do with it."""

    build: Callable[[Run, Path], Path]
    #: 'short' (the first passes of the bundled run) or 'full' (the whole bundled run)
    run: str = 'short'
    #: extra replay arguments
    args: Tuple[str, ...] = ()
    #: substrings that must be in the replay's warnings (none: no warning at all)
    warns: Tuple[str, ...] = ()
    #: when set, replay must exit 2 with this in its error line
    refusal: Optional[str] = None
    #: what the variant reproduces
    doc: str = ''


def source(v: Variant) -> Run:
    return bundled_run() if v.run == 'full' else short_run()


VARIANTS: Dict[str, Variant] = {
    # --- the rosbags Writer (rosbag2 v8 / v9 layout) ---
    'rosbags_mcap_v9': Variant(rosbags_dir('mcap', 9), doc='rosbags Writer, MCAP, v9'),
    'rosbags_mcap_v8': Variant(rosbags_dir('mcap', 8), doc='rosbags Writer, MCAP, v8 (Iron)'),
    'rosbags_sqlite3_v9': Variant(rosbags_dir('sqlite3', 9), doc='rosbags Writer, sqlite3'),
    'rosbags_sqlite3_v8': Variant(rosbags_dir('sqlite3', 8), doc='rosbags Writer, sqlite3, v8'),
    # --- metadata.yaml versions (Dashing .. Kilted) ---
    'metadata_v7_mcap': Variant(metadata_version(7, 'mcap'), doc='Iron (early)'),
    'metadata_v6_sqlite3': Variant(metadata_version(6, 'sqlite3'), doc='Humble'),
    'metadata_v5_mcap': Variant(metadata_version(5, 'mcap'), doc='Galactic / Humble'),
    'metadata_v4_sqlite3': Variant(metadata_version(4, 'sqlite3'), doc='Foxy'),
    'metadata_v3_prefixed_paths': Variant(metadata_version(3, 'sqlite3'),
                                          doc='Eloquent: paths prefixed with the folder'),
    'metadata_v1_prefixed_paths': Variant(metadata_version(1, 'sqlite3'), doc='Dashing'),
    'bare_mcap_file': Variant(bare_file('mcap'), doc='one .mcap, no directory'),
    'bare_db3_file': Variant(bare_file('sqlite3'), doc='one .db3, no directory'),
    # --- the mcap Writer ---
    'mcap_zstd_chunks': Variant(mcap_dir(), doc='mcap Writer defaults (1 MiB zstd chunks)'),
    'mcap_lz4_chunks': Variant(mcap_dir(compression='lz4')),
    'mcap_uncompressed_chunks': Variant(mcap_dir(compression='')),
    'mcap_tiny_chunks': Variant(mcap_dir(chunk_size=2048), doc='thousands of small chunks'),
    'mcap_channel_per_chunk_60s': Variant(mcap_dir(channel_chunks_s=60.0), run='full',
                                          doc='issue 12 item 2: one channel per 60 s chunk'),
    'mcap_channel_per_chunk_no_summary': Variant(mcap_dir(channel_chunks_s=60.0,
                                                          summary=False)),
    'mcap_jittered_log_times': Variant(transformed(jittered, mcap_dir(chunk_size=65536)),
                                       doc='log times back and forth in and across chunks'),
    'mcap_no_summary': Variant(mcap_dir(summary=False), doc='streaming writer: no summary'),
    'mcap_no_statistics': Variant(mcap_dir(statistics=False),
                                  doc='summary without a Statistics record'),
    'mcap_no_chunk_index': Variant(mcap_dir(chunk_index=False),
                                   doc='summary without chunk indexes'),
    'mcap_unchunked': Variant(mcap_dir(chunking=False)),
    'mcap_unchunked_no_summary': Variant(mcap_dir(chunking=False, summary=False)),
    # --- sqlite3 by hand ---
    'sqlite3_jazzy_schema': Variant(sqlite_dir()),
    'sqlite3_foxy_schema': Variant(sqlite_dir(version=4, schema='foxy')),
    'sqlite3_rows_reversed': Variant(sqlite_dir(order='reverse')),
    'sqlite3_two_recordings_merged': Variant(sqlite_dir(order='merged'), run='full',
                                             doc='issue 12 item 2: "no pass found"'),
    'sqlite3_shuffled_no_index': Variant(sqlite_dir(order='shuffled', index=False)),
    'sqlite3_wal_closed': Variant(sqlite_dir(wal=True), doc='resilient preset, closed'),
    'sqlite3_wal_left_by_kill': Variant(sqlite_dir(leave_wal=True),
                                        warns=('write-ahead log',),
                                        doc='resilient preset, recorder killed'),
    # --- split bags ---
    'split_12_mcap': Variant(split(12)),
    'split_12_no_metadata': Variant(split(12, metadata=False), run='full',
                                    warns=('metadata.yaml missing',),
                                    doc='issue 12 item 3: killed, _0 _1 _10 _11 _2 ...'),
    'split_unlisted_file': Variant(split_unlisted,
                                   warns=('not listed in metadata.yaml: read too',),
                                   doc='issue 12 item 3: a file not listed'),
    'split_listed_out_of_order': Variant(split_listed_out_of_order),
    'split_4_sqlite3_v5': Variant(split(4, 'sqlite3', version=5)),
    # --- rosbag2 compression ---
    'zstd_file_mcap': Variant(file_compressed('mcap'), doc='*_0.mcap.zstd, FILE'),
    'zstd_file_sqlite3': Variant(file_compressed('sqlite3'), doc='*_0.db3.zstd, FILE'),
    'zstd_message_mcap': Variant(message_compressed('mcap'), doc='MESSAGE'),
    'zstd_message_sqlite3': Variant(message_compressed('sqlite3'), doc='MESSAGE'),
    'zstd_file_rosbags': Variant(rosbags_dir('mcap', 9, 'file'), doc="rosbags' 'file'"),
    'zstd_message_rosbags': Variant(rosbags_dir('sqlite3', 9, 'message')),
    'zstd_file_split_killed': Variant(split(3, compress='FILE', metadata=False,
                                            leave_last_uncompressed=True),
                                      warns=('metadata.yaml missing',),
                                      doc='last file not compressed yet, no metadata'),
    'zstd_file_v4_prefixed_path': Variant(file_compressed('sqlite3', prefixed_v4=True)),
    'compression_lz4_refused': Variant(unknown_compression, refusal="format 'lz4'"),
    # --- names ---
    'type_names_without_msg': Variant(mcap_dir(type_names=NO_MSG)),
    'dds_type_names': Variant(sqlite_dir(type_names=DDS)),
    'extra_tf_topic_not_installed': Variant(transformed(with_tf, rosbags_dir())),
    'namespaced_topics': Variant(transformed(lambda r: namespaced(r, 'tractor'), mcap_dir()),
                                 args=('--namespace', 'tractor')),
    # --- several joints in one JointState ---
    'four_joints_refused': Variant(
        transformed(lambda r: with_joints(r, FOUR, (1.3, 1.3, 1.0, 1.0)), mcap_dir()),
        refusal='differ by more than 1%', doc='front and rear wheels, no --joint'),
    'four_joints_rear_selected': Variant(
        transformed(lambda r: with_joints(r, FOUR, (1.3, 1.3, 1.0, 1.0)), mcap_dir()),
        args=('--joint', ','.join(REAR))),
    'two_rear_joints_agree': Variant(
        transformed(lambda r: with_joints(r, REAR, (1.0, 1.0)), mcap_dir())),
}
