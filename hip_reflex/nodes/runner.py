"""
Start nodes on one SingleThreadedExecutor and shut down cleanly.

A start-up parameter that is refused (from YAML or ``-p``) ends the process
with exit code 2 and the reason on stderr instead of a traceback.
"""

import sys
from typing import Callable, List

from hip_reflex.nodes.params import ParameterRejected
import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor


def run_nodes(args, factory: Callable[[], List]) -> int:
    """Init rclpy, build the nodes with ``factory`` and spin them on ONE executor."""
    rclpy.init(args=args)
    nodes = []
    try:
        try:
            nodes = factory()
        except (InvalidParameterValueException, InvalidParameterTypeException,
                ParameterRejected) as exc:
            print(f'hip_reflex: refused parameter at start-up: {exc}', file=sys.stderr)
            return 2
        executor = SingleThreadedExecutor()
        for node in nodes:
            executor.add_node(node)
        try:
            executor.spin()
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        return 0
    finally:
        for node in nodes:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
