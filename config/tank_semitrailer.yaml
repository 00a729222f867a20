# A 5-axle tractor-semitrailer tanker: tractor with steer axle and tandem drive axles,
# semitrailer with a tandem axle and a 32.5 m^3 modified-oval fuel tank (the usual section of
# road fuel tankers) in three compartments, carrying diesel.  Semitrailer with full load:
# 6.3 t empty + 27.4 t of liquid = 33.7 t; gross 42 t.
#
# Sources for the values (representative values inside the published ranges, not one
# vehicle's measured data):
#   [F86] Fancher, Ervin, Winkler, Gillespie, "A fact book of the mechanical properties of the
#         components for single-unit and articulated heavy trucks", UMTRI-86-12, 1986:
#         tyre vertical stiffness 4,500-5,000 lb/in (0.79-0.88 MN/m) per tyre; truck tyre
#         cornering stiffness 0.10-0.20 /deg of load; leaf/air spring rates and spacings;
#         roll-centre heights 0.6-0.8 m; auxiliary roll stiffness of trailer air axles.
#   [W99] Winkler & Ervin, "Rollover of heavy commercial vehicles", UMTRI-99-19, 1999:
#         tanker C.G. heights 1.8-2.2 m at full load, SRT of tankers 0.30-0.45 g.
#   [G92] Gillespie, "Fundamentals of vehicle dynamics", SAE 1992, ch. 9 (roll model).
# In roll, tractor and semitrailer are one body (the fifth wheel taken as rigid in roll: the
# usual roll-plane SRT model [W99 ch. 4]); in yaw they articulate at the fifth wheel.
/**:  # any node name and namespace (a launch file's namespace:=... included)
  ros__parameters:
    tank:
      section: modified_oval
      width: 2.5                          # m overall
      height: 1.7                         # m overall
      side_radius: 0.5                    # m, the four-centre oval of physics.sections
      compartment_lengths: [3.7, 3.2, 3.2]  # m, front to rear: 32.5 m^3 in all
      fill: [0.6, 0.6, 0.6]               # volume fraction per compartment
      liquid_density: 840.0               # kg/m^3, diesel
    vehicle:
      sprung_mass: 10500.0                # kg: tractor 5.5 t + empty semitrailer 5.0 t sprung
      sprung_cg_x: -4.9                   # m behind the steer axle
      sprung_cg_height: 1.15              # m [W99]
      sprung_roll_inertia: 12000.0        # kg m^2 about its C.G. (~m (W^2 + H^2)/12)
      yaw_inertia: 35000.0                # kg m^2, the tractor (8.4 t, ~m L^2/12 with L = 6.5 m)
      roll_axis_height: 0.7               # m [F86: 0.6-0.8 m]
      unsprung_cg_height: 0.53            # m, wheel radius of 315/80 R22.5 tyres
      unsprung_roll_inertia: 3000.0       # kg m^2, all axles
      auxiliary_roll_stiffness: 1000000.0 # N m/rad: drive and trailer axles [F86]
      roll_stop: 0.1                      # rad of suspension roll before the bump stops
      friction: 0.8                       # dry asphalt
      tank_x_front: -2.8                  # m: the tank starts over the fifth wheel
      tank_centre_height: 2.25            # m: tank bottom 1.4 m above ground [W99]
      steering_ratio: 20.0
    trailer:
      hitch_x: -3.5                       # m: fifth wheel 0.4 m ahead of the drive tandem
      sprung_mass: 5000.0                 # kg of vehicle.sprung_mass: the empty semitrailer
      sprung_cg_x: -8.5                   # m
      yaw_inertia: 90000.0                # kg m^2 without liquid (~m L^2/12, L = 12.5 m)
    axles:
      names: [steer, drive, trailer]
      x: [0.0, -3.9, -11.6]               # m: tractor wheelbase 3.9 m, trailer tandem 7.7 m behind
      track: [2.05, 1.83, 1.83]           # m, tyre centres (dual tyres: centre of the pair) [F86]
      spring_spacing: [0.85, 1.0, 1.0]    # m [F86]
      suspension_stiffness: [250000.0, 900000.0, 700000.0]  # N/m per side (tandems: 2 axles)
      suspension_damping: [10000.0, 20000.0, 20000.0]       # N s/m per side
      tyre_stiffness: [850000.0, 3400000.0, 3400000.0]      # N/m per side (1, 4, 4 tyres) [F86]
      tyre_damping: [2000.0, 8000.0, 8000.0]                # N s/m per side
      cornering_stiffness: [300000.0, 800000.0, 800000.0]   # N/rad per group (2, 8, 8 tyres)
      unsprung_mass: [650.0, 2200.0, 1500.0]                # kg
      steered: [true, false, false]
      on_trailer: [false, false, true]
    # -- monitor node and estimator (every key optional; these are the defaults unless noted) --
    imu:
      frame_id: imu_link
      rotation: [0.0, 0.0, 0.0]           # rad [roll, pitch, yaw] of the IMU axes in base_link
      position: [-7.85, 0.0, 1.3]         # m in base_link: on the semitrailer frame under the
                                          # tank's middle (not a default: default [0, 0, 0])
    steering:
      message: float64                    # float64 (std_msgs/Float64) | joint_state
      joint_name: steering                # JointState joint holding the angle
      ratio: 1.0                          # topic angle per road-wheel angle (20.0 for the
                                          # steering-wheel angle of this truck)
    speed:
      message: odometry                   # odometry (nav_msgs/Odometry) | twist_stamped
    estimator:
      horizon: 3.0                        # s of forward prediction
      prediction_rate: 10.0               # Hz of stamp time
      input_timeout: 0.5                  # s: older steering/speed -> IMU-only, no prediction
      imu_timeout: 0.5                    # s: no IMU -> STALE; a longer stamp gap resets
      attitude_time_constant: 1.0         # s, complementary roll/pitch filter
      fill_deadband: 0.01                 # volume fraction that rebuilds the liquid model
    warning:                              # advisory defaults, not validated thresholds
      warn_ltr: 0.6
      error_ltr: 0.85
      warn_ttr: 2.5                       # s
      error_ttr: 1.0                      # s
      hysteresis: 0.05                    # LTR units; TTR: this fraction of its threshold
      hold_time: 1.0                      # s
      min_duration: 0.05                  # s a level's condition must hold before it is raised
      ltr_bandwidth: 3.0                  # Hz: the LTR that warns, low-passed (roll modes)
      min_speed: 3.0                      # m/s: below it no dynamic-rollover warning
      static_bandwidth: 0.2               # Hz: the LTR that warns below min_speed
    node:
      status_rate: 10.0                   # Hz, rollover/status (plus every level change)
      diagnostics_rate: 1.0               # Hz, /diagnostics
      marker_rate: 10.0                   # Hz, slosh/markers
