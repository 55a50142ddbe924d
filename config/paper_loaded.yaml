# Vehicle of Takano et al. (2003), Table 1, loaded (preset paper_loaded).
# The paper omits sprung mass, track width and roll-centre height: the values below
# assume sprung_mass = mass, track_width 1.8 m, roll_center_height 0.7 m. Load this
# after config/roll_predictor.yaml; edit the values for another truck.
/**:
  ros__parameters:
    vehicle_preset: paper_loaded
    vehicle:
      mass: 7660.0  # [kg]
      sprung_mass: 7660.0  # [kg]
      yaw_inertia: 24000.0  # [kg m^2]
      roll_inertia: 15000.0  # [kg m^2]
      roll_yaw_product_of_inertia: 0.0  # [kg m^2]
      roll_moment_arm: 0.9499  # [m]
      cg_to_front_axle: 2.056  # [m]
      cg_to_rear_axle: 1.674  # [m]
      front_cornering_stiffness: 32750.0  # [N/rad]
      rear_cornering_stiffness: 46000.0  # [N/rad]
      roll_stiffness: 300000.0  # [N m/rad]
      roll_damping: 22800.0  # [N m s/rad]
      front_roll_steer: -0.1  # [rad/rad]
      rear_roll_steer: 0.1  # [rad/rad]
      track_width: 1.8  # [m]
      roll_center_height: 0.7  # [m]
