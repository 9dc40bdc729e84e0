"""
Run one demo episode through the ROS graph and record it into a rosbag2 bag directory.

The graph is what a user runs: the ``sim_bridge`` executable in lockstep
(it steps once the reflex's command for the last tick arrived) and the
``reflex_node`` executable on simulated time, each a subprocess in its own
process group (found through the ament index, so the installed entry points
are used; without an install, ``python -c`` on the same entry functions).
The driver here (one rclpy node on its own executor):

1. records every topic of docs/interfaces.md and every topic the reflex nodes
   publish (:class:`hip_reflex.eval.bag_recorder.BagRecorder`, sim-time stamps);
2. waits until the reflex is commanding, checks through the parameter
   services that the controller variant is really what the node runs;
3. lets the robot stand under the reflex for ``STAND`` seconds of simulated
   time and pushes it while it runs, as a user does: the scenario's velocity
   change as an impulse on ``/sim_bridge/impulse`` (its 5 mm CoM offset is
   not a push and is left out).  A scenario with a trunk *pitch* (ATB: a
   state, not a push) is set, as an extra, as the bridge's reset
   perturbation (``initial_*``) with ``/sim_bridge/reset``: the robot is then
   in the pushed state at once; ``GraphOptions.protocol = 'reset'`` does so
   for every scenario;
4. stops after ``duration`` of simulated time (or a fall), closes the bag,
   stops the processes (SIGINT to the group, then SIGKILL).

The :class:`~hip_reflex.eval.episode.Episode` is then read back from the bag, so
the report shows exactly what the bag holds.  ``launch='inprocess'`` runs the
bridge and reflex nodes in this process on the driver's executor instead
(used by the tests).
"""

import math
from pathlib import Path
import re
import shutil
import time
from typing import List, Optional

from hip_reflex.eval.bag_recorder import BagRecorder
from hip_reflex.eval.episode import Episode, PlanInfo
from hip_reflex.eval.graph_setup import (FALL_HEIGHT, FALL_PITCH, GRAPH_TOPICS, GraphError,
                                         GraphOptions, REFLEX_NODES, REFLEX_PREFIXES, STAND,
                                         VariantNotApplicable)
from hip_reflex.eval.installed import command, config_path
from hip_reflex.eval.launch_args import params_yaml, ros_args
from hip_reflex.eval.processes import Processes
from hip_reflex.eval.scenarios import Controller, Scenario, Variant


def _remove(bag_path: Path) -> None:
    """Remove an earlier bag directory (or an older single-file bag) at ``bag_path``."""
    if bag_path.is_dir():
        shutil.rmtree(bag_path)
    elif bag_path.exists():
        bag_path.unlink()


def reflex_params_file() -> Optional[Path]:
    """Return the installed ``config/reflex.yaml`` (or the source tree's), if any."""
    return config_path('reflex.yaml')


class GraphEpisodeRunner:
    """
    Runs episodes; owns the driver node (rclpy must be initialised).

    Parameters
    ----------
    options : GraphOptions
    log_dir : Path
        Where the subprocesses' logs go.

    """

    def __init__(self, options: GraphOptions, log_dir: Path):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter
        if options.launch not in ('subprocess', 'inprocess'):
            raise ValueError(f"launch must be 'subprocess' or 'inprocess', "
                             f'got {options.launch!r}')
        self.options = options
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self._rclpy = rclpy
        self.node = rclpy.create_node(
            'push_demo', parameter_overrides=[Parameter('use_sim_time', value=True)])
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self._unavailable = {}  # controller key -> why no variant applies

    def close(self) -> None:
        """Destroy the driver node."""
        self.executor.remove_node(self.node)
        self.node.destroy_node()

    # ------------------------------------------------------------------ helpers
    def _spin_until(self, predicate, limit: float, procs: Optional[Processes] = None) -> bool:
        deadline = time.monotonic() + limit
        while not predicate():
            if time.monotonic() > deadline:
                return False
            if procs is not None:
                for name, proc in procs.procs:
                    if proc.poll() is not None:
                        raise GraphError(f'{name} exited with code {proc.returncode} (log: '
                                         f'{self.log_dir / (name + ".log")})')
            self.executor.spin_once(timeout_sec=0.01)
        return True

    def _call(self, srv_type, name: str, request, limit: float = 10.0, procs=None):
        client = self.node.create_client(srv_type, name)
        try:
            if not self._spin_until(client.service_is_ready, limit, procs):
                raise GraphError(f'service {name} did not come up within {limit} s')
            future = client.call_async(request)
            if not self._spin_until(future.done, limit, procs):
                raise GraphError(f'service {name} did not answer within {limit} s')
            return future.result()
        finally:
            self.node.destroy_client(client)

    def _parameters(self, node_name: str, names: List[str], procs) -> dict:
        """Return ``{name: value or None (undeclared)}`` of a remote node."""
        from rcl_interfaces.msg import ParameterType
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python
        out = {}
        for name in names:
            # One name per request: rclpy answers no values at all if any is undeclared.
            result = self._call(GetParameters, f'/{node_name}/get_parameters',
                                GetParameters.Request(names=[name]), procs=procs)
            value = result.values[0] if result.values else None
            out[name] = None if value is None or value.type == ParameterType.PARAMETER_NOT_SET \
                else parameter_value_to_python(value)
        return out

    def _check_variant(self, variant: Variant, procs) -> None:
        names = list(variant.parameters) + list(variant.absent)
        declared = {}
        for node_name in REFLEX_NODES:
            for name, value in self._parameters(node_name, names, procs).items():
                if value is not None:
                    declared.setdefault(name, value)
        for name in variant.absent:
            if name in declared:
                raise VariantNotApplicable(f'reflex_node declares {name!r}')
        for name, wanted in variant.parameters.items():
            if name not in declared:
                raise VariantNotApplicable(f'reflex_node has no parameter {name!r}')
            if declared[name] != wanted:
                raise VariantNotApplicable(f'{name} is {declared[name]!r}, not {wanted!r}')

    def _push(self, scenario: Scenario, procs, latest, publisher) -> float:
        """Push the running robot; return the sim time of the push [s]."""
        push = scenario.push
        if self.options.protocol == 'push' and push.pitch == 0.0:
            from geometry_msgs.msg import TwistStamped
            if not self._spin_until(lambda: publisher.get_subscription_count() >= 1, 10.0,
                                    procs):
                raise GraphError('sim_bridge does not subscribe /sim_bridge/impulse')
            msg = TwistStamped()
            msg.twist.linear.x = float(push.dx_dot)
            msg.twist.angular.y = float(push.dtheta_dot)
            before = latest['truth']
            publisher.publish(msg)
            # The first state after the impulse is the pushed one (1 ms resolution).
            self._spin_until(lambda: latest['truth'] > before, 10.0, procs)
            return before
        self._set_push(scenario, procs)
        from std_srvs.srv import Trigger
        result = self._call(Trigger, '/sim_bridge/reset', Trigger.Request(), procs=procs)
        if not result.success:
            raise GraphError(f'/sim_bridge/reset failed: {result.message}')
        match = re.search(r'at t = ([0-9.]+) s', result.message)
        if match is None:
            raise GraphError(f'cannot read the reset time from {result.message!r}')
        return float(match.group(1))

    def _set_push(self, scenario: Scenario, procs) -> None:
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        push = scenario.push
        values = {'initial_x': push.dx, 'initial_x_dot': push.dx_dot,
                  'initial_theta': push.pitch, 'initial_theta_dot': push.dtheta_dot}
        request = SetParameters.Request(
            parameters=[Parameter(k, value=float(v)).to_parameter_msg()
                        for k, v in values.items()])
        result = self._call(SetParameters, '/sim_bridge/set_parameters', request, procs=procs)
        refused = [r.reason for r in result.results if not r.successful]
        if refused:
            raise GraphError(f'sim_bridge refused the push {values}: {refused}')

    # ------------------------------------------------------------------ start
    def _start(self, variant: Variant, procs: Processes, inprocess: list) -> None:
        opts = self.options
        # A lockstep timeout far above the reflex's tick on a loaded machine: the
        # bridge waits for the command instead of stepping without it (deterministic).
        # /clock every step: the recorder times the commands (no stamp) by their receive
        # time on the simulated clock, which must not be coarser than a tick.
        bridge_params = {'mode': opts.mode, 'lockstep_timeout': 1.0, 'gui': opts.gui,
                         'clock_period_steps': 1}
        reflex_params = {'use_sim_time': True, 'sensor_timeout': opts.sensor_timeout}
        reflex_params.update(variant.parameters)
        params_file = reflex_params_file()
        if opts.launch == 'inprocess':
            from hip_reflex.nodes.reflex_node import ReflexNode
            from rclpy.parameter import Parameter
            from sim_bridge.node import SimBridgeNode
            bridge = SimBridgeNode(parameter_overrides=[
                Parameter(k, value=v) for k, v in bridge_params.items()])
            inprocess.append(bridge)
            try:
                reflex = ReflexNode(parameter_overrides=[
                    Parameter(k, value=v) for k, v in reflex_params.items()])
            except Exception as exc:  # noqa: BLE001 - a refused parameter: not this variant
                raise VariantNotApplicable(f'reflex_node refused {variant.parameters}: '
                                           f'{exc}') from exc
            for node in reflex.nodes():
                inprocess.append(node)
            for node in inprocess:
                self.executor.add_node(node)
            return
        args = ['--ros-args', *ros_args(bridge_params)]
        procs.start('sim_bridge', command('sim_bridge', 'sim_bridge.node') + args,
                    self.log_dir)
        args = ['--ros-args']
        if params_file is not None:
            args += ['--params-file', str(params_file)]
        # A second params file, for every node by name: a node-named section of the
        # first file would win over a plain `-p` (which is `/**`).
        overrides = self.log_dir / 'reflex_overrides.yaml'
        overrides.write_text(params_yaml(reflex_params, REFLEX_NODES))
        args += ['--params-file', str(overrides)]
        procs.start('reflex_node',
                    command('reflex_node', 'hip_reflex.nodes.reflex_node') + args,
                    self.log_dir)

    # ------------------------------------------------------------------ episode
    def run(self, scenario: Scenario, controller: Controller, bag_path: Path,
            omega: float) -> Episode:
        """
        Run one episode, trying the controller's variants in order.

        Returns
        -------
        Episode
            Read back from the bag; empty with a note if no variant applies.

        """
        reasons = self._unavailable.get(controller.key)
        if reasons is None:
            reasons = []
            for variant in controller.variants:
                try:
                    return self._run_variant(scenario, controller, variant, bag_path, omega)
                except VariantNotApplicable as exc:
                    reasons.append(str(exc))
            self._unavailable[controller.key] = reasons  # the same node for every scenario
        _remove(bag_path)
        episode = Episode(scenario.key, controller.key, scenario.push, omega)
        episode.note = 'skipped: this reflex_node does not offer it (' + '; '.join(reasons) + ')'
        return episode

    def _run_variant(self, scenario, controller, variant, bag_path: Path, omega: float):
        opts = self.options
        started = time.monotonic()
        procs, inprocess = Processes(), []
        _remove(bag_path)
        recorder = None
        reset_stamp = math.nan
        try:
            self._start(variant, procs, inprocess)
            recorder = BagRecorder(self.node, bag_path)
            latest = {'truth': -math.inf, 'commands': 0, 'pitch': 0.0, 'z': 1.0}
            from nav_msgs.msg import Odometry
            from rclpy.qos import QoSProfile, ReliabilityPolicy
            from std_msgs.msg import Float64MultiArray

            def on_truth(msg):
                stamp = msg.header.stamp
                latest['truth'] = stamp.sec + 1e-9 * stamp.nanosec
                q = msg.pose.pose.orientation
                latest['pitch'] = 2.0 * math.atan2(q.y, q.w)
                latest['z'] = msg.pose.pose.position.z

            def on_command(_msg):
                latest['commands'] += 1

            qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
            watch = [self.node.create_subscription(Odometry, '/sim_bridge/ground_truth',
                                                   on_truth, qos),
                     self.node.create_subscription(Float64MultiArray,
                                                   '/effort_controller/commands',
                                                   on_command, qos)]
            limit = opts.wall_limit
            try:
                ready = self._spin_until(lambda: latest['commands'] > 50, limit / 2, procs)
            except GraphError as exc:
                if 'reflex_node exited with code 2' in str(exc):
                    raise VariantNotApplicable(f'reflex_node refused {dict(variant.parameters)}'
                                               ) from exc
                raise
            if not ready:
                raise GraphError(f'the reflex did not command within {limit / 2:.0f} s '
                                 f'(commands seen: {latest["commands"]}; logs in '
                                 f'{self.log_dir})')
            self._check_variant(variant, procs)
            for topic, type_name in GRAPH_TOPICS:
                recorder.add(topic, type_name)
            recorder.add_discovered(REFLEX_PREFIXES)
            if not self._spin_until(lambda: math.isfinite(latest['truth']), 10.0, procs):
                raise GraphError('no ground truth from sim_bridge within 10 s')
            # The impulse publisher is made before the stand, so that discovery is complete
            # (a message sent right after the first match can be lost).
            from geometry_msgs.msg import TwistStamped
            impulse = self.node.create_publisher(TwistStamped, '/sim_bridge/impulse', qos)
            watch.append(impulse)
            stand_until = latest['truth'] + STAND
            self._spin_until(lambda: latest['truth'] >= stand_until,
                             max(5.0, limit - (time.monotonic() - started)), procs)
            reset_stamp = self._push(scenario, procs, latest, impulse)
            recorder.add_discovered(REFLEX_PREFIXES)  # outputs created on the first push
            fall = {'at': None}

            def finished():
                now = latest['truth']
                if abs(latest['pitch']) > FALL_PITCH or latest['z'] < FALL_HEIGHT:
                    fall['at'] = fall['at'] if fall['at'] is not None else now
                    return now - fall['at'] > 0.2
                return now >= reset_stamp + opts.duration

            self._spin_until(finished, max(5.0, limit - (time.monotonic() - started)), procs)
            self._spin_until(lambda: False, 0.1)  # drain what is in flight
            for entity in watch:
                if hasattr(entity, 'publish'):
                    self.node.destroy_publisher(entity)
                else:
                    self.node.destroy_subscription(entity)
        finally:
            if recorder is not None:
                recorder.close()
            procs.stop()
            for node in inprocess:
                self.executor.remove_node(node)
                node.destroy_node()
        from hip_reflex.eval.episode_from_bag import episode_from_bag
        episode = episode_from_bag(bag_path, scenario, controller.key, reset_stamp, omega)
        episode.wall_time = time.monotonic() - started
        episode.files['bag'] = str(bag_path)
        if variant is not controller.variants[0]:
            episode.note = f'run as {dict(variant.parameters)}'
        return episode


# The graph's set-up (graph_setup) stays importable from here.
__all__ = ['GraphEpisodeRunner', 'GraphOptions', 'GraphError', 'PlanInfo', 'GRAPH_TOPICS',
           'FALL_HEIGHT', 'FALL_PITCH', 'REFLEX_NODES', 'REFLEX_PREFIXES', 'STAND',
           'VariantNotApplicable', 'reflex_params_file']
