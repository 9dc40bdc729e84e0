"""
Identify the effective LIPFM of a robot from a bag (a `ros2 bag record` directory or .mcap).

Record the robot standing under the LQR with a hip-torque excitation
(``/joint_states``, ``/imu/data``, ``/effort_controller/commands``), then::

    PYTHONPATH=. .venv/bin/python scripts/identify_bag.py run_bag/ [--tau-max 20.0]

Prints the identified values and the LipfmParams to put in the robot's config.
"""

import argparse
import dataclasses

from hip_reflex.eval.identification_bag import identify_bag


def main():
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('bag', help='bag directory (metadata.yaml + storage) or .mcap file')
    parser.add_argument('--tau-max', type=float, default=20.0, help='hip torque limit [N m]')
    parser.add_argument('--joint-topic', default='/joint_states')
    parser.add_argument('--imu-topic', default='/imu/data')
    parser.add_argument('--command-topic', default='/effort_controller/commands')
    args = parser.parse_args()
    ident = identify_bag(args.bag, joint_topic=args.joint_topic, imu_topic=args.imu_topic,
                         command_topic=args.command_topic)
    for key, value in dataclasses.asdict(ident).items():
        print(f'{key:24s} {value}')
    print(ident.lipfm_params(args.tau_max))


if __name__ == '__main__':
    main()
