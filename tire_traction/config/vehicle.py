"""The vehicle parameters: the tractor's axles, wheelbase, hitch height and front lead
(docs/tractor.md), in the same params YAML as the model and node parameters.  ROS-free.

``vehicle.kind: single_wheel`` (the default) is the paper's case: one driven wheel at
``tyre.load_kn``; nothing here is used and every output is unchanged.  ``vehicle.kind:
tractor`` predicts the tractor (:class:`tire_traction.model.vehicle.TractorModel`): the wheel
load comes from the axle loads (``tyre.load_kn`` is not used), each axle has its tyre.

**Unset parameters.**  ``axle.<axle>.tyre.*`` and ``axle.<axle>.rolling_radius_m`` have no
default value of their own: *unset* means "the same as the parameter it inherits from"
(``tyre.<name>``, resp. the node's ``rolling_radius_m``).  Unset is represented as the
parameter being absent (a params file that does not name it) -- ``None`` in the
dictionaries of this module -- and, in the node, as a parameter declared with its type but
no value (rclpy's "not set": ``ros2 param get`` prints ``Parameter not set``); it can be set
live.  ``axle.<axle>.joints`` is unset the same way (no joint: the axle's wheel speeds are
not measured).

::

    /**:
      ros__parameters:
        vehicle: {kind: tractor, wheelbase_m: 2.6, hitch_height_m: 0.45, front_lead: 0.02}
        axle:
          front: {static_load_kn: 24.0, driven: true, wheels: 2,
                  joints: [front_left, front_right], rolling_radius_m: 0.62,
                  tyre: {outer_diameter_m: 1.26, section_width_m: 0.38}}
          rear:  {static_load_kn: 34.0, driven: true, wheels: 2, joints: [rear_left, rear_right]}
"""
from __future__ import annotations

from typing import Any, Dict, Mapping, Optional

from ..errors import ParameterError
from ..model.vehicle import AXLES, Axle, TractorModel, Vehicle
from .node import DEFAULT_ROLLING_RADIUS_M
from .parameters import PARAMETERS, to_si, validate, unknown_message
from .spec import ParamSpec, check_value, spec_table

__all__ = ["VEHICLE_PARAMETERS", "VEHICLE_KINDS", "TYRE_FIELDS",
           "vehicle_defaults", "validate_vehicle", "is_tractor", "axle_parameters",
           "to_vehicle", "build_tractor", "vehicle_yaml_lines", "DEFAULT_ROLLING_RADIUS_M"]

VEHICLE_KINDS = ("single_wheel", "tractor")
#: the ``tyre.*`` parameters an axle may set for its own tyre (``tyre.load_kn`` is not one:
#: the wheel load comes from the axle load)
TYRE_FIELDS = tuple(n.split(".", 1)[1] for n in PARAMETERS
                    if n.startswith("tyre.") and n != "tyre.load_kn")


def _d(name, default, unit, text, lo=None, hi=None, lo_inc=True, hi_inc=True, inherits=None):
    return ParamSpec(name, "double", None if default is None else float(default), unit, text,
                     lo, hi, lo_inc, hi_inc, group=name.split(".", 1)[0], inherits=inherits)


def _specs():
    out = [
        ParamSpec("vehicle.kind", "string", "single_wheel", "",
                  "what is predicted: 'single_wheel' = one driven wheel at "
                  "tyre.load_kn against the whole drawbar force (the paper's case); "
                  "'tractor' = the tractor of the axle.* parameters (ASAE D497 "
                  "method, docs/tractor.md)", choices=VEHICLE_KINDS, live=False,
                  group="vehicle"),
        _d("vehicle.wheelbase_m", 2.4, "m", "wheelbase L (weight transfer P h / L)",
           0.0, 20.0, lo_inc=False),
        _d("vehicle.hitch_height_m", 0.45, "m", "drawbar (hitch) height h above the ground "
           "(weight transfer P h / L; 0 = no transfer)", 0.0, 5.0),
        _d("vehicle.front_lead", 0.0, "-", "kinematic lead of the front axle: front "
           "theoretical speed / rear - 1 (front slip of a driven front axle whose wheel "
           "speeds are not measured: 1 - s_f = (1 - s_r)/(1 + lead))", -0.5, 0.5),
        ParamSpec("vehicle.weight_transfer", "string", "measured", "",
                  "which pull moves the axle loads in the estimator: 'measured' = "
                  "the drawbar force at the slip stamp (the predictions wait for it; "
                  "without one, the fixed point); 'predicted' = the fixed point on "
                  "the predicted pull (no drawbar force needed)",
                  choices=("measured", "predicted"), group="vehicle"),
    ]
    for axle, load, driven, wheels in (("front", 10.0, False, 2), ("rear", 23.5, True, 2)):
        p = f"axle.{axle}."
        out += [
            _d(p + "static_load_kn", load, "kN", f"static load of the {axle} axle (all its "
               "wheels; the wheel load is the dynamic axle load over the wheels)",
               0.0, 1000.0, lo_inc=False),
            ParamSpec(p + "driven", "bool", driven, "",
                      f"whether the {axle} axle is driven (2WD: rear only; MFWD / 4WD: both)",
                      group="axle"),
            ParamSpec(p + "wheels", "integer", wheels, "",
                      f"wheels on the {axle} axle (2; 4 with duals"
                      + ("; 0 = no front axle on the ground" if axle == "front" else "")
                      + ")", 0 if axle == "front" else 1, 8, group="axle"),
            ParamSpec(p + "joints", "string_array", None, "",
                      f"JointState names of the {axle} axle's wheels (their mean speed is the "
                      "axle's; unset or empty = not measured"
                      + ("; required in tractor mode)" if axle == "rear" else ")"),
                      live=False, group="axle", items="joint names"),
            _d(p + "rolling_radius_m", None, "m", f"rolling radius of the {axle} wheels "
               "(slip from their speed); unset = rolling_radius_m", 0.001, 10.0,
               inherits="rolling_radius_m"),
        ]
        for f in TYRE_FIELDS:
            base = PARAMETERS[f"tyre.{f}"]
            out.append(ParamSpec(
                f"{p}tyre.{f}", "double", None, base.unit,
                f"{axle} tyre: {base.description}; unset = tyre.{f}",
                base.min_value, base.max_value, base.min_inclusive, base.max_inclusive,
                group="axle", inherits=f"tyre.{f}"))
    return spec_table(out)


#: name -> :class:`~tire_traction.config.spec.ParamSpec`, in declaration order
VEHICLE_PARAMETERS: Dict[str, ParamSpec] = _specs()


def vehicle_defaults() -> Dict[str, Any]:
    """Every vehicle parameter with its default (``None``: unset)."""
    return {n: s.default for n, s in VEHICLE_PARAMETERS.items()}


def validate_vehicle(params: Mapping[str, Any], *, allow_unknown: bool = False
                     ) -> Dict[str, Any]:
    """Check a full or partial vehicle parameter set; return the full set (defaults filled
    in, unset ones ``None``, joints as tuples).

    Raises :class:`ParameterError` naming the parameter: an unknown name (unless
    ``allow_unknown``), a wrong type, a value out of range, a tractor whose rear axle is not
    driven, an axle joint named twice, a joint on both axles."""
    out = vehicle_defaults()
    for name, value in params.items():
        spec = VEHICLE_PARAMETERS.get(name)
        if spec is None:
            if allow_unknown:
                continue
            raise ParameterError(unknown_message(name, list(VEHICLE_PARAMETERS)), name)
        out[name] = check_value(spec, value)
    if out["vehicle.kind"] == "tractor" and not out["axle.rear.driven"]:
        raise ParameterError("parameter axle.rear.driven must be true in tractor mode (the "
                             "tractor's slip is the rear slip)", "axle.rear.driven")
    both = set(out["axle.front.joints"] or ()) & set(out["axle.rear.joints"] or ())
    if both:
        raise ParameterError(f"parameter axle.front.joints: joint(s) {sorted(both)} are on "
                             f"the rear axle too", "axle.front.joints")
    return out


def is_tractor(vehicle_params: Mapping[str, Any]) -> bool:
    """Whether ``vehicle.kind`` is 'tractor' (defaults: no)."""
    return vehicle_params.get("vehicle.kind", "single_wheel") == "tractor"


def axle_parameters(model_params: Mapping[str, Any], vehicle_params: Mapping[str, Any],
                    axle: str) -> Dict[str, Any]:
    """The model parameter set (paper units, validated) of one wheel of ``axle``: the
    ``tyre.*`` values with the axle's ``axle.<axle>.tyre.*`` where set, and ``tyre.load_kn``
    = the static axle load over its wheels.  ParameterError names the axle's parameter when
    the combination is impossible (e.g. a deflection beyond the axle tyre's section)."""
    vp = validate_vehicle(vehicle_params, allow_unknown=True)
    p = validate(model_params, allow_unknown=True)
    own = {}
    for f in TYRE_FIELDS:
        v = vp[f"axle.{axle}.tyre.{f}"]
        if v is not None:
            p[f"tyre.{f}"] = v
            own[f"tyre.{f}"] = f"axle.{axle}.tyre.{f}"
    wheels = vp[f"axle.{axle}.wheels"] or 1
    p["tyre.load_kn"] = vp[f"axle.{axle}.static_load_kn"] / wheels
    try:
        return validate(p)
    except ParameterError as exc:
        name = own.get(exc.name, exc.name)
        msg = str(exc)
        if exc.name in own:
            msg = msg.replace(f"parameter {exc.name}", f"parameter {name}")
        raise ParameterError(f"{axle} axle: {msg}", name) from None


def to_vehicle(model_params: Mapping[str, Any], vehicle_params: Mapping[str, Any],
               rolling_radius_m: Optional[float] = None):
    """The SI vehicle description: ``(Vehicle, front SIParameters, rear SIParameters)``.

    ``rolling_radius_m``: what an unset ``axle.*.rolling_radius_m`` inherits (the node's
    ``rolling_radius_m``; default :data:`DEFAULT_ROLLING_RADIUS_M`).  ParameterError for an
    impossible set."""
    from ..errors import ModelError
    vp = validate_vehicle(vehicle_params, allow_unknown=True)
    r_def = DEFAULT_ROLLING_RADIUS_M if rolling_radius_m is None else float(rolling_radius_m)
    axles = {}
    si = {}
    for name in AXLES:
        p = f"axle.{name}."
        r = vp[p + "rolling_radius_m"]
        axles[name] = Axle(static_load=vp[p + "static_load_kn"] * 1e3,
                           driven=bool(vp[p + "driven"]), wheels=int(vp[p + "wheels"]),
                           rolling_radius=r_def if r is None else float(r),
                           joints=tuple(vp[p + "joints"] or ()))
        si[name] = to_si(axle_parameters(model_params, vp, name))
    try:
        v = Vehicle(wheelbase=vp["vehicle.wheelbase_m"], hitch_height=vp["vehicle.hitch_height_m"],
                    front_lead=vp["vehicle.front_lead"], front=axles["front"], rear=axles["rear"])
    except ModelError as exc:
        raise ParameterError(f"parameter {exc.name}: {exc}", exc.name) from None
    return v, si["front"], si["rear"]


def build_tractor(model_params: Mapping[str, Any], vehicle_params: Mapping[str, Any],
                  kind: Optional[str] = None, rolling_radius_m: Optional[float] = None,
                  **table_options) -> TractorModel:
    """The tractor of a parameter set (paper units): the wheel model ``kind`` (default
    ``model.kind``) on each axle.  Raises ParameterError (validation) or ModelError (a
    wheel model without solution at some load of its table)."""
    v, fsi, rsi = to_vehicle(model_params, vehicle_params, rolling_radius_m)
    kind = kind or validate(model_params, allow_unknown=True)["model.kind"]
    return TractorModel(v, fsi, rsi, kind, **table_options)


def vehicle_yaml_lines(vehicle_params: Mapping[str, Any], indent: int = 4) -> list:
    """The set vehicle parameters as nested params-YAML lines (``vehicle:``, ``axle:``
    groups) at ``indent`` spaces, to go under ``ros__parameters:`` (unset ones are left
    out: they stay unset); floats with a decimal point so ROS types them as doubles."""
    vp = validate_vehicle(vehicle_params, allow_unknown=True)
    tree: Dict[str, Any] = {}
    for name, value in vp.items():
        if value is None:
            continue
        node = tree
        *parents, leaf = name.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value

    def fmt(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, float):
            s = repr(v)
            return s if ("." in s or "e" in s or "n" in s) else s + ".0"
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(str(x) for x in v) + "]"
        return str(v)

    out = []

    def walk(node, depth):
        for k, v in node.items():
            pad = " " * (indent + 2 * depth)
            if isinstance(v, dict):
                out.append(f"{pad}{k}:")
                walk(v, depth + 1)
            else:
                out.append(f"{pad}{k}: {fmt(v)}")
    walk(tree, 0)
    return out
