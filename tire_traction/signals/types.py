"""The input signals: which ROS message types carry them, and type-name spelling.

=========  ======================================  ===========================================
signal     message types                           value
=========  ======================================  ===========================================
WHEEL      ``sensor_msgs/msg/JointState``          ``velocity[i]`` [rad/s] of the selected
                                                   joints; ``effort[i]`` axle torque [N m]
           ``geometry_msgs/msg/TwistStamped``      ``twist.linear.x`` = omega r [m/s]
GROUND     ``geometry_msgs/msg/TwistStamped``      ``twist.linear.x`` [m/s] (body frame)
           ``nav_msgs/msg/Odometry``               ``twist.twist.linear.x`` [m/s] (body frame)
           ``geometry_msgs/msg/                    horizontal speed sqrt(x^2 + y^2) of
           TwistWithCovarianceStamped``            ``twist.twist.linear`` [m/s]: GNSS drivers
                                                   publish it in ENU (x east, y north)
FORCE      ``geometry_msgs/msg/WrenchStamped``     ``wrench.force.x`` [N], pull positive
POSITION   ``sensor_msgs/msg/NavSatFix``           latitude, longitude [deg], altitude [m],
                                                   status, position covariance [m^2]
=========  ======================================  ===========================================

The signals are the members of :class:`tire_traction.signals.vocabulary.Signal`, the one
vocabulary of the package; :data:`SIGNAL_TYPES` is keyed by them (``Signal.TORQUE`` has no
message of its own: it comes with the wheel's JointState).

Recorders spell type names in several ways: ``sensor_msgs/msg/JointState`` (rosbag2),
``sensor_msgs/JointState`` (ROS 1 style, some converters), ``sensor_msgs::msg::JointState``
and the DDS name ``sensor_msgs::msg::dds_::JointState_``.  :func:`normalize_type` maps all of
them to ``pkg/msg/Type``.
"""
from __future__ import annotations

import re

from .vocabulary import Signal

__all__ = ["JOINT_STATE", "TWIST_STAMPED", "ODOMETRY", "WRENCH_STAMPED", "VECTOR3_STAMPED",
           "TWIST_WITH_COVARIANCE_STAMPED", "NAV_SAT_FIX", "DIAGNOSTIC_ARRAY", "SIGNAL_TYPES",
           "POSITION_TYPES", "GROUND_SPEED_TYPES", "normalize_type", "type_matches"]

JOINT_STATE = "sensor_msgs/msg/JointState"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
ODOMETRY = "nav_msgs/msg/Odometry"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
VECTOR3_STAMPED = "geometry_msgs/msg/Vector3Stamped"
TWIST_WITH_COVARIANCE_STAMPED = "geometry_msgs/msg/TwistWithCovarianceStamped"
NAV_SAT_FIX = "sensor_msgs/msg/NavSatFix"
DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"

#: :class:`Signal` -> its accepted message types (normalised names), preferred first
SIGNAL_TYPES = {
    Signal.WHEEL: (JOINT_STATE, TWIST_STAMPED),
    Signal.GROUND: (TWIST_STAMPED, ODOMETRY, TWIST_WITH_COVARIANCE_STAMPED),
    Signal.FORCE: (WRENCH_STAMPED,),
    Signal.POSITION: (NAV_SAT_FIX,),
}
#: the node's ``ground_speed_type`` -> the ground-speed message type it subscribes to
GROUND_SPEED_TYPES = {"twist": TWIST_STAMPED, "odometry": ODOMETRY,
                      "twist_covariance": TWIST_WITH_COVARIANCE_STAMPED}
#: the optional position input (GNSS): its accepted message types
POSITION_TYPES = SIGNAL_TYPES[Signal.POSITION]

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
