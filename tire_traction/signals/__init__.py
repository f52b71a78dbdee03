"""The input signals (wheel speed, ground speed, drawbar force, and the optional GNSS
position): message types and the
one decode path every part of the package uses (node, replay, calibrate, play, estimate).

No ROS import: decoding works on CDR bytes (``struct`` fast path, ``mcap_ros2`` fallback).
"""
from ..errors import SignalError
from .cdr import stamped_packer
from .decode import (AGREEMENT, Fix, FixDecoder, ScalarDecoder, WheelDecoder, WheelGroups,
                     WheelReading, library_decoder, make_decoder)
from .types import (DIAGNOSTIC_ARRAY, GROUND_SPEED_TYPES, JOINT_STATE, NAV_SAT_FIX, ODOMETRY,
                    POSITION_TYPES, SIGNAL_TYPES, TWIST_STAMPED,
                    TWIST_WITH_COVARIANCE_STAMPED, VECTOR3_STAMPED, WRENCH_STAMPED,
                    normalize_type, type_matches)
from .vocabulary import Sample, Signal

__all__ = ["SignalError", "stamped_packer", "AGREEMENT", "ScalarDecoder", "WheelDecoder",
           "WheelGroups", "WheelReading", "library_decoder", "make_decoder", "Fix",
           "FixDecoder", "GROUND_SPEED_TYPES", "NAV_SAT_FIX", "POSITION_TYPES",
           "TWIST_WITH_COVARIANCE_STAMPED",
           "DIAGNOSTIC_ARRAY", "JOINT_STATE", "ODOMETRY", "SIGNAL_TYPES",
           "TWIST_STAMPED", "VECTOR3_STAMPED", "WRENCH_STAMPED", "normalize_type",
           "type_matches", "Signal", "Sample"]
