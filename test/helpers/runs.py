"""Synthetic field runs as arrays (no bag, no ROS): the input of ``segment_run`` and of the
small test bags of :mod:`helpers.bags`."""
import numpy as np

__all__ = ['S', 'R0', 'run_arrays']

S = 1_000_000_000          # ns per s
R0 = 0.79                  # rolling radius [m] the wheel speeds are made with


def run_arrays(passes, turn_s=20.0, stop_in_turn=None, rates=(100, 50, 20), seed=0,
               force_noise=50.0, torque=False):
    """passes: list of (duration_s, force_N, slip, v_m_s). Returns the segment_run args."""
    rng = np.random.default_rng(seed)
    segs, t = [], 10.0
    for d, f, s, v in passes:
        segs.append((t, t + d, f, s, v, True))
        t += d
        segs.append((t, t + turn_s, 0.0, 0.02, 1.0, False))
        t += turn_s
    t_end = t

    def sample(rate):
        tt = np.arange(int(t_end * rate)) / rate
        f = np.zeros_like(tt)
        s = np.full_like(tt, 0.02)
        v = np.full_like(tt, 1.0)
        for a, b, ff, ss, vv, _ in segs:
            m = (tt >= a) & (tt < b)
            f[m], s[m], v[m] = ff, ss, vv
        if stop_in_turn is not None:
            a, b = segs[2 * stop_in_turn + 1][:2]
            m = (tt >= a + 5) & (tt < b - 5)
            v[m] = 0.0
        return tt, f, s, v

    tf, f, _, _ = sample(rates[0])
    f = f + rng.normal(0, force_noise, f.size)
    tw, _, sw, vw = sample(rates[1])
    om = vw / (R0 * (1 - sw))
    tg, _, _, vg = sample(rates[2])
    ns = lambda x: (x * S).astype(np.int64)
    out = dict(force_t=ns(tf), force_n=f, ground_t=ns(tg), ground_m_s=vg, wheel_t=ns(tw),
               wheel_rad_s=om)
    if torque:
        # efficiency eta = F v / (T omega) = 0.6 during passes
        tq = np.where(f[:: rates[0] // rates[1]][: tw.size] > 500,
                      np.interp(tw, tf, f) * vw / (0.6 * np.maximum(om, 1e-9)), 0.0)
        out.update(torque_t=ns(tw), torque_nm=tq)
    return out
