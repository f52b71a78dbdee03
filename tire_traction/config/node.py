"""The estimator node's own parameters (topics, QoS, logging, ...), ROS-free and light.

The model parameters are :data:`tire_traction.config.PARAMETERS`; this table holds the
node-only ones, so the CLIs (``tire-traction replay --params``, ``tire-traction model
--params``) can accept a node params file (``config/u650_sandy_loam.yaml``) without importing
rclpy::

    from tire_traction.config import NODE_NAME, NODE_PARAMETERS, load_params_file
    load_params_file(path, NODE_NAME, known=set(NODE_PARAMETERS) | {'use_sim_time'})

Each entry is a :class:`~tire_traction.config.spec.ParamSpec` (docs/node.md, "Parameters").
The node declares these before it subscribes, so this module imports only
:mod:`tire_traction.config.spec` (no numpy, no model).
"""

from __future__ import annotations

from typing import Any, Dict, Mapping

from .spec import ParamSpec, check_value, spec_table

__all__ = ['NODE_NAME', 'NODE_PARAMETERS', 'DEFAULT_ROLLING_RADIUS_M', 'LIVE_NODE_PARAMETERS',
           'node_defaults', 'node_values', 'ROS_PARAMETERS']

NODE_NAME = 'tire_traction_estimator'
#: the default rolling radius r of the driven wheel [m]: half of table 1's outer diameter
#: (1.58 m); ``rolling_radius_m``'s default, the one place of the number
DEFAULT_ROLLING_RADIUS_M = 0.79


def _p(name, type_, default, description, unit='', lo=None, hi=None, live=False, choices=()):
    return ParamSpec(name, type_, default, unit, description, lo, hi, choices=tuple(choices),
                     live=live, group='node')


_TOPIC = "relative: resolved in the node's namespace"

#: name -> :class:`~tire_traction.config.spec.ParamSpec`, in declaration order
NODE_PARAMETERS: Dict[str, ParamSpec] = spec_table([
    _p('rolling_radius_m', 'double', DEFAULT_ROLLING_RADIUS_M,
       'rolling radius r of the driven wheel; s = 1 - v/(omega r)', 'm', 1e-3, 10.0, live=True),
    _p('wheel_speed_topic', 'string', 'wheel_speed', f'wheel speed input topic ({_TOPIC})'),
    _p('ground_speed_topic', 'string', 'ground_speed', f'ground speed input topic ({_TOPIC})'),
    _p('drawbar_force_topic', 'string', 'drawbar_force',
       f'drawbar force input topic (force.x [N], pull positive; {_TOPIC})'),
    _p('position_topic', 'string', 'fix',
       f"GNSS position input topic (sensor_msgs/NavSatFix; {_TOPIC}; '' = no position "
       "input): each estimate with a position is published on ~/position"),
    _p('position_interpolation_span_s', 'double', 1.0,
       "the GNSS position is linearly interpolated at an estimate's stamp between fixes at "
       'most this far apart (GNSS: 1-10 Hz; else the nearest fix within sync_tolerance_s)',
       's', 0.0, 10.0),
    _p('wheel_speed_type', 'string', 'joint_state',
       "wheel speed message: 'joint_state' = sensor_msgs/JointState velocity [rad/s] "
       "(effort = axle torque [N m]); 'twist' = geometry_msgs/TwistStamped linear.x = "
       'omega*r [m/s]', choices=('joint_state', 'twist')),
    _p('ground_speed_type', 'string', 'twist',
       "ground speed message: 'twist' = geometry_msgs/TwistStamped linear.x [m/s]; "
       "'odometry' = nav_msgs/Odometry twist.twist.linear.x [m/s]; 'twist_covariance' = "
       'geometry_msgs/TwistWithCovarianceStamped as GNSS drivers publish it (ENU): the '
       'horizontal speed sqrt(x^2 + y^2) [m/s]', choices=('twist', 'odometry', 'twist_covariance')),
    _p('wheel_joint', 'string', '',
       "JointState joint name(s) of the driven wheel(s), comma-separated; their mean speed "
       "is used ('' = every joint, whose speeds must agree within 1 %)"),
    _p('interpolation_span_s', 'double', 0.1,
       'the other speed signal and the drawbar force are linearly interpolated at a '
       'reference stamp between samples at most this far apart (else the nearest within '
       'sync_tolerance_s)', 's', 0.0, 10.0, live=True),
    _p('slip_reference', 'string', 'ground',
       "the signal whose samples the outputs are computed at: 'ground' (ground speed, "
       "usually the slower sensor) or 'wheel'", choices=('ground', 'wheel')),
    _p('clock_jump_threshold_s', 'double', 1.0,
       'a stamp this much older than the newest of its input is a clock jump (when every '
       'input does it)', 's', 0.001, 3600.0),
    _p('sync_tolerance_s', 'double', 0.02,
       'max |stamp difference| to the nearest sample when samples are not interpolated',
       's', 0.0, 10.0, live=True),
    _p('smoothing_window', 'integer', 1,
       'moving average of slip over this many samples (1 = none)', '-', 1, 10000, live=True),
    _p('stale_timeout_s', 'double', 0.5,
       'an input silent longer than this is STALE in /diagnostics', 's', 0.001, 3600.0,
       live=True),
    _p('diagnostics_period_s', 'double', 1.0, 'period of /diagnostics (steady clock)', 's',
       0.01, 3600.0),
    _p('frame_id', 'string', '', 'header.frame_id of the outputs'),
    _p('qos_reliability', 'string', 'best_effort',
       "input QoS reliability: 'best_effort' (sensor data) or 'reliable'",
       choices=('best_effort', 'reliable')),
    _p('output_qos_depth', 'integer', 1000,
       'output QoS history depth (reliable, keep last): absorbs executor stalls for slow '
       'subscribers (Fast DDS caps at 5000)', 'msgs', 1, 5000),
    _p('qos_depth', 'integer', 5,
       'input QoS history depth (sensor data: 5; Fast DDS caps at 5000)', 'msgs', 1, 5000),
    _p('log_enabled', 'bool', True, 'log every input and output to MCAP'),
    _p('log_dir', 'string', 'tire_traction_logs',
       'directory in which each run creates a new rosbag2 (MCAP) directory'),
    _p('log_flush_period_s', 'double', 0.5,
       'the MCAP log is flushed at least this often (kill -9 loses at most this much)', 's',
       0.01, 1.0),
    _p('log_compression', 'string', 'zstd', "MCAP chunk compression: 'zstd', 'lz4' or 'none'",
       choices=('zstd', 'lz4', 'none')),
    _p('executor', 'string', 'events',
       "executor used by main(): 'events' (rclpy.experimental.EventsExecutor, ~4x faster) "
       "or 'single' (SingleThreadedExecutor)", choices=('events', 'single')),
])

#: the parameters rclpy declares on every node (a node params file may set them)
ROS_PARAMETERS: Dict[str, ParamSpec] = spec_table([
    ParamSpec('use_sim_time', 'bool', False, '',
              "the node's clock follows /clock (receipt times, the log, the stale checks); "
              "rclpy's own parameter", group='ros'),
    ParamSpec('start_type_description_service', 'bool', True, '',
              "rclpy's type description service; rclpy's own parameter", live=False,
              group='ros'),
])

#: the node parameters that change while the node runs (the others are read-only)
LIVE_NODE_PARAMETERS = tuple(n for n, s in NODE_PARAMETERS.items() if s.live)


def node_defaults() -> Dict[str, Any]:
    """``{name: default}`` of every node parameter (a fresh dict)."""
    return {n: s.default for n, s in NODE_PARAMETERS.items()}


def node_values(params: Mapping[str, Any]) -> Dict[str, Any]:
    """Every node parameter: its value in ``params`` (other names ignored), checked
    (:func:`~tire_traction.config.spec.check_value`: type, range, choice), else its default.
    Raises :class:`~tire_traction.errors.ParameterError` naming the parameter."""
    return {n: (check_value(s, params[n]) if n in params else s.default)
            for n, s in NODE_PARAMETERS.items()}
