"""The pairing engine (estimator/pairing.py) on its own: :func:`value_at`'s values, offsets
and marks, and the engine's queues, counters and newest stamp, against values worked out by
hand from the rule in docs/node.md ("Alignment").  The core tests (test_core.py) check the
same rules through whole runs; these pin the edges a run rarely meets (a gap of exactly the
span, a stamp exactly one tolerance or one second ahead, outputs queued out of stamp order,
future-stamped samples), which the full mutation run of ``mutation/core.toml`` showed
unpinned.  Stamps in ns; S = 1 s."""
from tire_traction.estimator.diagnostics import InputCounters, PairingCounters
from tire_traction.estimator.inputs import INPUT_SIGNALS, INPUTS
from tire_traction.estimator.pairing import (AFTER, FUTURE_NS, NONE, WAIT, PairingEngine,
                                             Series, value_at)
from tire_traction.signals import Signal

S = 1_000_000_000
MS = 1_000_000


class Owner:
    used = 0


def series(*points):
    s = Series(Owner())
    for t, v in points:
        s.add(t, v)
    return s


# ----------------------------------------------------------------------------- value_at
def test_value_at_exact_before_and_waiting():
    s = series((100 * MS, 1.0), (200 * MS, 2.0))
    assert value_at(s, 200 * MS, 20 * MS, 500 * MS) == (2.0, 0)          # exact: offset 0
    assert s.u == [False, True] and s.inp.used == 1
    s = series((100 * MS, 1.0), (200 * MS, 2.0))
    # before the first sample, within the tolerance: the first (not the last) sample
    assert value_at(s, 90 * MS, 20 * MS, 500 * MS) == (1.0, 10 * MS)
    assert s.u == [True, False]
    # before the first, beyond the tolerance: AFTER with offset 0, nothing marked
    assert value_at(s, 50 * MS, 20 * MS, 500 * MS) == (AFTER, 0) and s.inp.used == 1
    assert value_at(s, 201 * MS, 20 * MS, 500 * MS) == (WAIT, 0)         # nothing at/after t
    assert value_at(series(), 1, 20 * MS, 500 * MS) == (WAIT, 0)


def test_value_at_interpolates_up_to_a_gap_of_exactly_the_span():
    span = 200 * MS
    s = series((100 * MS, 1.0), (300 * MS, 3.0))                      # gap == span
    assert value_at(s, 150 * MS, 10 * MS, span) == (1.5, 50 * MS)     # offset: the nearer
    assert value_at(s, 250 * MS, 10 * MS, span) == (2.5, 50 * MS)
    assert value_at(s, 130 * MS, 10 * MS, span) == (1.3, 30 * MS)
    assert s.u == [True, True]
    w = series((100 * MS, (2.0, 10.0)), (300 * MS, (4.0, 30.0)))       # tuples element-wise
    assert value_at(w, 200 * MS, 10 * MS, span) == ((3.0, 20.0), 100 * MS)
    # one ns wider than the span: the nearest sample within the tolerance, else NONE
    g = series((100 * MS, 1.0), (300 * MS + 1, 3.0))
    assert value_at(g, 105 * MS, 10 * MS, span) == (1.0, 5 * MS)
    assert value_at(g, 200 * MS, 10 * MS, span) == (NONE, 0)


def test_value_at_across_a_wide_gap_takes_the_nearer_sample_within_the_tolerance():
    tol, span = 10 * MS, 200 * MS
    pts = ((0, 0.5), (100 * MS, 1.0), (400 * MS, 3.0), (500 * MS, 4.0))   # 100..400: wide

    def at(t):
        s = series(*pts)
        v = value_at(s, t, tol, span)
        return v, [i for i, u in enumerate(s.u) if u]
    assert at(110 * MS) == ((1.0, 10 * MS), [1])           # exactly one tolerance after
    assert at(390 * MS) == ((3.0, 10 * MS), [2])           # exactly one tolerance before
    assert at(395 * MS) == ((3.0, 5 * MS), [2])
    assert at(111 * MS) == ((NONE, 0), [])
    assert at(389 * MS) == ((NONE, 0), [])
    wide = ((100 * MS, 1.0), (100 * MS + 2 * tol + span, 3.0))
    s = series(*wide)                                      # midway, both one tolerance
    assert value_at(s, 100 * MS + tol + span // 2, tol + span // 2, span) == \
        (1.0, tol + span // 2) and s.u == [True, False]   # a tie: the earlier sample
    first = series((100 * MS, 1.0), (150 * MS, 2.0), (190 * MS, 9.0))
    assert value_at(first, 90 * MS, tol, span) == (1.0, tol)   # before, exactly tol
    assert first.u == [True, False, False]


# ----------------------------------------------------------------------------- the engine
class Rig:
    """A pairing engine with the ground speed as the reference, tolerance 50 ms, span
    200 ms, jump threshold 5 s, horizon 10 s; what it hands the mode is recorded."""

    def __init__(self):
        self.inputs = [InputCounters(k, k, 0.0) for k in INPUTS]
        self.eng = PairingEngine(self.inputs, list(INPUT_SIGNALS), True, lambda: 0.0,
                                 PairingCounters())
        self.pairs, self.settled = [], []
        self.eng.connect(lambda t, v, w, rx: self.pairs.append((t, v, w)),
                         lambda item, f: self.settled.append((item[0], f)),
                         lambda items: None, lambda: None)
        self.eng.configure(0.05, 0.2, 5.0, 10.0)

    def feed(self, sig, t, v, rx=None):
        eng = self.eng
        eng.intake(eng.inputs[sig], sig, t, v, t + MS if rx is None else rx)
        return self

    def inp(self, sig):
        return self.eng.inputs[sig]


def test_newest_stamp_skips_future_stamped_samples():
    r = Rig().feed(Signal.GROUND, 10 * S, 1.5)
    assert r.eng.newest == 10 * S
    r.feed(Signal.WHEEL, 30 * S, (2.0, 0.0), rx=10 * S + 2 * MS)     # 20 s ahead: future
    assert r.inp(Signal.WHEEL).future == 1 and r.eng.newest == 10 * S
    r.feed(Signal.WHEEL, 10 * S + 500 * MS, (2.0, 0.0), rx=10 * S + 501 * MS)
    assert r.eng.newest == 10 * S + 500 * MS
    # received 1 ms *before* its stamp: not a future stamp (those are > 1 s ahead)
    r.feed(Signal.FORCE, 11 * S, 3000.0, rx=11 * S - MS)
    assert r.eng.newest == 11 * S and r.inp(Signal.FORCE).future == 0


def test_future_boundary_and_pre_jump_boundary_are_inclusive_of_the_allowed_side():
    r = Rig()
    r.feed(Signal.FORCE, 5 * S + FUTURE_NS, 1.0, rx=5 * S)          # exactly 1 s ahead: ok
    assert r.inp(Signal.FORCE).future == 0 and r.eng.newest == 6 * S
    r.feed(Signal.FORCE, 7 * S + FUTURE_NS + 1, 1.0, rx=7 * S)      # 1 ns more: future
    assert r.inp(Signal.FORCE).future == 1
    r.eng.clock_jump(100 * S, 'test')
    r.feed(Signal.GROUND, 100 * S + 5 * S, 1.5, rx=100 * S)         # exactly the threshold
    assert r.inp(Signal.GROUND).pre_jump_dropped == 0
    r.feed(Signal.WHEEL, 100 * S + 5 * S + 1, (2.0, 0.0), rx=100 * S)   # beyond: old line
    assert r.inp(Signal.WHEEL).pre_jump_dropped == 1
    assert r.eng.series[Signal.WHEEL].t == [] and r.eng.unpaired["reference"] == 1
    # the ground speed is on the new time line now (its 105 s, 5 s ahead of its receipt,
    # was kept as a future stamp): a later far stamp is one more future stamp, not dropped
    assert r.inp(Signal.GROUND).future == 1
    r.feed(Signal.GROUND, 200 * S, 1.5, rx=100 * S + 100 * MS)
    assert r.inp(Signal.GROUND).pre_jump_dropped == 0 and r.inp(Signal.GROUND).future == 2


def test_a_reference_waiting_is_paired_by_the_partner_sample_at_its_stamp():
    r = Rig().feed(Signal.WHEEL, 10 * S, (2.0, 0.0))
    r.feed(Signal.GROUND, 10 * S + 100 * MS, 1.4)                   # waits for the wheel
    r.feed(Signal.GROUND, 10 * S + 150 * MS, 1.6)
    assert r.pairs == []
    r.feed(Signal.WHEEL, 10 * S + 100 * MS, (3.0, 0.0))             # exactly the first's
    assert r.pairs == [(10 * S + 100 * MS, 1.4, (3.0, 0.0))]       # paired now, not later
    r.feed(Signal.WHEEL, 10 * S + 200 * MS, (4.0, 0.0))
    assert r.pairs[1] == (10 * S + 150 * MS, 1.6, (3.5, 0.0))


def test_a_future_stamped_partner_settles_only_the_references_at_its_own_stamp():
    """References at 10.10, 10.20 (a glitch: received 2 s before its stamp, future), 10.30
    and 10.40 s wait (the wheel's last in-order stamp is 10.00 s); a wheel sample stamped
    exactly 10.20 s, future too, settles the reference at 10.20 s alone; the others keep
    their order and are paired when the wheel catches up."""
    r = Rig().feed(Signal.WHEEL, 10 * S, (2.0, 0.0))
    r.feed(Signal.GROUND, 10 * S + 100 * MS, 1.1)
    r.feed(Signal.GROUND, 10 * S + 200 * MS, 1.2, rx=8 * S)
    assert r.inp(Signal.GROUND).future == 1
    r.feed(Signal.GROUND, 10 * S + 300 * MS, 1.3)
    r.feed(Signal.GROUND, 10 * S + 400 * MS, 1.4)
    r.feed(Signal.WHEEL, 10 * S + 200 * MS, (5.0, 0.0), rx=8 * S)
    assert r.inp(Signal.WHEEL).future == 1
    assert r.pairs == [(10 * S + 200 * MS, 1.2, (5.0, 0.0))]
    r.feed(Signal.WHEEL, 10 * S + 400 * MS, (7.0, 0.0))
    assert r.pairs[1:] == [(10 * S + 100 * MS, 1.1, (3.5, 0.0)),   # 2.0 .. 5.0, halfway
                           (10 * S + 300 * MS, 1.3, (6.0, 0.0)),   # 5.0 .. 7.0, halfway
                           (10 * S + 400 * MS, 1.4, (7.0, 0.0))]


def test_the_force_queue_stays_in_stamp_order_and_counts_what_finds_no_force():
    r = Rig().feed(Signal.FORCE, 10 * S, 100.0)
    assert r.eng.force_at((10 * S + 120 * MS, 1.0)) is WAIT        # queued out of order
    assert r.eng.force_at((10 * S + 60 * MS, 1.0)) is WAIT
    r.feed(Signal.FORCE, 10 * S + 100 * MS, 200.0)                  # covers 10.06 s only
    assert r.settled == [(10 * S + 60 * MS, 160.0)]
    assert r.inp(Signal.FORCE).unmatched == 0
    # the next force 300 ms later: wider than the span, 10.12 s is 20 ms from 10.10 s
    r.feed(Signal.FORCE, 10 * S + 400 * MS, 300.0)
    assert r.settled[1] == (10 * S + 120 * MS, 200.0)
    # a stamp 150 ms from both neighbours of a wide gap: no force, counted once
    assert r.eng.force_at((10 * S + 250 * MS, 1.0)) is NONE
    assert r.inp(Signal.FORCE).unmatched == 1
    assert r.eng.force_at((10 * S + 400 * MS, 1.0)) == 300.0        # found: not counted
    assert r.inp(Signal.FORCE).unmatched == 1
    # three queued: the third between the other two goes between them
    q = Rig().feed(Signal.FORCE, 10 * S, 100.0)
    for ms in (50, 120, 80):
        assert q.eng.force_at((10 * S + ms * MS, 1.0)) is WAIT
    q.feed(Signal.FORCE, 10 * S + 100 * MS, 200.0)
    assert q.settled == [(10 * S + 50 * MS, 150.0), (10 * S + 80 * MS, 180.0)]


def test_a_queued_output_whose_force_never_comes_near_is_settled_with_none_once():
    r = Rig().feed(Signal.FORCE, 10 * S, 100.0)
    assert r.eng.force_at((10 * S + 300 * MS, 1.0)) is WAIT
    # the next force comes 2 s later: 10.30 s is 1.7 s before it and 0.3 s after 10.0 s
    r.feed(Signal.FORCE, 12 * S, 500.0)
    assert r.settled == [(10 * S + 300 * MS, NONE)]
    assert r.inp(Signal.FORCE).unmatched == 1
    # a queued output before the only force sample, beyond the tolerance (AFTER at first)
    q = Rig().feed(Signal.GROUND, 9 * S, 1.0)
    assert q.eng.force_at((10 * S, 1.0)) is WAIT
    q.feed(Signal.FORCE, 11 * S, 100.0)
    assert q.settled == [(10 * S, NONE)] and q.inp(Signal.FORCE).unmatched == 1


def test_a_future_stamped_force_does_not_settle_the_outputs_before_it():
    r = Rig().feed(Signal.FORCE, 10 * S, 100.0)
    assert r.eng.force_at((10 * S + 100 * MS, 1.0)) is WAIT
    r.feed(Signal.FORCE, 20 * S, 900.0, rx=10 * S + 2 * MS)          # 10 s ahead: future
    assert r.settled == []
    r.feed(Signal.FORCE, 10 * S + 200 * MS, 300.0)
    assert r.settled == [(10 * S + 100 * MS, 200.0)]
    # and one stamped exactly at a queued output's stamp settles that output at once
    assert r.eng.force_at((25 * S, 1.0)) is WAIT
    r.feed(Signal.FORCE, 25 * S, 700.0, rx=10 * S + 300 * MS)
    assert r.settled[-1] == (25 * S, 700.0)
    # an output at the stamp of a future-stamped force that came first: settled at once
    assert r.eng.force_at((20 * S, 1.0)) == 900.0


def test_the_offset_ring_holds_the_last_offsets_of_every_pair():
    """RING + 40 pairs, each reference 5 ms after a wheel sample and 5 ms before the next:
    every slot of the offsets ring holds 5 ms (the diagnostics' offset statistics read it)."""
    from tire_traction.estimator.diagnostics import RING
    r = Rig()
    for k in range(RING + 41):
        t = 10 * S + k * 10 * MS
        r.feed(Signal.WHEEL, t, (2.0, 0.0))
        if k:
            r.feed(Signal.GROUND, t - 5 * MS, 1.5)
    c = r.eng.counters
    assert len(r.pairs) == RING + 40 and c.off_n == RING
    assert list(c.offsets) == [0.005] * RING
