"""
Build an :class:`~hip_reflex.eval.episode.Episode` from a recorded demo bag (ROS-free).

Reads, with rosbags (:func:`hip_reflex.eval.bag.read_topics`; a bag directory
or one ``.mcap`` file):

- ``/sim_bridge/ground_truth`` (nav_msgs/Odometry): CoM position and velocity
  in world, trunk pitch (rotation about +y) and rate;
- ``/effort_controller/commands``: the total hip torque on the trunk
  ``tau = -(u_left_hip + u_right_hip)`` (docs/conventions.md; the hips are
  the joints named ``*hip*`` in the default command order);
- ``/disturbance_classifier/disturbance`` (labelled array), the first at or
  after the push;
- ``/primitive_generator/plan`` (JointTrajectory: points at 0, aT, bT, T);
- ``/diagnostics``: the generator's ``solve_time_us`` and ``kind``, and the
  bridge's ``fallen`` flag.

Times are taken from the header stamps (simulated time) relative to the push.
The CoM relative to the foot is the CoM x minus the foot x of
``/sim_bridge/foot`` (recorded since the demo pushes a running robot); in an
older bag without it, the foot x implied by the pushed state (the foot does
not slip at mu = 0.8): ``x(t) = X(t) - (X(0) - dx)``.
"""

import math
from typing import Optional

from hip_reflex.eval.bag import read_topics
from hip_reflex.eval.episode import Episode, PlanInfo
from hip_reflex.model.robot_model import JOINT_ROLES
from sim_bridge.config import FALL_COM_HEIGHT, FALL_PITCH_LIMIT

DEFAULT_JOINTS = JOINT_ROLES  # the reflex's joint order (the command's)
#: Tolerance of the push stamp (the bridge reports it with 1 ms resolution) [s].
STAMP_TOL = 6e-4
KIND_NAMES = {1: 'STB', 2: 'ATB', 3: 'UTB', 4: 'PRATT'}


def _stamp(header) -> float:
    return header.stamp.sec + 1e-9 * header.stamp.nanosec


def _duration(d) -> float:
    return d.sec + 1e-9 * d.nanosec


def episode_from_bag(path, scenario, controller: str, push_stamp: float, omega: float,
                     joints=DEFAULT_JOINTS) -> Episode:
    """
    Read one episode from ``path``.

    Parameters
    ----------
    path : str or Path
        The episode's bag directory (or its ``.mcap`` file).
    scenario : hip_reflex.eval.scenarios.Scenario
        Its scenario (key and push).
    controller : str
        Controller key.
    push_stamp : float
        Simulated time of the pushed state [s] (nan: no push happened).
    omega : float
        sqrt(g / z0) [1/s] for S.
    joints : sequence of str
        The command order of ``/effort_controller/commands``.

    """
    episode = Episode(scenario.key, controller, scenario.push, omega)
    if math.isnan(push_stamp):
        episode.note = 'no push happened'
        return episode
    t0 = push_stamp - STAMP_TOL
    hips = [i for i, name in enumerate(joints) if 'hip' in name]
    truth, commands = [], []
    disturbance: Optional[dict] = None
    plan_msg = None
    solve_us, kind, fallen = math.nan, None, False
    topics = ['/sim_bridge/ground_truth', '/effort_controller/commands',
              '/disturbance_classifier/disturbance', '/primitive_generator/plan',
              '/diagnostics', '/sim_bridge/foot']
    foot = {}  # stamp [s] -> foot x [m]
    last_command_stamp = None
    for topic, log_ns, msg in read_topics(path, topics):
        if topic == '/sim_bridge/foot':
            foot[round(_stamp(msg.header), 6)] = msg.point.x
        elif topic == '/sim_bridge/ground_truth':
            t = _stamp(msg.header)
            if t >= t0:
                p, v = msg.pose.pose.position, msg.twist.twist.linear
                q = msg.pose.pose.orientation
                truth.append((t, p.x, v.x, 2.0 * math.atan2(q.y, q.w),
                              msg.twist.twist.angular.y, p.z))
        elif topic == '/effort_controller/commands':
            # Commands carry no stamp: the receive time (recorder on sim time).
            t = log_ns * 1e-9
            if t >= t0 and len(msg.data) == len(joints):
                if last_command_stamp is not None and t <= last_command_stamp:
                    t = last_command_stamp + 1e-6
                last_command_stamp = t
                commands.append((t, -sum(float(msg.data[i]) for i in hips)))
        elif topic == '/disturbance_classifier/disturbance' and disturbance is None:
            labels = [d.label for d in msg.layout.dim]
            values = dict(zip(labels, (float(v) for v in msg.data)))
            if values.get('stamp [s]', -math.inf) >= t0:
                disturbance = values
        elif topic == '/primitive_generator/plan' and plan_msg is None:
            if msg.points and _stamp(msg.header) >= t0:
                plan_msg = msg
        elif topic == '/diagnostics' and _stamp(msg.header) >= t0:
            for status in msg.status:
                values = {kv.key: kv.value for kv in status.values}
                if status.name.startswith('primitive_generator') and 'solve_time_us' in values:
                    if math.isnan(solve_us):
                        try:
                            solve_us = float(values['solve_time_us'])
                        except ValueError:
                            pass
                        kind = values.get('kind', kind)
                if str(values.get('fallen', '')).lower() == 'true':
                    fallen = True
    truth.sort()
    if not truth:
        episode.note = 'no ground truth after the push'
        return episode
    t, x, x_dot, theta, theta_dot, z = zip(*truth)
    if foot:
        feet = [foot.get(round(v, 6), math.nan) for v in t]
        last = next((f for f in feet if not math.isnan(f)), math.nan)
        relative = []
        for xv, f in zip(x, feet):
            last = f if not math.isnan(f) else last  # a foot sample lost: the one before
            relative.append(xv - last)
    else:
        foot_x = truth[0][1] - scenario.push.dx
        relative = [v - foot_x for v in x]
    episode.set_truth([v - push_stamp for v in t], relative, x_dot, theta, theta_dot, z)
    if commands:
        ct, tau = zip(*commands)
        episode.set_commands([v - push_stamp for v in ct], tau)
    episode.disturbance = disturbance or {}
    if plan_msg is not None:
        times = [_duration(p.time_from_start) for p in plan_msg.points]
        total = times[-1]
        if disturbance is not None and kind is None:
            kind = KIND_NAMES.get(int(round(disturbance.get(
                'kind [1=STB 2=ATB 3=UTB 4=PRATT]', 0))), '?')
        if total > 0.0:
            a = times[1] / total if len(times) >= 4 else 1.0
            b = times[2] / total if len(times) >= 4 else 1.0
            episode.plan = PlanInfo(kind or '?', _stamp(plan_msg.header) - push_stamp, total,
                                    a, b, solve_us)
    pitch_fell = (any(abs(v) > FALL_PITCH_LIMIT for v in theta)
                  or any(v < FALL_COM_HEIGHT for v in z))
    episode.fell = fallen or pitch_fell
    return episode
