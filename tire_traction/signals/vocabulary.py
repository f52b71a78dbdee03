"""The one vocabulary of the input signals: :class:`Signal` names them everywhere (the
estimation core, its soil identification, the segmentation of a run), :class:`Sample` is
one stamped value of one of them where it crosses from one module to another.

:class:`Signal` is an ``IntEnum``: its members index lists as fast as the ints they are
(the core's per-input counters, the segmenter's per-signal counters), and the codes the
segmenter's arrival buffer stores (``array('b')``) are these values.
"""
from __future__ import annotations

from enum import IntEnum
from typing import Any, NamedTuple

__all__ = ["Signal", "Sample"]


class Signal(IntEnum):
    """An input signal.  The values are the segmenter's codes (the four it takes come first,
    :meth:`segmented`); the core's inputs are :data:`tire_traction.estimator.inputs.INPUTS`
    (wheel, ground, force) with their signals in :data:`~tire_traction.estimator.inputs.
    INPUT_SIGNALS`."""

    FORCE = 0       #: drawbar force [N]
    GROUND = 1      #: ground speed [m/s]
    WHEEL = 2       #: wheel angular speed [rad/s] (the core: (omega, power[, front omega]))
    TORQUE = 3      #: axle torque [N m] (the segmenter only: power / omega)
    POSITION = 4    #: GNSS position (sensor_msgs/NavSatFix)

    @classmethod
    def segmented(cls) -> tuple:
        """The signals the segmentation takes (codes 0-3), in code order."""
        return _SEGMENTED


class Sample(NamedTuple):
    """One accepted sample of one signal, as the core pairs it."""

    signal: Signal
    stamp_ns: int           #: its stamp [ns]
    value: Any              #: the signal's value (see :class:`Signal`)
    receipt_ns: int         #: when it was received (node clock or a bag's log time) [ns]


_SEGMENTED = (Signal.FORCE, Signal.GROUND, Signal.WHEEL, Signal.TORQUE)
