"""
Sizing a robot's hips: capture region, largest push per direction, tau_max for a push.

The robot is a :class:`sim_bridge.config.SimConfig` (masses, lengths, the
SEA hip and knee actuators; ``config/sim.yaml``'s ``robot`` and
``actuators`` sections, ``--robot PATH``, with ``--set robot.trunk_mass=25.0``
style changes), its total hip torque ``tau_max`` (``--tau-max``: both hips'
torque limits scaled alike) and the planner's pitch limit ``theta_max``.
The controller plans on the robot's nominal LIPFM
(:meth:`hip_reflex.model.robot_model.RobotModel.lipfm_params`: whole mass,
``z0``, trunk inertia, ``tau_max``).

- *Model*: the capture region in the ``S0``-``theta_dot0`` plane
  (:func:`hip_reflex.eval.sweep_capture.model_grid`: the primitive exists,
  ``|S0| < Phi``, and its peak pitch is within ``theta_max``) and the
  largest push per direction (``+-x_dot0``, ``+-theta_dot0``,
  :func:`hip_reflex.eval.sweep_margin.model_limit`).
- *Simulation*: per direction, a bisection with
  :func:`hip_reflex.eval.evaluation.run_episode` on the simulated robot (one
  sweep episode each, :func:`size_episode`).
- *Inverse*: the ``tau_max`` whose model limit equals a target push
  (:func:`tau_max_for`, :func:`scipy.optimize.brentq` on the model limit).
"""

import math

from hip_reflex.control.control_defaults import THETA_MAX
from hip_reflex.eval.evaluation import controller_config
from hip_reflex.eval.sweep_engine import SweepError
from hip_reflex.eval.sweep_margin import (bisect_largest, model_limit, recovers,
                                          task_plant, TRUNK_BRACKET)
from hip_reflex.model.robot_model import RobotModel

__all__ = ['DIRECTIONS', 'robot_model_of', 'run_size', 'size_episode', 'sized_config',
           'tau_max_for']

#: The pushes of the sizing: name -> (push, sign).
DIRECTIONS = {'x_dot+': ('x_dot', 1.0), 'x_dot-': ('x_dot', -1.0),
              'theta_dot+': ('theta_dot', 1.0), 'theta_dot-': ('theta_dot', -1.0)}


def sized_config(base=None, changes=None, tau_max=None):
    """
    Return the robot: ``base`` (a SimConfig, default ``SimConfig()``) with changes.

    ``changes`` maps ``config/sim.yaml`` keys (``robot.trunk_mass``,
    ``actuators.hip.stiffness``, ...) to values; ``tau_max`` [N m] scales both
    hip actuators' torque and motor torque limits so that their total is
    ``tau_max``.
    """
    from sim_bridge.config import SimConfig
    base = SimConfig() if base is None else base
    data = base.to_dict()
    for key, value in (changes or {}).items():
        *path, name = key.split('.')
        section = data
        for part in path:
            section = section.get(part) if isinstance(section, dict) else None
        if not isinstance(section, dict) or name not in section:
            raise SweepError(f'unknown robot key {key!r} (e.g. robot.trunk_mass, '
                             f'actuators.hip.stiffness)')
        section[name] = value
    if tau_max is not None:
        if not (isinstance(tau_max, (int, float)) and math.isfinite(tau_max) and tau_max > 0):
            raise SweepError(f'tau_max must be finite and > 0, got {tau_max!r}')
        hip = data['actuators']['hip']
        scale = tau_max / (2.0 * hip['torque_limit'])
        hip['torque_limit'] *= scale
        hip['motor_torque_limit'] *= scale
    return SimConfig.from_dict(data)


def robot_model_of(sim) -> RobotModel:
    """Return the controller's :class:`RobotModel` of a SimConfig (its nominal values)."""
    return RobotModel(trunk_mass=sim.trunk_mass, trunk_inertia=sim.trunk_pitch_inertia,
                      thigh_length=sim.thigh_length, shank_length=sim.shank_length,
                      thigh_mass=sim.thigh_mass, shank_mass=sim.shank_mass,
                      foot_radius=sim.foot_radius, com_height=sim.com_height,
                      hip_torque_limit=sim.hip_torque_limit_total,
                      knee_torque_limit=sim.knee_actuator.torque_limit, gravity=sim.gravity,
                      joint_names=sim.joint_names)


def size_episode(spec: dict) -> dict:
    """
    One simulated bisection of a direction: ``largest`` recovered push (a magnitude).

    ``spec``: ``sim`` (``SimConfig.to_dict()``), ``direction`` (of
    :data:`DIRECTIONS`), ``hi`` (bracket), ``iterations``, ``controller``,
    ``theta_max``.  Also returns ``trace`` (the ``[size, recovered]`` pairs).
    """
    from sim_bridge.config import SimConfig
    sim = SimConfig.from_dict(spec['sim'])
    model = robot_model_of(sim)
    params = model.lipfm_params()
    config = controller_config(spec['controller'], params=params, theta_max=spec['theta_max'])
    push, sign = DIRECTIONS[spec['direction']]
    trace = []
    with task_plant(sim) as plant:
        def predicate(size):
            ok = recovers(config, push, sign * size, plant, params=params, model=model)
            trace.append([size, ok])
            return ok

        largest = bisect_largest(predicate, 0.0, spec['hi'], spec['iterations'])
    return {'largest': largest, 'trace': str(trace)}


def tau_max_for(push, target, sim, theta_max=THETA_MAX, rel_tol=1e-6):
    """
    Return the ``tau_max`` [N m] whose model limit for ``push`` is ``target``.

    :func:`scipy.optimize.brentq` on ``model_limit(push, params(tau)) - target``,
    bracketed by halving and doubling the robot's ``tau_max`` (at most 40 times).

    With the pitch limit the model limit is not monotonic in ``tau_max``: it
    rises, peaks and falls (a larger torque pitches the trunk further); the
    bracket is searched on the rising branch, the smallest ``tau_max`` is
    returned.

    Raises
    ------
    SweepError
        If ``target`` is not > 0, or exceeds the peak of the rising branch
        (the pitch limit caps the push whatever the torque), or no
        ``tau_max`` in ``[tau / 2^40, tau 2^40]`` brackets it.

    """
    from scipy.optimize import brentq
    if not (isinstance(target, (int, float)) and math.isfinite(target) and target > 0.0):
        raise SweepError(f'target push must be finite and > 0, got {target!r}')
    base = robot_model_of(sim)

    def margin(tau):
        params = robot_model_of(sized_config(sim, tau_max=tau)).lipfm_params()
        return model_limit(push, params, theta_max) - target

    tau0 = base.hip_torque_limit
    lo = hi = tau0
    previous = -math.inf
    for _ in range(40):
        value = margin(hi)
        if value >= 0.0:
            break
        if value < previous:  # past the peak: more torque, more pitch, a smaller limit
            raise SweepError(
                f'no tau_max recovers a {push} push of {target!r} within theta_max = '
                f'{theta_max!r} rad: the model limit peaks near {previous + target:.4g} '
                f'(tau_max about {lo:g} N m) and falls beyond')
        previous = value
        lo, hi = hi, 2.0 * hi
    else:
        raise SweepError(f'no tau_max up to {hi:g} N m recovers a {push} push of {target!r}')
    for _ in range(40):
        if margin(lo) <= 0.0:
            break
        lo, hi = 0.5 * lo, lo
    else:
        raise SweepError(f'every tau_max down to {lo:g} N m recovers {push} = {target!r}')
    if margin(lo) == 0.0:
        return lo
    return brentq(margin, lo, hi, xtol=rel_tol * tau0)


def run_size(client, directory, sim, theta_max=THETA_MAX, controller='closed_loop',
             iterations=6, targets=None, progress=True):
    """
    Size ``sim``: model limits and region, simulated limits (a sweep), ``tau_max`` for targets.

    ``targets`` maps ``'x_dot'`` / ``'theta_dot'`` to a push to survive.
    Returns ``(SweepResult, summary)``.
    """
    from hip_reflex.eval.sweep_engine import run_sweep
    params = robot_model_of(sim).lipfm_params()
    model = {d: model_limit(push, params, theta_max, sign=sign)
             for d, (push, sign) in DIRECTIONS.items()}
    brackets = {d: params.phi if DIRECTIONS[d][0] == 'x_dot' else TRUNK_BRACKET * model[d]
                for d in DIRECTIONS}
    specs = [{'episode': i, 'direction': d, 'hi': brackets[d], 'iterations': iterations,
              'controller': controller, 'theta_max': theta_max, 'sim': sim.to_dict()}
             for i, d in enumerate(DIRECTIONS)]
    result = run_sweep(client, size_episode, specs, directory,
                       {'sweep': 'size', 'sim': sim.to_dict(), 'theta_max': theta_max,
                        'controller': controller, 'iterations': iterations},
                       progress=progress, description='size')
    simulated = {r['direction']: r.get('largest') for r in result.records}
    summary = {'sweep': 'size', 'robot': sim.to_dict(), 'theta_max': theta_max,
               'controller': controller,
               'lipfm': {'mass': params.mass, 'com_height': params.com_height,
                         'inertia': params.inertia, 'tau_max': params.tau_max,
                         'phi': params.phi, 'omega': params.omega},
               'table': [{'direction': d, 'model_limit': model[d], 'simulated': simulated[d],
                          'simulated/model': (None if simulated[d] is None
                                              else simulated[d] / model[d]),
                          'bracket': brackets[d]} for d in DIRECTIONS],
               'tau_max_needed': {push: {'target': target,
                                         'tau_max': tau_max_for(push, target, sim, theta_max)}
                                  for push, target in (targets or {}).items()}}
    return result, summary


def plot_size(summary, path, n_model=61):
    """Draw the model capture region with the limits per direction, and tau_max vs the limit."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from sim_bridge.config import SimConfig
    from hip_reflex.eval.sweep_capture import model_grid
    sim = SimConfig.from_dict(summary['robot'])
    params = robot_model_of(sim).lipfm_params()
    theta_max = summary['theta_max']
    rows = {r['direction']: r for r in summary['table']}
    td = 1.3 * max(rows['theta_dot+']['model_limit'], rows['theta_dot-']['model_limit'])
    u, v, ok = model_grid('S0-theta_dot0', n_model, params, theta_max,
                          extent=((-1.2 * params.phi, 1.2 * params.phi), (-td, td)))
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.5))
    left.contourf(u, v, ok.astype(float), levels=[0.5, 1.5], colors=['0.85'])
    for d, r in rows.items():
        push, sign = DIRECTIONS[d]
        for value, marker, color, label in ((r['model_limit'], '+', 'k', 'model limit'),
                                            (r['simulated'], 'o', 'tab:green',
                                             'simulated limit')):
            if value is None:
                continue
            point = (sign * value, 0.0) if push == 'x_dot' else (0.0, sign * value)
            left.plot(*point, marker, ms=9, color=color,
                      label=label if d == 'x_dot+' else None)
    for s in (-params.phi, params.phi):
        left.axvline(s, color='k', ls='--', lw=1)
    left.set_xlabel('S0 [m/s]')
    left.set_ylabel('theta_dot0 [rad/s]')
    left.set_title(f'capture region (model, |theta| <= {theta_max} rad), tau_max '
                   f'{params.tau_max:.3g} N m', fontsize=9)
    left.legend(fontsize=8, loc='lower left')
    taus = [params.tau_max * 2.0 ** (-1.5 + 3.0 * i / 11) for i in range(12)]
    sized = [robot_model_of(sized_config(sim, tau_max=t)).lipfm_params() for t in taus]
    right.plot(taus, [model_limit('x_dot', p, theta_max) for p in sized], 'o-',
               color='tab:blue', label='x_dot0 (left axis)')
    trunk = right.twinx()
    trunk.plot(taus, [model_limit('theta_dot', p, theta_max) for p in sized], 's-',
               color='tab:orange', label='theta_dot0 (right axis)')
    for push, need in summary['tau_max_needed'].items():
        right.axvline(need['tau_max'], color='tab:red', ls=':', lw=1,
                      label=f'needed for {push} = {need["target"]:g}')
    right.axvline(params.tau_max, color='k', ls='--', lw=1, label='this robot')
    right.set_xlabel('tau_max [N m] (both hips)')
    right.set_ylabel('model limit x_dot0 [m/s]')
    trunk.set_ylabel('model limit theta_dot0 [rad/s]')
    right.set_title('largest push of the model vs tau_max', fontsize=9)
    right.legend(fontsize=7, loc='lower right')
    trunk.legend(fontsize=7, loc='upper left')
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def add_arguments(subs, common):
    """Add the ``size`` sub-command to ``subs`` (``common`` adds the shared options)."""
    import ast
    sub = subs.add_parser('size', help="a robot's hips: capture region, largest push, "
                                       'tau_max for a push')
    common(sub)
    sub.add_argument('--robot', default=None,
                     help='a sim.yaml-style file (robot and actuators sections); '
                          'default the simulated biped')
    sub.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                     type=lambda t: (t.partition('=')[0], ast.literal_eval(t.partition('=')[2])),
                     help='change a robot value, e.g. robot.trunk_mass=25.0 (repeatable)')
    sub.add_argument('--tau-max', type=float, default=None, help='total hip torque [N m]')
    sub.add_argument('--theta-max', type=float, default=THETA_MAX,
                     help='pitch limit of the planner [rad]')
    sub.add_argument('--controller', default='closed_loop')
    sub.add_argument('--iterations', type=int, default=6, help='bisection steps per direction')
    sub.add_argument('--target-x-dot', type=float, default=None,
                     help='a push x_dot0 [m/s] to survive: the tau_max it needs')
    sub.add_argument('--target-theta-dot', type=float, default=None,
                     help='a trunk push theta_dot0 [rad/s] to survive: the tau_max it needs')
    sub.add_argument('--png', default=None, help='plots (default DIR/size.png)')


def _command(args, client):
    from sim_bridge.config import SimConfig
    base = SimConfig.from_yaml(args.robot) if args.robot else None
    sim = sized_config(base, dict(args.set), args.tau_max)
    targets = {k: v for k, v in (('x_dot', args.target_x_dot),
                                 ('theta_dot', args.target_theta_dot)) if v is not None}
    result, summary = run_size(client, args.out, sim, args.theta_max, args.controller,
                               args.iterations, targets, progress=not args.no_progress)
    for r in summary['table']:
        print(f'{r["direction"]:11s} model {r["model_limit"]:.4f}  simulated '
              f'{r["simulated"] if r["simulated"] is None else round(r["simulated"], 4)}')
    for push, need in summary['tau_max_needed'].items():
        print(f'{push} = {need["target"]}: tau_max {need["tau_max"]:.3f} N m')
    plot_size(summary, args.png or args.out / 'size.png')
    return result, summary


#: The sub-commands of this module: name -> function(args, client) -> (SweepResult, summary).
COMMANDS = {'size': _command}
