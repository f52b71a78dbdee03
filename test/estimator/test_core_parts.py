"""The parts of the estimation core (issue 22) and the extension points it declares: the
vehicle modes chosen by kind, the sample taps (typed samples), the emitter wrappers, the
prediction selector.  Messages are serialized by rosbags (test/helpers/cdr.py); expected
values come from the generating functions and from the model built by config, not from the
core."""
import ast
import math
from pathlib import Path

import numpy as np

from helpers import cdr
from helpers.core_run import CoreRun
from tire_traction.config import VEHICLE_KINDS, build_model, defaults, validate
from tire_traction.estimator.core import EstimatorCore
from tire_traction.estimator.emitters import Emitters
from tire_traction.estimator.inputs import INPUT_SIGNALS, INPUTS
from tire_traction.estimator.modes import MODES, VehicleMode, mode_class
from tire_traction.estimator.single_wheel import SingleWheelMode
from tire_traction.signals import Sample, Signal

S = 1_000_000_000
PKG = Path(__file__).resolve().parents[2] / 'tire_traction'
KEYS = ('slip', 'predicted_net_traction', 'predicted_efficiency', 'measured_net_traction',
        'measured_efficiency', 'position', 'optimal_slip')
NAV_SAT_FIX = 'sensor_msgs/msg/NavSatFix'


class Run(CoreRun):
    """A core and what it emitted (``out[key]``: the emitted tuples), fed with events."""

    def __init__(self, **params):
        super().__init__(params, KEYS)


def omega_of(ts):
    return 2.0 + 0.5 * ts


def v_of(ts):
    return 1.45 + 0.1 * ts


def force_of(ts):
    return 3000.0 + 400.0 * math.sin(3 * ts)


def events(t0=100 * S, seconds=3.0, fix_hz=0.0):
    """Wheel 100 Hz, ground 20 Hz, force 250 Hz (and fixes), merged in receipt order; each
    (kind, bytes, receipt_ns, stamp_ns, value)."""
    out = []
    for kind, hz, off in (('w', 100.0, 0.0), ('g', 20.0, 0.0037), ('f', 250.0, 0.0011),
                          ('p', fix_hz, 0.0)):
        for i in range(int(seconds * hz)):
            ts = i / hz + off
            t = t0 + int(round(ts * 1e9))
            if kind == 'w':
                val = omega_of(ts)
                data = cdr.joint_state(t, val)
            elif kind == 'g':
                val = v_of(ts)
                data = cdr.twist(t, val)
            elif kind == 'f':
                val = force_of(ts)
                data = cdr.wrench(t, val)
            else:
                val = (52.0 + 1e-5 * ts, 13.0, 100.0)
                data = _fix(t, *val)
            out.append((kind, data, t + 2_000_000, t, val))
    out.sort(key=lambda e: e[2])
    return out


def _fix(t_ns, lat, lon, alt):
    T = cdr.STORE.types
    msg = T[NAV_SAT_FIX](header=cdr.header(t_ns, 'gnss'),
                         status=T['sensor_msgs/msg/NavSatStatus'](status=0, service=1),
                         latitude=lat, longitude=lon, altitude=alt,
                         position_covariance=np.zeros(9), position_covariance_type=0)
    return bytes(cdr.STORE.serialize_cdr(msg, NAV_SAT_FIX))


# ----------------------------------------------------------------------------- modes
def test_each_vehicle_kind_has_its_mode_chosen_once_at_construction():
    assert set(MODES) == set(VEHICLE_KINDS)
    for kind in VEHICLE_KINDS:
        cls = mode_class(kind)
        assert issubclass(cls, VehicleMode) and cls.kind == kind
    core = EstimatorCore({}, {})
    assert type(core.mode) is SingleWheelMode and not core.tractor_mode


def test_a_mode_module_knows_no_other_mode():
    """A third kind is a new module and a line in modes.MODES: no mode module, nor modes.py
    or core.py, imports a mode module (core.py picks it through modes.mode_class)."""
    mode_modules = {v.split(':')[0].lstrip('.') for v in MODES.values()}
    for name in mode_modules | {'modes', 'core'}:
        tree = ast.parse((PKG / 'estimator' / f'{name}.py').read_text())
        imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)
                    and n.level == 1 and n.module}
        assert not (imported & mode_modules) - {name}, (name, imported & mode_modules)


# ----------------------------------------------------------------------------- signals
def test_the_inputs_signals_are_the_one_vocabulary():
    assert INPUTS == ('wheel_speed', 'ground_speed', 'drawbar_force')
    assert INPUT_SIGNALS == (Signal.WHEEL, Signal.GROUND, Signal.FORCE)
    # the segmenter's codes (analysis.segmentation): force 0, ground 1, wheel 2, torque 3
    assert [int(s) for s in Signal.segmented()] == [0, 1, 2, 3]
    assert list(Signal.segmented()) == [Signal.FORCE, Signal.GROUND, Signal.WHEEL,
                                         Signal.TORQUE]
    assert [0, 1, 2, 3, 4][Signal.POSITION] == 4           # an IntEnum indexes lists


# ----------------------------------------------------------------------------- sample taps
def test_a_sample_tap_sees_each_accepted_sample_once_typed_before_its_pairing():
    ev = events()
    extra = []
    g = [e for e in ev if e[0] == 'g']
    extra.append(('g', g[10][1], g[10][2] + 1000))          # a duplicate ground stamp
    f_t = [e for e in ev if e[0] == 'f'][20][3] + 1
    extra.append(('f', cdr.wrench(f_t, math.nan), f_t + 2_000_000))   # non-finite: dropped
    extra.append(('w', b'\x00\x01', ev[-1][2]))             # undecodable: dropped
    run = Run()
    seen = []
    slips_before = []

    def tap(sample):
        seen.append(sample)
        slips_before.append(len(run.out['slip']))
    run.core.add_sample_tap(tap)
    assert run.core.sample_taps == (tap,)
    run.feed([(k, d, rx) for k, d, rx, *_ in ev] + extra)
    assert all(type(s) is Sample and type(s.signal) is Signal for s in seen)
    want = {(k, t): v for k, _, _, t, v in ev}
    kind = {Signal.WHEEL: 'w', Signal.GROUND: 'g', Signal.FORCE: 'f'}
    got = {}
    for s in seen:
        key = (kind[s.signal], s.stamp_ns)
        assert key not in got, key                          # each accepted sample once
        got[key] = s.value[0] if s.signal == Signal.WHEEL else s.value
        assert s.receipt_ns == s.stamp_ns + 2_000_000
    assert set(got) == set(want)                            # duplicate, NaN, garbage: not
    for key, v in want.items():
        assert math.isclose(got[key], v, rel_tol=1e-12), key
    # each ground sample (the reference) is seen before the slip it makes is emitted
    for s, n in zip(seen, slips_before):
        if s.signal == Signal.GROUND:
            assert all(o[0] != s.stamp_ns for o in run.out['slip'][:n])
    run.core.remove_sample_tap(tap)
    n = len(seen)
    run.feed([(k, d, rx + 10 * S) for k, d, rx, *_ in events(t0=110 * S, seconds=0.5)])
    assert len(seen) == n and run.core.sample_taps == ()


# ----------------------------------------------------------------------------- emitters
def test_emitter_wrappers_compose_in_attachment_order_and_come_off():
    calls = []

    def base(t, rx, x):
        calls.append(('base', x))

    def wrapper(name):
        def wrap(inner):
            def f(t, rx, x):
                calls.append((name, x))
                inner(t, rx, x)
            return f
        return wrap
    changes = []
    e = Emitters({'k': base, 'other': base})
    e.on_change(lambda: changes.append(e.get('k')))
    w1, w2 = wrapper('w1'), wrapper('w2')
    e.wrap('k', w1)
    e.wrap('k', w2)
    e.get('k')(1, 2, 7.0)
    assert calls == [('w2', 7.0), ('w1', 7.0), ('base', 7.0)]
    assert e.wrapped() == ('k', 'k') and e.get('other') is base and e.base('k') is base
    e.unwrap('k', w1)
    calls.clear()
    e.get('k')(1, 2, 8.0)
    assert calls == [('w2', 8.0), ('base', 8.0)]
    e.unwrap('k', w2)
    assert e.get('k') is base and e.wrapped() == () and len(changes) == 4
    assert e.get('missing') is None


def test_position_and_advice_both_see_every_slip():
    """Two wrappers of the slip emitter (the GNSS position, the advice): each slip gets its
    position whether or not the advice counts it too (before issue 22 the advice replaced
    the position's wrapper)."""
    ev = events(fix_hz=10.0)
    fixes = [t for k, _, _, t, _ in ev if k == 'p']
    outs = {}
    for advice in (False, True):
        run = Run(position_topic='fix', **{'advice.enabled': advice})
        run.feed([(k, d, rx) for k, d, rx, *_ in ev])
        outs[advice] = run.out
        assert run.core.outputs.wrapped() == (('slip', 'slip', 'measured_net_traction')
                                              if advice else ('slip',))
        slips = [o[0] for o in run.out['slip']]
        want = [t for t in slips if fixes[0] <= t <= fixes[-1]]
        assert len(want) > 40
        assert [o[0] for o in run.out['position']] == want
        lat = [o[3] for o in run.out['position']]            # interpolated latitude
        assert np.allclose(lat, [52.0 + 1e-5 * (t - 100 * S) / 1e9 for t in want],
                           rtol=0, atol=1e-9)
    assert outs[True]['position'] == outs[False]['position']
    assert outs[True]['slip'] == outs[False]['slip']


# ----------------------------------------------------------------------------- prediction
def test_the_prediction_selector_switches_the_predictions_by_stamp():
    p1 = validate(defaults())
    p2 = dict(p1, **{'soil.cohesion_kpa': p1['soil.cohesion_kpa'] * 1.5})
    m1, m2 = build_model(validate(p1)), build_model(validate(p2))
    run = Run()
    core = run.core
    f2 = core.build_prediction(p2)
    configured = core.configured_prediction()
    assert configured(0.1) == m1.predict_one(0.1) and f2(0.1) == m2.predict_one(0.1)
    T = 101 * S
    core.set_prediction_selector(lambda t: f2 if t >= T else configured)
    ev = [(k, d, rx) for k, d, rx, *_ in events()]
    run.feed(ev)
    slip = {o[0]: o[2] for o in run.out['slip']}
    pred = run.out['predicted_net_traction']
    assert any(t < T for t, *_ in pred) and any(t >= T for t, *_ in pred)
    for t, _rx, f in pred:
        m = m2 if t >= T else m1
        assert f == m.predict_one(slip[t])[0], t
    # no selector: the function in effect (the last one selected, then the one set)
    core.set_prediction_selector(None)
    core.set_prediction(configured)
    n = len(pred)
    run.feed([(k, d, rx + 5 * S) for k, d, rx, *_ in events(t0=105 * S, seconds=1.0)])
    slip = {o[0]: o[2] for o in run.out['slip']}
    assert len(pred) > n and all(f == m1.predict_one(slip[t])[0] for t, _, f in pred[n:])


def _measured_run(force_n, effort_nm, force_late):
    """Wheel (omega 2 rad/s, axle torque ``effort_nm``) at 100 Hz and force ``force_n`` at
    100 Hz over 0.1 s around one ground-speed sample (1.5 m/s at +50 ms, received 1 ms
    later); the force messages received at once, after the ground sample, when
    ``force_late`` (the output then waits in the core's force queue)."""
    t0 = 100 * S
    evs = [('g', cdr.twist(t0 + 50_000_000, 1.5), t0 + 51_000_000)]
    for k in range(11):
        t = t0 + k * 10_000_000
        evs.append(('w', cdr.joint_state(t, 2.0, effort=effort_nm), t + 1_000_000))
        evs.append(('f', cdr.wrench(t, force_n), t0 + 300_000_000 + k if force_late
                    else t + 1_000_000))
    evs.sort(key=lambda e: e[2])
    return Run().feed(evs).out


def test_measured_outputs_keep_the_pairs_receipt_and_the_efficiency_rule():
    """F v / P by hand; the receipt of a measured output is its pair's (the ground sample's,
    received at +51 ms) also when it waited for the force; a positive power below 1 W still
    gives an efficiency; an F v / P that overflows to inf gives none (mutants of modes.py
    the core tests left alive: the receipt taken from the power, ``power > 1.0``, ``and`` ->
    ``or``)."""
    t_g, rx_g = 100 * S + 50_000_000, 100 * S + 51_000_000
    for late in (False, True):
        out = _measured_run(3000.0, 100.0, late)
        assert out['measured_net_traction'] == [(t_g, rx_g, 3000.0)], late
        assert out['measured_efficiency'] == [(t_g, rx_g, 3000.0 * 1.5 / (100.0 * 2.0))], late
    tiny = _measured_run(3000.0, 0.25, True)              # P = 0.5 W
    assert tiny['measured_efficiency'] == [(t_g, rx_g, 3000.0 * 1.5 / 0.5)]
    huge = _measured_run(1.5e308, 100.0, False)           # F v = 2.25e308: inf
    assert huge["measured_net_traction"] == [(t_g, rx_g, 1.5e308)]
    assert huge['measured_efficiency'] == []
