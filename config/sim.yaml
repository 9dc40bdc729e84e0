# Simulated SEA biped (sim_bridge). Robot and actuator values are read by
# sim_bridge.config.SimConfig.from_yaml; the sim_bridge node adds its own
# parameters to this section. Units SI; see docs/simulation.md.
/**/sim_bridge:
  ros__parameters:
    robot:
      trunk_mass: 20.0            # [kg] paper section 5
      trunk_pitch_inertia: 1.6    # [kg m^2] about the trunk CoM, pitch
      trunk_size: [0.16, 0.3, 0.3]  # [m] collision box (x, y, z) at the trunk frame (hip)
      trunk_com_offset_x: 0.0     # [m] trunk CoM fore of the hip axis (a payload's shift)
      trunk_com_offset_z: 0.0     # [m] trunk CoM above the hip axis
      thigh_length: 0.25          # [m]
      shank_length: 0.25          # [m] knee axis to foot sphere centre
      thigh_mass: 0.45            # [kg] per leg
      shank_mass: 0.45            # [kg] per leg
      thigh_com_fraction: 0.5     # [-] link CoM from the proximal joint
      shank_com_fraction: 0.5     # [-]
      leg_radius: 0.02            # [m] rod radius (inertia, thigh capsule)
      foot_radius: 0.02           # [m] foot sphere
      hip_half_width: 0.1         # [m] left hip at +y, right at -y
      com_height: 0.4             # [m] standing whole-robot CoM height z0
      ground_friction: 0.8        # [-] effective foot-ground Coulomb coefficient
      gravity: 9.81               # [m/s^2]
      time_step: 0.001            # [s] physics step
      joint_names: [left_hip, left_knee, right_hip, right_knee]
      fall_pitch_limit: 1.4       # [rad] |pitch| beyond this = fallen
      fall_airborne_time: 0.1     # [s] both feet off the ground this long = fallen
    actuators:
      mode: sea                   # sea | ideal (joint torque = clipped command)
      hip:                        # per hip joint (total hip limit 2 x 10 = 20 N m)
        motor_inertia: 0.05       # [kg m^2] reflected rotor inertia
        stiffness: 300.0          # [N m/rad] series spring
        damping: 1.0              # [N m s/rad] spring damping
        kp: 9.0                   # [-] torque-loop proportional gain
        kd: 0.054                 # [s] torque-loop derivative gain
        motor_torque_limit: 20.0  # [N m]
        torque_limit: 10.0        # [N m] joint torque command limit
      knee:
        motor_inertia: 0.05
        stiffness: 300.0
        damping: 1.0
        kp: 9.0
        kd: 0.054
        motor_torque_limit: 120.0
        torque_limit: 60.0
    # sim_bridge node (ROS interface); descriptions and ranges: `ros2 param describe`.
    mode: realtime                # realtime (wall-clock paced) | lockstep (step per command)
    joints: [left_hip, left_knee, right_hip, right_knee]  # = robot.joint_names; command order
    hold_until_command: true      # realtime: the robot held at its start/reset state until a command
    command_timeout: 0.1          # [s] sim time a command is held before efforts go to zero
    lockstep_timeout: 0.1         # [s] wall: lockstep steps without a command after this
    push_duration: 0.1            # [s] sim time a /push wrench acts
    real_time_factor: 1.0         # [-] realtime mode pacing target
    max_catch_up_steps: 20        # [steps] realtime: most steps per timer callback when late
    control_period_steps: 1       # [steps] physics steps per published state / lockstep command
    clock_period_steps: 10        # [steps] /clock every 10 physics steps (100 Hz; 1 = every step)
    diagnostics_period: 0.5       # [s] wall, /diagnostics period
    gui: false                    # PyBullet GUI instead of headless DIRECT
    imu_frame_id: imu_link
    world_frame_id: world         # /sim_bridge/ground_truth frame_id; /push frame
    com_frame_id: com             # /sim_bridge/ground_truth child_frame_id
    initial_x: 0.0                # [m] perturbation at start and on /sim_bridge/reset
    initial_x_dot: 0.0            # [m/s]
    initial_theta: 0.0            # [rad]
    initial_theta_dot: 0.0        # [rad/s]
    imu_orientation_variance: 1.0e-6          # [rad^2] diagonal; -1 = unknown
    imu_angular_velocity_variance: 1.0e-6     # [(rad/s)^2]
    imu_linear_acceleration_variance: 1.0e-4  # [(m/s^2)^2]
