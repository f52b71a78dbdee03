"""The one registry of model kinds.

=============  ================  =====================================================
kind           family            model
=============  ================  =====================================================
``constant``   semi_empirical    the paper's model, constant section width (eq. 5)
``elliptic``   semi_empirical    the paper's model, elliptic cross-section (eqs. 6-9)
``brixius``    baseline          Brixius (1987), ASAE D497 (:mod:`.baselines`)
``wismer_luth`` baseline         Wismer & Luth (1974) (:mod:`.baselines`)
=============  ================  =====================================================

``model.kind`` (the parameter) takes any kind, or ``semi_empirical``: the semi-empirical
model with the deformation of ``model.deformation`` (:func:`resolve_kind`).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterable

from ..errors import ModelError
from .baselines import BrixiusModel, WismerLuthModel
from .inputs import SIParameters
from .traction import TractionModel

__all__ = ["ModelKind", "KINDS", "MODEL_KINDS", "SEMI_EMPIRICAL_KINDS", "BASELINE_KINDS",
           "KIND_CHOICES", "resolve_kind", "build", "build_all"]


@dataclass(frozen=True)
class ModelKind:
    """One model kind: its name, its family and how it is built from :class:`SIParameters`."""

    name: str
    family: str                    #: 'semi_empirical' or 'baseline'
    description: str
    make: Callable[[SIParameters], object]


KINDS: dict[str, ModelKind] = {k.name: k for k in (
    ModelKind("constant", "semi_empirical", "the paper's model, constant section width",
              lambda si: TractionModel(si, "constant")),
    ModelKind("elliptic", "semi_empirical",
              "the paper's model, elliptic cross-section widening under load",
              lambda si: TractionModel(si, "elliptic")),
    ModelKind("brixius", "baseline", "Brixius (1987) bias-ply equations, ASAE D497",
              BrixiusModel),
    ModelKind("wismer_luth", "baseline", "Wismer & Luth (1974)", WismerLuthModel),
)}

#: every model kind, in report order
MODEL_KINDS = tuple(KINDS)
#: the semi-empirical model's two deformation models
SEMI_EMPIRICAL_KINDS = tuple(k for k, v in KINDS.items() if v.family == "semi_empirical")
#: the empirical cone-index baselines
BASELINE_KINDS = tuple(k for k, v in KINDS.items() if v.family == "baseline")
#: what the ``model.kind`` parameter accepts
KIND_CHOICES = ("semi_empirical",) + MODEL_KINDS


def resolve_kind(kind: str, deformation: str) -> str:
    """The model kind a ``model.kind`` value names.

    The model kind a ``model.kind`` value names: ``semi_empirical`` is the deformation
    model ``deformation``; any other value must be a kind of :data:`KINDS`.
    """
    if kind == "semi_empirical":
        kind = deformation
    if kind not in KINDS:
        raise ModelError(f"unknown model {kind!r}: choose from {', '.join(KIND_CHOICES)}",
                         "model.kind")
    return kind


def build(si: SIParameters, kind: str):
    """One model of ``kind`` for ``si``.

    One model of ``kind`` (``semi_empirical`` allowed) for ``si``; :class:`ModelError`
    when the kind is unknown or the model has no solution.
    """
    return KINDS[resolve_kind(kind, si.deformation)].make(si)


def build_all(si: SIParameters, kinds: Iterable[str] = SEMI_EMPIRICAL_KINDS) -> dict:
    """One model per kind, in the order given: ``{kind: model}``."""
    return {k: build(si, k) for k in kinds}
