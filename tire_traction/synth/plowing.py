"""Build ``bags/plowing_u650``: a rosbag2 (MCAP) reconstruction of the paper's plowing test.

``tire-traction make-bag OUT [--seed 650] [--rate FORCE_HZ] [--force]``
(:mod:`tire_traction.cli.make_bag`)

What is measured and what is synthesised (bags/README.md says the same):

* **Measured (paper, table 2):** for each of the nine operating points the wheel slip
  (6, 9, 14, 17, 18, 20, 25, 26, 29 %), the mean net traction [kN] and its standard error.
  The bag is built so that the replay's segmentation (default options) gives back exactly
  these statistics: each pass's n_i = 9 window means are drawn at random (seeded), then
  rescaled to the table's mean and SE exactly; the force samples of each window are shifted
  so that they average exactly to the window mean; the wheel speed of each pass is scaled so
  that the pass's mean slip is exactly the table's slip.
* **Synthesised:** everything else — time line, plowing speeds (1.35–1.95 m/s, lower at
  heavier settings), the within-pass fluctuations (AR(1) noise of draft and slip), sensor
  noise, plough lowering / lifting ramps, headland turns (plough lifted, force ≈ 0, slower
  turning, one stop after pass 4), sensor rates and latencies, frame and joint names. No
  torque is recorded: the paper publishes no measured efficiency.

Topics (see docs/ARCHITECTURE.md "Signals"):
``/wheel_speed`` sensor_msgs/msg/JointState 50 Hz (joint ``rear_left_wheel_joint``, velocity
[rad/s], position [rad], no effort); ``/ground_speed`` geometry_msgs/msg/TwistStamped 20 Hz
(radar, linear.x [m/s]); ``/drawbar_force`` geometry_msgs/msg/WrenchStamped 50 Hz (force.x
[N]). Header stamps are the sample times; log times add a 1–4 ms transport delay.
Storage: rosbag2 version 9, MCAP with zstd chunk compression, cdr, ros2msg schemas.
"""

import math

import numpy as np

from ..analysis.segmentation import (SegmentationConfig, clean_series, detect_passes,
                                     interpolate_at, slip_series, trimmed_indices,
                                     window_slices)
from ..config.node import DEFAULT_ROLLING_RADIUS_M
from ..model.paper import TABLE2 as _PAPER_TABLE2
from .bagfile import recorder_qos, write_run_bag
from .noise import ar1_noise

__all__ = ['TABLE2', 'ROLLING_RADIUS_M', 'JOINT_NAME', 'build_run', 'write_bag']

#: table 2 of the paper: slip [%], mean net traction [kN], standard error [kN]
TABLE2 = tuple(row[:3] for row in _PAPER_TABLE2)
ROLLING_RADIUS_M = DEFAULT_ROLLING_RADIUS_M
JOINT_NAME = 'rear_left_wheel_joint'
N_WINDOWS = 9
START_NS = 1_400_000_000 * 1_000_000_000   # arbitrary epoch (2014-05-13 16:53:20 UTC)
RATES_HZ = {'force': 50.0, 'wheel': 50.0, 'ground': 20.0}


def _profile(seed):
    """Piecewise time line of the run: list of phases with start/end [s] and targets."""
    rng = np.random.default_rng([seed, 1])
    phases = []
    t = 0.0
    # approach: tractor moving slowly to the first furrow, plough lifted
    phases.append(dict(kind='turn', t0=t, t1=t + 12.0, v=1.1, stop=False))
    t += 12.0
    for i, (s_pct, _, _) in enumerate(TABLE2):
        v = 1.95 - 0.025 * (s_pct - 6) + rng.uniform(-0.03, 0.03)   # heavier setting: slower
        dur = 60.0 / v + rng.uniform(-4, 4) + 14.0                  # ~60 m of steady plowing
        phases.append(dict(kind='pass', t0=t, t1=t + dur, v=v, slip=s_pct / 100.0, index=i))
        t += dur
        turn = 22.0 + rng.uniform(-3, 3) + (10.0 if i == 3 else 0.0)
        phases.append(dict(kind='turn', t0=t, t1=t + turn, v=1.0, stop=(i == 3)))
        t += turn
    return phases, t


def build_run(seed=650, force_rate_hz=None):
    """Synthesize the run in memory (a few hundred thousand floats).

    Returns a dict with per-signal 't' (int64 stamps [ns]) and values: force [N],
    ground [m/s], wheel [rad/s], wheel position [rad]; and 'targets' (table 2 per pass).
    """
    rates = dict(RATES_HZ)
    if force_rate_hz:
        rates['force'] = float(force_rate_hz)
    rng = np.random.default_rng(seed)
    phases, t_end = _profile(seed)
    r = ROLLING_RADIUS_M

    def grid(rate):
        n = int(t_end * rate)
        return np.arange(n) / rate

    # ---- true (noise-free) speed and slip profiles on a fine time base
    def speed_slip_force(tt):
        v = np.zeros_like(tt)
        s = np.zeros_like(tt)
        f = np.zeros_like(tt)
        for ph in phases:
            m = (tt >= ph['t0']) & (tt < ph['t1'])
            x = tt[m] - ph['t0']
            d = ph['t1'] - ph['t0']
            if ph['kind'] == 'pass':
                # plough lowering over 3 s while accelerating, lifting over 2 s at the end
                up = np.clip(x / 3.0, 0, 1)
                down = np.clip((d - x) / 2.0, 0, 1)
                ramp = np.minimum(up, down)
                v[m] = 1.0 + (ph['v'] - 1.0) * np.clip(x / 4.0, 0, 1)
                s[m] = 0.03 + (ph['slip'] - 0.03) * ramp
                f[m] = 1000.0 * TABLE2[ph['index']][1] * ramp
            else:
                v_turn = np.full(x.shape, ph['v'])
                if ph['stop']:
                    # slow down, stand still for 8 s in the middle of the turn, drive off
                    mid = d / 2
                    v_turn *= np.clip(np.abs(x - mid) / 3.0 - 4.0 / 3.0, 0, 1)
                v[m] = v_turn
                s[m] = 0.03
                f[m] = 0.0
        return v, s, f

    out = {}
    # ground speed (radar, 20 Hz)
    tg = grid(rates['ground'])
    v_true, _, _ = speed_slip_force(tg)
    vg = v_true * (1 + ar1_noise(rng, tg.size, 1 / rates['ground'], 3.0, 0.015)) \
        + rng.normal(0, 0.02, tg.size)
    vg = np.where(v_true > 0, np.maximum(vg, 0.0), 0.0)
    # wheel (encoder, 50 Hz): omega = v / (r (1 - s)), slip fluctuates with the soil
    tw = grid(rates['wheel'])
    v_w, s_w, _ = speed_slip_force(tw)
    s_noise = ar1_noise(rng, tw.size, 1 / rates['wheel'], 1.5, 0.012)
    s_act = np.clip(s_w + np.where(v_w > 0, s_noise, 0.0), 0.0, 0.6)
    v_fine = v_w * (1 + ar1_noise(rng, tw.size, 1 / rates['wheel'], 3.0, 0.015))
    om = np.where(v_w > 0, v_fine / (r * (1 - s_act)), 0.0) * (1 + rng.normal(0, 0.004, tw.size))
    # drawbar force (load cell, 100 Hz): draft fluctuates ±8 % (clods, depth changes)
    tf = grid(rates['force'])
    _, _, f_true = speed_slip_force(tf)
    f = f_true * (1 + ar1_noise(rng, tf.size, 1 / rates['force'], 0.6, 0.08)) \
        + rng.normal(0, 35.0, tf.size)

    to_ns = lambda x: START_NS + np.round(x * 1e9).astype(np.int64)
    tf_ns, tg_ns, tw_ns = to_ns(tf), to_ns(tg), to_ns(tw)

    # ---- make the replay's statistics equal table 2 exactly
    cfg = SegmentationConfig(windows=N_WINDOWS, rolling_radius_m=r)
    force = clean_series(tf_ns, f)
    ground = clean_series(tg_ns, vg)
    spans = detect_passes(force, ground, cfg)
    if len(spans) != len(TABLE2):
        raise RuntimeError(f'synthesis found {len(spans)} passes, expected {len(TABLE2)}')
    tol = int(cfg.align_tolerance_s * 1e9)
    for (i0, i1), (s_pct, mean_kn, se_kn) in zip(spans, TABLE2):
        idx = trimmed_indices(force, i0, i1, cfg)
        z = rng.standard_normal(N_WINDOWS)
        z = (z - z.mean()) / z.std(ddof=1)
        targets = 1000.0 * mean_kn + 1000.0 * se_kn * math.sqrt(N_WINDOWS) * z
        targets += 1000.0 * mean_kn - targets.mean()
        for sl, w in zip(window_slices(idx.size, N_WINDOWS), targets):
            j = idx[sl]
            f[j] += w - f[j].mean()
        # wheel speed: scale omega so that the pass's mean slip is the table's slip
        t_a, t_b = tf_ns[idx[0]], tf_ns[idx[-1]]
        ft = tf_ns[idx]
        for _ in range(3):  # exact after the first step (linear in 1/omega); repeat for fp
            wheel = clean_series(tw_ns, om)
            s = slip_series(interpolate_at(wheel, ft, tol), interpolate_at(ground, ft, tol), r)
            ws = [np.nanmean(s[sl]) for sl in window_slices(idx.size, N_WINDOWS)]
            s_meas = float(np.mean(ws))
            k = (1 - s_meas) / (1 - s_pct / 100.0)
            if abs(k - 1) < 1e-15:
                break
            # factor k inside the pass (±1 s), tapering to 1 over 3 s outside
            dt = np.maximum(t_a - 1_000_000_000 - tw_ns, tw_ns - t_b - 1_000_000_000) / 1e9
            taper = np.clip(1 - dt / 3.0, 0, 1)
            om *= 1 + (k - 1) * taper
    # check that the adjustments did not move the passes
    if detect_passes(clean_series(tf_ns, f), ground, cfg) != spans:
        raise RuntimeError('force adjustment changed the pass detection')
    pos = np.concatenate(([0.0], np.cumsum(0.5 * (om[1:] + om[:-1]) * np.diff(tw))))
    lat = lambda n: rng.integers(1_000_000, 4_000_000, n)
    out['force'] = dict(t=tf_ns, log=tf_ns + lat(tf_ns.size), value=f)
    out['ground'] = dict(t=tg_ns, log=tg_ns + lat(tg_ns.size), value=vg)
    out['wheel'] = dict(t=tw_ns, log=tw_ns + lat(tw_ns.size), value=om, position=pos)
    out['targets'] = TABLE2
    out['phases'] = phases
    return out


def _qos():
    return recorder_qos()


def write_bag(run, out_dir, custom_data=None):
    """Write a run from :func:`build_run` as a rosbag2 directory (MCAP, zstd chunks), with
    metadata.yaml's ``custom_data`` {str: str}."""
    empty = np.zeros(0, dtype=np.float64)

    def wheel(JointState, header, d, i):
        return JointState(header=header, name=[JOINT_NAME], position=np.array([d['position'][i]]),
                          velocity=np.array([d['value'][i]]), effort=empty)
    return write_run_bag(run, out_dir, wheel, ('base_link', 'radar', 'dynamometric_frame'),
                         custom_data)
