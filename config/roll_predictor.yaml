# Parameters of the roll_predictor node, every one at its default. Generated:
#   python -m roll_predictor.params yaml > config/roll_predictor.yaml
# (test/test_params.py checks it is current). Floats are written as floats: ROS 2 rejects
# an integer for a double parameter.
/**:
  ros__parameters:
    # vehicle preset whose values are the defaults of vehicle.*; paper_unloaded | paper_loaded (read-only)
    vehicle_preset: paper_loaded
    # The preset's values; uncomment a line to override it.
    # vehicle:
      # total vehicle mass m; [100, 200000] kg
      # mass: 7660.0
      # sprung mass m_s (<= mass); [50, 200000] kg
      # sprung_mass: 7660.0
      # yaw moment of inertia I; [10, 5e+06] kg m^2
      # yaw_inertia: 24000.0
      # roll moment of inertia I_phi about the roll axis; [10, 5e+06] kg m^2
      # roll_inertia: 15000.0
      # roll-yaw product of inertia I_xz (the paper uses 0); [-1e+06, 1e+06] kg m^2
      # roll_yaw_product_of_inertia: 0.0
      # roll moment arm h_s: sprung CG above roll axis; [0.01, 5] m
      # roll_moment_arm: 0.9499
      # distance CG to front axle l_f; [0.1, 15] m
      # cg_to_front_axle: 2.056
      # distance CG to rear axle l_r; [0.1, 15] m
      # cg_to_rear_axle: 1.674
      # cornering stiffness K_f of one front tyre; [100, 2e+06] N/rad
      # front_cornering_stiffness: 32750.0
      # cornering stiffness K_r of one rear tyre; [100, 2e+06] N/rad
      # rear_cornering_stiffness: 46000.0
      # total roll stiffness K_phi; [100, 1e+08] N m/rad
      # roll_stiffness: 300000.0
      # total roll damping C_phi; [1, 1e+07] N m s/rad
      # roll_damping: 22800.0
      # front roll steer d(alpha_f)/d(phi); < 0 is roll understeer; [-1, 1] rad/rad
      # front_roll_steer: -0.1
      # rear roll steer d(alpha_r)/d(phi); > 0 is roll understeer; [-1, 1] rad/rad
      # rear_roll_steer: 0.1
      # track width T (for load transfer); [0.5, 4] m
      # track_width: 1.8
      # roll-centre height h_R above ground (for load transfer); [0, 3] m
      # roll_center_height: 0.7
    imu:
      # IMU mounting model: body (on the sprung mass, raw specific force), chassis (does not roll), gravity_compensated; body | chassis | gravity_compensated (read-only)
      mounting: body
      # height of the IMU above the roll axis (sprung mountings); [-3, 3] m
      lever_arm: 0.3
      # roll of the IMU's body relative to the frame per m/s^2 of lateral specific force: 0 for an IMU on the frame or a rigid cab; an air-suspended cab rolls 0.5-1.5 deg/(m/s^2) (0.009-0.026 rad/(m/s^2)); body mounting only; [0, 0.05] rad/(m/s^2) (read-only)
      cab_roll_gradient: 0.0
      # (roll, pitch, yaw) of the IMU frame in the vehicle frame; [-3.14159, 3.14159] rad
      rotation: [0.0, 0.0, 0.0]
      # remove from the roll gyro the yaw rate a pitched IMU (road grade, mount tilt) mixes into it, the pitch from the longitudinal specific force minus dV/dt (docs/estimation.md)
      pitch_compensation: true
      # update with the roll-rate gyro (angular_velocity.x); false for chassis (read-only)
      use_roll_rate: true
    filter:
      # process noise: PSD of unmodelled lateral force; (0, 1e+12] N^2 s
      lateral_force_psd: 100000.0
      # steady-state std of the lateral tyre-force disturbance d_F (Gauss-Markov state); (0, 1e+06] N
      disturbance_force_std: 20000.0
      # steady-state std of the yaw-moment disturbance d_M (Gauss-Markov state); (0, 1e+07] N m
      disturbance_moment_std: 20000.0
      # correlation time of the tyre-force disturbances; (0, 1000] s
      disturbance_time_constant: 1.0
      # process noise: PSD of unmodelled yaw moment; (0, 1e+13] (N m)^2 s
      yaw_moment_psd: 100000.0
      # process noise: PSD of unmodelled roll moment; (0, 1e+13] (N m)^2 s
      roll_moment_psd: 10000.0
      # process noise: PSD of the road-wheel angle error; (0, 1] rad^2 s
      steer_psd: 1.0e-06
      # random-walk PSD of the lateral accelerometer bias (slow drift; road bank has its own state); (0, 1] (m/s^2)^2/s
      accel_bias_psd: 1.0e-05
      # random-walk PSD of the yaw gyro bias; (0, 1] (rad/s)^2/s
      yaw_gyro_bias_psd: 1.0e-08
      # random-walk PSD of the roll gyro bias; (0, 1] (rad/s)^2/s
      roll_gyro_bias_psd: 1.0e-08
      # yaw-rate noise std of one sample (when the message has no covariance); (0, 1] rad/s
      yaw_rate_std: 0.003
      # roll-rate noise std of one sample (when the message has no covariance); (0, 1] rad/s
      roll_rate_std: 0.003
      # lateral specific-force noise std of one sample (when the message has no covariance); (0, 10] m/s^2
      lateral_accel_std: 0.08
      # steady-state std of the road-bank rate (Gauss-Markov state); (0, 1] rad/s
      bank_rate_std: 0.006
      # correlation time of the road-bank rate (how long a bank transition lasts); (0, 1000] s
      bank_rate_time_constant: 2.0
      # time over which an estimated road bank relaxes to a level road without evidence; (0, 1e+06] s
      bank_time_constant: 300.0
      # low-speed (kinematic) model: PSD of the yaw acceleration beyond the kinematic yaw rate V delta / L; (0, 1000] (rad/s^2)^2 s
      kinematic_yaw_accel_psd: 0.05
      # low-speed (kinematic) model: PSD of the roll acceleration (roll from the gyro and the gravity term of the specific force, no roll model); (0, 1000] (rad/s^2)^2 s
      kinematic_roll_accel_psd: 0.002
      # filter steps per second; the IMU samples between two steps are averaged (0: one filter step per IMU sample); [0, 1000] Hz
      rate: 0.0
      # lowest speed of the 3-DOF model alone; below it the kinematic low-speed filter is blended in (alone below half of it); [0.5, 50] m/s
      min_speed: 3.0
      # below this speed the estimate is inactive (standstill; the gyros update their biases); [0.05, 2] m/s
      standstill_speed: 0.2
      # a filter re-enters above its lowest speed (standstill_speed, or half of min_speed for the 3-DOF one) plus this; [0, 20] m/s
      speed_hysteresis: 0.1
      # per-channel chi-square (1 dof) gate on the normalised innovation squared; 0 disables gating; [0, 1e+06]
      gate_threshold: 30.0
      # after this many rejections in a row a channel is accepted again (the pipeline then drops it as inconsistent or restarts the filter, see docs/faults.md), so a persistent change is followed instead of ignored; [1, 100000]
      max_consecutive_rejections: 25
      # initial standard deviations of the sensor biases b_ay [m/s^2], b_gz, b_gx [rad/s] (the IMU's turn-on bias: its datasheet or calibration); (0, 10]
      initial_bias_std: [0.5, 0.01, 0.01]
      # after a (re)start of the filter the road bank and sensor biases are held (considered, not updated) for this long while the motion states converge; [0, 60] s
      restart_settle_time: 3.0
      # initial standard deviations of the road bank [rad] and its rate [rad/s] where the filter starts (default: a nearly level, steady road; about the ground's bank where it is not level: an accelerometer offset at the start is shared between bank and b_ay by these priors; used when the filter starts); (0, 1]
      initial_bank_std: [0.002, 0.0005]
    prediction:
      # prediction horizon; [0.05, 60] s
      horizon: 3.0
      # propagation step; horizon / step is rounded to a whole number of steps; [0.001, 1] s
      step: 0.05
      # 'hold' or 'extrapolate' (see the module docstring); hold | extrapolate
      steering: hold
      # decay time constant of the extrapolated steering rate; [0.01, 10] s
      steer_rate_time_constant: 0.3
      # 'ltr' (|LTR| >= ltr_limit) or 'roll' (|phi| >= roll_limit, for users without track geometry); ltr | roll
      limit: ltr
      # LTR limit of the time to rollover (1 = wheel lift); [0.05, 2]
      ltr_limit: 0.9
      # roll-angle limit of the 'roll' alternative; [0.001, 1] rad
      roll_limit: 0.10471975511965978
      # 'anchored' (nonlinear axle forces learned from the filter's tyre-force disturbances), 'brush' (steer replaced by its brush-tyre equivalent) or 'none' (plain linear prediction); see the module docstring; none | brush | anchored
      friction: anchored
      # tyre-road friction coefficient of the friction limit (for 'anchored', the prior of the learned axle grip); [0.05, 2]
      mu: 0.9
      # log standard deviation of that prior ('anchored'): how far the truck's axle grip may be from mu times the axle load before the filter's tyre forces say so; [0.01, 3]
      mu_spread: 0.3
      # low-pass time constant of the model residual and the learned axle characteristics of an 'anchored' horizon (roll_predictor.horizon_anchor); [0.01, 60] s
      residual_time_constant: 0.5
      # k2 of the tyres' load-degressive stiffness K(F_z) = K x (1 - k2 (x - 1)), x = F_z / F_z0, along an 'anchored' horizon (roll_predictor.axle_tyres): how much axle stiffness the load transfer costs (typical truck tyres 0.1-0.3); [0, 0.5]
      load_degression: 0.2
      # 'hold', 'decay' or 'ignore': the tyre-force disturbance states along the horizon (see the module docstring); hold | decay | ignore
      disturbance: decay
      # speed bin of the precomputed horizon matrices; [0.001, 5] m/s
      speed_resolution: 0.25
      # below this speed the 1/V model is not valid (no prediction); [0.5, 50] m/s
      min_speed: 3.0
      # the horizon is recomputed at most this often of message time (0: every filter step); between, the pipeline reuses it with the current LTR and the times shifted, so a 1 kHz IMU does not pay for 1000 horizons a second; [0, 1] s
      period: 0.02
    warning:
      # caution when the time to rollover is <= this; [0, 20] s
      caution_time: 2.0
      # critical when the time to rollover is <= this; [0, 20] s
      critical_time: 1.2
      # caution when the exceedance probability is >= this (1 disables); [0, 1]
      caution_probability: 0.8
      # critical when the probability of a crossing within critical_time is >= this (1 disables); [0, 1]
      critical_probability: 0.95
      # a level is kept while the time to rollover is <= its threshold plus this; [0, 10] s
      time_hysteresis: 0.3
      # a level is kept while the probability is >= its threshold minus this; [0, 1]
      probability_hysteresis: 0.1
      # a level drops only after its keep condition was false this long; [0, 60] s
      hold_time: 1.0
    steering:
      # message type on vehicle/steering_angle: std_msgs/Float64 or sensor_msgs/JointState; float64 | joint_state (read-only)
      type: float64
      # JointState joint whose position is the steering angle (steering.type joint_state)
      joint_name: steering
      # raw steering units per road-wheel radian (1 for a road-wheel angle, e.g. 20 for a steering-wheel angle in rad); [0.05, 100]
      ratio: 1.0
      # raw steering value when the wheels point straight ahead; [-10, 10]
      offset: 0.0
      # the steering sample stamped t describes the moment t - delay (CAN latency against the IMU's stamps); the filter then runs max(steering.delay, speed.delay) behind the newest IMU sample, inputs aligned (docs/estimation.md); [0, 1] s
      delay: 0.0
    speed:
      # message type on vehicle/speed: std_msgs/Float64, nav_msgs/Odometry (twist.twist.linear.x) or geometry_msgs/TwistStamped (twist.linear.x); float64 | odometry | twist_stamped (read-only)
      type: float64
      # the speed sample stamped t describes the moment t - delay (see steering.delay); [0, 1] s
      delay: 0.0
    # steering or speed older than this (message time) is stale; [0.001, 60] s
    input_timeout: 0.5
    # an IMU gap longer than this re-initialises the filter; [0.001, 60] s
    max_gap: 0.5
    # a stamp this much before the previous one of the same input is a time jump (filter and warning logic reset, also on the node clock), a smaller step back is an out-of-order sample (dropped); [0, 3600] s
    backward_jump: 1.0
    plausibility:
      # largest road-wheel angle magnitude (after steering.ratio); [0.05, 10] rad
      max_steering_angle: 1.0
      # largest road-wheel angle rate between two samples; [0.05, 1000] rad/s
      max_steering_rate: 3.0
      # largest yaw rate (IMU z, vehicle frame); [0.05, 100] rad/s
      max_yaw_rate: 2.0
      # largest roll rate (IMU x, vehicle frame); [0.05, 100] rad/s
      max_roll_rate: 2.0
      # largest lateral specific force (IMU y, vehicle frame); [1, 1000] m/s^2
      max_specific_force: 30.0
      # largest forward speed magnitude; [1, 1000] m/s
      max_speed: 50.0
    load_estimation:
      # learn the truck online (off: the configured vehicle is used as is); needs the roll-rate gyro on the sprung mass (imu.mounting body or gravity_compensated, imu.use_roll_rate true): without it nothing is learned and /diagnostics says why (read-only)
      enabled: true
      # forgetting time constant of the regression while excited; [1, 100000] s
      forgetting_time: 120.0
      # sample period of the learner: its band-pass, excitation gate and regression step once per period, on the period's inputs (decorrelates the band-passed samples); [0.001, 10] s
      sample_period: 0.1
      # high-pass corner of the regression band-pass; [0.001, 5] Hz (read-only)
      band_low: 0.03
      # low-pass corner of the regression band-pass; [0.05, 50] Hz (read-only)
      band_high: 1.5
      # time constant of the excitation RMS; [0.05, 600] s (read-only)
      excitation_window: 2.0
      # minimum RMS of the band-passed kinematic lateral acceleration (speed x yaw rate); [0, 20] m/s^2
      min_lateral_excitation: 0.25
      # minimum RMS of the band-passed roll rate; [0, 1] rad/s
      min_roll_rate_excitation: 0.0005
      # no learning below this speed; [0, 100] m/s
      min_speed: 1.0
      # no learning while the filter's |LTR| exceeds this; [0.05, 2]
      max_ltr: 0.6
      # period (message time) of feeding the vehicle back to the filter; [0.01, 3600] s
      update_period: 1.0
      # feed back only when a vehicle field changed by more than this fraction; [0, 1]
      min_relative_change: 0.01
      # a feedback that changes the roll gradient m_s h_s / (K_phi - m_s g h_s) by more than this fraction rebuilds the filter from its checkpoint at a moment without lateral excitation (see checkpoint_std), replaying the samples since with the new vehicle (what the wrong vehicle taught the filter's accelerometer bias and side slip in the meantime is discarded); [0, 10]
      rebuild_change: 0.0
      # longest replay; older checkpoints are dropped (plain swap); [0, 600] s (read-only)
      max_rebuild_time: 30.0
      # recorded filter steps a rebuild replays per live filter step (a shadow filter catches up while the live one runs on with the new vehicle and takes over its state when it has; the backlog shrinks by this minus one per step, so a rebuild takes max_rebuild_time / (this - 1) at most, whatever the IMU rate); [2, 100000]
      rebuild_steps_per_update: 25
      # the rebuild checkpoint moves on only while the h_s standard deviation is at most this (the roll gradient's, relative, at most this / h_s): before, the filter's state (above all its accelerometer bias) is shaped by a vehicle that may be wrong, so a rebuild goes back to the start of the drive (or the oldest unexcited step within max_rebuild_time); [0, 5] m
      checkpoint_std: 0.05
      # lower bound of the estimate (the configured h_s is always within the bounds); [0.01, 5] m (read-only)
      min_roll_moment_arm: 0.3
      # upper bound of the estimate (the configured h_s is always within the bounds); [0.01, 5] m (read-only)
      max_roll_moment_arm: 2.0
      # relative prior standard deviation of h_s; [0.01, 2] (read-only)
      arm_prior_std: 0.3
      # relative prior standard deviation of the roll stiffness; [0.01, 2] (read-only)
      stiffness_prior_std: 0.5
      # relative prior standard deviation of the roll damping; [0.01, 2] (read-only)
      damping_prior_std: 0.7
      # keep the configured vehicle until the learned roll gradient is more than this many of its standard deviations from the configured one, the learned one from then on (0: always the learned vehicle); see docs/load_estimation.md; [0, 10]
      significance: 2.0
      # once the configured gradient is rejected, the fed-back vehicle changes at the end of an excitation episode where the learned h_s, K_phi, C_phi have moved more than this many posterior standard deviations from it (Mahalanobis distance); at once, and again as learned at the end of the episode, at the rejection and where the roll gradient is known twice as well as when it was fed (0: at the end of every episode; see docs/load_estimation.md); [0, 100]
      hysteresis: 4.0
      # floor of the regression's band-passed roll error per sample (the RMS of its residuals is used above it); [1e-06, 0.1] rad
      roll_noise_std: 0.0002
    # period of the /diagnostics report (ROS time); [0.05, 60] s
    diagnostics_period: 1.0
    # vehicle frame of the outputs (child_frame_id of ~/state, frame_id of ~/lateral_acceleration)
    frame_id: base_link
