# A Class-8 6x4 tractor without trailer (bobtail), about 10.5 t, IMU in the cab: typical
# values as a user would look them up (spec sheet, axle weights on a scale, tyre data), not
# fitted to a recording. Load it after config/roll_predictor.yaml. The road-wheel angle comes
# from the steering-wheel angle sensor on CAN (J1939 VDC2, rad at the hand wheel), the speed
# from the wheel speeds (CCVS/EBC2); both arrive late against the IMU (the delays below, e.g.
# from a cross-correlation of V tan(delta) / L with the yaw gyro in slow turns; the node does
# not estimate them).
/**:
  ros__parameters:
    vehicle_preset: paper_unloaded  # the defaults below override every vehicle value
    vehicle:
      mass: 10500.0  # [kg] steer axle 5.5 t + tandem 5.0 t on a scale, with fuel
      sprung_mass: 8300.0  # [kg] mass minus axles, wheels and tyres (about 2.2 t)
      yaw_inertia: 35000.0  # [kg m^2] about m (1.8 m)^2
      roll_inertia: 11000.0  # [kg m^2] about the roll axis (frame, engine, cab: 6 t m^2 at the CG + m_s h_s^2)
      roll_yaw_product_of_inertia: 0.0  # [kg m^2]
      roll_moment_arm: 0.65  # [m] CG 1.2 m above ground, roll centre 0.55 m
      cg_to_front_axle: 2.4  # [m] from the axle weights and the 5.0 m wheelbase (to the tandem centre)
      cg_to_rear_axle: 2.6  # [m]
      front_cornering_stiffness: 230000.0  # [N/rad] 2 x 315/80R22.5 at 2.75 t (about 2000 N/deg each)
      rear_cornering_stiffness: 450000.0  # [N/rad] tandem, 8 tyres, effective
      roll_stiffness: 1000000.0  # [N m/rad] leaf front, air rear with anti-roll bar
      roll_damping: 40000.0  # [N m s/rad]
      front_roll_steer: 0.0  # [rad/rad]
      rear_roll_steer: 0.0  # [rad/rad]
      track_width: 2.0  # [m]
      roll_center_height: 0.55  # [m]
    steering:
      ratio: 24.0  # hand-wheel rad per road-wheel rad (overall ratio from the spec sheet)
      delay: 0.15  # [s] CAN steering angle late against the IMU
    speed:
      delay: 0.2  # [s] CAN wheel speed late against the IMU
    imu:
      lever_arm: 1.4  # [m] IMU in the cab, above the frame's roll axis
      # an air-suspended cab rolls on the frame 0.5-1.5 deg per m/s^2 of lateral specific
      # force (the middle of that range, 1 deg/(m/s^2), in rad/(m/s^2))
      cab_roll_gradient: 0.0175
    filter:
      # the ground is not level where the truck starts (about 1.5 deg); the IMU's accelerometer
      # zero offset is calibrated to about 5 mg (0.05 m/s^2), the gyros to 0.01 rad/s
      initial_bank_std: [0.026, 0.0005]  # [rad, rad/s]
      initial_bias_std: [0.05, 0.01, 0.01]  # [m/s^2, rad/s, rad/s]
