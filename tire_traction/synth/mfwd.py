"""Build ``bags/mfwd_tractor``: a SYNTHETIC run of an MFWD tractor with four wheel joints,
drawing an implement at several drawbar loads.  Nothing in it is measured data.

``tire-traction make-bag --kind mfwd OUT [--seed 4497] [--force]``
(:mod:`tire_traction.cli.make_bag`)

The true parameter set is :data:`TRUE_MODEL_PARAMETERS` (soil, model) and
:data:`TRUE_VEHICLE_PARAMETERS` (the tractor), the same values as ``config/mfwd_tractor.yaml``
(a test checks they agree) and bags/README.md.  The tractor is the package's own
:class:`~tire_traction.model.vehicle.TractorModel` with the default semi-empirical model
(elliptic), so replaying the bag with those parameters scores the model against itself plus
noise, and calibrating from other soil values should find these again.

How a pass is made (seeded, deterministic):

* a rear-slip target per pass (:data:`PASS_SLIPS`: 4 ... 22 %), the plough lowered over 3 s
  and lifted over 2 s (the slip ramps from the self-propelled slip, where the predicted pull
  is zero, to the target); a ground speed that is lower at heavier pulls;
* the rear slip fluctuates around its target (AR(1), sigma 0.008, tau 1.5 s: soil
  variability); the front slip follows from the kinematic lead at the same ground speed,
  1 - s_f = (1 - s_r)/(1 + lead); wheel speeds omega = v / (r (1 - s)), each wheel with its
  encoder noise (0.3 %) and a steady +-0.15 % left/right radius difference;
* the drawbar force is the tractor's predicted pull at the instantaneous rear slip (fixed
  point of the weight transfer) plus draft noise (AR(1), 4 % of the pull, tau 0.6 s) and
  load-cell noise (40 N);
* the wheel torques (JointState effort) are the axle's gross traction per wheel times the
  rolling radius at that slip and the dynamic wheel load, with 1 % noise: the measured
  tractive efficiency F v / sum(T omega) is then the model's P / sum(GT / (1 - s)) plus
  noise;
* headland turns between passes: plough lifted (force 0 +- 40 N), the self-propelled slip.

Topics: ``/wheel_speed`` sensor_msgs/msg/JointState 50 Hz (joints :data:`JOINTS`: position
[rad], velocity [rad/s], effort = wheel torque [N m]); ``/ground_speed``
geometry_msgs/msg/TwistStamped 20 Hz; ``/drawbar_force`` geometry_msgs/msg/WrenchStamped
50 Hz.  Header stamps are the sample times, log times 1-4 ms later.  Storage: rosbag2
version 9, MCAP, zstd chunks, cdr.
"""
from __future__ import annotations


import numpy as np

from ..config import build_tractor, defaults
from ..config.node import DEFAULT_ROLLING_RADIUS_M
from ..model.vehicle import front_slip_from_lead
from .bagfile import TOPICS, write_run_bag
from .noise import ar1_noise

__all__ = ["TRUE_MODEL_PARAMETERS", "TRUE_VEHICLE_PARAMETERS", "JOINTS", "PASS_SLIPS",
           "SEED", "RATES_HZ", "TOPICS", "true_tractor", "build_run", "write_bag"]

#: the soil and model of the synthetic run (paper units; the rest: the package defaults)
TRUE_MODEL_PARAMETERS = {
    "soil.cohesion_kpa": 20.0,
    "soil.shear_modulus_m": 0.04,
    "model.kind": "semi_empirical",
    "model.deformation": "elliptic",
}
#: the tractor of the synthetic run (vehicle parameters, paper units)
TRUE_VEHICLE_PARAMETERS = {
    "vehicle.kind": "tractor",
    "vehicle.wheelbase_m": 2.5,
    "vehicle.hitch_height_m": 0.45,
    "vehicle.front_lead": 0.02,
    "axle.front.static_load_kn": 18.0,
    "axle.front.driven": True,
    "axle.front.wheels": 2,
    "axle.front.joints": ["front_left", "front_right"],
    "axle.front.rolling_radius_m": 0.60,
    "axle.front.tyre.outer_diameter_m": 1.24,
    "axle.front.tyre.section_height_m": 0.30,
    "axle.front.tyre.section_width_m": 0.34,
    "axle.front.tyre.contact_width_m": 0.28,
    "axle.front.tyre.deflection_m": 0.018,
    "axle.rear.static_load_kn": 26.0,
    "axle.rear.driven": True,
    "axle.rear.wheels": 2,
    "axle.rear.joints": ["rear_left", "rear_right"],
    "axle.rear.rolling_radius_m": DEFAULT_ROLLING_RADIUS_M,
}
JOINTS = ("front_left", "front_right", "rear_left", "rear_right")
#: rear-slip target of each pass [-]
PASS_SLIPS = (0.04, 0.06, 0.08, 0.10, 0.12, 0.15, 0.18, 0.22)
SEED = 4497
START_NS = 1_650_000_000 * 1_000_000_000    # arbitrary epoch
RATES_HZ = {"force": 50.0, "wheel": 50.0, "ground": 20.0}
_SIDE = (1.0015, 0.9985)     # left / right wheel speed factor (rolling-radius difference)


def true_tractor(soil=None):
    """The synthetic run's tractor (:class:`~tire_traction.model.vehicle.TractorModel`);
    ``soil``: paper-unit model parameters over :data:`TRUE_MODEL_PARAMETERS`."""
    p = defaults()
    p.update(TRUE_MODEL_PARAMETERS)
    p.update(soil or {})
    return build_tractor(p, TRUE_VEHICLE_PARAMETERS)


def _self_propelled_slip(tm) -> float:
    """The rear slip at which the predicted drawbar pull is zero (bisection)."""
    lo, hi = 0.0, 0.2
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if tm.evaluate_one(mid)[0] > 0.0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def _profile(rng, tm, slips=PASS_SLIPS):
    phases, t = [], 0.0
    s0 = _self_propelled_slip(tm)
    phases.append({"kind": "turn", "t0": t, "t1": t + 10.0, "v": 1.2})
    t += 10.0
    for i, s in enumerate(slips):
        p_kn = tm.evaluate_one(s)[0] / 1e3
        v = 2.0 - 0.04 * p_kn + rng.uniform(-0.03, 0.03)
        dur = 35.0 / v + 10.0 + rng.uniform(-2.0, 2.0)
        phases.append({"kind": "pass", "t0": t, "t1": t + dur, "v": v, "slip": s, "index": i})
        t += dur
        turn = 15.0 + rng.uniform(-2.0, 2.0)
        phases.append({"kind": "turn", "t0": t, "t1": t + turn, "v": 1.1})
        t += turn
    return phases, t, s0


def build_run(seed: int = SEED, soil=None, slips=PASS_SLIPS, rates=None):
    """Synthesize the run in memory (``soil``: model parameters over
    :data:`TRUE_MODEL_PARAMETERS`; ``slips``: the passes' rear-slip targets [-]; ``rates``:
    {signal: Hz} over :data:`RATES_HZ`; the defaults build ``bags/mfwd_tractor``).

    Returns a dict with per-signal ``t`` (int64 stamps [ns]), ``log`` (log times [ns]) and
    values: ``force`` [N], ``ground`` [m/s], ``wheel`` velocity / position / effort arrays
    (n x 4, :data:`JOINTS` order) with the true ``rear_slip`` [-] and predicted ``pull`` [N]
    at each wheel sample; ``phases``; ``self_propelled_slip``.
    """
    rng = np.random.default_rng(seed)
    tm = true_tractor(soil)
    rate = {**RATES_HZ, **(rates or {})}
    v_ = tm.vehicle
    r_f, r_r = v_.front.rolling_radius, v_.rear.rolling_radius
    phases, t_end, s0 = _profile(np.random.default_rng([seed, 1]), tm, slips)

    def grid(rate):
        return np.arange(int(t_end * rate)) / rate

    def targets(tt):
        v = np.zeros_like(tt)
        s = np.full_like(tt, s0)
        work = np.zeros_like(tt)
        for ph in phases:
            m = (tt >= ph["t0"]) & (tt < ph["t1"])
            x = tt[m] - ph["t0"]
            d = ph["t1"] - ph["t0"]
            if ph["kind"] == "pass":
                ramp = np.minimum(np.clip(x / 3.0, 0, 1), np.clip((d - x) / 2.0, 0, 1))
                v[m] = 1.2 + (ph["v"] - 1.2) * np.clip(x / 4.0, 0, 1)
                s[m] = s0 + (ph["slip"] - s0) * ramp
                work[m] = 1.0
            else:
                v[m] = ph["v"]
        return v, s, work

    # the rear slip on the wheel time base (50 Hz): target + soil variability while working
    tw = grid(rate["wheel"])
    v_w, s_w, work_w = targets(tw)
    s_r = np.clip(s_w + work_w * ar1_noise(rng, tw.size, 1 / rate["wheel"], 1.5, 0.008),
                  0.0, 0.6)
    s_f = front_slip_from_lead(s_r, v_.front_lead)
    v_fine = v_w * (1 + ar1_noise(rng, tw.size, 1 / rate["wheel"], 3.0, 0.01))
    om_r = v_fine / (r_r * (1 - s_r))
    om_f = v_fine / (r_f * (1 - s_f))
    vel = np.empty((tw.size, 4))
    for j, (om, side) in enumerate(((om_f, _SIDE[0]), (om_f, _SIDE[1]), (om_r, _SIDE[0]),
                                    (om_r, _SIDE[1]))):
        vel[:, j] = om * side * (1 + rng.normal(0, 0.003, tw.size))
    # wheel torques: gross traction per wheel x rolling radius at the state of that instant
    eff = np.empty((tw.size, 4))
    pull_w = np.empty(tw.size)
    nf, nr = v_.front.wheels, v_.rear.wheels
    for i in range(tw.size):
        st = tm.solve(s_r[i])
        pull_w[i] = st.drawbar_pull
        eff[i, 0:2] = st.front.gross_traction / nf * r_f
        eff[i, 2:4] = st.rear.gross_traction / nr * r_r
    eff *= 1 + rng.normal(0, 0.01, eff.shape)
    pos = np.concatenate((np.zeros((1, 4)), np.cumsum(
        0.5 * (vel[1:] + vel[:-1]) * np.diff(tw)[:, None], axis=0)))

    # ground speed (radar, 20 Hz)
    tg = grid(rate["ground"])
    vg = np.interp(tg, tw, v_fine) + rng.normal(0, 0.015, tg.size)
    # drawbar force (50 Hz): the predicted pull at the rear slip of that instant + noise,
    # 0 with the implement lifted
    tf = grid(rate["force"])
    work_f = np.interp(tf, tw, work_w)
    p_true = np.interp(tf, tw, pull_w) * (work_f > 0)
    f = p_true * (1 + ar1_noise(rng, tf.size, 1 / rate["force"], 0.6, 0.04)) \
        + rng.normal(0, 40.0, tf.size)

    to_ns = lambda x: START_NS + np.round(x * 1e9).astype(np.int64)
    lat = lambda n: rng.integers(1_000_000, 4_000_000, n)
    tw_ns, tg_ns, tf_ns = to_ns(tw), to_ns(tg), to_ns(tf)
    return {
        "force": {"t": tf_ns, "log": tf_ns + lat(tf_ns.size), "value": f},
        "ground": {"t": tg_ns, "log": tg_ns + lat(tg_ns.size), "value": vg},
        "wheel": {"t": tw_ns, "log": tw_ns + lat(tw_ns.size), "value": vel, "position": pos,
                      "effort": eff, "rear_slip": s_r, "pull": pull_w},
        "phases": phases, "self_propelled_slip": s0,
    }


def write_bag(run, out_dir, custom_data=None):
    """Write a run from :func:`build_run` as a rosbag2 directory (MCAP, zstd chunks), with
    metadata.yaml's ``custom_data`` {str: str}."""
    def wheel(JointState, header, d, i):
        return JointState(header=header, name=list(JOINTS),
                          position=np.ascontiguousarray(d["position"][i]),
                          velocity=np.ascontiguousarray(d["value"][i]),
                          effort=np.ascontiguousarray(d["effort"][i]))
    return write_run_bag(run, out_dir, wheel, ("base_link", "radar", "drawbar_load_cell"),
                         custom_data)
