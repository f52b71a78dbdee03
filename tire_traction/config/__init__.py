"""The parameter contract: names, units, ranges, params YAML, presets.

Names carry the paper's units (kN, kPa, degrees); :func:`to_si` converts them once into the
:class:`tire_traction.model.SIParameters` the model takes.  No ROS import here: the node
declares these parameters with rclpy, the commands read the same params files.
"""
from ..errors import ParameterError
from .identify import (IDENTIFY_NODE_TABLE, IDENTIFY_PARAMETERS, AdviceSettings,
                       IdentifySettings, identify_defaults, identify_settings)
from .node import NODE_NAME, NODE_PARAMETERS
from .parameters import (MODEL_PARAMETER_NAMES, PARAMETERS, ParamSpec, build_model,
                         build_models, defaults, to_si, unknown_message, validate)
from .params_file import (ROS_STANDARD_PARAMETERS, flatten, identify_parameters_from_file,
                          load_params_file, model_parameters_from_file, read_params_yaml)
from .presets import FIG4_SCREEN, PRESETS, U650_SANDY_LOAM, preset
from .vehicle import (VEHICLE_KINDS, VEHICLE_PARAMETERS, build_tractor, is_tractor,
                      to_vehicle, validate_vehicle, vehicle_defaults)
from .params_file import vehicle_parameters_from_file

__all__ = ["ParameterError", "NODE_NAME", "NODE_PARAMETERS", "MODEL_PARAMETER_NAMES",
           "PARAMETERS", "ParamSpec", "build_model", "build_models", "defaults", "to_si",
           "unknown_message", "validate", "ROS_STANDARD_PARAMETERS", "flatten",
           "load_params_file", "model_parameters_from_file", "read_params_yaml",
           "FIG4_SCREEN", "PRESETS", "U650_SANDY_LOAM", "preset", "VEHICLE_KINDS",
           "VEHICLE_PARAMETERS", "build_tractor", "is_tractor", "to_vehicle", "validate_vehicle",
           "vehicle_defaults", "vehicle_parameters_from_file", "IDENTIFY_PARAMETERS",
           "IDENTIFY_NODE_TABLE", "IdentifySettings", "AdviceSettings", "identify_defaults",
           "identify_settings", "identify_parameters_from_file"]
