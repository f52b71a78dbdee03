"""The estimator's inputs: their keys and message types, ROS-free and light.

The node subscribes to these before it imports the core and the model (docs/node.md,
"Start-up"), so this module imports nothing but :mod:`tire_traction.signals.types` and the
signal vocabulary (:mod:`tire_traction.signals.vocabulary`).
"""
from __future__ import annotations

from typing import Dict, Mapping

from ..signals.types import GROUND_SPEED_TYPES, JOINT_STATE, TWIST_STAMPED, WRENCH_STAMPED
from ..signals.vocabulary import Signal

__all__ = ["INPUTS", "INPUT_SIGNALS", "input_types"]

#: the input keys, in the order of the core's input counters (and of its statuses)
INPUTS = ("wheel_speed", "ground_speed", "drawbar_force")
#: the signal of each input key, in the order of :data:`INPUTS`
INPUT_SIGNALS = (Signal.WHEEL, Signal.GROUND, Signal.FORCE)


def input_types(params: Mapping[str, object]) -> Dict[str, str]:
    """``{input key: ROS message type}`` for the ``wheel_speed_type`` and
    ``ground_speed_type`` parameters in ``params`` (their defaults when absent; the node
    checks their choices first)."""
    wheel = params.get("wheel_speed_type", "joint_state")
    ground = params.get("ground_speed_type", "twist")
    return {"wheel_speed": TWIST_STAMPED if wheel == "twist" else JOINT_STATE,
            "ground_speed": GROUND_SPEED_TYPES[ground],
            "drawbar_force": WRENCH_STAMPED}
