"""Writing a synthesised run as a rosbag2 directory (MCAP, zstd chunks), with the rosbags
Writer: the three input streams merged in log-time order.  Shared by the bundled bags'
synthesisers (:mod:`.plowing`, :mod:`.mfwd`)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["TOPICS", "TYPES", "recorder_qos", "write_run_bag"]

#: signal -> topic of the bundled runs
TOPICS = {"wheel": "/wheel_speed", "ground": "/ground_speed", "force": "/drawbar_force"}
#: signal -> message type
TYPES = {"wheel": "sensor_msgs/msg/JointState", "ground": "geometry_msgs/msg/TwistStamped",
         "force": "geometry_msgs/msg/WrenchStamped"}
_SIGS = ("wheel", "ground", "force")


def recorder_qos():
    """The offered QoS ``ros2 bag record`` stores for a reliable keep-last-10 publisher."""
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)
    inf = QosTime(9223372036, 854775807)
    return Qos(QosHistory.KEEP_LAST, 10, QosReliability.RELIABLE, QosDurability.VOLATILE,
               inf, inf, QosLiveliness.AUTOMATIC, inf, False)


def write_run_bag(run, out_dir, joint_state, frames=("base_link", "radar", "dynamometric_frame"),
                  custom_data=None):
    """Write ``run`` (``run[signal]['t']``, ``['log']`` [ns], ``['value']``, ...) to the new
    rosbag2 directory ``out_dir``; ``custom_data`` {str: str}: metadata.yaml's
    ``custom_data`` (as ``ros2 bag record --custom-data KEY=VALUE`` writes it).

    ``joint_state(JointState, header, d, i)`` builds the wheel message of sample ``i`` of
    ``d = run['wheel']``; ``frames``: the header frame ids of wheel, ground and force.
    """
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    T = store.types
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    Vector3 = T["geometry_msgs/msg/Vector3"]
    Twist, TwistStamped = T["geometry_msgs/msg/Twist"], T["geometry_msgs/msg/TwistStamped"]
    Wrench, WrenchStamped = T["geometry_msgs/msg/Wrench"], T["geometry_msgs/msg/WrenchStamped"]
    JointState = T["sensor_msgs/msg/JointState"]
    zero = Vector3(x=0.0, y=0.0, z=0.0)
    frame = dict(zip(_SIGS, frames))

    def hdr(ns, sig):
        return Header(stamp=Time(sec=int(ns // 1_000_000_000),
                                 nanosec=int(ns % 1_000_000_000)), frame_id=frame[sig])

    # merge the three streams in log-time order (ties: signal, then sample order)
    keys = [np.stack([run[sig]["log"], np.full(run[sig]["log"].size, k),
                      np.arange(run[sig]["log"].size)], axis=1) for k, sig in enumerate(_SIGS)]
    allk = np.concatenate(keys)
    allk = allk[np.lexsort((allk[:, 2], allk[:, 1], allk[:, 0]))]
    writer = Writer(Path(out_dir), version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    for key, value in (custom_data or {}).items():
        writer.set_custom_data(str(key), str(value))
    with writer:
        conns = {sig: writer.add_connection(TOPICS[sig], TYPES[sig], typestore=store,
                                            offered_qos_profiles=[recorder_qos()])
                 for sig in _SIGS}
        ser = store.serialize_cdr
        for log, which, i in allk:
            sig = _SIGS[which]
            d = run[sig]
            ns = int(d["t"][i])
            if sig == "force":
                msg = WrenchStamped(header=hdr(ns, sig), wrench=Wrench(
                    force=Vector3(x=float(d["value"][i]), y=0.0, z=0.0), torque=zero))
            elif sig == "ground":
                msg = TwistStamped(header=hdr(ns, sig), twist=Twist(
                    linear=Vector3(x=float(d["value"][i]), y=0.0, z=0.0), angular=zero))
            else:
                msg = joint_state(JointState, hdr(ns, sig), d, i)
            writer.write(conns[sig], int(log), ser(msg, TYPES[sig]))
    return Path(out_dir)
