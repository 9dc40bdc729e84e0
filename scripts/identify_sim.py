"""
Identify the effective LIPFM of the simulated SEA biped.

The tuned LQR keeps the robot up while a seeded multi-sine hip torque
excites it; the estimator's output and the commanded hip torque are logged
and fitted by :func:`hip_reflex.estimation.identification.identify_lipfm`.  Prints the
identified values (they are the defaults in hip_reflex/control/control_defaults.py and
docs/control.md), the residuals, and the ``lipfm.*_scale`` parameters they give
(identified over the robot model's rigid LIPFM); ``--json PATH`` writes them.

    PYTHONPATH=. .venv/bin/python scripts/identify_sim.py [--seed 0] [--seconds 8]
"""

import argparse
import dataclasses
import json
import math

from hip_reflex.control.control_defaults import lipfm_scale, lqr_gain, TUNED_Q, TUNED_R
from hip_reflex.estimation.estimator import Estimator, ImuSample, JointSample
from hip_reflex.estimation.identification import identify_lipfm
from hip_reflex.model.robot_model import RobotModel
from hip_reflex.model.virtual_leg import joint_efforts
import numpy as np


def log_excitation(seconds, seed, amplitude=6.0, actuator_mode='sea'):
    """Run the excitation experiment; return the logged arrays."""
    from sim_bridge.config import SimConfig
    from sim_bridge.plant import BipedPlant
    model = RobotModel()
    params = model.lipfm_params()
    gain = lqr_gain(params, TUNED_Q, TUNED_R)
    rng = np.random.default_rng(seed)
    freqs = np.array([0.4, 0.7, 1.1, 1.7, 2.6, 3.9, 5.3])  # [Hz]
    phases = rng.uniform(0.0, 2.0 * math.pi, freqs.size)
    amps = amplitude / math.sqrt(freqs.size) * np.ones(freqs.size)
    log = []
    with BipedPlant(SimConfig(actuator_mode=actuator_mode)) as plant:
        obs = plant.reset()
        est = Estimator(model)
        for _ in range(int(round(seconds / plant.time_step))):
            j, imu = obs.joints, obs.imu
            est.update_joints(JointSample(obs.time, j.names, j.position, j.velocity, j.effort))
            est.update_imu(ImuSample(obs.time, imu.orientation_xyzw, imu.angular_velocity_body,
                                     imu.linear_acceleration_body))
            s = est.state
            u = float(np.sum(amps * np.sin(2.0 * math.pi * freqs * obs.time + phases)))
            tau = -(gain[0] * s.x + gain[1] * s.x_dot + gain[2] * s.theta
                    + gain[3] * s.theta_dot) + u
            tau = max(-params.tau_max, min(params.tau_max, tau))
            log.append((obs.time, s.x, s.x_dot, s.theta, s.theta_dot, tau))
            if obs.truth.fallen:
                raise RuntimeError(f'the robot fell at t = {obs.time:.3f} s during excitation')
            efforts = joint_efforts(model, tau, s.theta, s.q_hip, s.q_knee, s.x, s.z, s.z_dot)
            obs = plant.step(efforts)
    return np.array(log)


def main():
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--seconds', type=float, default=8.0)
    parser.add_argument('--actuators', default='sea', choices=('sea', 'ideal'))
    parser.add_argument('--json', default=None)
    args = parser.parse_args()
    data = log_excitation(args.seconds, args.seed, actuator_mode=args.actuators)
    ident = identify_lipfm(*data.T)
    nominal = RobotModel().lipfm_params()
    out = dataclasses.asdict(ident)
    out['nominal'] = {'omega': nominal.omega,
                      'torque_gain': 1.0 / (nominal.mass * nominal.com_height),
                      'inertia': nominal.inertia, 'com_height': nominal.com_height,
                      'mass': nominal.mass}
    scale = lipfm_scale(ident.lipfm_params(nominal.tau_max), RobotModel())
    out['parameters'] = dict(zip(('lipfm.mass_scale', 'lipfm.com_height_scale',
                                  'lipfm.inertia_scale'), scale))
    for key, value in out.items():
        print(f'{key:24s} {value}')
    if args.json:
        with open(args.json, 'w') as handle:
            json.dump(out, handle, indent=2)


if __name__ == '__main__':
    main()
