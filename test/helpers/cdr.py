"""CDR bytes of the three input messages, serialized by rosbags (an independent serializer:
not the package's own packers).  No rclpy needed."""
import numpy as np
from rosbags.typesys import Stores, get_typestore

STORE = get_typestore(Stores.ROS2_JAZZY)
_T = STORE.types
JOINT_STATE = 'sensor_msgs/msg/JointState'
TWIST_STAMPED = 'geometry_msgs/msg/TwistStamped'
WRENCH_STAMPED = 'geometry_msgs/msg/WrenchStamped'
ODOMETRY = 'nav_msgs/msg/Odometry'


def header(t_ns, frame=''):
    return _T['std_msgs/msg/Header'](stamp=_T['builtin_interfaces/msg/Time'](
        sec=int(t_ns // 10**9), nanosec=int(t_ns % 10**9)), frame_id=frame)


def _v3(x=0.0):
    return _T['geometry_msgs/msg/Vector3'](x=float(x), y=0.0, z=0.0)


def joint_state(t_ns, velocity, effort=None, names=('rear_left_wheel_joint',)):
    """JointState with one velocity per name (a float is used for every joint)."""
    if np.ndim(velocity) == 0:
        velocity = [float(velocity)] * len(names)
    eff = np.zeros(0) if effort is None else np.array(
        [float(effort)] * len(names) if np.ndim(effort) == 0 else effort, dtype=float)
    return bytes(STORE.serialize_cdr(_T[JOINT_STATE](
        header=header(t_ns, 'base_link'), name=list(names), position=np.zeros(0),
        velocity=np.array(velocity, dtype=float), effort=eff), JOINT_STATE))


def twist(t_ns, v, frame='radar'):
    return bytes(STORE.serialize_cdr(_T[TWIST_STAMPED](
        header=header(t_ns, frame), twist=_T['geometry_msgs/msg/Twist'](
            linear=_v3(v), angular=_v3())), TWIST_STAMPED))


def wrench(t_ns, f, frame='load_cell'):
    return bytes(STORE.serialize_cdr(_T[WRENCH_STAMPED](
        header=header(t_ns, frame), wrench=_T['geometry_msgs/msg/Wrench'](
            force=_v3(f), torque=_v3())), WRENCH_STAMPED))


def decode(msgtype, data):
    return STORE.deserialize_cdr(data, msgtype)
