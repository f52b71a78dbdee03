"""The estimation core's soil identification and slip advice (docs/identification.md §10)
through the core's public interface only (``EstimatorCore`` fed CDR bytes, its outputs,
``statuses``, ``propose`` / ``apply``, ``finish``), on short synthetic runs whose pass ends
are placed where the release rule's terms matter; the expected stamps, counts and words
written out from the documented rules.

The run (helpers.runs.run_arrays, the messages serialized by rosbags): pass 1 working from
10 s to 37.5 s, a 4 s turn, pass 2 from 41.5 s to 55.5 s, a 4 s turn (stamps from
T0 = 1 700 000 000 s, a multiple of 10 s).  Pass 1's last working sample e1 = 37.49 s: its
estimate takes effect at the first multiple of 10 s at least max_gap_s (2) +
reorder_horizon_s (10) + 1 s = 13 s after it: 60 s (12 s would give 50 s).  The segmenter
closes pass 1 when the stamps reach 50 s (e1 + 2 s settled 10 s behind the newest stamp),
before 60 s: it is pending.  Pass 2 (e2 = 55.49 s, its stamp 70 s) is still open when the
inputs end (59.49 s): ``finish`` closes it and releases both, with their stamps, in stamp
order.
"""
import pytest

from helpers import cdr
from helpers.core_run import CoreRun
from helpers.runs import S, run_arrays
from tire_traction.config import defaults
from tire_traction.estimator.outputs import LEVEL_STALE, OUTPUTS

T0 = 1_700_000_000 * S
TWO_PASSES = [(27.5, 3000.0, 0.10, 1.5), (14.0, 4000.0, 0.20, 1.5)]
THREE_PASSES = TWO_PASSES + [(20.0, 3500.0, 0.15, 1.5)]
CLOCK = 1000.0                       # the caller's clock [s], held (the advice's staleness)
LATENCY = 1_000_000                  # receipt = stamp + 1 ms


def release_stamp(end_ns):
    """docs/identification.md §10: the first multiple of 10 s at least 13 s after ``end``."""
    return -(-(end_ns + 13 * S) // (10 * S)) * (10 * S)


def synthetic(passes, turn_s=4.0, force_noise=50.0):
    """(kind, CDR, stamp) of a run_arrays run, in stamp order (wheel 50 Hz, ground 20 Hz,
    force 100 Hz)."""
    a = run_arrays(passes, turn_s=turn_s, rates=(100, 50, 20), seed=3, force_noise=force_noise)
    out = [('w', cdr.joint_state(int(t) + T0, float(w)), int(t) + T0)
           for t, w in zip(a['wheel_t'], a['wheel_rad_s'])]
    out += [('g', cdr.twist(int(t) + T0, float(v)), int(t) + T0)
            for t, v in zip(a['ground_t'], a['ground_m_s'])]
    out += [('f', cdr.wrench(int(t) + T0, float(f)), int(t) + T0)
            for t, f in zip(a['force_t'], a['force_n'])]
    out.sort(key=lambda m: (m[2], m[0]))
    return out, a


class Run(CoreRun):
    """A core fed in stamp order (receipt = stamp + 1 ms) with the caller's clock held."""

    def __init__(self, **extra):
        super().__init__({**defaults(), **extra}, OUTPUTS, clock_s=CLOCK)

    def feed(self, msgs):
        return super().feed(msgs, LATENCY)

    def status(self, name, now=CLOCK):
        return {s.name: s for s in self.core.statuses(now)}[name]


def _values(status):
    return dict(status.values)


def _end_of_pass(a, start_s, end_s):
    """The last force stamp in [start, end) s of the run: the pass's last working sample."""
    t = a['force_t']
    return int(t[(t >= start_s * S) & (t < end_s * S)][-1]) + T0


@pytest.fixture(scope='module')
def two():
    return synthetic(TWO_PASSES)


@pytest.fixture(scope='module')
def three():
    return synthetic(THREE_PASSES)


def test_two_pending_estimates_are_released_at_their_stamps_in_order(two):
    msgs, a = two
    e1, e2 = _end_of_pass(a, 10.0, 37.5), _end_of_pass(a, 41.5, 55.5)
    assert (release_stamp(e1), release_stamp(e2)) == (T0 + 60 * S, T0 + 70 * S)
    run = Run(**{'identify.enabled': True})
    st = _values(run.status('soil identification'))
    assert (st['in_effect_from_stamp'], st['pending'], st['releases']) == ('', '0', '0')
    run.feed(msgs)
    assert run.out['soil_estimate'] == []               # pass 1 waits for its stamp, 60 s
    st = _values(run.status('soil identification'))
    assert (st['in_effect_from_stamp'], st['pending'], st['releases'],
            st['late_releases']) == ('', '1', '0', '0')
    end_rx = T0 + 99 * S                                # a receipt no input had
    run.core.finish(end_rx)
    rel = run.out['soil_estimate']
    assert [(r[0], r[1]) for r in rel] == [(T0 + 60 * S, end_rx), (T0 + 70 * S, end_rx)]
    passes = [dict(zip(r[2], r[3]))['passes'] for r in rel]
    assert [dict(zip(r[2], r[3]))['determined'] for r in rel] == [0.0, 0.0]
    st = _values(run.status('soil identification'))
    assert (st['in_effect_from_stamp'], st['pending'], st['releases'], st['late_releases'],
            st['passes_seen']) == (f'{(T0 + 70 * S) * 1e-9:.3f}', '0', '2', '0', '2')
    assert passes == [0.0, 0.0]            # undetermined: no pass used by a fit yet


@pytest.mark.parametrize('period_s, stale_timeout_s, stale_s', [(2.0, 0.5, 6.0),
                                                                (1.0, 10.0, 10.0)])
def test_the_advice_counts_its_periods_and_goes_stale_after_the_documented_time(
        two, period_s, stale_timeout_s, stale_s):
    """One advice per closed ``advice.period_s`` of stamp time that had a valid slip (the
    newest period is still open at the end); the status is STALE once no advice came for
    max(3 periods, stale_timeout_s) of the caller's clock, not at exactly that time."""
    msgs, _ = two
    run = Run(**{'advice.enabled': True, 'advice.period_s': period_s,
                 'stale_timeout_s': stale_timeout_s}).feed(msgs)
    run.core.finish(msgs[-1][2] + LATENCY)
    P = int(period_s * S)
    periods = {t // P for t, *_ in run.out['slip']}
    n = len(periods) - 1
    assert n == len(run.out['optimal_slip']) > 20
    st = run.status('slip advice', CLOCK + stale_s)
    assert st.level != LEVEL_STALE and _values(st)['advices'] == str(n)
    st = run.status('slip advice', CLOCK + stale_s + 0.25)
    assert st.level == LEVEL_STALE
    assert st.message.startswith(f'no slip advice for {stale_s + 0.25:.1f} s')


def test_an_advice_change_leaves_the_estimate_an_identify_change_leaves_the_advice(three):
    """Live changes (propose / apply) mid-run: an ``advice.*`` change (at 65 s) does not
    refit (no ~/soil_estimate); an ``identify.*`` change (at 72 s) refits at once (one
    ~/soil_estimate, stamped with the newest input stamp) and keeps the advice's open
    periods: every period from the one after the advice change on is advised (the newest
    one, still open at the end, aside)."""
    msgs, _ = three
    c1 = next(i for i, m in enumerate(msgs) if m[2] >= T0 + 65 * S)
    c2 = next(i for i, m in enumerate(msgs) if m[2] >= T0 + 72 * S)
    run = Run(**{'identify.enabled': True, 'advice.enabled': True})
    run.feed(msgs[:c1])
    assert [r[0] for r in run.out['soil_estimate']] == [T0 + 60 * S]
    core = run.core
    core.apply(core.propose({'advice.slip_high_margin_pct': 2.0}))
    assert len(run.out['soil_estimate']) == 1
    assert _values(run.status('soil identification'))['releases'] == '1'
    run.feed(msgs[c1:c2])
    assert [r[0] for r in run.out['soil_estimate']] == [T0 + 60 * S, T0 + 70 * S]
    core.apply(core.propose({'identify.window_s': 1000.0}))
    assert [r[0] for r in run.out['soil_estimate']] == [T0 + 60 * S, T0 + 70 * S,
                                                        msgs[c2 - 1][2]]
    run.feed(msgs[c2:])
    run.core.finish(msgs[-1][2] + LATENCY)
    periods = sorted({t // S for t, *_ in run.out['slip'] if t >= T0 + 66 * S})
    advised = {t // S for t, *_ in run.out['optimal_slip']}
    assert (T0 + 72 * S) // S in periods
    assert set(periods[:-1]) <= advised


def test_an_undetermined_estimate_advises_with_the_configured_soil(three):
    """Until the estimate is determined (3 passes for 2 parameters) the advice is that of
    the configured values, and says so; the released estimates do not change it."""
    msgs, _ = three
    cut = next(i for i, m in enumerate(msgs) if m[2] >= T0 + 75 * S)
    run = Run(**{'identify.enabled': True, 'advice.enabled': True}).feed(msgs[:cut])
    assert [r[0] for r in run.out['soil_estimate']] == [T0 + 60 * S, T0 + 70 * S]
    st = run.status('slip advice')
    assert st.message.startswith('slip ') and 'with the configured soil values' in st.message
    assert 'on this soil' not in st.message


def test_without_identification_the_advice_counts_500_n_as_working():
    """advice on, identify off: the working share counts the measured forces at or above
    500 N (the segmenter's default force_threshold_n, docs/identification.md), so a draft
    of exactly 500 N is working."""
    msgs, _ = synthetic([(20.0, 500.0, 0.10, 1.5)], turn_s=3.0, force_noise=0.0)
    cut = next(i for i, m in enumerate(msgs) if m[2] >= T0 + 25 * S)
    run = Run(**{'advice.enabled': True}).feed(msgs[:cut])
    assert 'soil identification' not in {st.name for st in run.core.statuses(CLOCK)}
    during = [f for t, _, f in run.out['measured_net_traction'] if T0 + 11 * S < t < T0 + 25 * S]
    assert during and set(during) == {500.0}
    st = run.status('slip advice')
    assert st.message.startswith('slip '), st.message
    assert _values(st)['state'] != 'not working'
