"""Online soil identification: recovery with honest intervals on synthetic runs of known soil,
the bundled run against the offline fit, the live feed == calibrate --online, the gates,
outliers, the sliding window, clock jumps, batching, the message helpers."""
import math
from pathlib import Path

import numpy as np
import pytest

from tire_traction.analysis.advice import optimal_slip
from tire_traction.analysis.calibration import (Predictor, calibrate, parameter_bounds,
                                                read_points)
from tire_traction.analysis.identification import (OnlineIdentifier, SoilPredictor,
                                                   joint_state_fields, pass_uncertainty,
                                                   run_online, slip_levels)
from tire_traction.analysis.segmentation import FORCE
from tire_traction.bagio import open_bag
from tire_traction.config import build_model, defaults, validate
from tire_traction.signals import (JOINT_STATE, TWIST_STAMPED, WRENCH_STAMPED, Signal,
                                   WheelGroups, make_decoder)
from tire_traction.synth.soil_runs import SOIL_A, SOIL_B, SOIL_CI, soil_run

BAG = Path(__file__).resolve().parents[2] / "bags" / "plowing_u650"
needs_bag = pytest.mark.skipif(not BAG.exists(), reason="bundled bag missing")
NAMES = ("soil.cohesion_kpa", "soil.shear_modulus_m")
#: the seeds of the coverage test (the docs' larger count is bench/identification_coverage.py)
SEEDS = range(20)
WIDE = {"identify.window_s": 7200.0}       # every pass of a synthetic run in the window


def identify(run, settings=WIDE, prior=None, **kw):
    ident = OnlineIdentifier(prior or defaults(), settings, **kw)
    ident.extend(*run.samples())
    ident.finish()
    return ident


def true_optimum(truth):
    p = defaults()
    p.update(truth)
    return optimal_slip(build_model(p, None)).slip


# ----------------------------------------------------------------------------- recovery
@pytest.mark.parametrize("truth", [SOIL_A, SOIL_B], ids=["soil_A", "soil_B"])
def test_final_intervals_cover_the_truth_and_the_optimal_slip_is_within_0_01(truth):
    """20 seeds per soil, 20 passes each (one 30-min window; the docs' 100 seeds per soil:
    bench/identification_coverage.py).  95 % intervals: at least 18 of 20 must cover (90 %,
    the issue's bar; 100 seeds gave 92-96 %); the optimal slip of the final estimate within
    0.01 of the true soil's for every seed (100 seeds: max 0.0092)."""
    s_true = true_optimum(truth)
    covered = dict.fromkeys(truth, 0)
    for seed in SEEDS:
        ident = identify(soil_run(truth, seed=seed, passes=20))
        est = ident.estimate
        assert est.determined, (seed, est.reason)
        # 20 passes; a light one may be split where its pull dips under the 500 N threshold
        assert 20 <= est.passes_seen <= 21 and est.passes_in_window == est.passes_seen
        for n, v in truth.items():
            pe = est.parameters[n]
            assert pe.ci95[0] < pe.value < pe.ci95[1]
            covered[n] += pe.ci95[0] <= v <= pe.ci95[1]
        assert abs(est.optimum.slip - s_true) <= 0.01, (seed, est.optimum.slip, s_true)
        assert ident.params_for_prediction() == ident.prior      # identify.apply is off
    assert all(c >= 18 for c in covered.values()), covered


def test_cone_index_of_a_baseline_is_identified():
    truth = {"soil.cone_index_kpa": 450.0}
    prior = dict(defaults(), **{"model.kind": "brixius"})
    est = identify(soil_run(SOIL_CI, seed=3, passes=12), prior=prior).estimate
    pe = est.parameters["soil.cone_index_kpa"]
    assert list(est.parameters) == ["soil.cone_index_kpa"]      # DEFAULT_FIT of brixius
    assert est.determined and pe.ci95[0] <= truth["soil.cone_index_kpa"] <= pe.ci95[1]
    assert pe.ci95[1] - pe.ci95[0] < 60.0


def test_synthetic_runs_are_deterministic_with_table_2_noise():
    a, b = soil_run(SOIL_A, seed=5), soil_run(SOIL_A, seed=5)
    assert np.array_equal(a.force_n, b.force_n) and np.array_equal(a.wheel_t, b.wheel_t)
    ident = identify(a)
    rel = np.median([q.se / q.force for q in ident._points])
    # table 2: SE / mean 1.9-5.3 %, median 3.1 %
    assert 0.025 < rel < 0.04, rel
    assert sorted(np.round(a.slips, 4)) == sorted(np.round(np.linspace(0.06, 0.3, 12), 4))


def test_headland_turns_and_the_stop_make_no_pass():
    run = soil_run(SOIL_A, seed=2, passes=12)
    est = identify(run).estimate
    # 12 passes driven, 13 turns (one with an 8 s stop): 12 passes found, none skipped
    assert est.passes_seen == 12 and est.passes_used == 12
    # the passes, in driving order, are the driven ones (turns: 3 %), to the radar-vs-encoder
    # error of a pass-mean slip (AR(1) 1.5 % each, tau 3 s: sd 0.79 points over 120 passes,
    # max 2.4): 0.03 is 3.8 sd
    slips = [q.slip for q in identify(run)._points]
    assert np.allclose(slips, run.slips, atol=0.03) and min(slips) > 0.045


# ----------------------------------------------------------------------------- bundled run
@needs_bag
def test_bundled_run_final_estimate_is_inside_the_offline_interval():
    ident, _ = run_online(BAG, defaults())
    est = ident.estimate
    pts, _, _ = read_points(BAG)
    off = calibrate(pts, defaults(), "elliptic", None, cross_validate=False)
    assert est.determined and est.passes_used == 9 and est.rejected == ()
    for n in NAMES:
        fp = off.parameters[n]
        assert fp.ci_low <= est.parameters[n].value <= fp.ci_high, n
    # converged inside the offline interval from pass 6 on (docs/identification.md)
    from tire_traction.cli.calibrate_online import inside_from
    offd = {n: {"value": fp.value, "ci95": [fp.ci_low, fp.ci_high], "determined": True}
            for n, fp in off.parameters.items()}
    assert inside_from(ident.history, offd) == 6
    assert [h.pass_number for h in ident.history] == list(range(1, 10))
    assert not ident.history[1].determined and ident.history[2].determined
    # the numbers of docs/identification.md (a change of the weighting moves them)
    assert est.parameters["soil.cohesion_kpa"].value == pytest.approx(26.675, rel=1e-4)
    assert est.parameters["soil.shear_modulus_m"].value == pytest.approx(0.054854, rel=1e-4)
    assert est.optimum.slip == pytest.approx(0.1389, abs=1e-4)


@needs_bag
def test_with_calibrates_weights_the_final_estimate_is_calibrates_fit():
    """identify.slip_errors false, se_shrinkage 0: the same problem as calibrate (the passes'
    own force SEs as weights) on the same passes; LM and TRF agree to their tolerance along
    the flat c-K ridge (2e-6 relative, against intervals of +-65 %)."""
    ident, _ = run_online(BAG, defaults(), {"identify.slip_errors": False,
                                            "identify.se_shrinkage": 0.0})
    pts, _, _ = read_points(BAG)
    off = calibrate(pts, defaults(), "elliptic", None, cross_validate=False)
    for n in NAMES:
        fp, pe = off.parameters[n], ident.estimate.parameters[n]
        assert pe.value == pytest.approx(fp.value, rel=2e-6)
        assert pe.ci95[0] == pytest.approx(max(fp.ci_low, fp.lower_bound), rel=1e-4)
        assert pe.ci95[1] == pytest.approx(fp.ci_high, rel=1e-4)


def feed_like_the_core(ident, bag, poll_period_s=1.0):
    """The bag's messages in arrival order through the core's decoders (signals), the
    duplicates and non-finite values dropped as the core drops them, fed where the core's
    _dispatch would feed them; poll() on the receipt clock every diagnostics period, then
    the idle flush the node's timer gives when the inputs stop."""
    groups = WheelGroups((), rolling_radius=0.79)
    dec = {"/wheel_speed": make_decoder(Signal.WHEEL, JOINT_STATE, groups.joints),
           "/ground_speed": make_decoder(Signal.GROUND, TWIST_STAMPED),
           "/drawbar_force": make_decoder(Signal.FORCE, WRENCH_STAMPED)}
    last = {}
    next_poll = None
    now = 0.0
    with open_bag(bag) as b:
        for raw in b.messages(tuple(dec)):
            rx = raw.log_time_ns
            if raw.topic == "/wheel_speed":
                r = dec[raw.topic](raw.data)
                (omega, power), = groups.split(r)
                t, ok = r.stamp_ns or rx, math.isfinite(omega)
            else:
                t, v = dec[raw.topic](raw.data)
                t, ok = t or rx, math.isfinite(v)
            if ok and last.get(raw.topic) != t:
                last[raw.topic] = t
                if raw.topic == "/wheel_speed":
                    ident.wheel(t, omega, power)
                elif raw.topic == "/ground_speed":
                    ident.ground(t, v)
                else:
                    ident.force(t, v)
            now = rx * 1e-9
            if next_poll is None or now >= next_poll:
                ident.poll(now)
                next_poll = now + poll_period_s
    for k in range(1, 4):                      # the node keeps polling after the bag ends
        ident.poll(now + k * ident.idle_flush_s)


@needs_bag
def test_live_feed_through_the_core_decoders_equals_calibrate_online():
    live = OnlineIdentifier(defaults())
    feed_like_the_core(live, BAG)
    offline, _ = run_online(BAG, defaults())           # what calibrate --online runs
    assert live.passes_seen == offline.passes_seen == 9
    assert len(live.history) == len(offline.history) == 9
    for a, b in zip(live.history, offline.history):
        assert (a.pass_number, a.t_s, a.determined) == (b.pass_number, b.t_s, b.determined)
        assert a.values == b.values and a.ci95.keys() == b.ci95.keys()
    assert live.estimate.final_dict() == offline.estimate.final_dict()
    assert live.optimum == offline.optimum


@needs_bag
def test_batching_does_not_change_anything():
    """The segmenter's rule does not depend on how the samples are batched."""
    offline, _ = run_online(BAG, defaults())
    from tire_traction.analysis.runs import read_run
    r = read_run(BAG)
    codes = np.concatenate([np.full(r[k][0].size, c, np.int8)
                            for k, c in (("force", 0), ("ground", 1), ("wheel", 2))])
    stamps = np.concatenate([r[k][0] for k in ("force", "ground", "wheel")])
    values = np.concatenate([r[k][1] for k in ("force", "ground", "wheel")])
    order = np.argsort(stamps, kind="stable")
    for chunk in (997, 20_000):
        ident = OnlineIdentifier(defaults())
        for a in range(0, stamps.size, chunk):
            sl = order[a:a + chunk]
            ident.extend(codes[sl], stamps[sl], values[sl])
        ident.finish()
        assert [h.values for h in ident.history] == [h.values for h in offline.history]


# ----------------------------------------------------------------------------- gates
def test_one_slip_level_is_undetermined_and_keeps_the_prior():
    run = soil_run(SOIL_A, seed=1, slips=[0.15, 0.155, 0.16, 0.15, 0.158, 0.152])
    ident = identify(run, {"identify.apply": True, **WIDE})
    est = ident.estimate
    assert not est.determined and not est.applied and not est.waiting
    assert "1 distinct slip level" in est.reason and "work at different drafts" in est.reason
    assert ident.params_for_prediction() == ident.prior
    assert all(math.isnan(pe.ci95[0]) for pe in est.parameters.values())
    assert est.diagnostic()[0] == 1 and "undetermined" in est.diagnostic()[1]


def test_pass_uncertainty_by_hand():
    f = np.array([1000.0, 2000.0, 4000.0])
    se = np.array([30.0, 100.0, 120.0])           # relative 3 %, 5 %, 3 %: median r = 3 %
    sse = np.array([0.002, 0.004, 0.003])         # median 0.003
    slope = np.array([30e3, 20e3, 10e3])          # N per unit slip
    assert np.array_equal(pass_uncertainty(f, se, sse, None, 0.0), se)   # calibrate's
    shrunk = np.sqrt(0.5 * se ** 2 + 0.5 * (0.03 * f) ** 2)             # 30, 82.46, 120
    assert np.allclose(pass_uncertainty(f, se, sse, None, 0.5), shrunk, rtol=1e-14)
    assert np.allclose(pass_uncertainty(f, se, sse, None, 1.0), 0.03 * f, rtol=1e-14)
    s_sh = np.sqrt(0.5 * sse ** 2 + 0.5 * 0.003 ** 2)
    u = np.sqrt(shrunk ** 2 + (slope * s_sh) ** 2)                      # 82.2, 108.6, 123.7
    assert np.allclose(pass_uncertainty(f, se, sse, slope, 0.5), u, rtol=1e-14)
    assert np.allclose(u, [82.16, 108.63, 123.69], atol=0.01)


def test_slip_levels_count():
    assert slip_levels([0.10, 0.11, 0.115, 0.2, 0.3], 0.02) == 3
    assert slip_levels([], 0.02) == 0


def test_too_few_passes_wait_without_warning():
    run = soil_run(SOIL_A, seed=1, slips=[0.1, 0.25])
    ident = identify(run)
    est = ident.estimate
    assert est.passes_in_window == 2 and not est.determined and est.waiting
    assert "2 pass(es) in the window for 2 parameter(s): at least 3" in est.reason
    level, msg, _ = est.diagnostic()
    assert level == 0 and "undetermined" in msg
    assert [h.determined for h in ident.history] == [False, False]


def test_collinear_parameters_are_said_and_the_prior_kept():
    names = ["soil.cohesion_kpa", "soil.friction_angle_deg", "soil.shear_modulus_m"]
    ident = identify(soil_run(SOIL_A, seed=4),
                     {"identify.parameters": names, "identify.apply": True, **WIDE})
    est = ident.estimate
    assert not est.determined and "collinear" in est.reason
    assert not est.parameters["soil.cohesion_kpa"].determined
    assert ident.params_for_prediction() == ident.prior
    assert not est.applied and joint_state_fields(est)[1][-2] == 0.0    # 'applied' = 0


def test_unknown_or_choice_parameter_is_refused():
    from tire_traction.errors import ParameterError
    with pytest.raises(ParameterError, match="is a choice"):
        OnlineIdentifier(defaults(), {"identify.parameters": ["model.shear"]})


# ----------------------------------------------------------------------------- robustness
def _spoil_pass(run, k, factor):
    """Scale the force of the k-th pass (0-based, driving order) by ``factor``."""
    ph = [p for p in run.phases if p["kind"] == "pass"][k]
    t = (run.force_t - run.force_t[0]) * 1e-9
    m = (t >= ph["t0"]) & (t < ph["t1"])
    run.force_n[m] *= factor
    return run


def test_a_spoiled_pass_is_set_aside_and_the_estimate_stays_honest():
    """A drawbar-sensor fault (+35 %) during the pass at the highest slip, where the curve is
    flat: no slip error explains it.  (At 7 % slip the same fault is a 3-point slip error
    to the steep curve: it is weighted down by its slip SE instead, docs.)"""
    truth = SOIL_A
    clean_run = soil_run(truth, seed=6)
    k = int(np.argmax(clean_run.slips))
    clean = identify(clean_run).estimate
    est = identify(_spoil_pass(soil_run(truth, seed=6), k, 1.35)).estimate
    raw = identify(_spoil_pass(soil_run(truth, seed=6), k, 1.35),
                   {"identify.outlier_threshold": 0.0, **WIDE}).estimate
    assert est.rejected == (k + 1,) and raw.rejected == () and clean.rejected == ()
    for n, v in truth.items():
        pe = est.parameters[n]
        assert pe.ci95[0] <= v <= pe.ci95[1]
        assert abs(pe.value - v) < abs(raw.parameters[n].value - v)
    assert est.passes_used == 11


def test_slip_errors_keep_steep_low_slip_passes():
    """At 5 % slip the curve is steep: a slip off by its own SE moves the pull by several
    force SEs -- not an outlier (seed 0 puts its 5 % pass where that happens)."""
    assert identify(soil_run(SOIL_A, seed=0)).estimate.rejected == ()


# ----------------------------------------------------------------------------- window, time
def _after(run, later, gap_s=30.0):
    """``later``'s samples shifted to start ``gap_s`` after ``run`` ends."""
    end = max(run.force_t[-1], run.ground_t[-1], run.wheel_t[-1])
    dt = end + int(gap_s * 1e9) - later.force_t[0]
    for k in ("force_t", "ground_t", "wheel_t"):
        setattr(later, k, getattr(later, k) + dt)
    return later


def test_the_window_follows_a_change_of_soil():
    a = soil_run(SOIL_A, seed=11, passes=12)
    b = _after(a, soil_run(SOIL_B, seed=12, passes=14))
    ident = OnlineIdentifier(defaults(), {"identify.window_s": 1000.0})
    ident.extend(*a.samples())
    ident.extend(*b.samples())
    est = ident.finish()
    # 1000 s hold the 14 passes of soil B (~72 s each with the turns) and none of soil A
    assert est.passes_seen == 26 and est.passes_in_window == 14
    assert min(q.pass_number for q in ident._points) == 13
    for n, v in SOIL_B.items():
        pe = est.parameters[n]
        assert pe.ci95[0] <= v <= pe.ci95[1], n
    # without forgetting, soil A's passes are still in the fit
    allp = OnlineIdentifier(defaults(), WIDE)
    allp.extend(*a.samples())
    allp.extend(*b.samples())
    assert allp.finish().passes_in_window == 26


def test_clock_jump_keeps_the_passes_and_does_not_mix_time_lines():
    first, second = soil_run(SOIL_A, seed=21, passes=8), soil_run(SOIL_A, seed=22, passes=8)
    assert second.force_t[0] < first.force_t[-1]            # the stamps go back
    ident = OnlineIdentifier(defaults(), WIDE)
    ident.extend(*first.samples())
    ident.on_clock_jump()
    ident.extend(*second.samples())
    est = ident.finish()
    assert est.passes_seen == 16 and est.passes_used == 16
    t = [h.t_s for h in ident.history]
    assert all(b > a for a, b in zip(t, t[1:]))             # one time line, in order
    assert est.determined
    # without the jump call the second line is older than the first: late, dropped
    naive = OnlineIdentifier(defaults(), WIDE)
    naive.extend(*first.samples())
    naive.extend(*second.samples())
    assert naive.finish().passes_seen == 8


def test_poll_processes_on_time_and_flushes_when_inputs_stop():
    run = soil_run(SOIL_A, seed=3, passes=4)
    codes, stamps, values = run.samples()
    last = [p for p in run.phases if p["kind"] == "pass"][-1]
    # the inputs stop 4 s after the last pass: the gap rule alone cannot close it yet
    stop = stamps[0] + int((last["t1"] + 4.0) * 1e9)
    ident = OnlineIdentifier(defaults(), WIDE, process_every=1 << 40)
    t0, peak = stamps[0], 0
    for c, t, v in zip(codes, stamps, values):
        if t > stop:
            break
        ident.feed(int(c), int(t), float(v))
        if (t - t0) % 1_000_000_000 < 20_000_000:            # ~1 Hz of stamp time
            ident.poll((t - t0) * 1e-9)
            peak = max(peak, ident.buffered)
    assert peak <= 62 * 121                                 # processed every 60 s
    now = (stop - t0) * 1e-9
    ident.process()
    assert ident.estimate.passes_seen == 3                  # the 4th pass still open...
    assert not ident.poll(now + 1.0)
    assert ident.poll(now + 1.0 + ident.idle_flush_s)       # ... closed by the idle flush
    assert ident.estimate.passes_seen == 4 and ident.history[-1].pass_number == 4
    assert not ident.poll(now + 100.0)                      # nothing new: no refit
    # the caller's clock going back (log time of a looped bag) restarts the timers
    ident.feed(FORCE, int(stop) + 1, 1.0)
    assert not ident.poll(5.0) and ident.buffered == 1
    assert not ident.poll(5.0 + ident.idle_flush_s) and ident.buffered == 0    # flushed


# ----------------------------------------------------------------------------- use
def test_apply_uses_the_identified_values_once_determined():
    run = soil_run(SOIL_A, seed=8)
    ident = OnlineIdentifier(defaults(), {"identify.apply": True, **WIDE})
    codes, stamps, values = run.samples()
    ident.extend(codes[:2000], stamps[:2000], values[:2000])
    assert ident.params_for_prediction() == ident.prior and not ident.estimate.applied
    ident.extend(codes[2000:], stamps[2000:], values[2000:])
    est = ident.finish()
    p = ident.params_for_prediction()
    assert est.applied
    for n in NAMES:
        assert p[n] == est.parameters[n].value != ident.prior[n]
    # the advice's model is the optimum's: TE there is the optimum's TE
    assert ident.model_for_advice().predict_one(est.optimum.slip)[1] == pytest.approx(
        est.optimum.efficiency, rel=1e-9)
    # a new prior (the node's parameters changed): refitted, the estimate kept
    assert ident.set_prior(dict(defaults(), **{"tyre.load_kn": 12.5}))
    assert ident.params_for_prediction()["tyre.load_kn"] == 12.5 and ident.estimate.applied
    # apply switched off live
    ident.configure({"identify.apply": False, **WIDE})
    assert ident.params_for_prediction() == ident.prior


def test_soil_predictor_fast_path_equals_the_generic_predictor():
    s = np.linspace(0.02, 0.4, 17)
    for kind, names in (("elliptic", NAMES), ("brixius", ("soil.cone_index_kpa",)),
                        ("constant", ("soil.friction_angle_deg", "soil.shear_modulus_m"))):
        fast = SoilPredictor(defaults(), kind, names)
        assert fast.fast
        gen = Predictor(defaults(), kind)
        for k in range(3):
            theta = [0.5 * sum(parameter_bounds(n)) * (0.3 + 0.2 * k) for n in names]
            p = dict(defaults(), **dict(zip(names, theta)))
            assert np.allclose(fast.predict_theta(theta, s), gen(validate(p), s), rtol=1e-13,
                               atol=0)
    assert not SoilPredictor(defaults(), "elliptic", ("tyre.load_kn",)).fast


def test_a_plugged_predictor_is_used_for_the_fit_and_the_optimum():
    """The tractor's pull prediction plugs in the same way (calibration.TractorPredictor);
    here a Predictor of another model kind, without the fast path."""
    prior = dict(defaults(), **{"model.kind": "brixius"})
    pred = Predictor(validate(prior), "brixius")
    ident = OnlineIdentifier(prior, WIDE, predictor=pred)
    ident.extend(*soil_run(SOIL_CI, seed=3, passes=12).samples())
    est = ident.finish()
    assert est.determined
    ref = identify(soil_run(SOIL_CI, seed=3, passes=12), prior=prior).estimate
    pe, pr = est.parameters["soil.cone_index_kpa"], ref.parameters["soil.cone_index_kpa"]
    assert pe.value == pytest.approx(pr.value, rel=1e-6)
    m = pred.model_at(validate(dict(prior, **{"soil.cone_index_kpa": pe.value})))
    assert est.optimum.slip == pytest.approx(optimal_slip(m).slip, abs=1e-9)


def test_message_helpers():
    est = identify(soil_run(SOIL_A, seed=9)).estimate
    names, pos, lo, hi = joint_state_fields(est)
    assert names == [*NAMES, "determined", "applied", "passes"]
    assert pos[:2] == [est.parameters[n].value for n in NAMES]
    assert lo[:2] == [est.parameters[n].ci95[0] for n in NAMES]
    assert hi[:2] == [est.parameters[n].ci95[1] for n in NAMES]
    assert pos[2:] == lo[2:] == hi[2:] == [1.0, 0.0, 12.0]
    level, msg, vals = est.diagnostic()
    assert level == 0 and msg.startswith("identified from 12 pass(es), not applied")
    d = dict(vals)
    assert d["passes_used"] == "12" and d["applied"] == "false"
    assert float(d["soil.cohesion_kpa"]) == pytest.approx(est.parameters[NAMES[0]].value,
                                                          rel=1e-5)
    f = est.final_dict()
    assert set(f[NAMES[0]]) == {"value", "ci95", "determined"}


def test_feed_codes_are_the_segmenters():
    ident = OnlineIdentifier(defaults())
    ident.feed(FORCE, 5, 1.0)
    ident.wheel(6, 2.0, 10.0)               # power 10 W at 2 rad/s: torque 5 N m
    sig, t, v = (list(a) for a in (ident._sig, ident._t, ident._v))
    assert sig == [0, 2, 3] and t == [5, 6, 6] and v == [1.0, 2.0, 5.0]


def test_studentised_residuals_of_a_straight_line_by_hand():
    """The outlier screen's statistic for a straight-line fit (J = [1, x]): the leverage is
    the textbook h_i = 1/n + (x_i - mean)^2 / Sxx, sigma = max(1, 1.4826 median |r / u|),
    t_i = r_i / (sigma u_i sqrt(1 - h_i)); the screen's cap is a fifth of the passes."""
    from tire_traction.analysis.identification import MAX_OUTLIER_FRACTION, _studentised
    x = np.array([0.05, 0.08, 0.12, 0.2, 0.31, 0.45])
    J = np.column_stack([np.ones_like(x), x])
    r = np.array([1.5, -0.7, 3.2, -2.9, 0.4, 6.0])
    h = 1 / x.size + (x - x.mean()) ** 2 / np.sum((x - x.mean()) ** 2)
    sigma = max(1.0, 1.4826 * np.median(np.abs(r)))
    assert np.allclose(_studentised(J, r), r / (sigma * np.sqrt(1 - h)), rtol=1e-12)
    u = np.array([1.0, 2.0, 1.0, 0.5, 1.0, 3.0])
    sigma_u = max(1.0, 1.4826 * np.median(np.abs(r / u)))
    assert np.allclose(_studentised(J, r, u), r / (sigma_u * u * np.sqrt(1 - h)), rtol=1e-12)
    small = r * 1e-3                                       # sigma never below 1
    assert np.allclose(_studentised(J, small), small / np.sqrt(1 - h), rtol=1e-12)
    assert MAX_OUTLIER_FRACTION == 0.2


def test_diagnostic_words_and_values_by_hand():
    """The ``soil identification`` status from an Estimate written here: determined (OK,
    'identified from N pass(es)', applied or not), undetermined while waiting (OK) or not
    (WARN, the reason), and the exact key/value list."""
    from tire_traction.analysis.advice import SlipOptimum
    from tire_traction.analysis.identification import Estimate, ParameterEstimate
    pe = {"soil.cohesion_kpa": ParameterEstimate("soil.cohesion_kpa", 18.234, (7.1, 29.37),
                                                 True, 4.0, 5.6),
          "soil.shear_modulus_m": ParameterEstimate("soil.shear_modulus_m", 0.04153,
                                                    (0.0217, 0.0613), True, 0.0254, 0.01)}
    est = Estimate(pe, True, False, 8, 9, 10, (3,), "", False, (), 600.0, 7.5, 6, 1.25,
                   SlipOptimum(0.1234, 0.6789))
    level, msg, vals = est.diagnostic()
    assert level == 0
    assert msg == ("identified from 8 pass(es), not applied (identify.apply is false): "
                   "soil.cohesion_kpa 18.23 [7.1, 29.37] kPa, soil.shear_modulus_m 0.04153 "
                   "[0.0217, 0.0613] m")
    assert vals == [("soil.cohesion_kpa", "18.234"), ("soil.cohesion_kpa.ci95_low", "7.1"),
                    ("soil.cohesion_kpa.ci95_high", "29.37"),
                    ("soil.cohesion_kpa.determined", "true"),
                    ("soil.shear_modulus_m", "0.04153"),
                    ("soil.shear_modulus_m.ci95_low", "0.0217"),
                    ("soil.shear_modulus_m.ci95_high", "0.0613"),
                    ("soil.shear_modulus_m.determined", "true"),
                    ("determined", "true"), ("applied", "false"), ("passes_used", "8"),
                    ("passes_in_window", "9"), ("passes_seen", "10"),
                    ("rejected_passes", "3"), ("chi2", "7.5"), ("dof", "6"), ("reason", ""),
                    ("optimal_slip", "0.1234"), ("optimal_efficiency", "0.6789")]
    applied = Estimate(pe, True, True, 8, 9, 10)
    assert applied.diagnostic()[1].startswith("identified from 8 pass(es), applied: ")
    wait = Estimate(pe, False, False, 0, 2, 2, reason="2 pass(es) in the window", waiting=True)
    assert wait.diagnostic()[:2] == (0, "undetermined, using the configured values: "
                                        "2 pass(es) in the window")
    bad = Estimate(pe, False, False, 5, 5, 5, reason="collinear", waiting=False)
    assert bad.diagnostic()[:2] == (1, "undetermined, using the configured values: collinear")
    assert "optimal_slip" not in dict(bad.diagnostic()[2])
