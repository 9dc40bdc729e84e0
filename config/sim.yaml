# Simulated SEA biped (sim_bridge). Robot and actuator values are read by
# sim_bridge.config.SimConfig.from_yaml; the sim_bridge node adds its own
# parameters to this section. Units SI; see docs/simulation.md.
sim_bridge:
  ros__parameters:
    robot:
      trunk_mass: 20.0            # [kg] paper section 5
      trunk_pitch_inertia: 1.6    # [kg m^2] about the trunk CoM, pitch
      trunk_size: [0.16, 0.3, 0.3]  # [m] collision box (x, y, z) at the trunk CoM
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
