"""Segmentation: uneven passes, stops, missing samples, too-short passes, all unusable."""
import math

import numpy as np
import pytest
from scipy import stats

from tire_traction.analysis.segmentation import (SegmentationConfig, SegmentationError,
                                                 Series, clean_series, detect_passes,
                                                 interpolate_at, point_statistics,
                                                 segment_run, window_slices)
from tire_traction.errors import AnalysisError

from helpers.runs import S, run_arrays


def test_window_slices_and_stats():
    sl = window_slices(20, 9)
    sizes = [s.stop - s.start for s in sl]
    assert sum(sizes) == 20 and max(sizes) - min(sizes) <= 1 and sl[0].start == 0
    with pytest.raises(SegmentationError):
        window_slices(8, 9)
    w = np.arange(9.0)
    m, se, ci = point_statistics(w)
    assert m == 4.0
    assert se == pytest.approx(np.std(w, ddof=1) / 3)
    assert ci == pytest.approx(stats.t.ppf(0.975, 8) * se)


def test_uneven_passes_found_with_right_statistics():
    passes = [(30, 2000, 0.06, 1.9), (75, 3500, 0.18, 1.6), (45, 5800, 0.29, 1.4)]
    res = segment_run(**run_arrays(passes))
    assert len(res.points) == 3 and not res.warnings
    for p, (d, f, s, v) in zip(res.points, passes):
        assert p.slip == pytest.approx(s, abs=1e-9)
        assert p.measured_net_traction_n == pytest.approx(f, abs=10)
        assert p.n == 9 and len(p.window_force_n) == 9
        # trimmed 5 s at each end (pass edges within one sample)
        assert (p.trim_end_ns - p.trim_start_ns) / S == pytest.approx(d - 10, abs=0.05)
        assert p.ground_speed_m_s == pytest.approx(v)
    # SE is std(ddof=1)/3 of the 9 window means
    p = res.points[1]
    assert p.standard_error_n == pytest.approx(np.std(p.window_force_n, ddof=1) / 3)
    assert not res.has_torque and math.isnan(p.efficiency)


def test_stop_with_plough_in_splits_pass():
    # a stop in the middle of a pass with the plough still loaded ends the pass
    a = run_arrays([(60, 3000, 0.15, 1.5)])
    tg, vg = a['ground_t'], a['ground_m_s'].copy()
    vg[(tg >= 35 * S) & (tg < 45 * S)] = 0.0
    a['ground_m_s'] = vg
    tw, om = a['wheel_t'], a['wheel_rad_s'].copy()
    om[(tw >= 35 * S) & (tw < 45 * S)] = 0.0
    a['wheel_rad_s'] = om
    res = segment_run(**a)
    assert len(res.points) == 2


def test_stop_in_headland_turn():
    res = segment_run(**run_arrays([(40, 2500, 0.1, 1.8), (40, 4000, 0.2, 1.5)],
                                   stop_in_turn=0, turn_s=30))
    assert [round(p.slip, 6) for p in res.points] == [0.1, 0.2]


def test_missing_samples_and_nan():
    a = run_arrays([(60, 3000, 0.15, 1.5), (60, 4000, 0.22, 1.4)])
    # force dropout of 1 s inside pass 1 (shorter than max_gap_s: same pass)
    keep = ~((a['force_t'] >= 40 * S) & (a['force_t'] < 41 * S))
    a['force_t'], a['force_n'] = a['force_t'][keep], a['force_n'][keep]
    # radar dropout of 3 s in pass 2 (slip missing there, force still counts)
    keep = ~((a['ground_t'] >= 120 * S) & (a['ground_t'] < 123 * S))
    a['ground_t'], a['ground_m_s'] = a['ground_t'][keep], a['ground_m_s'][keep]
    # NaNs and a shuffled order of wheel samples
    a['wheel_rad_s'] = a['wheel_rad_s'].copy()
    a['wheel_rad_s'][::97] = np.nan
    perm = np.random.default_rng(3).permutation(a['wheel_t'].size)
    a['wheel_t'], a['wheel_rad_s'] = a['wheel_t'][perm], a['wheel_rad_s'][perm]
    res = segment_run(**a)
    assert len(res.points) == 2
    assert res.points[0].slip == pytest.approx(0.15, abs=1e-9)
    assert res.points[1].slip == pytest.approx(0.22, abs=1e-9)
    assert res.points[0].measured_net_traction_n == pytest.approx(3000, abs=10)
    assert any('non-finite' in w for w in res.warnings)


def test_long_force_dropout_splits_pass():
    a = run_arrays([(80, 3000, 0.15, 1.5)])
    keep = ~((a['force_t'] >= 45 * S) & (a['force_t'] < 50 * S))
    a['force_t'], a['force_n'] = a['force_t'][keep], a['force_n'][keep]
    assert len(segment_run(**a).points) == 2


def test_short_pass_skipped_with_warning():
    a = run_arrays([(60, 3000, 0.15, 1.5), (12, 3000, 0.15, 1.5)], rates=(100, 50, 20))
    res = segment_run(**a, config=SegmentationConfig(trim_s=5.95))
    # pass 2: 12 s - 2*5.95 s = 0.1 s -> ~10 samples at 100 Hz; with 20 windows it is skipped
    res = segment_run(**a, config=SegmentationConfig(trim_s=5.95, windows=20))
    assert len(res.passes) == 2 and res.passes[1].skipped and not res.passes[0].skipped
    assert any('pass 2 skipped' in w for w in res.warnings)


def test_all_unusable_raises():
    a = run_arrays([(12, 3000, 0.15, 1.5)])
    with pytest.raises(SegmentationError, match='unusable'):
        segment_run(**a, config=SegmentationConfig(trim_s=5.99, windows=50))
    b = run_arrays([(40, 100, 0.15, 1.5)])        # never above the force threshold
    with pytest.raises(SegmentationError, match='no pass'):
        segment_run(**b)


def test_no_valid_slip_skips_pass():
    a = run_arrays([(40, 3000, 0.15, 1.5), (40, 3000, 0.15, 1.5)])
    tw = a['wheel_t']
    om = a['wheel_rad_s'].copy()
    om[tw > 60 * S] = -1.0                           # reversing wheel in pass 2
    a['wheel_rad_s'] = om
    res = segment_run(**a)
    assert res.passes[1].skipped and 'no valid slip' in res.passes[1].reason


def test_trim_fraction_and_windows_option():
    a = run_arrays([(100, 3000, 0.15, 1.5)])
    res = segment_run(**a, config=SegmentationConfig(trim_fraction=0.2, windows=5))
    p = res.points[0]
    assert p.n == 5 and (p.trim_end_ns - p.trim_start_ns) / S == pytest.approx(60, abs=0.05)


@pytest.mark.parametrize('windows', [2, 5, 9, 13])
def test_windows_are_counted_and_computed_from_the_samples(windows):
    """``windows`` (n_i) splits the trimmed samples of a pass into that many consecutive
    groups: the number of window means, each mean, the SE and the CI are recomputed here from
    the force samples themselves (pass edges, 5 s trim, numpy.array_split), not read back from
    ``p.n`` (which is the configured number)."""
    a = run_arrays([(40, 3000, 0.15, 1.5)], force_noise=0.0)
    tf, f = a['force_t'], a['force_n'].copy()
    working = f >= 500
    f[working] += 10.0 * np.arange(np.count_nonzero(working))   # a ramp: every window differs
    a['force_n'] = f
    p, = segment_run(**a, config=SegmentationConfig(windows=windows)).points
    tw = tf[working]
    inside = (tf >= tw[0] + 5 * S) & (tf <= tw[-1] - 5 * S)
    means = np.array([g.mean() for g in np.array_split(f[inside], windows)])
    assert p.samples == np.count_nonzero(inside)
    assert (p.trim_start_ns, p.trim_end_ns) == (tf[inside][0], tf[inside][-1])
    assert (p.start_ns, p.end_ns) == (tw[0], tw[-1])
    assert p.window_force_n.size == p.window_slip.size == windows
    np.testing.assert_allclose(p.window_force_n, means, rtol=1e-12)
    se = np.std(means, ddof=1) / math.sqrt(windows)
    assert p.measured_net_traction_n == pytest.approx(means.mean(), rel=1e-12)
    assert p.standard_error_n == pytest.approx(se, rel=1e-9)
    assert p.ci95_halfwidth_n == pytest.approx(stats.t.ppf(0.975, windows - 1) * se, rel=1e-9)
    assert p.n == windows
    assert p.slip == pytest.approx(0.15, abs=1e-9)


def test_measured_efficiency_with_torque():
    res = segment_run(**run_arrays([(40, 3000, 0.15, 1.5)], torque=True, force_noise=0.0))
    assert res.has_torque
    assert res.points[0].efficiency == pytest.approx(0.6, abs=1e-3)


def test_interpolation_tolerance():
    s = clean_series([0, S], [0.0, 10.0])
    v = interpolate_at(s, [S // 2, 2 * S], tolerance_ns=S)
    assert v[0] == pytest.approx(5.0) and math.isnan(v[1])
    assert math.isnan(interpolate_at(s, [S // 2], tolerance_ns=S // 4)[0])


def test_config_validation():
    assert issubclass(AnalysisError, ValueError)
    with pytest.raises(AnalysisError):
        SegmentationConfig(windows=1).validate()
    with pytest.raises(AnalysisError):
        SegmentationConfig(trim_fraction=0.6).validate()


# ----------------------------------------------------------------------------- streaming
from tire_traction.analysis.segmentation import (FORCE, GROUND, TORQUE, WHEEL,  # noqa: E402
                                                 StreamingSegmenter)


def _same_result(a, b):
    assert a.warnings == b.warnings and a.has_torque == b.has_torque
    assert len(a.passes) == len(b.passes)
    for p, q in zip(a.passes, b.passes):
        for k, v in vars(p).items():
            w = getattr(q, k)
            if isinstance(v, np.ndarray):
                np.testing.assert_array_equal(v, w)      # bit-identical, NaN == NaN
            elif isinstance(v, float) and math.isnan(v):
                assert math.isnan(w), k
            else:
                assert v == w, (k, v, w)


def _arrival(a, rng, jitter_s=0.05, swaps=20, swap_s=3.0):
    """The run's samples in a recorder's storage order: log time = stamp + latency, and a few
    samples held back by up to ``swap_s`` (out of order within and across topics)."""
    sig, t, v = [], [], []
    for code, tk, vk in ((FORCE, 'force_t', 'force_n'), (GROUND, 'ground_t', 'ground_m_s'),
                         (WHEEL, 'wheel_t', 'wheel_rad_s'), (TORQUE, 'torque_t', 'torque_nm')):
        if tk in a:
            t.append(np.asarray(a[tk]))
            v.append(np.asarray(a[vk], dtype=float))
            sig.append(np.full(t[-1].size, code, dtype=np.int8))
    sig, t, v = np.concatenate(sig), np.concatenate(t), np.concatenate(v)
    log = t + rng.integers(0, int(jitter_s * S), t.size)
    if swaps:
        held = rng.choice(t.size, swaps, replace=False)
        log[held] += rng.integers(0, int(swap_s * S), swaps)
    order = np.argsort(log, kind='stable')
    return sig[order], t[order], v[order]


def _stream(arrival, config=None, every=500):
    seg = StreamingSegmenter(config, process_every=every)
    for s, t, v in zip(*(x.tolist() for x in arrival)):
        seg.add(s, t, v)
    return seg, seg.finish()


@pytest.mark.parametrize('seed', range(6))
def test_streaming_equals_batch_on_random_runs(seed):
    rng = np.random.default_rng(seed)
    passes = [(float(rng.uniform(12, 90)), float(rng.uniform(800, 6000)),
               float(rng.uniform(0.03, 0.35)), float(rng.uniform(0.8, 2.2)))
              for _ in range(int(rng.integers(2, 6)))]
    a = run_arrays(passes, turn_s=float(rng.uniform(5, 30)), seed=seed, torque=seed % 2 == 1,
                   stop_in_turn=0 if seed % 3 == 0 else None)
    a['wheel_rad_s'] = a['wheel_rad_s'].copy()
    a['wheel_rad_s'][rng.random(a['wheel_rad_s'].size) < 0.01] = np.nan
    cfg = SegmentationConfig(windows=int(rng.integers(3, 12)))
    batch = segment_run(**a, config=cfg)
    seg, streamed = _stream(_arrival(a, rng), cfg, every=int(rng.integers(50, 2000)))
    _same_result(batch, streamed)
    assert sum(seg.late) == 0 and streamed.stats['late']['force'] == 0


def test_streaming_memory_bounded_by_the_longest_pass():
    def peak(n_passes):
        a = run_arrays([(60, 3000, 0.15, 1.5)] * n_passes, turn_s=20)
        seg, res = _stream(_arrival(a, np.random.default_rng(0)), every=2000)
        assert len(res.points) == n_passes
        return seg.peak_buffered
    small, large = peak(3), peak(12)
    # 60 s pass at 100 Hz = 6000 force samples (+ gap, horizon and batch of arrivals); the
    # peak depends on where the process() calls fall, not on the length of the run
    assert large <= small + 2000
    assert large < 6000 + 2.5 * 170 + 10 * 170 + 2000 + 500


def test_late_sample_dropped_and_counted():
    a = run_arrays([(40, 3000, 0.15, 1.5), (40, 4000, 0.2, 1.5)])
    arr = _arrival(a, np.random.default_rng(1), swaps=0)
    sig, t, v = (x.copy() for x in arr)
    # move one force sample of pass 1 30 s later in the stream: beyond the 10 s horizon
    i = int(np.flatnonzero((sig == FORCE) & (t > 30 * S))[0])
    j = int(np.flatnonzero(t > t[i] + 30 * S)[0])
    order = np.r_[np.arange(i), np.arange(i + 1, j), i, np.arange(j, t.size)]
    seg, res = _stream((sig[order], t[order], v[order]))
    assert seg.late[FORCE] == 1 and sum(seg.late) == 1
    assert any('reorder horizon' in w for w in res.warnings)
    keep = a['force_t'] != t[i]
    b = dict(a, force_t=a['force_t'][keep], force_n=a['force_n'][keep])
    ref = segment_run(**b)
    assert [p.measured_net_traction_n for p in res.points] == \
        [p.measured_net_traction_n for p in ref.points]
    # within the horizon nothing is lost
    _same_result(segment_run(**a), _stream(_arrival(a, np.random.default_rng(2), swaps=50,
                                                    swap_s=9.0))[1])


def test_sensor_dropout_does_not_grow_memory():
    # the radar dies for 10 min in the middle of a long run: its force samples are aligned
    # (with no ground speed) after max_interp_gap_s, not held until the radar comes back
    a = run_arrays([(60, 3000, 0.15, 1.5)] * 12, turn_s=20)
    keep = ~((a['ground_t'] > 200 * S) & (a['ground_t'] < 800 * S))
    a['ground_t'], a['ground_m_s'] = a['ground_t'][keep], a['ground_m_s'][keep]
    seg, res = _stream(_arrival(a, np.random.default_rng(3)), every=2000)
    _same_result(segment_run(**a), res)
    assert seg.peak_buffered < 6000 + 60 * 100 + 12 * 170 + 2000 + 500
    assert any(p.skipped and 'no valid slip' in p.reason for p in res.passes)


def test_interpolation_not_across_long_gaps():
    s = clean_series([0, 100 * S], [1.0, 3.0])
    assert interpolate_at(s, [S // 10], S)[0] == pytest.approx(1.002)
    assert math.isnan(interpolate_at(s, [S // 10], S, max_span_ns=60 * S)[0])
    assert interpolate_at(s, [0], S, max_span_ns=60 * S)[0] == 1.0          # exact hit
    assert interpolate_at(s, [S // 10], S, max_span_ns=101 * S)[0] == pytest.approx(1.002)


# ----------------------------------------------------------------- edges of the rule
def test_documented_defaults():
    c = SegmentationConfig()
    assert (c.windows, c.trim_s, c.trim_fraction, c.force_threshold_n, c.min_speed_m_s,
            c.max_gap_s, c.min_pass_s, c.align_tolerance_s, c.rolling_radius_m,
            c.max_interp_gap_s, c.reorder_horizon_s) == (9, 5.0, 0.0, 500.0, 0.2, 2.0, 10.0,
                                                         0.25, 0.79, 60.0, 10.0)


def test_config_bounds_are_inclusive_where_documented():
    SegmentationConfig(windows=2, trim_s=0.0, reorder_horizon_s=0.0).validate()
    SegmentationConfig(windows=3, trim_s=0.5, reorder_horizon_s=0.5).validate()
    SegmentationConfig(reorder_horizon_s=999999.5, trim_fraction=0.0).validate()
    for bad in ({'trim_s': -0.5}, {'reorder_horizon_s': -0.5}, {'windows': 2.5},
                {'reorder_horizon_s': 1e6}, {'trim_fraction': -0.1}, {'rolling_radius_m': 0.0},
                {'rolling_radius_m': -0.5}, {'max_gap_s': 0.0}, {'min_pass_s': -1.0},
                {'align_tolerance_s': 0.0}, {'max_interp_gap_s': -1.0}):
        with pytest.raises(AnalysisError):
            SegmentationConfig(**bad).validate()
    assert Series(np.zeros(0, np.int64), np.zeros(0)).dropped == 0
    assert Series(np.zeros(0, np.int64), np.zeros(0)).duplicates == 0


def test_detect_passes_public_function():
    a = run_arrays([(30, 2500, 0.1, 1.8), (30, 4000, 0.2, 1.5)], force_noise=0.0)
    force = clean_series(a['force_t'], a['force_n'])
    ground = clean_series(a['ground_t'], a['ground_m_s'])
    cfg = SegmentationConfig()
    spans = detect_passes(force, ground, cfg)
    assert len(spans) == 2
    for (i0, i1), (t0, d) in zip(spans, ((10.0, 30), (60.0, 30))):
        assert force.t[i0] == pytest.approx(t0 * S, abs=0.011 * S)
        assert (force.t[i1] - force.t[i0]) / S == pytest.approx(d, abs=0.02)
    assert detect_passes(force, None, cfg) == spans          # unknown speed does not veto
    # a stop with the plough loaded: the ground speed splits the pass, unknown speed not
    tg, vg = a['ground_t'], a['ground_m_s'].copy()
    vg[(tg >= 23 * S) & (tg < 26 * S)] = 0.0        # 10-23 s and 26-40 s: two passes
    stopped = clean_series(tg, vg)
    assert len(detect_passes(force, stopped, cfg)) == 3
    assert len(detect_passes(force, None, cfg)) == 2
    one = clean_series(force.t[:1], force.v[:1])
    assert detect_passes(one, ground, cfg) == []             # one sample is no pass
    assert detect_passes(clean_series([], []), ground, cfg) == []


def test_interpolation_span_uses_the_bracketing_samples():
    s = clean_series([0, 10 * S, 20 * S], [0.0, 1.0, 2.0])
    # 10.5 s: bracketed by 10 s and 20 s (10 s apart, within a 15 s span)
    assert interpolate_at(s, [10 * S + S // 2], S, max_span_ns=15 * S)[0] == pytest.approx(1.05)
    assert math.isnan(interpolate_at(s, [10 * S + S // 2], S, max_span_ns=9 * S)[0])
    # an exact hit on the last sample needs no bracket, however long the gap before it
    assert interpolate_at(s, [20 * S], S, max_span_ns=5 * S)[0] == 2.0


def test_efficiency_only_where_the_axle_takes_power():
    a = run_arrays([(40, 3000, 0.15, 1.5)], torque=True, force_noise=0.0)
    tq = a['torque_nm'].copy()
    tt = a['torque_t']
    tq[(tt >= 25 * S) & (tt < 32 * S)] = -0.1     # 7 s of a slightly negative axle torque
    a['torque_nm'] = tq
    p, = segment_run(**a).points
    # T w <= 0 there: no measured efficiency (not a negative one); the rest is 0.6
    assert p.efficiency == pytest.approx(0.6, abs=0.01)
    assert np.all(p.window_efficiency[np.isfinite(p.window_efficiency)] > 0.5)


def test_windows_without_slip_are_named_in_a_warning():
    a = run_arrays([(40, 3000, 0.15, 1.5), (40, 3000, 0.15, 1.5)])
    om = a['wheel_rad_s'].copy()
    tw = a['wheel_t']
    om[(tw > 16 * S) & (tw < 22 * S)] = np.nan    # the first windows of pass 1: no slip
    a['wheel_rad_s'] = om
    res = segment_run(**a)
    assert any(w.startswith('pass 1: ') and 'window(s) without valid slip' in w
               for w in res.warnings), res.warnings


def test_all_unusable_names_each_pass():
    a = run_arrays([(12, 3000, 0.15, 1.5), (12, 3000, 0.15, 1.5)])
    with pytest.raises(SegmentationError, match=r'pass 1: .*; pass 2: '):
        segment_run(**a, config=SegmentationConfig(trim_s=5.99, windows=50))


@pytest.mark.parametrize('signal,what', [('force_n', 'drawbar force'),
                                         ('wheel_rad_s', 'wheel speed'),
                                         ('ground_m_s', 'ground speed')])
def test_a_signal_without_finite_samples_is_named(signal, what):
    a = run_arrays([(30, 3000, 0.15, 1.5)])
    a[signal] = np.full(a[signal].size, np.nan)
    with pytest.raises(SegmentationError, match=f'no finite {what} samples .*none finite'):
        segment_run(**a)


def test_streaming_counters():
    a = run_arrays([(30, 3000, 0.15, 1.5)], torque=True)
    a['torque_nm'] = a['torque_nm'].copy()
    a['torque_nm'][:7] = np.nan
    res = segment_run(**a)
    st = res.stats
    assert st['received'] == {'force': a['force_t'].size, 'ground': a['ground_t'].size,
                              'wheel': a['wheel_t'].size, 'torque': a['torque_t'].size}
    assert st['dropped'] == {'force': 0, 'ground': 0, 'wheel': 0, 'torque': 7}
    assert st['duplicates'] == st['late'] == {'force': 0, 'ground': 0, 'wheel': 0, 'torque': 0}
    seg = StreamingSegmenter()
    with pytest.raises(AnalysisError, match='differ in length'):
        seg.extend([FORCE, FORCE], [1, 2, 3], [1.0, 2.0, 3.0])


def test_streaming_one_or_two_samples_at_a_time_and_without_a_gap_limit():
    a = run_arrays([(25, 3000, 0.15, 1.5), (25, 4000, 0.2, 1.4)], turn_s=8,
                   rates=(50, 25, 10))
    a['wheel_rad_s'] = a['wheel_rad_s'].copy()
    a['wheel_rad_s'][::5] = np.nan          # batches of two with one non-finite sample
    for cfg in (SegmentationConfig(), SegmentationConfig(max_interp_gap_s=math.inf)):
        ref = segment_run(**a, config=cfg)
        for every in (1, 2):
            _same_result(ref, _stream(_arrival(a, np.random.default_rng(5), swaps=0), cfg,
                                      every=every)[1])


def test_clean_series_counts():
    c = clean_series([3, 1, 1, 2, 5], [np.nan, 1.0, 2.0, 3.0, 4.0])
    assert c.t.tolist() == [1, 2, 5] and c.v.tolist() == [1.0, 3.0, 4.0]
    assert (c.dropped, c.duplicates) == (1, 1)
    c = clean_series([1, 2], [1.0, 2.0])
    assert (c.dropped, c.duplicates) == (0, 0)


def test_point_statistics_of_no_or_one_window_without_warnings():
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        assert all(math.isnan(x) for x in point_statistics([]))
        assert all(math.isnan(x) for x in point_statistics([np.nan, np.nan]))
        m, se, ci = point_statistics([4.0, np.nan])
        assert m == 4.0 and math.isnan(se) and math.isnan(ci)


def test_moving_at_exactly_the_speed_threshold_is_working():
    res = segment_run(**run_arrays([(30, 3000, 0.15, 0.2)]))     # 0.2 m/s = min_speed_m_s
    assert len(res.points) == 1


def test_a_gap_of_exactly_max_gap_keeps_the_pass():
    # a 30 s pass (10 s to 40 s) with the gap at 25 s: 15 s of pass each side of it, both
    # longer than min_pass_s (10 s); 3 s after the pass (> max_gap_s) end the run
    a = run_arrays([(30, 3000, 0.15, 1.5)], turn_s=3.0, force_noise=0.0)
    tf = a['force_t']
    for gap_s, passes in ((2.0, 1), (2.02, 2)):
        keep = ~((tf > 25 * S) & (tf < 25 * S + int(gap_s * S)))
        b = dict(a, force_t=tf[keep], force_n=a['force_n'][keep])
        assert len(segment_run(**b).passes) == passes, gap_s
        # the same gap inside one batch of the pass detector, and between two (fed one
        # sample at a time)
        force = clean_series(b['force_t'], b['force_n'])
        assert len(detect_passes(force, None, SegmentationConfig())) == passes, gap_s
        cfg = SegmentationConfig(reorder_horizon_s=0.0)
        got = _stream(_arrival(b, np.random.default_rng(0), jitter_s=1e-9, swaps=0), cfg,
                      every=1)[1]
        assert len(got.passes) == passes, gap_s


def test_skipped_pass_has_no_windows_and_no_trimmed_span():
    a = run_arrays([(40, 3000, 0.15, 1.5), (11, 3000, 0.15, 1.5)])
    res = segment_run(**a, config=SegmentationConfig(trim_s=6.0))
    p = res.passes[1]
    assert p.skipped and p.samples == 0 and (p.trim_start_ns, p.trim_end_ns) == (0, 0)
    assert p.window_force_n.size == p.window_slip.size == 0
    assert 'pass 2 skipped: 0 samples after trimming' in ' '.join(res.warnings)


def test_no_valid_slip_warning_names_the_pass():
    a = run_arrays([(40, 3000, 0.15, 1.5), (40, 3000, 0.15, 1.5)])
    om = a['wheel_rad_s'].copy()
    om[a['wheel_t'] > 60 * S] = -1.0
    a['wheel_rad_s'] = om
    res = segment_run(**a)
    assert any(w.startswith('pass 2 skipped: no valid slip') for w in res.warnings)


@pytest.mark.parametrize('seconds,defined', [(3.0, True), (1.2, False)])
def test_efficiency_needs_two_windows_with_it(seconds, defined):
    """Torque only at the start of the trimmed pass: 2 windows (of 9, 2.2 s each) or 1 have a
    measured efficiency; the point has one only with at least two."""
    a = run_arrays([(30, 3000, 0.15, 1.5)], torque=True, force_noise=0.0)
    tq = a['torque_nm'].copy()
    tt = a['torque_t']
    tq[(tt < 15 * S) | (tt > 15 * S + int(seconds * S))] = 0.0
    a['torque_nm'] = tq
    p, = segment_run(**a).points
    n = int(np.isfinite(p.window_efficiency).sum())
    assert n == (2 if defined else 1), p.window_efficiency
    assert math.isfinite(p.efficiency) == defined
    if defined:
        assert p.efficiency == pytest.approx(np.nanmean(p.window_efficiency))


def test_a_run_that_ends_during_a_pass():
    a = run_arrays([(30, 3000, 0.15, 1.5), (30, 4000, 0.2, 1.5)])
    cut = dict(a)
    end = 85 * S                                  # pass 2 runs 60..90 s: cut at 85 s
    for tk, vk in (('force_t', 'force_n'), ('ground_t', 'ground_m_s'),
                   ('wheel_t', 'wheel_rad_s')):
        keep = a[tk] < end
        cut[tk], cut[vk] = a[tk][keep], a[vk][keep]
    res = segment_run(**cut)
    assert len(res.points) == 2 and res.points[1].slip == pytest.approx(0.2, abs=1e-9)


def test_one_ground_sample_or_one_force_sample():
    a = run_arrays([(30, 3000, 0.15, 1.5)])
    one = dict(a, ground_t=a['ground_t'][400:401], ground_m_s=a['ground_m_s'][400:401])
    assert len(segment_run(**one).points) == 1    # unknown speed does not veto
    f = dict(a, force_t=a['force_t'][1500:1501], force_n=a['force_n'][1500:1501])
    with pytest.raises(SegmentationError, match='no pass found'):
        segment_run(**f)


def test_repeated_stamps_are_dropped_and_counted():
    a = run_arrays([(30, 3000, 0.15, 1.5)])
    i = 1500
    b = dict(a, force_t=np.insert(a["force_t"], i + 1, a["force_t"][i]),
             force_n=np.insert(a["force_n"], i + 1, 99999.0))   # after the first
    res = segment_run(**b)
    assert res.stats['duplicates']['force'] == 1
    assert any('repeated stamp' in w for w in res.warnings)
    ref = segment_run(**a)
    assert [p.measured_net_traction_n for p in res.points] == \
        [p.measured_net_traction_n for p in ref.points]


def test_late_across_batches_and_per_signal():
    seg = StreamingSegmenter()
    seg.extend([FORCE, FORCE], [1 * S, 20 * S], [600.0, 600.0])
    seg.extend([FORCE, TORQUE], [5 * S, 6 * S], [600.0, 10.0])   # 15 s before the newest
    assert seg.late[FORCE] == 1 and seg.late[TORQUE] == 1


def test_buffered_counts_what_is_held():
    seg = StreamingSegmenter(process_every=10**9)
    for k in range(5):
        seg.add(FORCE, (k + 1) * S, 600.0)
    assert seg.buffered == 5                       # in the arrival buffer
    seg.process()
    assert seg.buffered == 5                       # within the reorder horizon, unsettled
