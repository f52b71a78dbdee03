"""The parameter contract: names, units, ranges, params YAML, presets.

Names carry the paper's units (kN, kPa, degrees); :func:`to_si` converts them once into the
:class:`tire_traction.model.SIParameters` the model takes.  No ROS import here: the node
declares these parameters with rclpy, the commands read the same params files.

The names below are loaded from their module on first use (PEP 562), so importing one light
module (``tire_traction.config.node``, the node's own table, which the estimator node
declares before it subscribes) does not import the model, numpy and scipy.
"""
import importlib

from ..errors import ParameterError

#: module -> the public names it gives this package
_EXPORTS = {
    "catalog": ("ALL_PARAMETERS", "validate_parameters"),
    "identify": ("IDENTIFY_PARAMETERS", "AdviceSettings", "IdentifySettings",
                 "identify_defaults", "identify_settings"),
    "node": ("NODE_NAME", "NODE_PARAMETERS", "DEFAULT_ROLLING_RADIUS_M", "LIVE_NODE_PARAMETERS",
             "node_defaults"),
    "parameters": ("MODEL_PARAMETER_NAMES", "PARAMETERS", "build_model",
                   "build_models", "defaults", "to_si", "unknown_message", "validate"),
    "spec": ("ParamSpec", "check_value", "range_text"),
    "params_file": ("ROS_STANDARD_PARAMETERS", "flatten", "identify_parameters_from_file",
                    "load_params_file", "model_parameters_from_file", "read_params_yaml",
                    "vehicle_parameters_from_file"),
    "presets": ("FIG4_SCREEN", "PRESETS", "U650_SANDY_LOAM", "preset"),
    "vehicle": ("VEHICLE_KINDS", "VEHICLE_PARAMETERS", "build_tractor", "is_tractor",
                "to_vehicle", "validate_vehicle", "vehicle_defaults"),
}
_SOURCE = {name: mod for mod, names in _EXPORTS.items() for name in names}

__all__ = ["ParameterError", "NODE_NAME", "NODE_PARAMETERS", "DEFAULT_ROLLING_RADIUS_M",
           "LIVE_NODE_PARAMETERS", "node_defaults", "check_value", "range_text",
           "ALL_PARAMETERS", "validate_parameters", "MODEL_PARAMETER_NAMES",
           "PARAMETERS", "ParamSpec", "build_model", "build_models", "defaults", "to_si",
           "unknown_message", "validate", "ROS_STANDARD_PARAMETERS", "flatten",
           "load_params_file", "model_parameters_from_file", "read_params_yaml",
           "FIG4_SCREEN", "PRESETS", "U650_SANDY_LOAM", "preset", "VEHICLE_KINDS",
           "VEHICLE_PARAMETERS", "build_tractor", "is_tractor", "to_vehicle", "validate_vehicle",
           "vehicle_defaults", "vehicle_parameters_from_file", "IDENTIFY_PARAMETERS",
           "IdentifySettings", "AdviceSettings", "identify_defaults",
           "identify_settings", "identify_parameters_from_file"]


def __getattr__(name):
    if name in ("catalog", "identify", "node", "parameters", "params_file", "presets", "spec",
                "vehicle"):                           # a submodule not imported yet
        return importlib.import_module(f".{name}", __name__)
    mod = _SOURCE.get(name)
    if mod is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{mod}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
