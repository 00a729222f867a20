# The seed paper's simulation case (Yu et al., section 3) as far as it is given, with the
# conflicts written down.  Given: truck mass 5000 kg, liquid 4000 kg, suspension stiffness
# 1000 kN/m, damping 15 kN s/m, half track 2 m, half spring spacing 3 m, ellipse 2.4 m x 1.8 m,
# friction 0.5, turning radius 25 m at "80 km/h".
#
# Conflicts (kept as printed, so this file reproduces the paper's vehicle, not a real one):
#   - 80 km/h on a 25 m radius is 19.8 m/s^2 (2.0 g), four times what friction 0.5 allows:
#     drive this config at <= 40 km/h on that radius (sqrt(0.5 g 25 m) = 11.1 m/s); the
#     simulate examples use 30 km/h.
#   - a 2 m half track (4 m track) is twice a truck's, and a 3 m half spring spacing puts the
#     springs outside the wheels: the roll stiffness is far above any real truck's.
#   - "suspension stiffness 1000 kN/m" is read here as per side.
# Not given, chosen by us: the axle layout and wheelbase, heights, inertias, tyre stiffness and
# cornering stiffness (values of a 9 t two-axle truck, see tank_semitrailer.yaml's sources); the
# tank length 2.36 m, which makes the 4000 kg of water a 50 % fill.
/**:  # any node name and namespace (a launch file's namespace:=... included)
  ros__parameters:
    tank:
      section: ellipse
      width: 2.4
      height: 1.8
      compartment_lengths: [2.36]
      fill: [0.5]
      liquid_density: 1000.0
    vehicle:
      sprung_mass: 4200.0                 # kg: 5000 kg truck less 800 kg of axles
      sprung_cg_x: -2.0
      sprung_cg_height: 1.0
      sprung_roll_inertia: 3500.0
      yaw_inertia: 20000.0
      roll_axis_height: 0.6
      unsprung_cg_height: 0.45
      unsprung_roll_inertia: 600.0
      auxiliary_roll_stiffness: 0.0
      roll_stop: 0.1
      friction: 0.5                       # as printed
      tank_x_front: -0.9
      tank_centre_height: 2.0
      steering_ratio: 18.0
    axles:
      names: [front, rear]
      x: [0.0, -4.0]
      track: [4.0, 4.0]                   # m: half track 2 m as printed
      spring_spacing: [6.0, 6.0]          # m: half spring spacing 3 m as printed
      suspension_stiffness: [1000000.0, 1000000.0]  # N/m per side, as printed
      suspension_damping: [15000.0, 15000.0]        # N s/m per side, as printed
      tyre_stiffness: [800000.0, 1600000.0]
      tyre_damping: [2000.0, 4000.0]
      cornering_stiffness: [150000.0, 300000.0]
      unsprung_mass: [350.0, 450.0]
      steered: [true, false]
    # -- monitor node and estimator (every key optional; these are the defaults unless noted) --
    imu:
      frame_id: imu_link
      rotation: [0.0, 0.0, 0.0]           # rad [roll, pitch, yaw] of the IMU axes in base_link
      position: [-2.0, 0.0, 1.0]          # m in base_link: on the frame at the sprung C.G.
                                          # (not a default: default [0, 0, 0])
    steering:
      message: float64                    # float64 (std_msgs/Float64) | joint_state
      joint_name: steering
      ratio: 1.0                          # topic angle per road-wheel angle
    speed:
      message: odometry                   # odometry | twist_stamped
    estimator:
      horizon: 3.0                        # s
      prediction_rate: 10.0               # Hz of stamp time
      input_timeout: 0.5                  # s
      imu_timeout: 0.5                    # s
      attitude_time_constant: 1.0         # s
      fill_deadband: 0.01
    warning:                              # advisory defaults, not validated thresholds
      warn_ltr: 0.6
      error_ltr: 0.85
      warn_ttr: 2.5                       # s
      error_ttr: 1.0                      # s
      hysteresis: 0.05
      hold_time: 1.0                      # s
      min_duration: 0.05                  # s a level's condition must hold before it is raised
      ltr_bandwidth: 3.0                  # Hz: the LTR that warns, low-passed (roll modes)
      min_speed: 3.0                      # m/s: below it no dynamic-rollover warning
      static_bandwidth: 0.2               # Hz: the LTR that warns below min_speed
    node:
      status_rate: 10.0                   # Hz
      diagnostics_rate: 1.0               # Hz
      marker_rate: 10.0                   # Hz
