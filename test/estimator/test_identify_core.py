"""The online soil identification and the slip advice in the ROS-free estimation core
(docs/identification.md §10): the core fed the bundled run's messages as they arrived equals
``calibrate --online`` (every refit, the final estimate); ``~/soil_estimate`` is released at
the documented stamp with the documented fields; ``identify.apply`` switches the predictions
exactly at that stamp; ``~/optimal_slip`` follows the stamped advice periods; every output is
a function of the stamps (not of how the topics interleave); off by default, nothing new;
live changes through propose/apply; a clock jump; the tractor mode (its pull, its TE)."""
import functools
import math

import numpy as np
import pytest

from tire_traction.analysis.advice import advise, optimal_slip
from tire_traction.analysis.identification import joint_state_fields, run_online
from tire_traction.bagio import open_bag
from tire_traction.config import build_model, defaults, validate
from tire_traction.errors import ParameterError
from tire_traction.estimator.core import EstimatorCore
from tire_traction.estimator.offline import _stamp_of
from tire_traction.estimator.outputs import OUTPUTS
from tire_traction.estimator.soil import PROCESS_PERIOD_S, RELEASE_MARGIN_S
from tire_traction.resources import bag_path, config_path

S = 1_000_000_000
TOPICS = ('/wheel_speed', '/ground_speed', '/drawbar_force')
BAG = bag_path('plowing_u650')
MFWD = bag_path('mfwd_tractor')
ON = {'identify.enabled': True}


@functools.lru_cache(maxsize=None)
def messages(bag=BAG):
    """The bag's input messages (topic, CDR, log time) in log (arrival) order."""
    with open_bag(bag) as b:
        return tuple((m.topic, bytes(m.data), m.log_time_ns) for m in b.messages(TOPICS))


class Run:
    """A core and what it emitted: ``out[key]`` = [(stamp_ns, receipt_ns, *values)]; fed as
    the node feeds it (poll once per second of the receipt clock), then ``finish()``."""

    def __init__(self, params=None, **extra):
        p = dict(defaults() if params is None else params)
        p.update(extra)
        self.out = {k: [] for k in OUTPUTS}
        self.now = [0.0]
        self.core = EstimatorCore(p, {k: self._sink(k) for k in OUTPUTS},
                                  clock=lambda: self.now[0])
        #: the advice's inputs per stamp period (period, slips, sum, forces, working, newest)
        self.periods = []
        soil = self.core.soil
        if soil is not None and soil._advisor is not None:
            orig = soil._advise

            def spy(k, b, rx):
                self.periods.append((k, *b))
                orig(k, b, rx)
            soil._advise = spy

    def _sink(self, key):
        lst = self.out[key]
        return lambda *a: lst.append(a)

    def feed(self, msgs, finish=True):
        h = {'/wheel_speed': self.core.wheel, '/ground_speed': self.core.ground,
             '/drawbar_force': self.core.force}
        nxt = None
        rx = 0
        for topic, data, rx in msgs:
            self.now[0] = rx * 1e-9
            if nxt is None or rx >= nxt:
                self.core.poll(self.now[0], rx)
                nxt = rx + S
            h[topic](data, rx)
        if finish:
            self.core.finish(rx)
        return self

    def stamped(self, key):
        """The output's (stamp, values) in stamp order, without the receipt times."""
        return sorted((a[0],) + tuple(_key(v) for v in a[2:]) for a in self.out[key])


def _key(v):
    if isinstance(v, (list, tuple)):
        return tuple(_key(x) for x in v)
    return 'nan' if isinstance(v, float) and math.isnan(v) else v


def same(a, b) -> bool:
    """Equal, NaN equal to NaN (the intervals of an undetermined estimate)."""
    return _key(a) == _key(b)


def release_stamp(end_ns: int) -> int:
    """docs/identification.md §10: the first multiple of 10 s at least 13 s (max_gap_s 2 +
    reorder_horizon_s 10 + 1 s margin) after the pass's last working sample."""
    assert (PROCESS_PERIOD_S, RELEASE_MARGIN_S) == (10.0, 1.0)      # the documented rule
    return -(-(end_ns + 13 * S) // (10 * S)) * (10 * S)


@functools.lru_cache(maxsize=None)
def online():
    """What ``calibrate --online`` runs on the bundled bag (passes recorded)."""
    ident, _ = run_online(BAG, defaults(), record=True)
    return ident


@functools.lru_cache(maxsize=None)
def run_arrival(**extra):
    return Run(**extra).feed(messages())


def late(msgs, topic, seconds):
    """``topic``'s messages received ``seconds`` later (another interleaving)."""
    d = int(seconds * S)
    return sorted(((t, m, rx + (d if t == topic else 0)) for t, m, rx in msgs),
                  key=lambda m: m[2])


def by_stamp_order(msgs):
    return sorted(msgs, key=lambda m: (_stamp_of(m[1], m[2]), m[2]))


# ----------------------------------------------------------------------------- identification
def test_the_core_over_the_bundled_run_equals_calibrate_online():
    """Fed as the node is fed: the last pass (its release stamp lies after the bag's end) is
    closed when the inputs have stopped for 25 s of the caller's clock, or by finish()."""
    run = Run(**ON).feed(messages(), finish=False)
    assert len(run.out['soil_estimate']) == 8
    closed_at = None
    for k in range(1, 31):                                  # the node's timer, once a second
        run.core.poll(run.now[0] + k, 0)
        if closed_at is None and len(run.out['soil_estimate']) == 9:
            closed_at = k
    assert closed_at == 26          # 25 s after the first poll that saw no new message
    run.core.finish(0)
    assert len(run.out['soil_estimate']) == 9               # nothing more to close
    ident, off = run.core.soil.ident, online()
    assert len(ident.history) == len(off.history) == 9
    for a, b in zip(ident.history, off.history):
        assert (a.pass_number, a.t_s, a.determined, a.passes_used) == \
            (b.pass_number, b.t_s, b.determined, b.passes_used)
        assert a.values == b.values and same(a.ci95, b.ci95)
    assert ident.estimate.final_dict() == off.estimate.final_dict()
    assert ident.optimum == off.optimum
    # one ~/soil_estimate per refit, stamped where the pass is closed whatever the arrival
    # order, carrying that refit's estimate
    se = run.out['soil_estimate']
    usable = [p for p in off.recorded]
    assert [a[0] for a in se] == [release_stamp(p.end_ns) for p in usable]
    for (_, _, names, pos, lo, hi), h in zip(se, off.history):
        n = list(h.values)
        assert names == n + ['determined', 'applied', 'passes']
        assert pos[:2] == [h.values[k] for k in n]
        assert same(lo[:2], [h.ci95[k][0] for k in n]) and same(hi[:2], [h.ci95[k][1] for k in n])
        assert pos[2:] == [float(h.determined), 0.0, float(h.passes_used)]
    assert same(se[-1][2:], joint_state_fields(off.estimate))       # the final one, exactly
    st = {s.name: s for s in run.core.statuses(run.now[0])}['soil identification']
    assert st.level == 0 and st.message.startswith('identified from 9 pass(es), not applied')
    assert dict(st.values)['late_releases'] == '0'


def test_outputs_are_functions_of_the_stamps_not_of_the_arrival_order():
    """identify.apply and the advice on: the bag as it arrived, in stamp order, and with the
    radar 0.4 s late (another interleaving, other receipt times) give the same messages."""
    extra = dict(ON, **{'identify.apply': True, 'advice.enabled': True})
    a = run_arrival(**extra)
    b = Run(**extra).feed(by_stamp_order(messages()))
    c = Run(**extra).feed(late(messages(), '/ground_speed', 0.4))
    d = Run(**extra).feed(late(messages(), '/drawbar_force', 0.4))
    assert len(a.out['soil_estimate']) == 9 and len(a.out['optimal_slip']) > 600
    for key in OUTPUTS:
        ref = a.stamped(key)
        for other in (b, c, d):
            assert other.stamped(key) == ref, key
    # what each advice period was made of: complete (every force settled) in any order
    assert len(a.periods) > 600
    for other in (b, c, d):
        assert sorted(other.periods) == sorted(a.periods)
    assert all(r.core.soil.late_releases == 0 for r in (a, b, c, d))


def test_apply_switches_the_predictions_exactly_at_the_release_stamp():
    run = run_arrival(**dict(ON, **{'identify.apply': True, 'advice.enabled': True}))
    rel, models, model_at = _model_by_stamp(run)
    assert [r[1]['applied'] for r in rel] == [0.0, 0.0] + [1.0] * 7
    slip = {a[0]: a[2] for a in run.out['slip']}
    first = rel[2][0]
    before = after = 0
    for t, _, f in run.out['predicted_net_traction']:
        assert f == model_at(t).predict_one(slip[t])[0], t
        before += t < first
        after += t >= first
    assert before > 1000 and after > 1000
    # around the switch: the last prediction before it is the prior's, the first after not
    ts = sorted(slip)
    i = int(np.searchsorted(ts, first))
    t0, t1 = ts[i - 1], ts[i]
    pred = {a[0]: a[2] for a in run.out['predicted_net_traction']}
    assert pred[t0] == models[None].predict_one(slip[t0])[0]
    assert pred[t1] != models[None].predict_one(slip[t1])[0]
    # efficiency too
    eff = {a[0]: a[2] for a in run.out['predicted_efficiency']}
    assert eff[t1] == model_at(t1).predict_one(slip[t1])[1]
    # without identify.apply the predictions stay the configured model's
    plain = run_arrival(**ON)
    m = build_model(validate(defaults()))
    ps = {a[0]: a[2] for a in plain.out['slip']}
    assert all(f == m.predict_one(ps[t])[0] for t, _, f in plain.out['predicted_net_traction'])


def test_a_pass_closed_late_takes_effect_where_it_closed():
    """A 15 s radar outage right after pass 4: the segmenter can close the pass only when
    the radar is back, after its release stamp; its estimate then takes effect at the
    boundary reached (counted), and ~/soil_estimate's stamp still tells from which stamp on
    every prediction uses it."""
    end = online().recorded[3].end_ns
    msgs = [m for m in messages() if not (m[0] == '/ground_speed' and end + S // 2
                                          <= _stamp_of(m[1], m[2]) <= end + 15 * S)]
    run = Run(**dict(ON, **{'identify.apply': True})).feed(msgs)
    assert run.core.soil.late_releases == 1
    assert release_stamp(end) not in [a[0] for a in run.out['soil_estimate']]
    _rel, _models, model_at = _model_by_stamp(run)
    slip = {a[0]: a[2] for a in run.out['slip']}
    for t, _, f in run.out['predicted_net_traction']:
        assert f == model_at(t).predict_one(slip[t])[0], t
    assert run.core.soil.ident.estimate.final_dict() == online().estimate.final_dict()


def _model_by_stamp(run):
    """The soil_estimate messages and the model each says is in effect at a stamp."""
    rel = [(a[0], dict(zip(a[2], a[3]))) for a in run.out['soil_estimate']]
    prior = validate(defaults())
    models = {}

    def model_at(t):
        values = None
        for q, f in rel:
            if q <= t:
                values = f if f['applied'] else None
        key = None if values is None else (values['soil.cohesion_kpa'],
                                           values['soil.shear_modulus_m'])
        if key not in models:
            p = dict(prior)
            if key is not None:
                p['soil.cohesion_kpa'], p['soil.shear_modulus_m'] = key
            models[key] = build_model(validate(p))
        return models[key]
    model_at(0)
    return rel, models, model_at


# ----------------------------------------------------------------------------- advice
def _reference_advice(run, optimum_at, model_at, period_s=1.0, tau=10.0, thr=500.0):
    """~/optimal_slip recomputed from the core's own slip and measured-force outputs."""
    P = int(period_s * S)
    per = {}
    for t, _, s, *_ in run.out['slip']:
        b = per.setdefault(t // P, [0, 0.0, 0, 0, t])
        b[0] += 1
        b[1] += s
        b[4] = max(b[4], t)
    for t, _, f in run.out['measured_net_traction']:
        b = per.setdefault(t // P, [0, 0.0, 0, 0, t])
        b[2] += 1
        b[3] += f >= thr
    out, avg, last = [], math.nan, None
    for k in sorted(per):
        ns, ss, nf, nw, tmax = per[k]
        if ns == 0:
            continue
        now = (k + 1) * P * 1e-9
        dt = math.inf if last is None else now - last
        last = now
        o = optimum_at(k * P)
        if not (nf > 0 and 2 * nw >= nf):
            avg = math.nan
            out.append((tmax, o.slip, o.efficiency, 'nan'))
            continue
        mean = ss / ns
        avg = mean if math.isnan(avg) else avg + (1 - math.exp(-dt / tau)) * (mean - avg)
        out.append((tmax, o.slip, o.efficiency, model_at(k * P).predict_one(avg)[1]))
    return out, avg


def test_optimal_slip_and_the_advice_follow_the_stamped_periods():
    """advice on, identify off (the configured soil): one ~/optimal_slip per second of stamp
    time with a valid slip, stamped with its newest slip; x, y the model's best slip and
    TE; z the TE at the exponential average (10 s) of the working periods' mean slips; the
    status says it in words, above and below the best slip."""
    run = Run(**{'advice.enabled': True, 'advice.slip_high_margin_pct': 1.0,
                 'advice.slip_low_margin_pct': 1.0})
    soil = run.core.soil
    seen = []
    orig = soil._advise

    def spy(k, b, rx):
        orig(k, b, rx)
        seen.append(soil.last_advice)
    soil._advise = spy
    run.feed(messages()[:30000], finish=False)
    m = build_model(validate(defaults()))
    opt = optimal_slip(m)
    assert opt.slip == pytest.approx(0.1343, abs=1e-4)
    ref, _ = _reference_advice(run, lambda t: opt, lambda t: m)
    got = run.stamped('optimal_slip')
    # the last period is still open (its report comes with the next period's first slip)
    assert len(ref) - 1 <= len(got) <= len(ref)
    assert got == [tuple(_key(v) for v in r) for r in ref[:len(got)]]
    assert sum(1 for g in got if g[3] == 'nan') > 10       # headland turns: not working
    assert sum(1 for g in got if g[3] != 'nan') > 150
    # the words: advise() of the averaged slip, with the margins of the parameters
    for a in seen:
        if a.message.startswith('slip'):
            want = advise(a.slip, opt, high_margin=0.01, low_margin=0.01,
                          efficiency=a.efficiency, soil='with the configured soil values')
            assert (a.level, a.message) == (want.level, want.message)
    words = {(a.level, a.message.split(': ')[-1].split(' (')[0]) for a in seen}
    assert (1, 'reduce draft or add ballast') in words
    assert (1, 'increase draft or remove ballast') in words
    st = {s.name: s for s in run.core.statuses(run.now[0])}['slip advice']
    assert (st.level, st.message) == (seen[-1].level, seen[-1].message)


def test_the_advice_uses_the_identified_soil_from_its_release_stamp():
    run = run_arrival(**dict(ON, **{'identify.apply': True, 'advice.enabled': True}))
    rel = run.out['soil_estimate']
    first = rel[2][0]                                      # the first determined estimate
    cfg = optimal_slip(build_model(validate(defaults())))
    # (a period is stamped with its newest slip: before Q <=> it started before Q)
    before = [a for a in run.out['optimal_slip'] if a[0] < first]
    assert before and all((a[2], a[3]) == (cfg.slip, cfg.efficiency) for a in before)
    assert next(a for a in run.out['optimal_slip'] if a[0] >= first)[2] != cfg.slip
    # after the last release inside the run: that estimate's optimum (the last pass's is
    # released at the end of the run)
    q, values = rel[-2][0], dict(zip(rel[-2][2], rel[-2][3]))
    p = dict(validate(defaults()), **{k: values[k] for k in
                                      ('soil.cohesion_kpa', 'soil.shear_modulus_m')})
    want = optimal_slip(build_model(validate(p)))
    tail = [a for a in run.out['optimal_slip'] if a[0] >= q]
    assert tail and all(a[2] == pytest.approx(want.slip, abs=1e-6) for a in tail)
    assert all(a[2] != cfg.slip for a in tail)
    st = {s.name: s for s in run.core.statuses(run.now[0])}['slip advice']
    assert 'on this soil' in st.message or 'not working' in st.message


# ----------------------------------------------------------------------------- default, live
def test_off_by_default_nothing_new_and_the_features_change_no_other_output():
    msgs = messages()[:20000]
    plain = Run().feed(msgs)
    core = plain.core
    assert core.soil is None
    # nothing attached to the core's extension points, and nothing shadows its methods
    assert core.sample_taps == () and core.mode.prediction_selector is None
    assert not set(vars(core)) & set(dir(type(core)))
    assert core.outputs.wrapped() == ()
    assert core.outputs.get('slip') is core.outputs.base('slip')
    assert core.outputs.get('measured_net_traction') is core.outputs.base(
        'measured_net_traction')
    assert plain.out['soil_estimate'] == [] and plain.out['optimal_slip'] == []
    names = [s.name for s in core.statuses(plain.now[0])]
    assert names == ['input wheel_speed', 'input ground_speed', 'input drawbar_force', 'slip',
                     'model']
    both = Run(**dict(ON, **{'advice.enabled': True})).feed(msgs)
    for key in OUTPUTS:
        if OUTPUTS[key].feature:
            continue
        assert both.out[key] == plain.out[key], key          # stamps, receipts, values


def test_live_changes_through_propose_and_apply():
    msgs = messages()
    run = Run()
    core = run.core
    with pytest.raises(ParameterError, match='identify.window_s'):
        core.propose({'identify.enabled': True, 'identify.window_s': 5.0})
    with pytest.raises(ParameterError, match='identify.parameters'):
        core.propose({'identify.enabled': True, 'identify.parameters': ['soil.cohesion']})
    assert core.soil is None                                # refused: nothing changed
    core.apply(core.propose({'identify.enabled': True}))
    assert core.soil is not None and len(core.sample_taps) == 1
    run.feed(msgs[:62000], finish=False)                    # passes 1-7
    est = core.soil.current
    assert est.determined and not est.applied

    def predictions_after(n0, until=1 << 62):
        slip = {a[0]: a[2] for a in run.out['slip']}
        return [(slip[t], f) for t, _, f in run.out['predicted_net_traction'][n0:]
                if t < until]
    n_rel = len(run.out['soil_estimate'])
    core.apply(core.propose({'identify.apply': True}))      # at once, for every later stamp
    assert core.soil.current.applied
    assert len(run.out['soil_estimate']) == n_rel + 1       # said at once
    m = build_model(validate(dict(validate(defaults()), **core.soil.current.values())))
    n0 = len(run.out['predicted_net_traction'])
    run.feed(msgs[62000:63000], finish=False)
    # (until the next pass's estimate takes effect)
    nxt = [a[0] for a in run.out['soil_estimate'][n_rel + 1:]]
    new = predictions_after(n0, min(nxt, default=1 << 62))
    assert len(new) > 20 and all(f == m.predict_one(s)[0] for s, f in new)
    # a model parameter change: the prior follows, the identified values stay applied
    core.apply(core.propose({'tyre.load_kn': 12.0}))
    assert core.soil.ident.prior['tyre.load_kn'] == 12.0 and core.soil.current.applied
    core.apply(core.propose({'identify.enabled': False}))
    assert core.soil is None and core.sample_taps == ()
    n0 = len(run.out['predicted_net_traction'])
    run.feed(msgs[63000:64000], finish=False)
    new = predictions_after(n0)
    assert new and all(f == core.model.predict_one(s)[0] for s, f in new)


def test_a_clock_jump_keeps_the_passes_and_starts_a_new_time_line():
    """The first ~4 passes twice, the second time with the same stamps (a bag played in a
    loop): the jump closes the old line (as the end of a run would), keeps its passes, and
    nothing is mixed across it."""
    part = messages()[:30000]
    shift = part[-1][2] - part[0][2] + S
    again = [(t, d, rx + shift) for t, d, rx in part]
    once = Run(**ON).feed(part)
    n = once.core.soil.ident.passes_seen
    run = Run(**ON).feed(list(part) + again)
    ident = run.core.soil.ident
    assert run.core.clock_jumps == 1 and n >= 3
    assert ident.passes_seen == 2 * n and len(ident.history) == 2 * n
    assert [h.values for h in ident.history[:n]] == [h.values for h in
                                                      once.core.soil.ident.history]
    t = [h.t_s for h in ident.history]
    assert all(b > a for a, b in zip(t, t[1:]))             # one time line, in order
    se = [a[0] for a in run.out['soil_estimate']]
    assert se[:n] == [a[0] for a in once.out['soil_estimate']]
    assert len(se) == 2 * n and se[n] < se[n - 1]          # the new line's own stamps
    assert se[n:] == se[:n]                                 # same stamps, the loop's


def test_a_clock_jump_restarts_the_advice_a_loop_advises_as_its_first_lap():
    """advice on (identify off: the configured soil on both laps): a stretch of the bag
    from the middle of the first pass to the middle of the second played twice with the
    same stamps (a simulator reset while ploughing: working before and after the jump).
    The second lap's ~/optimal_slip is exactly the one a fresh core gives for that stretch
    (the averaged slip restarts, the periods of the old line are dropped, not folded into
    the new one); the first lap's is that run's up to the periods still open at the jump."""
    part = messages()[3000:12000]
    shift = part[-1][2] - part[0][2] + S
    again = [(t, d, rx + shift) for t, d, rx in part]
    adv = {'advice.enabled': True, 'advice.slip_high_margin_pct': 1.0,
           'advice.slip_low_margin_pct': 1.0}
    once = Run(**adv).feed(part)
    loop = Run(**adv).feed(list(part) + again)
    assert loop.core.clock_jumps == 1
    ref = [(a[0],) + a[2:] for a in once.out['optimal_slip']]
    lap1 = [(a[0],) + a[2:] for a in loop.out['optimal_slip'] if a[1] < again[0][2]]
    lap2 = [(a[0],) + a[2:] for a in loop.out['optimal_slip'] if a[1] >= again[0][2]]
    assert len(ref) > 60 and sum(1 for a in ref if a[3] == a[3]) > 40
    assert ref[0][3] == ref[0][3] and ref[-1][3] == ref[-1][3]     # working at both ends
    assert _key(lap2) == _key(ref)
    assert len(ref) - 2 <= len(lap1) <= len(ref) and _key(lap1) == _key(ref[:len(lap1)])
    # the status after the loop: the same words as after the first run
    a = {s.name: s for s in once.core.statuses(once.now[0])}['slip advice']
    b = {s.name: s for s in loop.core.statuses(loop.now[0])}['slip advice']
    assert (a.level, a.message) == (b.level, b.message)


# ----------------------------------------------------------------------------- tractor mode
def test_tractor_mode_fits_the_pull_and_advises_on_the_tractors_te():
    """vehicle.kind tractor: the identifier fits the tractor's drawbar pull
    (TractorPredictor, as calibrate --online at the tractor level) and the advice is on the
    tractor's TE curve (its best slip and TE), not the rear wheel's."""
    from tire_traction.analysis.calibration import TractorPredictor
    from tire_traction.analysis.runs import RunTopics
    from tire_traction.analysis.segmentation import SegmentationConfig
    from tire_traction.config import (model_parameters_from_file,
                                      vehicle_parameters_from_file)
    cfg = config_path('mfwd_tractor.yaml')
    mp = model_parameters_from_file(cfg)
    vp = vehicle_parameters_from_file(cfg)
    params = dict(defaults(), **mp, **vp, **ON, **{'advice.enabled': True,
                                                   'identify.apply': True})
    run = Run(params).feed(messages(MFWD))
    core = run.core
    # the tractor's predictions switch by stamp too: the radar late, the same messages
    other = Run(params).feed(late(messages(MFWD), '/ground_speed', 0.4))
    for key in OUTPUTS:
        assert other.stamped(key) == run.stamped(key), key
    assert len(run.out['predicted_drawbar_pull']) > 5000
    assert isinstance(core.soil.ident.predictor, TractorPredictor)
    rear = tuple(vp['axle.rear.joints'])
    ref, _ = run_online(MFWD, dict(defaults(), **mp), config=SegmentationConfig(
        rolling_radius_m=vp['axle.rear.rolling_radius_m']), topics=RunTopics(
        joints=rear, power_joints=rear + tuple(vp['axle.front.joints'])),
        predictor=TractorPredictor(dict(defaults(), **mp), vp, 'elliptic'))
    est = core.soil.ident.estimate
    assert est.determined and len(core.soil.ident.history) == len(ref.history) == 8
    assert est.final_dict() == ref.estimate.final_dict()
    assert [h.values for h in core.soil.ident.history] == [h.values for h in ref.history]
    # the advice: the tractor's TE (configured soil until the first determined estimate)
    tractor, wheel = optimal_slip(core.tractor), optimal_slip(core.model)
    assert abs(tractor.slip - wheel.slip) > 1e-3
    first = next(a[0] for a in run.out['soil_estimate'] if dict(zip(a[2], a[3]))['determined'])
    early = [a for a in run.out['optimal_slip'] if a[0] < first]
    assert early and all((a[2], a[3]) == (tractor.slip, tractor.efficiency) for a in early)
    ref_adv, _ = _reference_advice(run, lambda t: tractor, lambda t: core.tractor)
    got = {a[0]: a[4] for a in early}
    checked = 0
    for tmax, _x, _y, z in ref_adv:
        if tmax in got and z != 'nan':
            assert got[tmax] == z
            checked += 1
    assert checked > 20
    # after the last release inside the run: the tractor TE optimum of that estimate
    q, values = run.out['soil_estimate'][-2][0], dict(zip(*run.out['soil_estimate'][-2][2:4]))
    p = dict(validate(dict(defaults(), **mp)), **{k: values[k] for k in
                                                 ('soil.cohesion_kpa', 'soil.shear_modulus_m')})
    want = optimal_slip(core.soil.ident.predictor.model_at(validate(p)))
    after_q = [a for a in run.out["optimal_slip"] if a[0] >= q]
    assert after_q and all(a[2] == pytest.approx(want.slip, abs=1e-9) for a in after_q)
    assert abs(want.slip - optimal_slip(build_model(validate(p))).slip) > 1e-3
