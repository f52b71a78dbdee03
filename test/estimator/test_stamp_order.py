"""The order in which ``estimate`` and ``map`` (``estimator.offline``) hand a bag's messages
to the core: header-stamp order through a reorder buffer of ``reorder_horizon_s``.  The
batched implementation (``_stamp_batches``, on the reader's lists) against the rule written
out as a plain heap, one message at a time (the implementation before issue 23's speed-up),
on streams with jitter, equal stamps, zero and big-endian stamps (log time), and late
messages anywhere, list boundaries included; the vectorised header stamps against
``_stamp_of``."""
import heapq
import random
import struct

import pytest

from tire_traction.bagio.reader import RawMessage
from tire_traction.estimator import offline

H = 10_000_000_000          # the default horizon, 10 s [ns]


def _cdr(stamp_ns: int, big_endian: bool = False) -> bytes:
    sec, nsec = divmod(stamp_ns, 1_000_000_000)
    if big_endian:
        return b'\x00\x00\x00\x00' + struct.pack('>iI', sec, nsec) + b'x'
    return b'\x00\x01\x00\x00' + struct.pack('<iI', sec, nsec) + b'payload'


class _Bag:
    """The reader's ``message_lists``: lists of ``B`` messages (a chunk each)."""

    def __init__(self, msgs):
        self.msgs = msgs

    def message_lists(self, topics):
        for i in range(0, len(self.msgs), B):
            b = self.msgs[i:i + B]
            yield [m.topic for m in b], [m.log_time_ns for m in b], [m.data for m in b]


def _reference(msgs, horizon):
    """The rule: after each message, release everything stamped more than ``horizon``
    before the newest stamp, smallest (stamp, log time, read order) first."""
    heap, out = [], []
    late = 0
    newest = None
    for seq, m in enumerate(msgs):
        d = m.data
        if len(d) >= 12 and d[0] == 0 and d[1] == 1:
            sec, nsec = struct.unpack_from('<iI', d, 4)
            st = sec * 1_000_000_000 + nsec or m.log_time_ns
        else:
            st = m.log_time_ns
        if newest is not None and st < newest - horizon:
            late += 1
        newest = st if newest is None else max(newest, st)
        heapq.heappush(heap, (st, m.log_time_ns, seq, m.topic, m.data))
        while heap and heap[0][0] < newest - horizon:
            out.append(heapq.heappop(heap))
    while heap:
        out.append(heapq.heappop(heap))
    return out, late


def _stream(n, seed, late_at=(), jitter_s=3.0, zero_every=0, big_every=0, dup_every=0):
    """n messages on three topics, 100 per second of log time, stamps jittered by up to
    ``jitter_s`` (within the horizon), some stamps 0 or big-endian (log time used), some
    repeated; the messages at ``late_at`` stamped 15 s back (later than the buffer)."""
    rng = random.Random(seed)
    out = []
    for i in range(n):
        log = 1_700_000_000_000_000_000 + i * 10_000_000
        st = log - int(rng.random() * jitter_s * 1e9)
        if dup_every and i % dup_every == 1:
            st = out[-1][1]
        if i in late_at:
            st = log - 15_000_000_000
        big = bool(big_every) and i % big_every == 0
        data = _cdr(0 if zero_every and i % zero_every == 0 else st, big)
        out.append((f'/t{i % 3}', st, RawMessage(f'/t{i % 3}', 'x/msg/Y', log, data)))
    return [m for _, _, m in out]


def _batched(msgs, horizon):
    late = [0]
    got = [x for b in offline._stamp_batches(_Bag(msgs), ['/t0', '/t1', '/t2'], horizon, late)
           for x in b]
    return got, late[0]


B = 4096                    # messages per list (a chunk of the bundled field run: ~6850)


@pytest.mark.parametrize('case', [
    dict(n=3 * B + 17, seed=1),
    dict(n=3 * B + 17, seed=2, jitter_s=0.0),
    dict(n=2 * B, seed=3, zero_every=7, big_every=11, dup_every=5),
    dict(n=3 * B, seed=4, late_at={5, B - 1, B, B + 1, 2 * B + 100}),
    dict(n=3 * B, seed=5, late_at=set(range(B + 10, B + 30)), dup_every=3),
    dict(n=10, seed=6, late_at={3}),
    dict(n=1, seed=7),
])
def test_batches_release_what_the_heap_releases_in_its_order(case):
    msgs = _stream(**case)
    want, want_late = _reference(msgs, H)
    got, late = _batched(msgs, H)
    assert late == want_late >= len(case.get('late_at', ()))   # (a repeat of a late stamp is late)
    assert got == want
    if not want_late:                       # no late message: plain stamp order
        assert got == sorted(got)


def test_a_zero_horizon_is_stamp_order_within_what_has_arrived():
    msgs = _stream(B + 500, seed=8, jitter_s=0.5)
    want, want_late = _reference(msgs, 0)
    got, late = _batched(msgs, 0)
    assert (got, late) == (want, want_late) and late > 0


def test_no_message():
    assert _batched([], H) == ([], 0)


def test_stamp_ordered_feeds_the_same_order():
    msgs = _stream(2 * B + 3, seed=9, late_at={40, B + 2})
    fed = []
    late = offline._stamp_ordered(_Bag(msgs), ['/t0'], fed.append, H)
    assert (fed, late) == _reference(msgs, H)


@pytest.mark.parametrize('in_batch', [True, False])
def test_the_horizon_to_the_nanosecond(in_batch):
    """A stamp exactly ``horizon`` before the newest is in time and waits (released only by a
    newer stamp); one nanosecond older is late.  Both in a batch of their own and among
    others."""
    T = 1_700_000_000_000_000_000

    def m(log, st):
        return RawMessage('/t0', 'x/msg/Y', log, _cdr(st))
    head = [m(T + i, T + i * 1000) for i in range(B - 3 if in_batch else 5)]
    top = head[-1].log_time_ns
    newest = T + (len(head) - 1) * 1000
    tail = [m(top + 1, newest + H), m(top + 2, newest), m(top + 3, newest - 1),
            m(top + 4, newest + H - 1 + 0), m(top + 5, newest + 1), m(top + 6, newest + 2)]
    msgs = head + tail
    want, want_late = _reference(msgs, H)
    got, late = _batched(msgs, H)
    assert (got, late) == (want, want_late)
    assert want_late == 1           # newest - 1 arrives after newest + H: late by 1 ns


def test_equal_stamps_across_a_batch_boundary_keep_log_time_order():
    """A stamp exactly ``horizon`` before the newest waits at the end of a batch: the next
    batch may bring the same stamp with an earlier log time (a bag whose log times go back),
    which goes first."""
    T = 1_700_000_000_000_000_000

    def m(log, st):
        return RawMessage('/t0', 'x/msg/Y', log, _cdr(st))
    n = T + (B - 2) * 1000
    head = [m(T + 10 * i, T + i * 1000) for i in range(B - 1)]      # newest stamp n
    msgs = head + [m(T + 10 * B, n + H),                         # the batch's last message
                   m(T - 5, n), m(T + 10 * B + 1, n + H + 1)]
    want, want_late = _reference(msgs, H)
    got, late = _batched(msgs, H)
    assert (got, late) == (want, want_late) and late == 0
    i = [x[1] for x in got].index(T - 5)
    assert got[i + 1][1] == head[-1].log_time_ns          # same stamp, later log time after


def test_stamps_of_a_batch_are_stamp_of_each():
    """The vectorised header stamps against ``_stamp_of`` one message at a time: short
    data, big-endian, zero and negative stamps, the largest seconds, empty data, and log
    times beyond the signed 64-bit range (the plain path)."""
    datas = [_cdr(1_700_000_000_123_456_789), b'', b'\x00\x01\x00\x00' + bytes(7),
             _cdr(5, big_endian=True), _cdr(0), b'\x00\x01\x00\x00' + struct.pack(
                 '<iI', -3, 999_999_999), b'\x00\x01\x00\x00' + struct.pack(
                 '<iI', 2**31 - 1, 2**32 - 1) + b'tail', b'\x00\x01' + bytes(10),
             b'\x01\x01\x00\x00' + struct.pack('<iI', 7, 7)]
    logs = [10 + i for i in range(len(datas))]
    want = [offline._stamp_of(d, t) for d, t in zip(datas, logs)]
    assert offline._stamps(datas, logs) == want
    assert want[1:5] == [11, 12, 13, 14] and want[5] == -2_000_000_001
    big = [2**64 - 1 - i for i in range(len(datas))]
    assert offline._stamps(datas, big) == [offline._stamp_of(d, t) for d, t in zip(datas, big)]
    assert offline._stamps([], []) == []
