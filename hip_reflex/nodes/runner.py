"""
Start nodes on one executor, spin them, and shut down cleanly.

The executor is rclpy's ``EventsExecutor`` (``rclpy.experimental``): it
dispatches each ready entity from C++ instead of rebuilding a wait set of
every subscription, timer, service and guard condition on each pass, which
at 1 kHz is most of a process's CPU (measured in docs/benchmarks.md: a bare
JointState + Imu echo costs 69 % of a core on ``SingleThreadedExecutor`` and
23 % on ``EventsExecutor``).  It is spun with ``spin_once`` in a loop:
with rclpy 7.1.6 its ``spin()`` ran no timer callbacks at all here (a 1 kHz
timer fired 0 times in 3 s), while ``spin_once`` dispatches every callback.
``HIP_REFLEX_EXECUTOR=single_threaded`` selects rclpy's
``SingleThreadedExecutor`` instead (for comparison in the benchmarks).

Signals: rclpy's own SIGINT handler is not installed.  SIGINT and SIGTERM
only set a flag (:class:`StopRequest`) that the spin loop checks after each
``spin_once``: an exception raised asynchronously inside a callback or inside
rclpy's C++ (``take_message``) would end the process with a traceback and no
final command.  The context stays valid until the nodes have sent their
final command (:func:`shut_down` calls ``final_command()`` of every node that
has one) and are destroyed; then rclpy shuts down.  No callback runs on an
invalid context, so there are no ``RCLError`` tracebacks at Ctrl-C.

A start-up parameter that is refused (from YAML or ``-p``) ends the process
with exit code 2 and the reason on stderr instead of a traceback.
"""

import os
import signal
import sys
from typing import Callable, Iterable, List

from hip_reflex.nodes.params import ParameterRejected
import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

#: Longest wait [s] of one ``spin_once``: how late a signal is noticed at worst.
SPIN_TIMEOUT = 0.1
#: ``spin_once`` calls between two checks of ``rclpy.ok()`` (at most 64 x SPIN_TIMEOUT).
OK_EVERY = 64
#: Environment variable that picks the executor (``events`` or ``single_threaded``).
EXECUTOR_ENV = 'HIP_REFLEX_EXECUTOR'


def make_executor():
    """Return the executor named by ``HIP_REFLEX_EXECUTOR`` (default: the EventsExecutor)."""
    name = os.environ.get(EXECUTOR_ENV, 'events')
    if name == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    if name == 'single_threaded':
        return SingleThreadedExecutor()
    raise ValueError(f'{EXECUTOR_ENV} must be events or single_threaded, got {name!r}')


class StopRequest:
    """The signal handler of SIGINT and SIGTERM: records the signal, nothing else."""

    def __init__(self):
        self.signal = None

    def __call__(self, signum, frame) -> None:
        """Record ``signum`` (the spin loop stops after its current ``spin_once``)."""
        self.signal = signum

    @property
    def requested(self) -> bool:
        """Return whether a stop was asked for."""
        return self.signal is not None


def init_with_signals(args=None) -> StopRequest:
    """``rclpy.init`` without rclpy's signal handler; return the SIGINT/SIGTERM flag."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopRequest()
    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    return stop


def spin_until_shutdown(executor, stop: StopRequest) -> None:
    """Spin until the context shuts down or ``stop`` is requested."""
    try:
        while not stop.requested and rclpy.ok():
            # rclpy.ok() takes a lock in Python (2 % of a core at two callbacks per
            # millisecond): asked once per OK_EVERY callbacks.
            for _ in range(OK_EVERY):
                executor.spin_once(timeout_sec=SPIN_TIMEOUT)
                if stop.requested:
                    return
    except ExternalShutdownException:
        pass


def shut_down(executor, nodes: Iterable) -> None:
    """Run every node's ``final_command()``, destroy the nodes, shut down."""
    nodes = list(nodes)
    if rclpy.ok():
        for node in nodes:
            hook = getattr(node, 'final_command', None)
            if hook is not None:
                try:
                    hook()
                except Exception as exc:  # a failing hook must not skip the cleanup
                    print(f'hip_reflex: {node.get_name()} final_command failed: {exc}',
                          file=sys.stderr)
    if executor is not None:
        executor.shutdown()
    for node in nodes:
        node.destroy_node()
    rclpy.try_shutdown()


def run_nodes(args, factory: Callable[[], List]) -> int:
    """Init rclpy, build the nodes with ``factory`` and spin them on ONE executor."""
    stop = init_with_signals(args)
    nodes, executor = [], None
    try:
        try:
            nodes = factory()
        except (InvalidParameterValueException, InvalidParameterTypeException,
                ParameterRejected) as exc:
            print(f'hip_reflex: refused parameter at start-up: {exc}', file=sys.stderr)
            return 2
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        spin_until_shutdown(executor, stop)
        return 0
    finally:
        shut_down(executor, nodes)
