# Parameters of the hip_reflex nodes (docs/nodes.md has the full table).
#   ros2 run hip_reflex reflex_node --ros-args --params-file reflex.yaml
# `/**` applies to every node (reflex_node, disturbance_classifier,
# primitive_generator, lqr_fallback): the robot model is shared, so set it
# here once.  Floats are written with a decimal point (ROS parameters are
# statically typed: `20` would be an integer and is refused for a float).
/**:
  ros__parameters:
    # Robot model (docs/simulation.md; must match the robot or config/sim.yaml).
    joints: [left_hip, left_knee, right_hip, right_knee]  # command order
    trunk_mass: 20.0          # [kg]
    trunk_inertia: 1.6        # [kg m^2] pitch, about the trunk CoM (LIPFM J)
    thigh_length: 0.25        # [m]
    shank_length: 0.25        # [m] knee to foot-sphere centre
    thigh_mass: 0.45          # [kg] per leg
    shank_mass: 0.45          # [kg] per leg
    foot_radius: 0.02         # [m]
    com_height: 0.4           # [m] z0, whole-robot CoM above the ground
    tau_max: 20.0             # [N m] total hip torque (each hip: tau_max / 2)
    knee_torque_limit: 50.0   # [N m] per knee
    gravity: 9.81             # [m/s^2]
    # The controller's LIPFM (detector, planner, LQR design) follows the robot
    # model above: its rigid LIPFM times these factors, by default the ones
    # identified on the simulated SEA biped (docs/control.md,
    # control_defaults.IDENTIFIED_SCALE); put your robot's identified factors
    # (identified value / the robot model's) here.
    lipfm:
      mass_scale: 1.0109954        # [-] m = 22.0397 kg for the 21.8 kg above
      com_height_scale: 1.024825   # [-] z0 = 0.40993 m, omega = sqrt(g / z0)
      inertia_scale: 1.0074375     # [-] J = 1.6119 kg m^2
    # Knee height hold: F_z = M (g + k_p (z0 - z) - k_d z_dot).
    height_hold:
      stiffness: 400.0        # [1/s^2]
      damping: 40.0           # [1/s]
    # Standing law: an unmodelled payload's CoM offset and the torque that holds
    # the trunk, a disturbance observer (hip_reflex.control.payload;
    # docs/control.md 7). Off by default: see docs/control.md 7 for what it costs.
    payload:
      enabled: false
      bandwidth: 8.0          # [1/s] the hold torque observer's double pole
      offset_bandwidth: 5.6   # [1/s] the CoM filter's offset bandwidth (angular momentum)
      inertia_ratio_error: 0.6  # [-] relative uncertainty of the model's J / (m z0)
    margin_warn: 0.2          # [-] WARN when 1 - |S0|/Phi is below this
    # The IMU: its frame (samples in another frame are rejected; '' = not checked)
    # and its mounting on the trunk, roll/pitch/yaw of the IMU frame in the trunk
    # frame (x forward, y left, z up). Pitch is read whatever the heading.
    imu:
      frame_id: imu_link
      mounting_rpy: [0.0, 0.0, 0.0]   # [rad]
    # Control tick (nodes that read the sensors).
    control_rate: 1000.0      # [Hz] upper bound of the command rate
    sensor_timeout: 0.05      # [s] sensor silence that means STALE

/**/disturbance_classifier:
  ros__parameters:
    detection:                # hip_reflex.estimation.detector (hysteresis: clear < trigger)
      s_trigger: 0.03         # [m/s] |S| that means a push
      s_clear: 0.01           # [m/s] recovered below (re-arm)
      theta_dot_trigger: 0.2  # [rad/s]
      theta_dot_clear: 0.05   # [rad/s]
      theta_trigger: 0.1      # [rad]
      theta_clear: 0.01       # [rad]
      trigger_hold: 0.0       # [s] trigger condition must persist this long
      clear_hold: 0.2         # [s] recovered this long before re-arming
      jump_window: 0.02       # [s] new-push-while-disarmed test window
      s_jump: 0.05            # [m/s] unexplained change of S = a new push
      theta_dot_jump: 0.3     # [rad/s] unexplained change of theta_dot = a new push
    classification:           # Table 1 tolerances on the frozen state
      offset_tol: 0.01        # [m/s] |S0| counted as no horizontal disturbance
      theta_tol: 0.01         # [rad] |theta0| counted as upright
      theta_dot_tol: 0.05     # [rad/s] |theta_dot0| counted as at rest

/**/primitive_generator:
  ros__parameters:
    # closed_loop (default) | tracking | replan | open_loop | pratt | lqr; takes
    # effect between pushes.
    controller: closed_loop
    enabled: true              # false: LQR alone, the same as controller: lqr
    torque_headroom: 0.85      # [-] kappa: primitives planned with kappa tau_max
    theta_max: 1.25            # [rad] planner pitch limit (0.0: not checked)
    mu: 0.8                    # [-] planner friction limit (0.0: not checked)
    closed_loop:               # the closed-loop follower (hip_reflex.control.replanner)
      handover_s: 0.02         # [m/s] hand-over box |S|
      handover_theta: 0.02     # [rad] hand-over box |theta|
      handover_theta_dot: 0.1  # [rad/s] hand-over box |theta_dot|
      reenter_s: 0.1           # [m/s] re-plan after a hand-over beyond this |S|
      switch_advance: 0.004    # [s] effective actuator (SEA) delay
      stage_duration: 0.38     # [s] target duration of a residual stage
      max_stages: 4            # primitives per push, then the LQR
      pitch_guard: 1.3         # [rad] brake fully beyond this (0.0: off)
      orbit_tail: true         # LQR on the deviation from the stable orbit after
    adaptation:                # online torque-gain identification (reflex_node only)
      enabled: true            # re-design the LQR, plan with the identified gains
      model_tolerance: 0.05    # [-] no primitive while a gain is off lipfm.* by more
      lag: 0.005               # [s] command-to-effect delay (actuator + sensing)
      forget_time: 300.0       # [s] forgetting time constant
      cold_wait: 0.1           # [s] first push: LQR until identified (0.0: no wait)
    best_effort_duration: 0.5  # [s] longest single bang for an unrecoverable push
    unrecoverable_exit_s: 0.01  # [m/s] best effort ends once |S| is below

/**/lqr_fallback:
  ros__parameters:
    # Q = diag(q) for [x, x_dot, theta, theta_dot], R = r (paper Eq. 39): the
    # tuned weights (control_defaults.TUNED_Q, TUNED_R; docs/control.md).
    q: [68.93, 33.58, 915.8, 67.98]
    r: 1.0
