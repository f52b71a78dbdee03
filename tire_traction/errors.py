"""The error classes of tire_traction: one base, one class per layer.

Every error the package raises on purpose is a :class:`TireTractionError`, so a caller can
catch them all in one place; each layer has its own subclass, so a caller can also tell a
model without solution from an unreadable bag.  ``str(err)`` is one line that names what is
wrong (the parameter, the topic, the file) and, where it helps, what to do.

=========================  ==========================  ==================================
class                      layer                       raised for
=========================  ==========================  ==================================
:class:`ModelError`        ``tire_traction.model``     no contact geometry, Bn not finite,
                                                       unknown model kind
:class:`ParameterError`    ``tire_traction.config``    unknown, impossible or malformed
                                                       parameters and params files
:class:`SignalError`       ``tire_traction.signals``   a message that cannot be decoded,
                                                       a joint selection that does not fit
:class:`AnalysisError`     ``tire_traction.analysis``  no usable pass
                                                       (:class:`SegmentationError`), bad
                                                       calibration input
                                                       (:class:`CalibrationError`)
``BagError``               ``tire_traction.bagio``     see :mod:`tire_traction.bagio.errors`
:class:`EstimatorError`    ``tire_traction.estimator`` a node configuration that cannot run
                                                       (:class:`ConfigurationError`)
:class:`FieldError`        ``tire_traction.field``     a bag that cannot be mapped (no
                                                       position topic, never a fix)
=========================  ==========================  ==================================

The value-like errors also derive from :class:`ValueError` (and the bag errors from the
matching built-in where one fits, e.g. ``BagNotFound`` from :class:`FileNotFoundError`), so
code written against the built-ins keeps working.
"""
from __future__ import annotations

__all__ = [
    "TireTractionError",
    "ModelError",
    "ParameterError",
    "SignalError",
    "AnalysisError",
    "SegmentationError",
    "CalibrationError",
    "EstimatorError",
    "ConfigurationError",
    "FieldError",
]


class TireTractionError(Exception):
    """Base class of every error tire_traction raises on purpose.

    ``name`` is the parameter, topic or option the error is about (or ``None``).
    """

    def __init__(self, message: str = "", name: str | None = None):
        super().__init__(message)
        self.name = name
        self.message = message


class ModelError(TireTractionError, ValueError):
    """The model has no solution for this parameter set, or the model kind is unknown."""


class ParameterError(TireTractionError, ValueError):
    """An impossible, unknown or malformed parameter or params file."""


class SignalError(TireTractionError, ValueError):
    """A signal message that cannot be decoded, or a joint selection that does not fit it."""


class AnalysisError(TireTractionError, ValueError):
    """Base of the analysis layer (segmentation, scoring, calibration, identification)."""


class SegmentationError(AnalysisError):
    """No usable pass in the run (or unusable input series)."""


class CalibrationError(AnalysisError):
    """Bad calibration input (unknown model or parameter, unusable points)."""


class EstimatorError(TireTractionError):
    """Base of the estimator layer (core, node, offline estimate)."""


class ConfigurationError(EstimatorError, ValueError):
    """The node cannot start with this configuration: an unknown parameter name (from a
    ``--params-file``, ``-p`` or ``parameter_overrides``), a string parameter outside its
    choices, a malformed params file, a dependency the configuration needs is missing.
    ``main()`` prints it as one line and exits 2."""


class FieldError(TireTractionError, ValueError):
    """A field map that cannot be made: a bag without a position topic (the message names
    the bag and the topics it has), a position that never has a fix."""
