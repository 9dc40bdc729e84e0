"""
Capture maps: the recoverable region per controller, model and SEA simulation.

Two planes through the rest state:

* ``S0``-``theta_dot0`` (``x0 = 0``, ``x_dot0 = S0``, ``theta0 = 0``), and
* ``x0``-``x_dot0`` at ``theta0 = theta_dot0 = 0``.

*Model*: a state is recoverable if the universal primitive with the full
``tau_max`` exists (``|S0| < Phi``, :func:`hip_reflex.planning.solver.solve_primitive`)
and its analytic peak pitch stays within the planner's limit ``theta_max``,
on a fine grid (:func:`model_grid`).  *SEA simulation*: each point of a
coarse grid is one sweep episode (:func:`map_episode`,
:func:`hip_reflex.eval.evaluation.run_episode`, sensor noise seed 0);
recovered = the recovery test holds within the episode and the robot did not
fall.  Areas are the recovered fraction of the grid times the plane's extent.
"""

from hip_reflex.control.control_defaults import IDENTIFIED, THETA_MAX
from hip_reflex.errors import UnrecoverableDisturbance
from hip_reflex.eval.evaluation import controller_config, Push, run_episode
from hip_reflex.eval.sweep_margin import task_plant
from hip_reflex.planning.solver import solve_primitive
import numpy as np

__all__ = ['CONTROLLERS', 'PLANES', 'map_episode', 'map_specs', 'maps_summary', 'model_grid',
           'model_recoverable', 'plane_state', 'plot_maps']

PHI = IDENTIFIED.phi
CONTROLLERS = ('open_loop', 'closed_loop', 'lqr')
#: Plane extents: (S0 [m/s], theta_dot0 [rad/s]) and (x0 [m], x_dot0 [m/s]).
PLANES = {
    'S0-theta_dot0': ((-1.2 * PHI, 1.2 * PHI), (-4.0, 4.0)),
    'x0-x_dot0': ((-0.08, 0.08), (-0.6, 0.6)),
}


def plane_state(plane, u, v):
    """Return ``(x, x_dot, theta, theta_dot)`` of the point ``(u, v)`` of a plane."""
    if plane == 'S0-theta_dot0':
        return 0.0, u, 0.0, v
    return u, v, 0.0, 0.0


def model_recoverable(state, params=IDENTIFIED, theta_max=THETA_MAX):
    """Return whether the model primitive exists within the pitch limit."""
    try:
        solve_primitive(state, params, 'UTB', theta_max=theta_max)
    except UnrecoverableDisturbance:
        return False
    except ValueError:
        # hip_reflex.planning.closed_form._stb_duration raises a math domain error for
        # |S0| just below Phi (Newton overshoots w = 1); T would be unbounded there anyway.
        return False
    return True


def model_grid(plane, n, params=IDENTIFIED, theta_max=THETA_MAX, extent=None):
    """Return ``(u, v, recoverable[v, u])`` of the model on an ``n`` x ``n`` grid of a plane."""
    (u0, u1), (v0, v1) = PLANES[plane] if extent is None else extent
    um, vm = np.linspace(u0, u1, n), np.linspace(v0, v1, n)
    ok = np.array([[model_recoverable(plane_state(plane, u, v), params, theta_max)
                    for u in um] for v in vm])
    return um, vm, ok


def map_episode(spec: dict) -> dict:
    """One grid point of a map on the SEA biped: ``recovered``, ``recovery_time_s``."""
    x, x_dot, theta, theta_dot = plane_state(spec['plane'], spec['u'], spec['v'])
    with task_plant() as plant:  # a new plant: the point does not depend on the ones before
        r = run_episode(controller_config(spec['controller']),
                        Push(dx=x, dx_dot=x_dot, pitch=theta, dtheta_dot=theta_dot),
                        duration=4.0, seed=0, plant=plant, record=False,
                        stop_on_recovery=0.3)
    return {'recovered': bool(r.recovered), 'fallen': bool(r.fallen),
            'recovery_time_s': r.recovery_time}


def map_specs(n, controllers=CONTROLLERS):
    """Return one spec per controller, plane and point of the ``n`` x ``n`` SEA grid."""
    specs = []
    for controller in controllers:
        for plane, ((u0, u1), (v0, v1)) in PLANES.items():
            for j, v in enumerate(np.linspace(v0, v1, n)):
                for i, u in enumerate(np.linspace(u0, u1, n)):
                    specs.append({'episode': len(specs), 'controller': controller,
                                  'plane': plane, 'i': i, 'j': j, 'u': float(u),
                                  'v': float(v)})
    return specs


def maps_summary(records, n, n_model, controllers=CONTROLLERS):
    """
    Areas of the recovered regions (model and SEA) and their ratios, per plane.

    An episode that crashed (e.g. an unreachable reset posture) counts as not recovered.
    Returns ``(summary, grids)``, ``grids[plane] = (um, vm, model, us, vs)`` for :func:`plot_maps`.
    """
    by_point = {(r['controller'], r['plane'], r['i'], r['j']): bool(r.get('recovered'))
                for r in records}
    out = {'phi': PHI, 'theta_max': THETA_MAX, 'planes': {}}
    grids = {}
    for plane, ((u0, u1), (v0, v1)) in PLANES.items():
        um, vm, model = model_grid(plane, n_model)
        extent = (u1 - u0) * (v1 - v0)
        grids[plane] = (um, vm, model, np.linspace(u0, u1, n), np.linspace(v0, v1, n))
        info = {'extent': [u0, u1, v0, v1], 'model_area': float(model.mean() * extent),
                'sim': {}}
        for controller in controllers:
            ok = np.array([[by_point[(controller, plane, i, j)] for i in range(n)]
                           for j in range(n)])
            info['sim'][controller] = {'area': float(ok.mean() * extent),
                                       'recovered': ok.astype(int).tolist()}
        sim, model_area = info['sim'], max(info['model_area'], 1e-300)
        info['ratios'] = {f'{c}/model': sim[c]['area'] / model_area for c in controllers}
        if 'closed_loop' in sim and 'lqr' in sim:
            info['ratios']['closed_loop/lqr'] = (sim['closed_loop']['area']
                                                 / max(sim['lqr']['area'], 1e-300))
        out['planes'][plane] = info
    return out, grids


def plot_maps(out, grids, path, controllers=CONTROLLERS):
    """Draw the maps: model region shaded, SEA episodes as markers, ``|S0| = Phi`` lines."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    w = IDENTIFIED.omega
    fig, axes = plt.subplots(2, len(controllers), figsize=(4.3 * len(controllers), 8),
                             sharex='row', sharey='row', squeeze=False)
    for row, (plane, (um, vm, model, us, vs)) in enumerate(grids.items()):
        info = out['planes'][plane]
        for col, controller in enumerate(controllers):
            ax = axes[row, col]
            ax.contourf(um, vm, model.astype(float), levels=[0.5, 1.5], colors=['0.85'])
            ok = np.array(info['sim'][controller]['recovered'], dtype=bool)
            uu, vv = np.meshgrid(us, vs)
            ax.plot(uu[ok], vv[ok], 'o', color='tab:green', ms=5, label='recovered (SEA)')
            ax.plot(uu[~ok], vv[~ok], 'x', color='tab:red', ms=5, label='not recovered')
            if plane == 'S0-theta_dot0':
                for s in (-PHI, PHI):
                    ax.axvline(s, color='k', ls='--', lw=1)
                ax.set_xlabel('S0 [m/s]')
                ax.set_ylabel('theta_dot0 [rad/s]')
            else:
                xs = np.array(info['extent'][:2])
                for s in (-PHI, PHI):
                    ax.plot(xs, s - w * xs, 'k--', lw=1)
                ax.set_ylim(info['extent'][2], info['extent'][3])
                ax.set_xlabel('x0 [m]')
                ax.set_ylabel('x_dot0 [m/s]')
            ax.set_title(f'{controller}: area {info["sim"][controller]["area"]:.3g} '
                         f'(model {info["model_area"]:.3g})', fontsize=9)
    axes[0, 0].legend(loc='lower left', fontsize=7)
    fig.suptitle(f'Recoverable region: model with |theta| <= {THETA_MAX} rad (shaded), '
                 f'SEA simulation (markers); dashed |S0| = Phi = {PHI:.3f} m/s')
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def run_maps(client, directory, n=9, n_model=121, controllers=CONTROLLERS, progress=True):
    """Run the SEA grid as a sweep; return ``(SweepResult, summary, grids)``."""
    from hip_reflex.eval.sweep_engine import run_sweep
    params = {'sweep': 'maps', 'n': n, 'controllers': list(controllers),
              'planes': {k: [list(a), list(b)] for k, (a, b) in PLANES.items()}}
    result = run_sweep(client, map_episode, map_specs(n, controllers), directory, params,
                       progress=progress, description='maps')
    summary, grids = maps_summary(result.records, n, n_model, controllers)
    return result, summary, grids


def add_arguments(subs, common):
    """Add the ``maps`` sub-command to ``subs`` (``common`` adds the shared options)."""
    sub = subs.add_parser('maps', help='capture maps: model and SEA grid per controller')
    common(sub)
    sub.add_argument('--n', type=int, default=9, help='SEA grid points per axis')
    sub.add_argument('--n-model', type=int, default=121, help='model grid points per axis')
    sub.add_argument('--controllers', type=lambda t: tuple(t.split(',')), default=CONTROLLERS,
                     help=f'comma-separated, of {CONTROLLERS}')
    sub.add_argument('--png', default=None, help='draw the maps here')


def _command(args, client):
    result, summary, grids = run_maps(client, args.out, args.n, args.n_model, args.controllers,
                                      progress=not args.no_progress)
    if args.png:
        plot_maps(summary, grids, args.png, args.controllers)
    return result, summary


#: The sub-commands of this module: name -> function(args, client) -> (SweepResult, summary).
COMMANDS = {'maps': _command}
