"""The ROS-free estimation core: pairing by stamps (interpolation, order independence),
counters of used / unused samples, clock jumps, late sensors, the slip rules.  Messages are
serialized by rosbags (test/helpers/cdr.py), not by the package."""
import math
import random

import pytest

from helpers import cdr
from helpers.core_run import CoreRun
from tire_traction.analysis.slip import slip_ratio
from tire_traction.config import build_model, defaults
from tire_traction.estimator.outputs import LEVEL_OK, LEVEL_WARN

S = 1_000_000_000
R = 0.79
KEYS = ('slip', 'predicted_net_traction', 'predicted_efficiency', 'measured_net_traction',
        'measured_efficiency')


class Run(CoreRun):
    """A core and what it emitted (:class:`helpers.core_run.CoreRun`); events
    (kind, bytes, receipt_ns)."""

    def __init__(self, **params):
        super().__init__(params, KEYS)

    def by_stamp(self, key, i=2):
        return {a[0]: a[i] for a in self.out[key]}


def streams(t0=100 * S, seconds=3.0, wheel_hz=100.0, ground_hz=20.0, force_hz=250.0,
            omega=lambda t: 2.0 + 0.5 * t, v=lambda t: 1.45 + 0.1 * t,
            force=lambda t: 3000.0 + 400.0 * math.sin(3 * t), torque=None,
            offsets=(0.0, 0.0037, 0.0011), latency_s=(0.002, 0.004, 0.001)):
    """Three sensors at their own rates and phase offsets; each a list of (kind, bytes, rx)
    in stamp order; ``omega(t)``, ``v(t)``, ``force(t)`` with t in s from t0."""
    out = []
    for kind, hz, off, lat in (('w', wheel_hz, offsets[0], latency_s[0]),
                               ('g', ground_hz, offsets[1], latency_s[1]),
                               ('f', force_hz, offsets[2], latency_s[2])):
        ev = []
        n = int(seconds * hz)
        for i in range(n):
            ts = i / hz + off
            t = t0 + int(round(ts * 1e9))
            if kind == 'w':
                data = cdr.joint_state(t, omega(ts), None if torque is None else torque(ts))
            elif kind == 'g':
                data = cdr.twist(t, v(ts))
            else:
                data = cdr.wrench(t, force(ts))
            ev.append((kind, data, t + int(lat * 1e9)))
        out.append(ev)
    return out


def interleave(queues, rng):
    """A random interleaving that keeps each queue's order."""
    queues = [list(q) for q in queues]
    out = []
    while queues:
        q = rng.choice(queues)
        out.append(q.pop(0))
        if not q:
            queues.remove(q)
    return out


def by_receipt(queues):
    return sorted((e for q in queues for e in q), key=lambda e: e[2])


def test_outputs_do_not_depend_on_how_the_topics_interleave():
    """The same stamped inputs, delivered in 20 different interleavings of the three topics:
    every output (stamp and values) is identical.  Pairing by arrival order would not be."""
    qs = streams()
    ref = Run().feed(by_receipt(qs)).out
    assert len(ref['slip']) == 60 and len(ref['measured_net_traction']) == 60
    rng = random.Random(3)
    for _ in range(20):
        got = Run().feed(interleave(qs, rng)).out
        for k in KEYS:      # same stamps, same values, same order (receipt times differ)
            assert [(a[0],) + a[2:] for a in got[k]] == [(a[0],) + a[2:] for a in ref[k]], k


def test_ramp_with_known_slip_is_exact_by_interpolation():
    """An accelerating wheel (omega linear in time, 100 Hz) and a radar (20 Hz, 3.7 ms out of
    phase) with a true slip of 0.2 at every instant: the interpolated wheel speed at the
    ground stamp gives the true slip to rounding.  The nearest sample instead (the old rule)
    is up to half a wheel period off: slip errors of ~1e-3 on this ramp."""
    s_true = 0.2
    omega = lambda t: 1.0 + 4.0 * t
    v = lambda t: omega(t) * R * (1 - s_true)
    run = Run().feed(by_receipt(streams(omega=omega, v=v)))
    slips = [a[2] for a in run.out['slip']]
    assert len(slips) == 60
    assert max(abs(s - s_true) for s in slips) < 1e-9
    # the nearest-sample rule on the same data: the error this rule avoids
    nearest = []
    for a in run.out['slip']:
        tg = (a[0] - 100 * S) / 1e9
        tw = round(tg * 100) / 100
        nearest.append(slip_ratio(omega(tw), v(tg), R)[0])
    assert max(abs(s - s_true) for s in nearest) > 5e-4


def test_unused_samples_are_counted():
    """100 Hz wheel, 20 Hz radar, 250 Hz load cell: one output per radar sample; every wheel
    and force sample is either used (a bracket of an output) or counted unused."""
    qs = streams(seconds=10.0)
    run = Run().feed(by_receipt(qs))
    c = run.core
    w, g, f = (c.input_stats(k) for k in ('wheel_speed', 'ground_speed', 'drawbar_force'))
    assert (w.count, g.count, f.count) == (1000, 200, 2500)
    assert g.used == len(run.out['slip']) == 200
    # each radar stamp uses 2 wheel samples and 2 force samples (interpolation)
    assert w.used == 400 and f.used == 400
    statuses = {s.name: dict(s.values) for s in c.statuses(now=run.now[0])}
    held_w = 1000 - w.used - w.unused
    held_f = 2500 - f.used - f.unused
    # what is still in the pairing buffers: about 1 s behind the newest radar stamp
    assert 0 <= held_w <= 130 and 0 <= held_f <= 320, (held_w, held_f)
    assert w.unused >= 470 and f.unused >= 1780, (w.unused, f.unused)
    assert statuses['input wheel_speed']['unused'] == w.unused
    assert statuses['input drawbar_force']['used'] == 400


def test_late_stamping_sensor_is_warned():
    """A radar whose stamps are 150 ms behind the others' (same receipt latency otherwise):
    all inputs received, but /diagnostics warns about that input's stamp offset."""
    qs = streams(latency_s=(0.002, 0.152, 0.001))
    run = Run().feed(by_receipt(qs))
    st = {s.name: s for s in run.core.statuses(now=run.now[0])}
    assert st['input ground_speed'].level == LEVEL_WARN
    assert '151 ms later than the other inputs' in st['input ground_speed'].message
    assert st['input wheel_speed'].level == LEVEL_OK
    assert float(dict(st['input ground_speed'].values)['latency_median_s']) == \
        pytest.approx(0.152, abs=1e-6)
    ok = Run().feed(by_receipt(streams()))
    assert all(s.level == LEVEL_OK for s in ok.core.statuses(now=ok.now[0])
               if s.name.startswith('input'))


def test_clock_jump_back_never_pairs_across():
    """A run that restarts its clock (a bag played in a loop: the same stamps again): the
    jump is detected, counted, reported, and every output after it pairs only samples of
    the new time line (slip 0.25 after, 0.0625 never)."""
    before = streams(t0=100 * S, seconds=4.0, omega=lambda t: 2.0, v=lambda t: 2.0 * R * 0.9375)
    after = streams(t0=100 * S, seconds=4.0, omega=lambda t: 2.0, v=lambda t: 2.0 * R * 0.75)
    rx_shift = 10 * S
    after = [[(k, d, rx + rx_shift) for k, d, rx in q] for q in after]
    run = Run().feed(by_receipt(before) + by_receipt(after))
    slips = [a[2] for a in run.out['slip']]
    n_before = sum(1 for s in slips if abs(s - 0.0625) < 1e-9)
    n_after = sum(1 for s in slips if abs(s - 0.25) < 1e-9)
    assert n_before + n_after == len(slips)              # nothing paired across the jump
    assert n_before >= 78 and n_after >= 78
    assert run.core.clock_jumps == 1
    st = {s.name: s for s in run.core.statuses(now=run.now[0])}
    assert st['slip'].level == LEVEL_WARN and 'clock jump' in st['slip'].message
    assert dict(st['slip'].values)['clock_jumps'] == 1


def test_clock_jump_declared_by_the_node_callback():
    """clock_jump() (the node's ROS time-jump callback) clears what waits; samples still in
    flight with stamps from before the jump are dropped and counted."""
    run = Run()
    t = 50 * S
    run.feed([('w', cdr.joint_state(t, 2.0), t), ('g', cdr.twist(t, 1.4), t)])
    assert len(run.out['slip']) == 1
    run.core.clock_jump(5 * S)
    run.feed([('w', cdr.joint_state(t + S // 10, 2.0), 5 * S),      # in flight, old time line
              ('w', cdr.joint_state(5 * S, 2.0), 5 * S), ('g', cdr.twist(5 * S, 1.0), 5 * S)])
    assert [a[0] for a in run.out['slip']] == [t, 5 * S]
    assert run.core.input_stats('wheel_speed').pre_jump_dropped == 1
    assert run.core.clock_jumps == 1


def test_one_sensor_resetting_its_clock_alone():
    """Only the radar's stamps go back (it rebooted): after the threshold the core accepts
    its new time line alone (stamp_resets), never pairing it with old wheel samples."""
    qs = streams(seconds=2.0)
    events = by_receipt(qs)
    last_rx = events[-1][2]
    events += [('g', cdr.twist(1 * S + i * 50_000_000, 1.5), last_rx + (i + 1) * 50_000_000)
               for i in range(40)]
    run = Run().feed(events)
    assert run.core.input_stats('ground_speed').stamp_resets == 1
    assert run.core.clock_jumps == 0
    assert all(a[0] >= 100 * S for a in run.out['slip'])


def test_predictions_are_the_models_and_slip_rules_hold():
    m = build_model(defaults())
    run = Run()
    t = 10 * S
    ev = []
    for i, (w, v) in enumerate([(2.0, 1.4), (0.0, 0.0), (2.0, 1.9), (-2.0, -1.5), (2.2, 1.5)]):
        ts = t + i * 100_000_000
        ev += [('w', cdr.joint_state(ts, w, 5000.0), ts), ('g', cdr.twist(ts, v), ts),
               ('f', cdr.wrench(ts, 3000.0), ts)]
    run.feed(ev)
    slips = run.by_stamp('slip')
    assert sorted(slips) == [t, t + 4 * 100_000_000]       # standstill, skid, reversing: none
    c = run.core.status_counts
    assert (c['STANDSTILL'], c['SKID'], c['REVERSING'], c['OK']) == (1, 1, 1, 2)
    for ts, s in slips.items():
        assert run.by_stamp('predicted_net_traction')[ts] == m.predict_one(s)[0]
        assert run.by_stamp('predicted_efficiency')[ts] == m.predict_one(s)[1]
    w, v = 2.2, 1.5
    assert run.by_stamp('measured_efficiency')[t + 4 * 100_000_000] == \
        pytest.approx(3000.0 * v / (5000.0 * w), rel=1e-12)


def test_incompatible_qos_is_counted_and_reported():
    run = Run()
    run.core.count_incompatible_qos('ground_speed', 'reliability')
    run.core.count_incompatible_qos('ground_speed', 'reliability')
    st = {s.name: s for s in run.core.statuses(now=0.0)}['input ground_speed']
    assert 'incompatible' in st.message and 'reliability (2×)' in st.message
    assert dict(st.values)['incompatible_qos'] == 2


def test_parameter_proposal_is_validated_then_applied():
    from tire_traction.errors import ModelError, ParameterError
    run = Run()
    gen = run.core.model_generation
    with pytest.raises(ParameterError):
        run.core.propose({'tyre.deflection_m': 0.5})
    with pytest.raises(ModelError):
        run.core.propose({'model.sinkage_unit': 'm'})
    assert run.core.model_generation == gen                 # nothing applied
    p = run.core.propose({'soil.cohesion_kpa': 18.0})
    assert run.core.model_parameters()['soil.cohesion_kpa'] == 25.0
    run.core.apply(p)
    assert run.core.model_parameters()['soil.cohesion_kpa'] == 18.0
    assert run.core.model_generation == gen + 1


def _single(kind, t, value, effort=None):
    if kind == 'w':
        return ('w', cdr.joint_state(t, value, effort), t)
    if kind == 'g':
        return ('g', cdr.twist(t, value), t)
    return ('f', cdr.wrench(t, value), t)


def test_dropout_nearest_within_tolerance_else_unmatched():
    """Rule cases 3 and 4: a 0.3 s dropout of the 50 Hz wheel (its bracket wider than
    interpolation_span_s): a radar sample within 20 ms of a wheel sample takes that sample's
    value (no interpolation across the gap); one farther from both is unmatched."""
    ms = 1_000_000
    t0 = 100 * S
    wheel = [(t0 + i * 20 * ms, 2.0 + 0.01 * i) for i in range(11)]                  # 0..200 ms
    wheel += [(t0 + 500 * ms + i * 20 * ms, 3.0 + 0.01 * i) for i in range(6)]       # 500..600
    ground = [(t0 + 210 * ms, 1.40), (t0 + 250 * ms, 1.41), (t0 + 330 * ms, 1.42),
              (t0 + 488 * ms, 1.43), (t0 + 560 * ms, 1.44)]
    ev = sorted([_single('w', t, w) for t, w in wheel] + [_single('g', t, v) for t, v in ground],
                key=lambda e: e[2])
    run = Run().feed(ev)
    got = run.by_stamp('slip')
    # 210 ms: nearest wheel 200 ms (10 ms, value 2.10); 488 ms: nearest 500 ms (12 ms, 3.00);
    # 560 ms: inside the second stream, exact sample (3.03); 250 and 330 ms: 50 ms and more
    # from any wheel sample: unmatched
    assert sorted(got) == [t0 + 210 * ms, t0 + 488 * ms, t0 + 560 * ms]
    assert got[t0 + 210 * ms] == slip_ratio(2.10, 1.40, R)[0]
    assert got[t0 + 488 * ms] == slip_ratio(3.00, 1.43, R)[0]
    assert got[t0 + 560 * ms] == slip_ratio(3.03, 1.44, R)[0]
    g = run.core.input_stats('ground_speed')
    assert (g.used, g.unmatched) == (3, 2)
    assert run.core.pairs == 3
    st = {s.name: dict(s.values) for s in run.core.statuses(now=run.now[0])}
    assert st['input ground_speed']['unmatched'] == 2
    # the median distance to the nearest sample used: 10, 12, 0 ms -> 10 ms
    assert float(st['slip']['stamp_offset_median_s']) == pytest.approx(0.010, abs=1e-6)


def test_counters_after_a_known_stream():
    """pairs, per-status counts, slip min / max and the force's unmatched count, exactly."""
    ms = 1_000_000
    t0 = 10 * S
    ev = []
    cases = [(2.0, 1.40), (2.0, 1.20), (0.0, 0.0), (2.0, 1.30), (2.0, 2.5)]   # ok ok stand ok skid
    for i, (w, v) in enumerate(cases):
        t = t0 + i * 100 * ms
        ev += [_single('w', t, w), _single('g', t, v)]
    ev.append(_single('f', t0, 3000.0))                 # only the first output has a force
    ev.append(_single('f', t0 + 20 * ms, 3100.0))
    ev.append(_single('w', t0 + 500 * ms, 2.0))
    run = Run().feed(ev)
    c = run.core
    assert c.pairs == 5
    assert (c.status_counts['OK'], c.status_counts['STANDSTILL'], c.status_counts['SKID']) == \
        (3, 1, 1)
    s = [slip_ratio(2.0, v, R)[0] for v in (1.40, 1.20, 1.30)]
    assert c.slip_min == min(s) and c.slip_max == max(s)
    assert run.by_stamp('measured_net_traction') == {t0: 3000.0}
    # the outputs at 100 and 300 ms wait for a force at or after them: none comes within
    # the run, so they are still waiting, not (yet) unmatched
    assert c.unpaired['force'] == 2
    assert c.input_stats('drawbar_force').unmatched == 0


def test_a_future_stamped_sample_settles_nothing_but_its_own_stamp():
    """A radar sample waiting for the wheel; a wheel sample stamped an hour ahead (a glitch)
    must not settle it (it would be paired with nothing, or with the glitch); the next
    in-order wheel sample settles it by interpolation."""
    ms = 1_000_000
    t0 = 100 * S
    rx = t0
    run = Run()
    run.feed([('w', cdr.joint_state(t0, 2.0), rx), ('g', cdr.twist(t0 + 10 * ms, 1.4), rx),
              ('w', cdr.joint_state(t0 + 3600 * S, 9.0), rx)])
    assert run.out['slip'] == [] and run.core.unpaired['reference'] == 1
    assert run.core.input_stats('wheel_speed').future == 1
    run.feed([('w', cdr.joint_state(t0 + 20 * ms, 2.2), rx)])
    (t, _, s, _, _), = run.out['slip']
    assert t == t0 + 10 * ms and s == pytest.approx(slip_ratio(2.1, 1.4, R)[0], rel=1e-12)
    # a radar sample stamped exactly the glitch's stamp pairs with it (exact stamp)
    run.feed([('g', cdr.twist(t0 + 3600 * S, 1.0), rx)])
    assert run.out['slip'][-1][0] == t0 + 3600 * S


def test_braking_power_gives_no_measured_efficiency():
    """A negative axle torque (braking) or zero: the measured net traction is published, the
    measured efficiency F v / (T omega) is not (it is defined for positive input power)."""
    t0 = 10 * S
    ev = []
    for i, tq in enumerate((-500.0, 0.0, 500.0)):
        t = t0 + i * 100_000_000
        ev += [_single('w', t, 2.0, tq), _single('g', t, 1.4), _single('f', t, 1000.0)]
    run = Run().feed(ev)
    assert sorted(run.by_stamp('measured_net_traction')) == [t0, t0 + 100_000_000,
                                                             t0 + 200_000_000]
    assert run.by_stamp('measured_efficiency') == {
        t0 + 200_000_000: pytest.approx(1000.0 * 1.4 / (500.0 * 2.0), rel=1e-12)}
