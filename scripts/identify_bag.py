"""
Identify the effective LIPFM of a robot from a bag (a `ros2 bag record` directory or .mcap).

Record the robot standing under the LQR with a hip-torque excitation
(``/joint_states``, ``/imu/data``, ``/effort_controller/commands``), then::

    PYTHONPATH=. .venv/bin/python scripts/identify_bag.py run_bag/ \
        [--params-file my_robot_reflex.yaml]

The robot model (masses, lengths, CoM height, ``tau_max``, joint names) is
read from the ``/**`` section of the reflex YAML (default: the simulated
biped's, ``config/reflex.yaml``).  Prints the identified values, the
effective LIPFM, and the ``lipfm.*_scale`` parameters to put next to the
robot model in that YAML (identified over the model's rigid LIPFM).
"""

import argparse
import dataclasses
from pathlib import Path

from hip_reflex.control.control_defaults import lipfm_scale
from hip_reflex.eval.identification_bag import identify_bag
from hip_reflex.nodes.params import robot_model_from
from hip_reflex.param_spec import dotted_parameters
import yaml

DEFAULT_PARAMS = Path(__file__).resolve().parents[1] / 'config' / 'reflex.yaml'


def shared_parameters(path):
    """Return the ``/**`` section's parameters of a ROS 2 params file, keys dotted."""
    data = yaml.safe_load(Path(path).read_text()) or {}
    return dotted_parameters(data.get('/**', {}).get('ros__parameters', {}))


def main():
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('bag', help='bag directory (metadata.yaml + storage) or .mcap file')
    parser.add_argument('--params-file', default=str(DEFAULT_PARAMS),
                        help="reflex YAML whose '/**' section holds the robot model")
    parser.add_argument('--joint-topic', default='/joint_states')
    parser.add_argument('--imu-topic', default='/imu/data')
    parser.add_argument('--command-topic', default='/effort_controller/commands')
    args = parser.parse_args()
    model = robot_model_from(shared_parameters(args.params_file))
    ident = identify_bag(args.bag, model, joint_topic=args.joint_topic,
                         imu_topic=args.imu_topic, command_topic=args.command_topic)
    for key, value in dataclasses.asdict(ident).items():
        print(f'{key:24s} {value}')
    lipfm = ident.lipfm_params(model.hip_torque_limit, model.gravity)
    print(lipfm)
    names = ('lipfm.mass_scale', 'lipfm.com_height_scale', 'lipfm.inertia_scale')
    print('# for the /** section of', args.params_file)
    for name, value in zip(names, lipfm_scale(lipfm, model)):
        print(f'{name}: {value:.7g}')


if __name__ == '__main__':
    main()
