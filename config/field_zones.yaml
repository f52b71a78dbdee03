# The synthetic field run bags/field_zones (bags/README.md): the paper's U-650 wheel on its
# sandy loam (the configured soil: c = 25 kPa, K = 0.05 m), a GNSS receiver for position and
# ground speed.  `tire-traction map bags/field_zones --params THIS`; the node reads it too
# (`ros2 run tire_traction estimator --ros-args --params-file THIS`).
/**:
  ros__parameters:
    soil:
      k: 55.0                     # kPa/cm^n
      n: 1.3
      cohesion_kpa: 25.0          # kPa: configured; the map identifies it per cell
      friction_angle_deg: 32.0    # deg
      shear_modulus_m: 0.05       # m, K: held at this value by the map
      cone_index_kpa: 970.0       # kPa
    tyre:
      load_kn: 11.75
      outer_diameter_m: 1.58
      section_height_m: 0.307
      section_width_m: 0.370
      contact_width_m: 0.300
      deflection_m: 0.02
      volume_stiffness_kn_m3: 27000.0
      lug_height_m: 0.0
      super_ellipse_exponent: 3.5
    model:
      deformation: elliptic
    rolling_radius_m: 0.79
    wheel_speed_topic: /wheel_speed
    wheel_joint: rear_left_wheel_joint
    ground_speed_topic: /fix_velocity       # GNSS velocity, ENU
    ground_speed_type: twist_covariance     # geometry_msgs/TwistWithCovarianceStamped
    drawbar_force_topic: /drawbar_force
    position_topic: /fix                    # sensor_msgs/NavSatFix
    map:
      parameters: [soil.cohesion_kpa]
