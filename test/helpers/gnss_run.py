"""A short run as a GNSS-equipped tractor records it, written with the rosbags Writer (not
the package's writer): wheel JointState (with effort) at 50 Hz, load cell WrenchStamped at
50 Hz, and a GNSS receiver at ``gnss_hz``: ``/fix`` NavSatFix and ``/fix_velocity`` as
``geometry_msgs/TwistWithCovarianceStamped`` in ENU (``heading_deg`` 90 = east, 270 = west),
or ``TwistStamped`` with ``linear.x`` the forward speed (``velocity='twist'``).
``fix_offset_s``: the fixes stamped that much after the velocity (another receiver, or a
separate fix epoch).  The tractor drives straight at ``speed`` with slip ``slip``; fixes
listed in ``no_fix`` carry status -1 and latitude = longitude = 0, as drivers publish them."""
import math
from pathlib import Path

import numpy as np

S = 1_000_000_000
LAT0, LON0 = 48.05, 11.34          # UTM 32N
R_EARTH = 6_371_000.0


def write_gnss_run(path, seconds=12.0, heading_deg=90.0, speed=1.6, slip=0.15,
                   velocity='twist_covariance', gnss_hz=10.0, no_fix=(), t0=1_700_000_000 * S,
                   pull=3000.0, seed=3, fix_offset_s=0.0):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    T = store.types
    rng = np.random.default_rng(seed)
    r = 0.79

    def hdr(t, frame='f'):
        return T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
            sec=int(t // S), nanosec=int(t % S)), frame_id=frame)

    def v3(x=0.0, y=0.0, z=0.0):
        return T['geometry_msgs/msg/Vector3'](x=float(x), y=float(y), z=float(z))

    h = math.radians(heading_deg)
    ve, vn = speed * math.sin(h), speed * math.cos(h)
    events = []
    for i in range(int(seconds * 50)):
        t = t0 + int(i / 50 * S)
        w = speed / (r * (1 - slip)) * (1 + rng.normal(0, 0.002))
        events.append((t + 2_000_000, 'w', t, w))
        events.append((t + 3_000_000, 'f', t + 7_000_000, pull + rng.normal(0, 30)))
    fixes = []
    for i in range(int(seconds * gnss_hz)):
        ts = i / gnss_hz
        t = t0 + int(round(ts * S))
        tf = t + int(round(fix_offset_s * S))
        e, n = ve * (ts + fix_offset_s), vn * (ts + fix_offset_s)
        lat = LAT0 + math.degrees(n / R_EARTH)
        lon = LON0 + math.degrees(e / (R_EARTH * math.cos(math.radians(LAT0))))
        bad = i in no_fix
        fixes.append((tf, 0.0 if bad else lat, 0.0 if bad else lon, -1 if bad else 2))
        events.append((tf + 30_000_000, 'p', tf, i))
        events.append((t + 30_000_001, 'v', t, i))
    events.sort(key=lambda e: (e[0], e[1]))
    types = {'w': ('/wheel_speed', 'sensor_msgs/msg/JointState'),
             'f': ('/drawbar_force', 'geometry_msgs/msg/WrenchStamped'),
             'p': ('/fix', 'sensor_msgs/msg/NavSatFix'),
             'v': ('/fix_velocity', 'geometry_msgs/msg/TwistWithCovarianceStamped'
                   if velocity == 'twist_covariance' else 'geometry_msgs/msg/TwistStamped')}
    cov = np.diag([4e-4, 4e-4, 2.5e-3]).ravel()
    with Writer(Path(path), version=9, storage_plugin=StoragePlugin.MCAP) as wr:
        conns = {k: wr.add_connection(t, m, typestore=store) for k, (t, m) in types.items()}
        for log, k, t, x in events:
            if k == 'w':
                msg = T['sensor_msgs/msg/JointState'](
                    header=hdr(t), name=['wheel'], position=np.array([0.0]),
                    velocity=np.array([x]), effort=np.array([4000.0]))
            elif k == 'f':
                msg = T['geometry_msgs/msg/WrenchStamped'](
                    header=hdr(t), wrench=T['geometry_msgs/msg/Wrench'](force=v3(x),
                                                                         torque=v3()))
            elif k == 'p':
                ft, lat, lon, st = fixes[x]
                msg = T['sensor_msgs/msg/NavSatFix'](
                    header=hdr(t, 'gnss'), status=T['sensor_msgs/msg/NavSatStatus'](
                        status=st, service=1), latitude=lat, longitude=lon, altitude=500.0,
                    position_covariance=cov * (1 + x), position_covariance_type=2)
            elif velocity == 'twist_covariance':
                msg = T['geometry_msgs/msg/TwistWithCovarianceStamped'](
                    header=hdr(t, 'gnss'), twist=T['geometry_msgs/msg/TwistWithCovariance'](
                        twist=T['geometry_msgs/msg/Twist'](linear=v3(ve, vn, 0.01),
                                                           angular=v3()),
                        covariance=np.zeros(36)))
            else:
                msg = T['geometry_msgs/msg/TwistStamped'](
                    header=hdr(t, 'gnss'), twist=T['geometry_msgs/msg/Twist'](
                        linear=v3(speed), angular=v3()))
            wr.write(conns[k], log, store.serialize_cdr(msg, types[k][1]))
    return Path(path), fixes
