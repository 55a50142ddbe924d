# The CommonRoad medium truck (commonroad-vehicle-models' multi-body model with the parameter
# set roll_predictor/plant/commonroad_medium_truck.json): its equivalent linear 3-DOF
# parameters, as a user configures them. Cornering stiffness per tyre = |p_ky1| x static
# tyre load; roll inertia about the roll axis (I_Phi_s + m_s h_s^2); roll axis on the ground;
# roll stiffness and damping the suspension in series with the tyres. The multi-body model
# has no roll steer. Load this after config/roll_predictor.yaml.
/**:
  ros__parameters:
    vehicle_preset: paper_loaded
    vehicle:
      mass: 4436.69170224496  # [kg]
      sprung_mass: 3949.825965747112  # [kg]
      yaw_inertia: 15599.189839492272  # [kg m^2]
      roll_inertia: 8571.603071479862  # [kg m^2]
      roll_yaw_product_of_inertia: 0.0  # [kg m^2]
      roll_moment_arm: 1.25  # [m]
      cg_to_front_axle: 1.66864782348  # [m]
      cg_to_rear_axle: 1.9156477765200002  # [m]
      front_cornering_stiffness: 253143.79078909525  # [N/rad]
      rear_cornering_stiffness: 223878.6529761976  # [N/rad]
      roll_stiffness: 410538.84480719874  # [N m/rad]
      roll_damping: 16021.174342359642  # [N m s/rad]
      front_roll_steer: 0.0  # [rad/rad]
      rear_roll_steer: 0.0  # [rad/rad]
      track_width: 1.7929097999999999  # [m]
      roll_center_height: 0.0  # [m]
