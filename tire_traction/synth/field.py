"""``bags/field_zones``: a SYNTHETIC ploughing run over a field with two soil zones, with a
GNSS receiver (position and velocity) instead of a radar (bags/README.md, docs/field.md).

The field lies in UTM zone 32N (EPSG:32632), its south-west corner at easting
:data:`FIELD_E0`, northing :data:`FIELD_N0` (both multiples of 25 m, so that the map's
default 25-m cells cover one zone each).  Strips run east-west, :data:`STRIP_LENGTH_M` long,
:data:`STRIP_SPACING_M` apart (the plough's working width), driven alternately eastward and
westward, joined by half-circle headland turns with the plough lifted.  The soil: cohesion
c = :data:`ZONE_WEST` west of ``FIELD_E0 + ZONE_BOUNDARY_M``, :data:`ZONE_EAST` east of it,
every other soil value the configured one (``config/field_zones.yaml``: the paper's sandy
loam, K = 0.05 m).

Each strip has its own draft level (the plough depth): the target slip in each zone is the
slip at which that zone's pull curve gives the draft, so the slip jumps at the zone boundary
as a real wheel's would.  Around the target, the noise and sensors of
:mod:`tire_traction.synth.soil_runs` (slip AR(1) +-1.2 points, tau 1.5 s; speed AR(1)
+-1.5 %, tau 3 s; draft AR(1) +-8 % (0.6 s) and +-12 % (1.5 s); load cell 35 N, encoder
0.4 %); the pull is the zone's net traction at the actual slip; the wheel torque (JointState
effort) is r NT (1 - s) / TE of the zone's model (TE of eq. 16), so the measured efficiency
is the model's up to the draft noise.  Plough lowering 3 s, lifting 2 s.

GNSS at 10 Hz (one epoch: the fix and the velocity carry the same stamp, as receivers
publish them): ``/fix`` NavSatFix (RTK: status 2, service GPS+GLONASS, +-2 cm horizontal
noise, diagonal covariance, type 2), ``/fix_velocity`` TwistWithCovarianceStamped in ENU
(``linear.x`` east, ``linear.y`` north, +-0.02 m/s).  During the third headland turn the
receiver loses its fix for 3 s: status -1 with latitude = longitude = 0 (as drivers publish
it).  Log times: stamp + 1-4 ms (wheel, force), + 25-45 ms (GNSS).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..config import build_model, defaults, validate
from .plowing import JOINT_NAME, ROLLING_RADIUS_M, START_NS
from .noise import ar1_noise

__all__ = ["build_run", "write_bag", "FIELD_E0", "FIELD_N0", "UTM_EPSG", "ZONE_WEST",
           "ZONE_EAST", "ZONE_BOUNDARY_M", "STRIP_LENGTH_M", "STRIP_SPACING_M", "STRIPS",
           "TOPICS", "TYPES", "zone_truth"]

UTM_EPSG = 32632                 #: UTM zone 32N (WGS84)
FIELD_E0 = 675_000.0             #: [m] south-west corner, easting
FIELD_N0 = 5_325_000.0           #: [m] south-west corner, northing (about 48.05 N, 11.34 E)
STRIP_LENGTH_M = 150.0
STRIP_SPACING_M = 8.0
STRIPS = 7
ZONE_BOUNDARY_M = 75.0           #: [m] east of FIELD_E0: the zones' boundary
ZONE_WEST = {"soil.cohesion_kpa": 12.0}   #: loose soil
ZONE_EAST = {"soil.cohesion_kpa": 40.0}   #: firm soil
#: the draft level of each strip, in driving order [N]
DRAFTS_N = (2300.0, 3300.0, 2000.0, 2900.0, 2600.0, 3500.0, 2400.0)
RATES_HZ = {"wheel": 50.0, "force": 50.0, "gnss": 10.0}
TOPICS = {"wheel": "/wheel_speed", "force": "/drawbar_force", "fix": "/fix",
          "velocity": "/fix_velocity"}
TYPES = {"wheel": "sensor_msgs/msg/JointState", "force": "geometry_msgs/msg/WrenchStamped",
         "fix": "sensor_msgs/msg/NavSatFix",
         "velocity": "geometry_msgs/msg/TwistWithCovarianceStamped"}
_TURN_R = STRIP_SPACING_M / 2
_TURN_V = 1.0
_NOFIX = (2, 3.0)                 # (turn index, seconds): the fix lost


def zone_truth(easting_m: float) -> dict:
    """The true soil values (over the configured ones) at an easting [m, UTM 32N]."""
    return dict(ZONE_WEST if easting_m < FIELD_E0 + ZONE_BOUNDARY_M else ZONE_EAST)


def _zone_models():
    base = defaults()
    out = []
    for z in (ZONE_WEST, ZONE_EAST):
        p = dict(base)
        p.update(z)
        out.append(build_model(validate(p)))
    return out


def _slip_for(model, draft: float) -> float:
    s = np.linspace(0.01, 0.6, 600)
    f = np.asarray(model.net_traction(s), dtype=float)
    return float(np.interp(draft, f, s))


def _path(rng):
    """Phases: each strip (x from, x to, y, speed, draft) and each turn, with times [s]."""
    phases = []
    t = 8.0                                        # standing still, then off
    for i in range(STRIPS):
        y = STRIP_SPACING_M * (i + 0.5)
        east = i % 2 == 0
        v = 1.85 - 0.1 * (DRAFTS_N[i] - 2000.0) / 1500.0 + rng.uniform(-0.03, 0.03)
        dur = STRIP_LENGTH_M / v
        phases.append({"kind": "strip", "t0": t, "t1": t + dur, "y": y, "east": east,
                       "v": v, "draft": DRAFTS_N[i], "index": i})
        t += dur
        if i < STRIPS - 1:
            d = math.pi * _TURN_R / _TURN_V
            phases.append({"kind": "turn", "t0": t, "t1": t + d, "y": y, "east": east,
                           "index": i})
            t += d
    return phases, t + 4.0


def _kinematics(phases, t):
    """True antenna position (x east, y north) [m from the SW corner], velocity (vE, vN)
    [m/s] and the phase index at times ``t`` [s]."""
    x = np.zeros_like(t)
    y = np.zeros_like(t)
    ve = np.zeros_like(t)
    vn = np.zeros_like(t)
    ph_i = np.full(t.shape, -1)
    first = phases[0]
    x[:] = 0.0
    y[:] = first["y"]
    for k, ph in enumerate(phases):
        m = (t >= ph["t0"]) & (t < ph["t1"])
        u = t[m] - ph["t0"]
        ph_i[m] = k
        if ph["kind"] == "strip":
            v = ph["v"]
            # accelerate over 2 s from 1 m/s (the turn's speed) to the working speed
            a = (v - 1.0) / 2.0
            dist = np.where(u < 2.0, u + 0.5 * a * u * u, 2.0 + a * 2.0 + (u - 2.0) * v)
            speed = np.where(u < 2.0, 1.0 + a * u, v)
            scale = STRIP_LENGTH_M / (2.0 + a * 2.0 + (ph["t1"] - ph["t0"] - 2.0) * v)
            dist *= scale
            speed = speed * scale
            sgn = 1.0 if ph["east"] else -1.0
            x[m] = dist if ph["east"] else STRIP_LENGTH_M - dist
            y[m] = ph["y"]
            ve[m] = sgn * speed
            vn[m] = 0.0
        else:
            ang = u * _TURN_V / _TURN_R               # half circle northward
            cx = STRIP_LENGTH_M if ph["east"] else 0.0
            sgn = 1.0 if ph["east"] else -1.0
            x[m] = cx + sgn * _TURN_R * np.sin(ang)
            y[m] = ph["y"] + _TURN_R * (1 - np.cos(ang))
            ve[m] = sgn * _TURN_V * np.cos(ang)
            vn[m] = _TURN_V * np.sin(ang)
    last = phases[-1]
    after = t >= last["t1"]
    x[after] = STRIP_LENGTH_M if last["east"] else 0.0
    y[after] = last["y"]
    return x, y, ve, vn, ph_i


def build_run(seed: int = 2323) -> dict:
    """The run as arrays: ``{'wheel': {t, log, velocity, position, effort}, 'force': {t,
    log, value}, 'gnss': {t, log, lat, lon, alt, status, ve, vn, vu}, 'truth': ...}``
    (stamps and log times [ns]); deterministic for a seed."""
    from pyproj import Transformer
    rng = np.random.default_rng([seed, 23])
    models = _zone_models()
    phases, t_end = _path(rng)
    r = ROLLING_RADIUS_M

    def grid(rate):
        return np.arange(int(t_end * rate)) / rate

    def zone_of(x):
        return (x >= ZONE_BOUNDARY_M).astype(int)

    def profile(tt):
        """speed [m/s], target slip [-], draft ramp 0..1, working flag, zone, x, vE, vN."""
        x, y, ve, vn, ph_i = _kinematics(phases, tt)
        v = np.hypot(ve, vn)
        s = np.full(tt.shape, 0.03)
        ramp = np.zeros_like(tt)
        zone = zone_of(x)
        for k, ph in enumerate(phases):
            if ph["kind"] != "strip":
                continue
            m = ph_i == k
            u = tt[m] - ph["t0"]
            d = ph["t1"] - ph["t0"]
            rmp = np.minimum(np.clip(u / 3.0, 0, 1), np.clip((d - u) / 2.0, 0, 1))
            targets = np.array([_slip_for(mod, ph["draft"]) for mod in models])
            s[m] = 0.03 + (targets[zone[m]] - 0.03) * rmp
            ramp[m] = rmp
        return v, s, ramp, zone, x, y, ve, vn

    # wheel (encoder, 50 Hz): omega = v / (r (1 - s)); effort = the zone's torque
    tw = grid(RATES_HZ["wheel"])
    v_w, s_w, ramp_w, zone_w, _, _, _, _ = profile(tw)
    s_noise = ar1_noise(rng, tw.size, 1 / RATES_HZ["wheel"], 1.5, 0.012)
    s_act = np.clip(s_w + np.where(v_w > 0, s_noise, 0.0), 0.0, 0.6)
    v_fine = v_w * (1 + ar1_noise(rng, tw.size, 1 / RATES_HZ["wheel"], 3.0, 0.015))
    om = np.where(v_w > 0, v_fine / (r * (1 - s_act)), 0.0) \
        * (1 + rng.normal(0, 0.004, tw.size))
    pos = np.concatenate(([0.0], np.cumsum(0.5 * (om[1:] + om[:-1]) * np.diff(tw))))
    torque = np.full(tw.size, 250.0)               # rolling, plough lifted [N m]
    for z, mod in enumerate(models):
        m = (zone_w == z) & (ramp_w > 0)
        if m.any():
            nt, te = (np.asarray(a, dtype=float) for a in mod.predict(s_act[m]))
            work = r * nt * (1 - s_act[m]) / np.maximum(te, 1e-3)
            torque[m] = np.maximum(250.0, work * ramp_w[m] + 250.0 * (1 - ramp_w[m]))
    torque *= 1 + rng.normal(0, 0.01, tw.size)
    # drawbar force (50 Hz): the zone's net traction at the actual slip
    tf = grid(RATES_HZ["force"])
    _, _, ramp_f, zone_f, _, _, _, _ = profile(tf)
    s_f = np.interp(tf, tw, s_act)
    pull = np.zeros(tf.size)
    for z, mod in enumerate(models):
        m = zone_f == z
        pull[m] = np.asarray(mod.net_traction(s_f[m]), dtype=float)
    pull *= ramp_f
    fluct = 1 + ar1_noise(rng, tf.size, 1 / RATES_HZ["force"], 0.6, 0.08) \
        + ar1_noise(rng, tf.size, 1 / RATES_HZ["force"], 1.5, 0.12)
    f = pull * fluct + rng.normal(0, 35.0, tf.size)
    # GNSS (10 Hz): the true antenna track + RTK noise; velocity in ENU
    tg = grid(RATES_HZ["gnss"])
    _, _, _, _, x, y, ve, vn = profile(tg)
    vg_scale = np.interp(tg, tw, v_fine / np.maximum(v_w, 1e-9) * (v_w > 0)
                         + (v_w <= 0))       # the same speed fluctuation as the wheel's
    ve = ve * vg_scale + rng.normal(0, 0.02, tg.size)
    vn = vn * vg_scale + rng.normal(0, 0.02, tg.size)
    vu = rng.normal(0, 0.03, tg.size)
    e = FIELD_E0 + x + rng.normal(0, 0.02, tg.size)
    n = FIELD_N0 + y + rng.normal(0, 0.02, tg.size)
    to_geo = Transformer.from_crs(UTM_EPSG, 4326, always_xy=True)
    lon, lat = to_geo.transform(e, n)
    alt = 480.0 + rng.normal(0, 0.04, tg.size)
    status = np.full(tg.size, 2, dtype=np.int8)
    turns = [ph for ph in phases if ph["kind"] == "turn"]
    t0 = turns[_NOFIX[0]]["t0"] + 2.0
    lost = (tg >= t0) & (tg < t0 + _NOFIX[1])
    status[lost] = -1
    lat = np.where(lost, 0.0, lat)
    lon = np.where(lost, 0.0, lon)

    def ns(a):
        return START_NS + np.round(a * 1e9).astype(np.int64)

    def lat_ns(size, lo, hi):
        return rng.integers(lo, hi, size)
    return {
        "wheel": {"t": ns(tw), "log": ns(tw) + lat_ns(tw.size, 1_000_000, 4_000_000),
                  "velocity": om, "position": pos, "effort": torque},
        "force": {"t": ns(tf), "log": ns(tf) + lat_ns(tf.size, 1_000_000, 4_000_000),
                  "value": f},
        "gnss": {"t": ns(tg), "log": ns(tg) + lat_ns(tg.size, 25_000_000, 45_000_000),
                 "lat": lat, "lon": lon, "alt": alt, "status": status, "ve": ve, "vn": vn,
                 "vu": vu},
        "phases": phases, "seed": seed,
    }


def write_bag(run: dict, out_dir) -> Path:
    """Write ``run`` as a rosbag2 directory (MCAP, zstd chunks) with the rosbags Writer."""
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    from .bagfile import recorder_qos
    store = get_typestore(Stores.ROS2_JAZZY)
    T = store.types
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    V3 = T["geometry_msgs/msg/Vector3"]
    zero = V3(x=0.0, y=0.0, z=0.0)
    Twist, TwC = T["geometry_msgs/msg/Twist"], T["geometry_msgs/msg/TwistWithCovariance"]
    TwCS = T["geometry_msgs/msg/TwistWithCovarianceStamped"]
    Wrench, WrenchStamped = T["geometry_msgs/msg/Wrench"], T["geometry_msgs/msg/WrenchStamped"]
    JointState = T["sensor_msgs/msg/JointState"]
    Fix, FixStatus = T["sensor_msgs/msg/NavSatFix"], T["sensor_msgs/msg/NavSatStatus"]
    pos_cov = np.diag([0.02 ** 2, 0.02 ** 2, 0.05 ** 2]).ravel()
    vel_cov = np.diag([0.02 ** 2, 0.02 ** 2, 0.03 ** 2, -1.0, -1.0, -1.0]).ravel()
    nofix_cov = np.zeros(9)

    def hdr(ns, frame):
        return Header(stamp=Time(sec=int(ns // 1_000_000_000),
                                 nanosec=int(ns % 1_000_000_000)), frame_id=frame)
    w, fo, g = run["wheel"], run["force"], run["gnss"]
    streams = [("wheel", w["log"]), ("force", fo["log"]), ("fix", g["log"]),
               ("velocity", g["log"] + 1)]
    keys = np.concatenate([np.stack([log, np.full(log.size, k), np.arange(log.size)], axis=1)
                           for k, (_, log) in enumerate(streams)])
    keys = keys[np.lexsort((keys[:, 2], keys[:, 1], keys[:, 0]))]
    writer = Writer(Path(out_dir), version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    ser = store.serialize_cdr
    with writer:
        conns = {k: writer.add_connection(TOPICS[k], TYPES[k], typestore=store,
                                          offered_qos_profiles=[recorder_qos()])
                 for k, _ in streams}
        for log, which, i in keys:
            k = streams[which][0]
            if k == "wheel":
                msg = JointState(header=hdr(int(w["t"][i]), "base_link"), name=[JOINT_NAME],
                                 position=np.array([w["position"][i]]),
                                 velocity=np.array([w["velocity"][i]]),
                                 effort=np.array([w["effort"][i]]))
            elif k == "force":
                msg = WrenchStamped(header=hdr(int(fo["t"][i]), "dynamometric_frame"),
                                    wrench=Wrench(force=V3(x=float(fo["value"][i]), y=0.0,
                                                           z=0.0), torque=zero))
            elif k == "fix":
                ok = int(g["status"][i]) >= 0
                msg = Fix(header=hdr(int(g["t"][i]), "gnss_antenna"),
                          status=FixStatus(status=int(g["status"][i]), service=3 if ok else 0),
                          latitude=float(g["lat"][i]), longitude=float(g["lon"][i]),
                          altitude=float(g["alt"][i]),
                          position_covariance=pos_cov if ok else nofix_cov,
                          position_covariance_type=2 if ok else 0)
            else:
                msg = TwCS(header=hdr(int(g["t"][i]), "gnss_antenna"), twist=TwC(
                    twist=Twist(linear=V3(x=float(g["ve"][i]), y=float(g["vn"][i]),
                                          z=float(g["vu"][i])), angular=zero),
                    covariance=vel_cov))
            writer.write(conns[k], int(log), ser(msg, TYPES[k]))
    return Path(out_dir)
