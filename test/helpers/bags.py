"""Small rosbag2 test bags (no ROS: written with rosbags' Writer and Jazzy typestore), shared
by the bagio, cli and analysis tests.

* :func:`make_msg` / :func:`write_bag` -- any streams of the three signals' message types;
* :func:`simple_streams` -- a short steady run (50 wheel, 25 ground, 50 force messages);
* :func:`run_bag` -- a field run of :func:`helpers.runs.run_arrays` (passes and headland
  turns) as a bag, the input the replay / calibrate tests score;
* :func:`message_digest` -- the sha256 of a bag's MCAP messages (topic, log and publish time,
  bytes) and their count: a rebuilt bundled bag must equal the committed one.
"""
import hashlib
from pathlib import Path

import numpy as np

from tire_traction.signals import JOINT_STATE, ODOMETRY, TWIST_STAMPED, WRENCH_STAMPED

from .runs import run_arrays

__all__ = ['JS', 'TW', 'OD', 'WR', 'S', 'T0', 'TOPICS', 'store', 'make_msg', 'write_bag',
           'simple_streams', 'run_bag', 'message_digest']

JS, TW, OD, WR = JOINT_STATE, TWIST_STAMPED, ODOMETRY, WRENCH_STAMPED
S = 1_000_000_000
T0 = 1_700_000_000 * S
#: signal -> the default topic of a run
TOPICS = {'wheel': '/wheel_speed', 'ground': '/ground_speed', 'force': '/drawbar_force'}

_STORE = None


def store():
    """The rosbags Jazzy typestore (one per session)."""
    global _STORE
    if _STORE is None:
        from rosbags.typesys import Stores, get_typestore
        _STORE = get_typestore(Stores.ROS2_JAZZY)
    return _STORE


def make_msg(store, msgtype, stamp_ns, value, effort=None, joint='wheel_joint',
             extra_joint=False, other_velocity=0.0):
    """One message of ``msgtype`` carrying ``value`` (and ``effort`` for a JointState; with
    ``extra_joint`` the JointState lists 'other_joint' before ``joint``, at velocity
    ``other_velocity`` times ``value`` (default 0) and effort 0)."""
    T = store.types
    hdr = T['std_msgs/msg/Header'](
        stamp=T['builtin_interfaces/msg/Time'](sec=int(stamp_ns // S), nanosec=int(stamp_ns % S)),
        frame_id='f')
    V = T['geometry_msgs/msg/Vector3']
    z = V(x=0.0, y=0.0, z=0.0)
    if msgtype == JS:
        names = ['other_joint', joint] if extra_joint else [joint]
        vel = [other_velocity * value, value] if extra_joint else [value]
        eff = [] if effort is None else ([0.0, effort] if extra_joint else [effort])
        return T[JS](header=hdr, name=names, position=np.zeros(len(names)),
                     velocity=np.array(vel, dtype=float), effort=np.array(eff, dtype=float))
    if msgtype == TW:
        return T[TW](header=hdr, twist=T['geometry_msgs/msg/Twist'](
            linear=V(x=float(value), y=0.0, z=0.0), angular=z))
    if msgtype == WR:
        return T[WR](header=hdr, wrench=T['geometry_msgs/msg/Wrench'](
            force=V(x=float(value), y=0.0, z=0.0), torque=z))
    if msgtype == OD:
        P = T['geometry_msgs/msg/Point'](x=0.0, y=0.0, z=0.0)
        Q = T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0)
        pose = T['geometry_msgs/msg/PoseWithCovariance'](
            pose=T['geometry_msgs/msg/Pose'](position=P, orientation=Q), covariance=np.zeros(36))
        tw = T['geometry_msgs/msg/TwistWithCovariance'](
            twist=T['geometry_msgs/msg/Twist'](linear=V(x=float(value), y=0.0, z=0.0),
                                               angular=z), covariance=np.zeros(36))
        return T[OD](header=hdr, child_frame_id='base_link', pose=pose, twist=tw)
    raise ValueError(msgtype)


def write_bag(path, streams, storage='mcap', log_offset_ns=2_000_000, **kw):
    """streams: {topic: (msgtype, [(stamp_ns, value[, effort]), ...])}; messages are written
    in log-time order (stamp + offset). A stamp of 0 is written as 0 with log time from the
    index. ``kw`` goes to :func:`make_msg` (joint, extra_joint). Returns the path."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    st = store()
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    allm = []
    for topic, (ty, rows) in streams.items():
        for k, row in enumerate(rows):
            stamp = row[0]
            log = (stamp if stamp else T0 + k * 10_000_000) + log_offset_ns
            allm.append((log, topic, ty, row))
    allm.sort(key=lambda x: x[0])
    with Writer(path, version=9, storage_plugin=plugin) as w:
        conns = {t: w.add_connection(t, ty, typestore=st) for t, (ty, _) in streams.items()}
        for log, topic, ty, row in allm:
            msg = make_msg(st, ty, row[0], row[1], row[2] if len(row) > 2 else None, **kw)
            w.write(conns[topic], log, st.serialize_cdr(msg, ty))
    return path


def simple_streams(n=50, wheel=JS, ground=TW, effort=None):
    """n wheel messages (2.5 rad/s, or m/s for a TwistStamped), n/2 ground (1.8 m/s), n force
    (3000 + i N), 20 ms apart from T0."""
    t = [T0 + i * 20_000_000 for i in range(n)]
    return {
        '/wheel_speed': (wheel, [(x, 2.5, effort) if effort is not None else (x, 2.5)
                                 for x in t]),
        '/ground_speed': (ground, [(x, 1.8) for x in t[::2]]),
        '/drawbar_force': (WR, [(x, 3000.0 + i) for i, x in enumerate(t)]),
    }


def run_bag(tmp_path, name='b', storage='mcap', torque=False, passes=None, drop=None,
            namespace='', msg_kw=None, **kw):
    """A run of :func:`run_arrays` (default: two passes, 2.5 kN at 10 % and 4 kN at 20 %
    slip) as a bag ``tmp_path / name``; ``torque`` adds JointState effort; ``drop`` removes
    topics; ``kw`` replaces topics (``**{'/drawbar_force': (TW, rows)}``); ``namespace``
    prefixes the three topic names (``'/tractor'``); ``msg_kw`` goes to :func:`make_msg`
    (``dict(extra_joint=True)``)."""
    a = run_arrays(passes or [(30, 2500, 0.1, 1.8), (30, 4000, 0.2, 1.5)], rates=(50, 25, 20),
                   torque=torque, turn_s=15)
    tq = a.get('torque_nm')
    wheel = [(int(t), float(v)) + ((float(tq[i]),) if torque else ())
             for i, (t, v) in enumerate(zip(a['wheel_t'], a['wheel_rad_s']))]
    ns = namespace.rstrip('/')
    streams = {
        f'{ns}/wheel_speed': (JS, wheel),
        f'{ns}/ground_speed': (TW, list(zip(a['ground_t'].tolist(), a['ground_m_s'].tolist()))),
        f'{ns}/drawbar_force': (WR, list(zip(a['force_t'].tolist(), a['force_n'].tolist()))),
    }
    for k in drop or ():
        del streams[k]
    for k, v in kw.items():
        streams[k] = v
    return write_bag(tmp_path / name, streams, storage=storage, **(msg_kw or {}))


def message_digest(bag_dir):
    """(sha256 hex of every message's topic, log time, publish time and bytes in file order,
    message count) of the ``*.mcap`` in ``bag_dir``, read with the mcap library."""
    from mcap.reader import make_reader
    h = hashlib.sha256()
    n = 0
    with open(next(Path(bag_dir).glob('*.mcap')), 'rb') as fh:
        for _schema, channel, msg in make_reader(fh).iter_messages(log_time_order=False):
            h.update(channel.topic.encode())
            h.update(msg.log_time.to_bytes(8, 'little'))
            h.update(msg.publish_time.to_bytes(8, 'little'))
            h.update(msg.data)
            n += 1
    return h.hexdigest(), n
