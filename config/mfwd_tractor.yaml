# A SYNTHETIC MFWD tractor (bags/mfwd_tractor: the parameter set its run was generated from,
# tire_traction/synth/mfwd.py TRUE_MODEL_PARAMETERS / TRUE_VEHICLE_PARAMETERS; a test checks
# they agree).  Illustrative values, not a real tractor's data sheet.  docs/tractor.md.
# ROS 2 params file for `ros2 run tire_traction estimator --ros-args --params-file THIS`,
# also read by `tire-traction model|replay|calibrate|estimate --params THIS`.
/**:
  ros__parameters:
    soil:                           # the paper's sandy loam (table 3) with its own c and K
      k: 55.0                       # kPa/cm^n (eq. 3)
      n: 1.3
      cohesion_kpa: 20.0            # kPa (eq. 12)
      friction_angle_deg: 32.0      # deg
      shear_modulus_m: 0.04         # m, K (eq. 13)
      cone_index_kpa: 970.0         # kPa (eq. 15)
    tyre:                           # the rear tyre (the paper's 14.00-38); tyre.load_kn is
      outer_diameter_m: 1.58        # not used in tractor mode: the wheel load comes from
      section_height_m: 0.307       # the axle loads
      section_width_m: 0.370
      contact_width_m: 0.300
      deflection_m: 0.02
      volume_stiffness_kn_m3: 27000.0
      super_ellipse_exponent: 3.5
    model:
      kind: semi_empirical
      deformation: elliptic
    vehicle:
      kind: tractor                 # single_wheel (the paper's case) | tractor
      wheelbase_m: 2.5              # m, L
      hitch_height_m: 0.45          # m, h (weight transfer P h / L)
      front_lead: 0.02              # front theoretical speed / rear - 1
      weight_transfer: measured     # loads from the measured pull (predicted: fixed point)
    axle:
      front:
        static_load_kn: 18.0        # kN, both wheels
        driven: true                # MFWD
        wheels: 2
        joints: [front_left, front_right]
        rolling_radius_m: 0.60      # m
        tyre:                       # the front tyre; unset fields are tyre.*'s
          outer_diameter_m: 1.24
          section_height_m: 0.30
          section_width_m: 0.34
          contact_width_m: 0.28
          deflection_m: 0.018
      rear:
        static_load_kn: 26.0
        driven: true
        wheels: 2
        joints: [rear_left, rear_right]
        rolling_radius_m: 0.79      # m (tyre.* is the rear tyre)
    # node (estimator) parameters
    rolling_radius_m: 0.79          # m (unused here: both axles set their own)
    wheel_speed_topic: /wheel_speed
    ground_speed_topic: /ground_speed
    drawbar_force_topic: /drawbar_force
    sync_tolerance_s: 0.02
    log_dir: tire_traction_logs
