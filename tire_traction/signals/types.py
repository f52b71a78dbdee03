"""The three input signals: which ROS message types carry them, and type-name spelling.

=========  ======================================  ===========================================
signal     message types                           value
=========  ======================================  ===========================================
wheel      ``sensor_msgs/msg/JointState``          ``velocity[i]`` [rad/s] of the selected
                                                   joints; ``effort[i]`` axle torque [N m]
           ``geometry_msgs/msg/TwistStamped``      ``twist.linear.x`` = omega r [m/s]
ground     ``geometry_msgs/msg/TwistStamped``      ``twist.linear.x`` [m/s]
           ``nav_msgs/msg/Odometry``               ``twist.twist.linear.x`` [m/s]
force      ``geometry_msgs/msg/WrenchStamped``     ``wrench.force.x`` [N], pull positive
=========  ======================================  ===========================================

Recorders spell type names in several ways: ``sensor_msgs/msg/JointState`` (rosbag2),
``sensor_msgs/JointState`` (ROS 1 style, some converters), ``sensor_msgs::msg::JointState``
and the DDS name ``sensor_msgs::msg::dds_::JointState_``.  :func:`normalize_type` maps all of
them to ``pkg/msg/Type``.
"""
from __future__ import annotations

import re

__all__ = ["JOINT_STATE", "TWIST_STAMPED", "ODOMETRY", "WRENCH_STAMPED", "VECTOR3_STAMPED",
           "DIAGNOSTIC_ARRAY", "SIGNAL_TYPES", "SIGNALS", "normalize_type", "type_matches"]

JOINT_STATE = "sensor_msgs/msg/JointState"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
ODOMETRY = "nav_msgs/msg/Odometry"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
VECTOR3_STAMPED = "geometry_msgs/msg/Vector3Stamped"
DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"

#: signal -> accepted message types (normalised names), preferred first
SIGNAL_TYPES = {
    "wheel": (JOINT_STATE, TWIST_STAMPED),
    "ground": (TWIST_STAMPED, ODOMETRY),
    "force": (WRENCH_STAMPED,),
}
SIGNALS = tuple(SIGNAL_TYPES)

_DDS = re.compile(r"^(?P<pkg>\w+)::(?P<kind>\w+)::(?:dds_::)?(?P<name>\w+?)_?$")


def normalize_type(name: str) -> str:
    """``pkg/msg/Type`` for any common spelling of a ROS 2 message type name.

    >>> normalize_type('sensor_msgs/JointState')
    'sensor_msgs/msg/JointState'
    >>> normalize_type('sensor_msgs::msg::dds_::JointState_')
    'sensor_msgs/msg/JointState'
    """
    text = (name or "").strip()
    m = _DDS.match(text)
    if m:
        return f"{m['pkg']}/{m['kind']}/{m['name']}"
    parts = [p for p in text.split("/") if p]
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    return "/".join(parts)


def type_matches(found: str, expected) -> bool:
    """Whether the recorded type name ``found`` is one of ``expected`` (any spelling)."""
    f = normalize_type(found)
    return any(f == normalize_type(e) for e in ([expected] if isinstance(expected, str)
                                                 else expected))
