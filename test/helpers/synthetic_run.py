"""A short synthetic run written with the rosbags Writer (not the package's writer): wheel
JointState with effort at 50 Hz, radar TwistStamped at 20 Hz (out of phase), load cell
WrenchStamped at 100 Hz, each with its own transport latency; speeds, slip and draft vary."""
import math
from pathlib import Path

import numpy as np

S = 1_000_000_000


def write_run(path, seconds=20.0, t0=1_700_000_000 * S, seed=1, storage='mcap'):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    T = store.types
    rng = np.random.default_rng(seed)

    def hdr(t):
        return T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
            sec=int(t // S), nanosec=int(t % S)), frame_id='f')

    def v3(x=0.0):
        return T['geometry_msgs/msg/Vector3'](x=float(x), y=0.0, z=0.0)

    events = []
    for i in range(int(seconds * 50)):                  # wheel 50 Hz
        ts = i / 50
        t = t0 + int(ts * S)
        w = 2.0 + 0.3 * math.sin(0.5 * ts) + rng.normal(0, 0.01)
        tq = 4000.0 + 500.0 * math.sin(0.3 * ts)
        events.append((t + 2_000_000, 'w', t, w, tq))
    for i in range(int(seconds * 20)):                  # radar 20 Hz, 7 ms out of phase
        ts = i / 20 + 0.007
        t = t0 + int(ts * S)
        w = 2.0 + 0.3 * math.sin(0.5 * ts)
        s = 0.12 + 0.08 * math.sin(0.2 * ts)
        events.append((t + 4_000_000, 'g', t, w * 0.79 * (1 - s) + rng.normal(0, 0.01), 0.0))
    for i in range(int(seconds * 100)):                 # load cell 100 Hz
        ts = i / 100 + 0.003
        t = t0 + int(ts * S)
        events.append((t + 1_000_000, 'f', t, 3000.0 + 800 * math.sin(0.2 * ts)
                       + rng.normal(0, 30), 0.0))
    events.sort()
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    types = {'w': 'sensor_msgs/msg/JointState', 'g': 'geometry_msgs/msg/TwistStamped',
             'f': 'geometry_msgs/msg/WrenchStamped'}
    topics = {'w': '/wheel_speed', 'g': '/ground_speed', 'f': '/drawbar_force'}
    with Writer(Path(path), version=9, storage_plugin=plugin) as wr:
        conns = {k: wr.add_connection(topics[k], types[k], typestore=store) for k in types}
        for log, k, t, a, b in events:
            if k == 'w':
                msg = T[types[k]](header=hdr(t), name=['rear_left_wheel_joint'],
                                  position=np.zeros(0), velocity=np.array([a]),
                                  effort=np.array([b]))
            elif k == 'g':
                msg = T[types[k]](header=hdr(t), twist=T['geometry_msgs/msg/Twist'](
                    linear=v3(a), angular=v3()))
            else:
                msg = T[types[k]](header=hdr(t), wrench=T['geometry_msgs/msg/Wrench'](
                    force=v3(a), torque=v3()))
            wr.write(conns[k], int(log), bytes(store.serialize_cdr(msg, types[k])))
    return Path(path)
