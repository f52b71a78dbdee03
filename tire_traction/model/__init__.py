"""The paper's traction model and the empirical baselines: numpy and scipy only.

One module per physical concern, each equation in one place (docs/model.md has the map):

* :mod:`.soil` -- eqs. 3, 12, 13 (pressure-sinkage, Mohr-Coulomb, Janosi-Hanamoto)
* :mod:`.contact` -- eqs. 1, 2, 4-11 (the contact patch of both deformation models)
* :mod:`.rolling` -- eqs. 14, 15 (ASAE D497 rolling resistance and wheel numeric)
* :mod:`.traction` -- gross and net traction, eq. 16 (:class:`TractionModel`)
* :mod:`.baselines` -- Brixius (1987), Wismer & Luth (1974)
* :mod:`.registry` -- the model kinds
* :mod:`.vehicle` -- the tractor: axles, weight transfer, load tables (docs/tractor.md)
* :mod:`.curves` -- what every model shares: slip handling, eq. 16, the slip-sweep record
* :mod:`.inputs` -- :class:`SIParameters`, the model's inputs in SI units
* :mod:`.paper` -- the paper's printed numbers

Inputs are :class:`SIParameters` (SI units); ``tire_traction.config`` turns the paper-unit
parameter names into them.  This package imports nothing from config, I/O or ROS.
"""
from ..errors import ModelError
from .contact import ContactSolution, solve_contact
from .curves import TractionCurve, traction_efficiency
from .inputs import SIParameters
from .registry import (BASELINE_KINDS, KIND_CHOICES, KINDS, MODEL_KINDS,
                       SEMI_EMPIRICAL_KINDS, build, build_all, resolve_kind)
from .traction import TractionModel

__all__ = ["ModelError", "ContactSolution", "solve_contact", "TractionCurve",
           "traction_efficiency", "SIParameters", "BASELINE_KINDS", "KIND_CHOICES", "KINDS",
           "MODEL_KINDS", "SEMI_EMPIRICAL_KINDS", "build", "build_all", "resolve_kind",
           "TractionModel"]
