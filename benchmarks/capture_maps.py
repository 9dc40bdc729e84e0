"""
Capture maps: the recoverable region per controller, model and SEA simulation.

Two planes through the rest state:

* ``S0``-``theta_dot0`` (``x0 = 0``, ``x_dot0 = S0``, ``theta0 = 0``), and
* ``x0``-``x_dot0`` at ``theta0 = theta_dot0 = 0``.

*Model*: a state is recoverable if the universal primitive with the full
``tau_max`` exists (``|S0| < Phi``, :func:`hip_reflex.planning.solver.solve_primitive`)
and its analytic peak pitch stays within the planner's limit
``theta_max`` (:mod:`hip_reflex.planning.limits`), on a fine grid.  *SEA simulation*: each point
of a coarse grid is an episode (:func:`hip_reflex.eval.evaluation.run_episode`,
sensor noise seed 0) for the open-loop primitive + LQR, the closed-loop
reflex and the tuned LQR; recovered = the recovery test holds within the
episode and the robot did not fall.  Areas are the recovered fraction of the
grid times the plane's extent.  Writes a PNG (``--png``) and JSON (``--json``).

    PYTHONPATH=. .venv/bin/python benchmarks/capture_maps.py --n 9 --png docs/img/capture_maps.png
"""

import argparse
import json
import multiprocessing
import time

from hip_reflex.control.control_defaults import IDENTIFIED, THETA_MAX
from hip_reflex.errors import UnrecoverableDisturbance
from hip_reflex.eval.evaluation import controller_config, Push, run_episode
from hip_reflex.planning.solver import solve_primitive
import numpy as np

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


def model_recoverable(state):
    """Return whether the model primitive exists within the pitch limit."""
    try:
        solve_primitive(state, IDENTIFIED, 'UTB', theta_max=THETA_MAX)
    except UnrecoverableDisturbance:
        return False
    except ValueError:
        # hip_reflex.planning.closed_form._stb_duration raises a math domain error for
        # |S0| just below Phi (Newton overshoots w = 1); T would be unbounded
        # there anyway (reported to the solver's owner).
        return False
    return True


def _episode(job):
    controller, plane, i, j, u, v = job
    from sim_bridge.plant import BipedPlant
    global _PLANT
    if _PLANT is None:
        _PLANT = BipedPlant()
    x, x_dot, theta, theta_dot = plane_state(plane, u, v)
    try:
        r = run_episode(controller_config(controller),
                        Push(dx=x, dx_dot=x_dot, pitch=theta, dtheta_dot=theta_dot),
                        duration=4.0, seed=0, plant=_PLANT, record=False,
                        stop_on_recovery=0.3)
        ok = r.recovered
        t = r.recovery_time
    except ValueError:  # an unreachable reset posture counts as not recovered
        ok, t = False, None
    return controller, plane, i, j, bool(ok), t


_PLANT = None


def main():
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--n', type=int, default=9, help='SEA grid points per axis')
    parser.add_argument('--n-model', type=int, default=121, help='model grid points per axis')
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--png', default=None)
    parser.add_argument('--json', default=None)
    args = parser.parse_args()
    start = time.time()
    out = {'phi': PHI, 'theta_max': THETA_MAX, 'planes': {}}
    jobs = []
    grids = {}
    for plane, ((u0, u1), (v0, v1)) in PLANES.items():
        um = np.linspace(u0, u1, args.n_model)
        vm = np.linspace(v0, v1, args.n_model)
        model = np.array([[model_recoverable(plane_state(plane, u, v)) for u in um]
                          for v in vm])
        extent = (u1 - u0) * (v1 - v0)
        us = np.linspace(u0, u1, args.n)
        vs = np.linspace(v0, v1, args.n)
        grids[plane] = (um, vm, model, us, vs)
        out['planes'][plane] = {'extent': [u0, u1, v0, v1],
                                'model_area': float(model.mean() * extent), 'sim': {}}
        for controller in CONTROLLERS:
            for j, v in enumerate(vs):
                for i, u in enumerate(us):
                    jobs.append((controller, plane, i, j, float(u), float(v)))
    results = {}
    with multiprocessing.Pool(args.workers) as pool:
        for controller, plane, i, j, ok, t in pool.imap_unordered(_episode, jobs, chunksize=4):
            results[(controller, plane, i, j)] = (ok, t)
    for plane, (um, vm, model, us, vs) in grids.items():
        info = out['planes'][plane]
        u0, u1, v0, v1 = info['extent']
        extent = (u1 - u0) * (v1 - v0)
        for controller in CONTROLLERS:
            ok = np.array([[results[(controller, plane, i, j)][0] for i in range(args.n)]
                           for j in range(args.n)])
            info['sim'][controller] = {'area': float(ok.mean() * extent),
                                       'recovered': ok.astype(int).tolist()}
        sim = info['sim']
        info['ratios'] = {
            'closed_loop/lqr': sim['closed_loop']['area'] / max(sim['lqr']['area'], 1e-300),
            'closed_loop/model': sim['closed_loop']['area'] / max(info['model_area'], 1e-300),
            'open_loop/model': sim['open_loop']['area'] / max(info['model_area'], 1e-300),
            'lqr/model': sim['lqr']['area'] / max(info['model_area'], 1e-300)}
        print(f'{plane}: model area {info["model_area"]:.4g}; ' + ', '.join(
            f'{c} {sim[c]["area"]:.4g}' for c in CONTROLLERS) + '; ratios ' + ', '.join(
            f'{k} {v:.2f}' for k, v in info['ratios'].items()))
    out['seconds'] = time.time() - start
    print(f'{len(jobs)} episodes in {out["seconds"]:.0f} s')
    if args.json:
        with open(args.json, 'w') as handle:
            json.dump(out, handle, indent=1)
    if args.png:
        plot(out, grids, args.png)


def plot(out, grids, path):
    """Draw the maps: model region shaded, SEA episodes as markers, |S0| = Phi lines."""
    try:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover
        raise SystemExit('matplotlib is needed for --png (pip install matplotlib)') from exc
    w = IDENTIFIED.omega
    fig, axes = plt.subplots(2, 3, figsize=(13, 8), sharex='row', sharey='row')
    for row, (plane, (um, vm, model, us, vs)) in enumerate(grids.items()):
        info = out['planes'][plane]
        for col, controller in enumerate(CONTROLLERS):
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


if __name__ == '__main__':
    main()
