"""The tractor, not one wheel (ASAE D497 tractor-performance method).

The tractor, not one wheel: axles, dynamic weight transfer, per-axle slip, drawbar pull and
tractive efficiency, with any wheel model of :mod:`.registry` on each axle.  SI units (N, m),
slip as a 0-1 ratio.

The method is the tractor-performance method of ASAE D497 (the Brixius 1987 equations
applied per axle; Zoz & Grisso 2003, *Traction and tractor performance*, ASAE Distinguished
Lecture 27), done here with every model kind of the package (docs/tractor.md):

* **Dynamic weight transfer.** With drawbar pull P, hitch height h and wheelbase L::

      W_rear  = W_rear,static  + P h / L
      W_front = W_front,static - P h / L

  and the wheel load is the axle load over the axle's wheels.  P depends on the loads and
  the loads on P: :meth:`TractorModel.solve` finds the fixed point P = F(P) (secant steps
  from P = 0, bounded; :class:`~tire_traction.errors.ModelError` when it does not converge);
  given a measured pull, the loads follow from it directly (one evaluation).
* **Per-axle slip.** The rear slip is an input (from the rear wheels' speeds).  The front
  slip is an input where the front wheels' speeds are measured, else it follows from the
  kinematic lead λ (front theoretical speed / rear theoretical speed - 1) at the same ground
  speed: ``1 - s_front = (1 - s_rear) / (1 + λ)``.
* **Drawbar pull.** ``P = Σ_driven n NT(s_axle, W_wheel) - Σ_undriven n MR(W_wheel, s = 0)``
  with n the wheels of the axle, NT = GT - MR the wheel model's net traction.
* **Tractive efficiency.** ``TE = P / Σ_driven [n GT(s_axle, W_wheel) / (1 - s_axle)]``:
  drawbar power P v over the axle power at the same ground speed v (each driven axle
  delivers GT at its theoretical speed v / (1 - s)).  0 where P <= 0 (nothing delivered) or
  an axle slips completely, as eq. (16).  With one driven axle this is (1 - s) P / (n GT),
  eq. (16) for that axle.

**Load tables.**  The semi-empirical contact solve depends on the load (always through
tau_max and Bn; through the geometry too with ``balance = 'load'``), so the per-message path
never builds a model: each axle has a :class:`LoadTable` of wheel models at wheel loads on a
uniform grid (the axle's static wheel load is a node) covering the transfer of every pull in
``pull_range`` times the tractor's weight, and the forces are interpolated linearly in W
between the two nodes around the load (plain floats: ~1 us per axle).
:meth:`LoadTable.max_error` measures the interpolation error against full solves at the
interval midpoints (docs/tractor.md gives the figures).  A load outside the table is clamped
to its end (counted as ``clamped``).

References
----------
ASAE D497 (*Agricultural machinery management data*), the tractor performance section;
Brixius, W. W. (1987), ASAE Paper 87-1622; Zoz, F. M., Grisso, R. D. (2003), *Traction and
tractor performance*, ASAE Distinguished Lecture Series 27 (ASAE publication 913C0403).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, Optional, Tuple

import numpy as np

from ..errors import ModelError
from .inputs import SIParameters
from .registry import build, resolve_kind

__all__ = ["AXLES", "Axle", "Vehicle", "AxleState", "TractorState", "TractorCurve",
           "LoadTable", "TractorModel", "DEFAULT_TABLE_NODES", "DEFAULT_PULL_RANGE",
           "front_slip_from_lead"]

#: axle names, in report order
AXLES = ("front", "rear")
#: load-table nodes over the transfer range of one axle (docs/tractor.md "Load table")
DEFAULT_TABLE_NODES = 65
#: pulls covered by the load tables, as fractions of the tractor's static weight
DEFAULT_PULL_RANGE = (-0.5, 1.0)
_MIN_LOAD_FRACTION = 0.02       # the table's lowest wheel load, of the static wheel load
_TOLERANCE_N = 1e-6             # fixed point: |F(P) - P| <= this [N]
_MAX_ITERATIONS = 50
_ERROR_SLIPS = (0.0, 0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.5, 1.0)


def front_slip_from_lead(rear_slip, front_lead):
    """Front slip [-] of a driven front axle from the rear slip and the kinematic lead.

    ``1 - s_front = (1 - s_rear) / (1 + λ)`` at the same ground speed (docs/tractor.md), for
    a front axle whose wheel speeds are not measured.  The one place of the lead rule: the
    model, the estimator core and the synthetic MFWD runs use it.  ``rear_slip`` [-] (a float
    or a numpy array), ``front_lead`` λ [-] (> -1).
    """
    return 1.0 - (1.0 - rear_slip) / (1.0 + front_lead)


@dataclass(frozen=True)
class Axle:
    """One axle of the tractor (SI units).

    Attributes
    ----------
    static_load : float
        Static axle load [N] (both wheels together).
    driven : bool
        Whether the axle is driven.
    wheels : int
        Wheels on the axle (2; 4 with duals; 0: no axle on the ground, it carries and
        contributes nothing -- the single driven wheel of a test rig).
    rolling_radius : float
        Rolling radius of the axle's wheels [m] (the estimator's slip from wheel speeds).
    joints : tuple of str
        JointState names of the axle's wheels (empty: speeds not measured).
    """

    static_load: float
    driven: bool
    wheels: int
    rolling_radius: float
    joints: Tuple[str, ...] = ()

    @property
    def static_wheel_load(self) -> float:
        """Static wheel load [N] (0 without wheels)."""
        return self.static_load / self.wheels if self.wheels else 0.0


@dataclass(frozen=True)
class Vehicle:
    """The tractor's geometry and axles (SI units).

    Attributes
    ----------
    wheelbase : float
        L [m].
    hitch_height : float
        h, drawbar height above the ground [m].
    front_lead : float
        Kinematic lead of the front axle λ = front theoretical speed / rear - 1 [-].
    front, rear : Axle
    """

    wheelbase: float
    hitch_height: float
    front_lead: float
    front: Axle
    rear: Axle

    def __post_init__(self):
        if not (self.wheelbase > 0 and math.isfinite(self.wheelbase)):
            raise ModelError(f"wheelbase {self.wheelbase!r} m must be positive",
                             "vehicle.wheelbase_m")
        if not (self.hitch_height >= 0 and math.isfinite(self.hitch_height)):
            raise ModelError(f"hitch height {self.hitch_height!r} m must be >= 0",
                             "vehicle.hitch_height_m")
        if not (self.front_lead > -1 and math.isfinite(self.front_lead)):
            raise ModelError(f"front lead {self.front_lead!r} must be > -1",
                             "vehicle.front_lead")
        if not self.rear.driven or self.rear.wheels < 1:
            raise ModelError("the rear axle must be driven and have wheels (the tractor's "
                             "slip is the rear slip)", "axle.rear.driven")
        for name in AXLES:
            a = self.axle(name)
            if a.wheels and not (a.static_load > 0 and math.isfinite(a.static_load)):
                raise ModelError(f"{name} static axle load {a.static_load!r} N must be "
                                 f"positive", f"axle.{name}.static_load_kn")

    def axle(self, name: str) -> Axle:
        return self.front if name == "front" else self.rear

    @property
    def weight(self) -> float:
        """Static weight on the wheels [N] (the axles that have wheels)."""
        return sum(a.static_load for a in (self.front, self.rear) if a.wheels)

    @property
    def transfer_ratio(self) -> float:
        """H / L [-]: the load moved from the front to the rear axle per newton of pull."""
        return self.hitch_height / self.wheelbase

    @property
    def front_driven(self) -> bool:
        return bool(self.front.driven and self.front.wheels)


class LoadTable:
    """A wheel model tabulated over wheel load, interpolated linearly in W.

    A wheel model at wheel loads W_i = W_s + (i - i0) ΔW (the static wheel load W_s a
    node), interpolated linearly in W for (gross traction, motion resistance).

    Parameters
    ----------
    model
        The wheel model at the static wheel load (any kind of :mod:`.registry`; it is node
        i0 itself, so at W_s the table is that model exactly).
    low, high : float
        Wheel-load range to cover [N] (extended to whole steps around W_s).
    nodes : int
        About this many nodes over the range (at least 2 when the range is not empty).
    lazy : bool
        Build a node's model when it is first used (offline fits, where only the few nodes
        around the loads reached are ever needed) instead of all at once (the estimator: no
        model is ever built on its per-message path).
    """

    def __init__(self, model, low: float, high: float, nodes: int = DEFAULT_TABLE_NODES,
                 lazy: bool = False):
        ws = float(model.si.load)
        self.static_load = ws
        low, high = min(low, ws), max(high, ws)
        span = high - low
        if span <= 0.0 or nodes < 2:
            self.step = 1.0
            self.i0, n = 0, 1
        else:
            self.step = span / (nodes - 1)
            self.i0 = int(math.ceil((ws - low) / self.step - 1e-9))     # covers ``low``
            n = self.i0 + int(math.ceil((high - ws) / self.step - 1e-9)) + 1
        self._inv = 1.0 / self.step
        self.loads = tuple(ws + (i - self.i0) * self.step for i in range(n))
        if self.loads[0] <= 0.0:
            raise ModelError(f"load table reaches a wheel load {self.loads[0]:g} N <= 0",
                             "vehicle.hitch_height_m")
        self._base = model
        self._models = [None] * n
        self._models[self.i0] = model
        self._f = [None] * n
        self._f[self.i0] = model.forces_one
        self._last = n - 1
        self._error = None
        if not lazy:
            for i in range(n):
                self._node(i)

    def _node(self, i: int):
        """Node i's ``forces_one`` (its model built on first use)."""
        f = self._f[i]
        if f is None:
            m = self._base.at_load(self.loads[i])
            self._models[i] = m
            f = self._f[i] = m.forces_one
        return f

    @property
    def models(self) -> tuple:
        """The node models (all built)."""
        for i in range(len(self.loads)):
            self._node(i)
        return tuple(self._models)

    @property
    def low(self) -> float:
        return self.loads[0]

    @property
    def high(self) -> float:
        return self.loads[-1]

    def forces(self, slip: float, load: float) -> Tuple[float, float, bool]:
        """Gross traction and motion resistance [N] of one wheel, plain floats.

        (gross traction [N], motion resistance [N], clamped) of one wheel at ``slip``
        and wheel load ``load`` [N]; plain floats.  ``clamped``: the load was outside the
        table and its end node was used.
        """
        x = (load - self.static_load) * self._inv + self.i0
        f = self._f
        if x <= 0.0:
            gt, mr = (f[0] or self._node(0))(slip)
            return gt, mr, x < 0.0
        if x >= self._last:
            gt, mr = (f[self._last] or self._node(self._last))(slip)
            return gt, mr, x > self._last
        i = int(x)
        lam = x - i
        gt, mr = (f[i] or self._node(i))(slip)
        if lam == 0.0:
            return gt, mr, False
        gb, mb = (f[i + 1] or self._node(i + 1))(slip)
        return gt + (gb - gt) * lam, mr + (mb - mr) * lam, False

    def exact(self, slip: float, load: float) -> Tuple[float, float]:
        """Gross traction and motion resistance [N] of a wheel model solved at a load.

        (gross traction, motion resistance) [N] of a wheel model solved at ``load``
        (``model.at_load``: a full contact solve where the geometry depends on the load):
        the reference the table is measured against.
        """
        m = self._base
        m = m if load == self.static_load else m.at_load(load)
        return m.forces_one(slip)

    def max_error(self, slips=_ERROR_SLIPS) -> Dict[str, float]:
        """The interpolation error against full solves.

        The interpolation error against full solves at every interval midpoint and the
        slips ``slips``: ``{'gross_n', 'resistance_n', 'net_n', 'relative'}`` (max |error|
        [N] of GT, MR, NT; ``relative`` = max |NT error| / the node's GT at s = 1).
        Computed once (costs a model per interval).
        """
        if self._error is not None and slips is _ERROR_SLIPS:
            return dict(self._error)
        eg = er = en = rel = 0.0
        for i in range(len(self.loads) - 1):
            w = 0.5 * (self.loads[i] + self.loads[i + 1])
            ref = self._base.at_load(w)
            scale = abs(ref.forces_one(1.0)[0]) or 1.0
            for s in slips:
                gt, mr, _ = self.forces(s, w)
                g0, m0 = ref.forces_one(s)
                eg = max(eg, abs(gt - g0))
                er = max(er, abs(mr - m0))
                d = abs((gt - mr) - (g0 - m0))
                en = max(en, d)
                rel = max(rel, d / scale)
        out = {"gross_n": eg, "resistance_n": er, "net_n": en, "relative": rel,
               "nodes": len(self.loads), "step_n": self.step if len(self.loads) > 1 else 0.0}
        if slips is _ERROR_SLIPS:
            self._error = dict(out)
        return out


@dataclass(frozen=True)
class AxleState:
    """One axle at one operating point (forces are axle totals: wheels x per wheel) [N]."""

    name: str
    driven: bool
    wheels: int
    slip: float                 #: [-] (NaN: an undriven axle without measured speeds)
    load: float                 #: dynamic axle load [N]
    wheel_load: float           #: [N]
    gross_traction: float       #: [N] (0 for an undriven axle)
    motion_resistance: float    #: [N] (an undriven axle: at zero slip)
    net_traction: float         #: [N] the axle's contribution to the pull


@dataclass(frozen=True)
class TractorState:
    """The tractor at one rear slip: what :meth:`TractorModel.solve` returns."""

    slip: float                 #: rear slip [-]
    front_slip: float           #: [-] (NaN: undriven front without measured speeds)
    drawbar_pull: float         #: predicted P [N]
    tractive_efficiency: float  #: TE [-]
    front: AxleState
    rear: AxleState
    transfer_pull: float        #: the pull the weight transfer was computed with [N]
    iterations: int             #: fixed-point evaluations (0: transfer from a given pull)
    clamped: bool = False       #: a wheel load was outside its load table

    @property
    def front_load(self) -> float:
        return self.front.load

    @property
    def rear_load(self) -> float:
        return self.rear.load


@dataclass(frozen=True)
class TractorCurve:
    """A rear-slip sweep of the tractor: arrays of equal length (forces [N])."""

    slip: np.ndarray
    front_slip: np.ndarray
    drawbar_pull: np.ndarray
    tractive_efficiency: np.ndarray
    front_load: np.ndarray
    rear_load: np.ndarray
    axles: Dict[str, Dict[str, np.ndarray]] = field(default_factory=dict)
    iterations: np.ndarray = None

    def rows(self) -> list:
        """One dict per slip: the JSON layout of ``tire-traction model`` (``vehicle_curve``)."""
        out = []
        for i in range(self.slip.size):
            row = {"slip": float(self.slip[i]), "front_slip": float(self.front_slip[i]),
                   "drawbar_pull_n": float(self.drawbar_pull[i]),
                   "tractive_efficiency": float(self.tractive_efficiency[i]),
                   "front_load_n": float(self.front_load[i]),
                   "rear_load_n": float(self.rear_load[i])}
            for name, d in self.axles.items():
                for k in ("gross_traction_n", "motion_resistance_n", "net_traction_n"):
                    row[f"{name}_{k}"] = float(d[k][i])
            out.append(row)
        return out


class TractorModel:
    """A tractor of two axles, each with its own tyre (a wheel model of ``kind``).

    Parameters
    ----------
    vehicle : Vehicle
    front_si, rear_si : SIParameters
        Each axle's soil and tyre (the soil is normally the same); their ``load`` is
        ignored: the wheel load is the axle load over its wheels.
    kind : str
        Any kind of :data:`~tire_traction.model.registry.KIND_CHOICES` (``semi_empirical``:
        the deformation of ``rear_si.deformation``), the same on both axles.
    nodes : int
        Load-table nodes per axle (:class:`LoadTable`).
    pull_range : (float, float)
        Pulls the load tables cover, as fractions of the static weight.
    lazy : bool
        Load-table nodes built on first use (:class:`LoadTable`).

    Raises
    ------
    ModelError
        A wheel model without solution at some table load, or an impossible vehicle.
    """

    family = "tractor"
    contact = None

    def __init__(self, vehicle: Vehicle, front_si: SIParameters, rear_si: SIParameters,
                 kind: str = "semi_empirical", *, nodes: int = DEFAULT_TABLE_NODES,
                 pull_range: Tuple[float, float] = DEFAULT_PULL_RANGE,
                 lazy: bool = False, _base: Optional[dict] = None):
        self.vehicle = vehicle
        self.kind = resolve_kind(kind, rear_si.deformation)
        self.name = f"tractor[{self.kind}]"
        self.nodes = int(nodes)
        self.pull_range = tuple(pull_range)
        self.lazy = bool(lazy)
        self.si = {"front": front_si, "rear": rear_si}
        w = vehicle.weight
        k = vehicle.transfer_ratio
        p_lo, p_hi = pull_range[0] * w, pull_range[1] * w
        self.tables: Dict[str, Optional[LoadTable]] = {}
        self.wheel_models = {}
        for name in AXLES:
            a = vehicle.axle(name)
            if not a.wheels:
                self.tables[name] = None
                continue
            ws = a.static_wheel_load
            si = self.si[name].replace(load=ws)
            base = (_base or {}).get(name)
            model = build(si, self.kind) if base is None else base.with_parameters(si)
            self.wheel_models[name] = model
            sign = 1.0 if name == "rear" else -1.0
            d1, d2 = sorted((sign * p_lo * k / a.wheels, sign * p_hi * k / a.wheels))
            low = max(ws + d1, _MIN_LOAD_FRACTION * ws)
            self.tables[name] = LoadTable(model, low, ws + d2, self.nodes, self.lazy)
        self._front = self.tables["front"]
        self._rear = self.tables["rear"]
        self._nf = vehicle.front.wheels
        self._nr = vehicle.rear.wheels
        self._fdriven = vehicle.front_driven
        self._wfs = vehicle.front.static_load
        self._wrs = vehicle.rear.static_load
        self._k = k
        self._lead = vehicle.front_lead
        self._one_driven = not self._fdriven

    # ------------------------------------------------------------------ construction
    def with_parameters(self, front_si: SIParameters, rear_si: SIParameters,
                        vehicle: Optional[Vehicle] = None,
                        lazy: Optional[bool] = None) -> "TractorModel":
        """The tractor with other axle parameter sets (and vehicle).

        The tractor with other axle parameter sets (and vehicle): the wheel models are
        re-parametrised (``with_parameters``: no new contact solve unless the geometry
        changed) and the load tables rebuilt (``lazy``: default this model's).
        """
        return TractorModel(vehicle or self.vehicle, front_si, rear_si, self.kind,
                            nodes=self.nodes, pull_range=self.pull_range,
                            lazy=self.lazy if lazy is None else lazy,
                            _base=dict(self.wheel_models))

    def wheel_model(self, axle: str = "rear"):
        """The wheel model of ``axle`` at its static wheel load (None without wheels)."""
        return self.wheel_models.get(axle)

    def table_error(self) -> Dict[str, Dict[str, float]]:
        """:meth:`LoadTable.max_error` of each axle with wheels."""
        return {n: t.max_error() for n, t in self.tables.items() if t is not None}

    # ------------------------------------------------------------------ one operating point
    def _evaluate(self, sr: float, sf: float, pull: float, exact: bool = False):
        """The axle forces with the weight transfer of ``pull``, plain floats.

        The axle forces with the weight transfer of ``pull``: plain floats
        (P, W_f, W_r, gt_f, mr_f, gt_r, mr_r, clamped); per-wheel gt/mr.
        """
        d = pull * self._k
        wf = self._wfs - d
        wr = self._wrs + d
        clamped = False
        if exact:
            gr, mr = self._rear.exact(sr, wr / self._nr)
        else:
            gr, mr, clamped = self._rear.forces(sr, wr / self._nr)
        p = self._nr * (gr - mr)
        gf = mf = 0.0
        if self._front is not None:
            s = sf if self._fdriven else 0.0
            if exact:
                gf, mf = self._front.exact(s, wf / self._nf)
            else:
                gf, mf, c = self._front.forces(s, wf / self._nf)
                clamped = clamped or c
            if self._fdriven:
                p += self._nf * (gf - mf)
            else:
                p -= self._nf * mf
                gf = 0.0
        return p, wf, wr, gf, mf, gr, mr, clamped

    def _fixed_point(self, sr: float, sf: float, exact: bool = False):
        """Solve P = F(P) by secant steps from P = 0.

        P = F(P) by secant steps from P = 0 (plain iteration where a secant step is not
        defined); (evaluation at the solution, evaluations).
        """
        if self._k == 0.0:
            return self._evaluate(sr, sf, 0.0, exact), 1
        p0 = 0.0
        e = self._evaluate(sr, sf, p0, exact)
        g0 = e[0] - p0
        p1 = e[0]
        n = 1
        while n < _MAX_ITERATIONS:
            e = self._evaluate(sr, sf, p1, exact)
            n += 1
            g1 = e[0] - p1
            if abs(g1) <= _TOLERANCE_N or g1 != g1:
                break
            den = g1 - g0
            p2 = p1 - g1 * (p1 - p0) / den if den != 0.0 else e[0]
            if p2 != p2 or abs(p2) > 1e15:
                p2 = e[0]
            p0, g0, p1 = p1, g1, p2
        else:
            g1 = math.nan
        if not abs(g1) <= _TOLERANCE_N:
            raise ModelError(f"the weight-transfer fixed point did not converge in {n} "
                             f"evaluations at rear slip {sr:g} (|F(P) - P| = {abs(g1):.3g} "
                             "N): check vehicle.hitch_height_m and vehicle.wheelbase_m",
                             "vehicle.hitch_height_m")
        return e, n

    def _front_slip(self, sr: float, sf: float) -> float:
        if sf == sf:
            return sf
        if self._fdriven:
            return front_slip_from_lead(sr, self._lead)
        return math.nan

    def _te(self, p, sr, sf, gf, gr) -> float:
        if not p > 0.0:
            return 0.0 if p == p else math.nan
        if self._one_driven:
            g = self._nr * gr
            return (1.0 - sr) * p / g if sr < 1.0 and g > 0.0 else 0.0
        if not (sr < 1.0 and sf < 1.0):
            return 0.0
        den = self._nr * gr / (1.0 - sr) + self._nf * gf / (1.0 - sf)
        return p / den if den > 0.0 else 0.0

    def predict_one(self, slip: float) -> Tuple[float, float]:
        """Drawbar pull P [N] and tractive efficiency TE [-] at rear slip ``slip``.

        (drawbar pull P [N], tractive efficiency TE [-]) at rear slip ``slip`` in plain
        floats (fixed point, front slip from the lead): the wheel models' ``predict_one``
        contract.
        """
        r = self.evaluate_one(slip)
        return r[0], r[1]

    def evaluate_one(self, slip: float, front_slip: float = math.nan,
                     pull: float = math.nan) -> tuple:
        """The tractor at rear slip ``slip`` in plain floats.

        The tractor at rear slip ``slip`` in plain floats (the estimator's per-message
        path).  ``front_slip``: measured front slip (NaN: from the lead for a driven front);
        ``pull``: measured drawbar pull for the weight transfer [N] (NaN: the fixed point on
        the predicted pull).  Slips are clipped to [0, 1].

        Returns
        -------
        tuple
            (P [N], TE [-], front slip used [-], front axle NT [N], front axle load [N],
            rear axle NT [N], rear axle load [N], rear wheel NT [N], rear wheel efficiency
            [-], evaluations, clamped).  Raises ModelError when the fixed point does not
            converge.
        """
        sr = float(slip)
        sr = 0.0 if sr < 0.0 else (1.0 if sr > 1.0 else sr)
        sf = self._front_slip(sr, float(front_slip))
        if sf == sf:
            sf = 0.0 if sf < 0.0 else (1.0 if sf > 1.0 else sf)
        if pull == pull:
            e = self._evaluate(sr, sf, float(pull))
            n = 0
        else:
            e, n = self._fixed_point(sr, sf)
        p, wf, wr, gf, mf, gr, mr, clamped = e
        te = self._te(p, sr, sf, gf, gr)
        ntw = gr - mr
        eff = (1.0 - sr) * ntw / gr if ntw > 0.0 else 0.0
        if self._front is None:
            ntf = 0.0
        else:
            ntf = self._nf * (gf - mf) if self._fdriven else -self._nf * mf
        return (p, te, sf, ntf, wf, self._nr * ntw, wr, ntw, eff, n, clamped)

    def solve(self, slip: float, front_slip: Optional[float] = None,
              pull: Optional[float] = None, *, exact: bool = False) -> TractorState:
        """The tractor at rear slip ``slip`` [-] as a :class:`TractorState`.

        ``front_slip``: measured front slip (None: from the lead where the front is
        driven); ``pull``: a measured drawbar pull [N] for the weight transfer (None: the
        fixed point on the predicted pull); ``exact``: wheel models solved at the exact
        loads instead of the load tables (slow: the reference for the tables).
        """
        sr = float(np.clip(slip, 0.0, 1.0))
        sf = self._front_slip(sr, math.nan if front_slip is None else float(front_slip))
        if sf == sf:
            sf = float(np.clip(sf, 0.0, 1.0))
        if pull is not None:
            e, n = self._evaluate(sr, sf, float(pull), exact), 0
            transfer = float(pull)
        else:
            e, n = self._fixed_point(sr, sf, exact)
            transfer = None
        p, wf, wr, gf, mf, gr, mr, clamped = e
        if transfer is None:
            transfer = (wr - self._wrs) / self._k if self._k else 0.0
        te = self._te(p, sr, sf, gf, gr)
        v = self.vehicle
        nr = v.rear.wheels
        rear = AxleState("rear", True, nr, sr, wr, wr / nr, nr * gr, nr * mr, nr * (gr - mr))
        nf = v.front.wheels
        if nf:
            if self._fdriven:
                front = AxleState("front", True, nf, sf, wf, wf / nf, nf * gf, nf * mf,
                                  nf * (gf - mf))
            else:
                front = AxleState("front", False, nf, sf, wf, wf / nf, 0.0, nf * mf, -nf * mf)
        else:
            front = AxleState("front", False, 0, math.nan, 0.0, 0.0, 0.0, 0.0, 0.0)
        return TractorState(sr, sf, p, te, front, rear, transfer, n, clamped)

    # ------------------------------------------------------------------ arrays
    def curve(self, slip, *, exact: bool = False) -> TractorCurve:
        """The tractor over an array of rear slip.

        The tractor over an array of rear slip (fixed point at each, front slip from
        the lead): a :class:`TractorCurve`.
        """
        s = np.atleast_1d(np.asarray(slip, dtype=float))
        states = [self.solve(x, exact=exact) for x in s]
        ax = {}
        for name in AXLES:
            a = [getattr(st, name) for st in states]
            ax[name] = {"slip": np.array([x.slip for x in a]),
                        "load_n": np.array([x.load for x in a]),
                        "gross_traction_n": np.array([x.gross_traction for x in a]),
                        "motion_resistance_n": np.array([x.motion_resistance for x in a]),
                        "net_traction_n": np.array([x.net_traction for x in a])}
        return TractorCurve(
            s, np.array([st.front_slip for st in states]),
            np.array([st.drawbar_pull for st in states]),
            np.array([st.tractive_efficiency for st in states]),
            np.array([st.front_load for st in states]),
            np.array([st.rear_load for st in states]), ax,
            np.array([st.iterations for st in states]))

    def _map(self, slip, index):
        s = np.asarray(slip, dtype=float)
        flat = s.reshape(-1)
        out = np.empty(flat.shape)
        for i, x in enumerate(flat):
            out[i] = math.nan if x != x else self.evaluate_one(x)[index]
        return float(out[0]) if s.ndim == 0 else out.reshape(s.shape)

    def net_traction(self, slip):
        """Predicted drawbar pull P [N] at rear slip ``slip``.

        Predicted drawbar pull P [N] at rear slip ``slip`` (fixed point, front slip from
        the lead): the tractor's "net traction", what replay and calibrate score.
        """
        return self._map(slip, 0)

    def efficiency(self, slip):
        """Tractive efficiency TE [-] at rear slip ``slip`` (fixed point)."""
        return self._map(slip, 1)

    def predict(self, slip):
        """(P [N], TE [-]) at rear slip ``slip``."""
        return self.net_traction(slip), self.efficiency(slip)

    def __repr__(self) -> str:
        v = self.vehicle
        return (f"TractorModel({self.kind}: L={v.wheelbase:g} m, h={v.hitch_height:g} m, "
                f"lead={v.front_lead:g}, front {v.front.static_load / 1e3:g} kN x"
                f"{v.front.wheels}{' driven' if v.front_driven else ''}, rear "
                f"{v.rear.static_load / 1e3:g} kN x{v.rear.wheels} driven)")
