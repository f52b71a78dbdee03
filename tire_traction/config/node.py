"""The estimator node's own parameters (topics, QoS, logging, ...), ROS-free.

The model parameters are :data:`tire_traction.config.PARAMETERS`; this table holds the
node-only ones, so the CLIs (``tire-traction replay --params``, ``tire-traction model
--params``) can accept a node params file (``config/u650_sandy_loam.yaml``) without importing
rclpy::

    from tire_traction.config import NODE_NAME, NODE_PARAMETERS, load_params_file
    load_params_file(path, NODE_NAME, known=set(NODE_PARAMETERS) | {'use_sim_time'})

Each entry: ``name -> (default, description, (lo, hi) or None, read_only, choices)``
(docs/node.md, "Parameters").
"""

from __future__ import annotations

from typing import Dict

__all__ = ['NODE_NAME', 'NODE_PARAMETERS', 'DEFAULT_ROLLING_RADIUS_M']

NODE_NAME = 'tire_traction_estimator'
#: the default rolling radius r of the driven wheel [m]: half of table 1's outer diameter
#: (1.58 m); ``rolling_radius_m``'s default, the one place of the number
DEFAULT_ROLLING_RADIUS_M = 0.79

# name -> (default, description, (lo, hi) or None, read_only, choices)
NODE_PARAMETERS: Dict[str, tuple] = {
    'rolling_radius_m': (DEFAULT_ROLLING_RADIUS_M,
                         'rolling radius r of the driven wheel [m]; s = 1 - v/(omega r)',
                         (1e-3, 10.0), False, ()),
    'wheel_speed_topic': ('wheel_speed', 'wheel speed input topic (relative: resolved in the '
                          "node's namespace)", None, True, ()),
    'ground_speed_topic': ('ground_speed', 'ground speed input topic (relative: resolved in '
                           "the node's namespace)", None, True, ()),
    'drawbar_force_topic': ('drawbar_force', 'drawbar force input topic (force.x [N], pull '
                            "positive; relative: resolved in the node's namespace)", None, True,
                            ()),
    'position_topic': ('fix', "GNSS position input topic (sensor_msgs/NavSatFix; relative: "
                       "resolved in the node's namespace; '' = no position input): each "
                       'estimate with a position is published on ~/position', None, True, ()),
    'position_interpolation_span_s': (1.0, 'the GNSS position is linearly interpolated at an '
                                      "estimate's stamp between fixes at most this far apart "
                                      '[s] (GNSS: 1-10 Hz; else the nearest fix within '
                                      'sync_tolerance_s)', (0.0, 10.0), True, ()),
    'wheel_speed_type': ('joint_state', "wheel speed message: 'joint_state' = sensor_msgs/"
                         "JointState velocity [rad/s] (effort = axle torque [N m]); 'twist' = "
                         "geometry_msgs/TwistStamped linear.x = omega*r [m/s]", None, True,
                         ('joint_state', 'twist')),
    'ground_speed_type': ('twist', "ground speed message: 'twist' = geometry_msgs/TwistStamped "
                          "linear.x [m/s]; 'odometry' = nav_msgs/Odometry twist.twist.linear.x "
                          "[m/s]; 'twist_covariance' = geometry_msgs/TwistWithCovarianceStamped "
                          "as GNSS drivers publish it (ENU): the horizontal speed "
                          "sqrt(x^2 + y^2) [m/s]", None, True,
                          ('twist', 'odometry', 'twist_covariance')),
    'wheel_joint': ('', "JointState joint name(s) of the driven wheel(s), comma-separated; "
                    "their mean speed is used ('' = every joint, whose speeds must agree "
                    "within 1 %)", None, True, ()),
    'interpolation_span_s': (0.1, 'the other speed signal and the drawbar force are linearly '
                             'interpolated at a reference stamp between samples at most this '
                             'far apart [s] (else the nearest within sync_tolerance_s)',
                             (0.0, 10.0), False, ()),
    'slip_reference': ('ground', "the signal whose samples the outputs are computed at: "
                       "'ground' (ground speed, usually the slower sensor) or 'wheel'", None,
                       True, ('ground', 'wheel')),
    'clock_jump_threshold_s': (1.0, 'a stamp this much older than the newest of its input is '
                               'a clock jump (when every input does it) [s]', (0.001, 3600.0),
                               True, ()),
    'sync_tolerance_s': (0.02, 'max |stamp difference| to the nearest sample when samples are '
                         'not interpolated [s]', (0.0, 10.0), False, ()),
    'smoothing_window': (1, 'moving average of slip over this many samples (1 = none) [-]',
                         (1, 10000), False, ()),
    'stale_timeout_s': (0.5, 'an input silent longer than this is STALE in /diagnostics [s]',
                        (0.001, 3600.0), False, ()),
    'diagnostics_period_s': (1.0, 'period of /diagnostics [s] (steady clock)', (0.01, 3600.0),
                             True, ()),
    'frame_id': ('', 'header.frame_id of the outputs', None, True, ()),
    'qos_reliability': ('best_effort', "input QoS reliability: 'best_effort' (sensor data) or "
                        "'reliable'", None, True, ('best_effort', 'reliable')),
    'output_qos_depth': (1000, 'output QoS history depth (reliable, keep last): absorbs executor '
                         'stalls for slow subscribers (Fast DDS caps at 5000) [msgs]',
                         (1, 5000), True, ()),
    'qos_depth': (5, 'input QoS history depth (sensor data: 5; Fast DDS caps at 5000) [msgs]',
                  (1, 5000), True, ()),
    'log_enabled': (True, 'log every input and output to MCAP', None, True, ()),
    'log_dir': ('tire_traction_logs', 'directory in which each run creates a new rosbag2 '
                '(MCAP) directory', None, True, ()),
    'log_flush_period_s': (0.5, 'the MCAP log is flushed at least this often [s] (kill -9 '
                           'loses at most this much)', (0.01, 1.0), True, ()),
    'log_compression': ('zstd', "MCAP chunk compression: 'zstd', 'lz4' or 'none'", None, True,
                        ('zstd', 'lz4', 'none')),
    'executor': ('events', "executor used by main(): 'events' (rclpy.experimental."
                 "EventsExecutor, ~4x faster) or 'single' (SingleThreadedExecutor)", None, True,
                 ('events', 'single')),
}
