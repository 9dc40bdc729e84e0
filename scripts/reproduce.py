"""
Regenerate every number and picture of docs/reproduction.md (paper sections 4-5).

Part 1, the pure model (fast, no simulator): Figs. 3-6 of the paper with its
parameters (m = 10 kg, g = 9.8 m/s^2, z0 = 0.4 m, tau_max = 20 N m,
J = 0.8 kg m^2), solved with :func:`hip_reflex.solve_primitive` and drawn
from the exact closed-form propagation :func:`hip_reflex.propagate`.

Part 2, the simulated SEA biped (section 5, Figs. 7-13): the paper's
scenarios (:data:`hip_reflex.eval.evaluation.PAPER_SCENARIOS`) under the paper's
open-loop primitive + LQR, the closed-loop reflex and the tuned LQR (and
Pratt's single bang on the STB push), with the no-ROS runner
:func:`hip_reflex.eval.evaluation.run_episode`; medians over seeds of sensor
noise; phase portraits, time series and snapshot strips of seed 0.

Usage::

    PYTHONPATH=. .venv/bin/python scripts/reproduce.py [--quick] [--seeds N]
        [--out docs/img] [--model-only]

Prints the markdown tables of docs/reproduction.md.
"""

import argparse
from dataclasses import dataclass
import json
import math
from pathlib import Path
import statistics
import sys
import time

from hip_reflex import (classify_disturbance, LipfmParams, pitch_peak, Primitive, propagate,
                        solve_primitive, stable_offset)
import numpy as np

#: The paper's section-4 parameters (Figs. 3-6; J from Fig. 5's caption).
PAPER = LipfmParams(mass=10.0, com_height=0.4, inertia=0.8, tau_max=20.0, gravity=9.8)

#: Fig. 3's initial state (x0 [m], x_dot0 [m/s]).
FIG3_STATE = (0.0, -0.15, 0.0, 0.0)
#: Fig. 3's family of durations [s] (the paper: 0.36-0.56 s).
FIG3_DURATIONS = np.round(np.linspace(0.36, 0.56, 11), 3)
#: Fig. 4: the paper does not list its five initial states; these are ours.
FIG4_STATES = ((0.0, -0.15, 0.0, 0.0), (0.02, 0.10, 0.0, 0.0), (-0.02, 0.20, 0.0, 0.0),
               (0.03, -0.30, 0.0, 0.0), (-0.01, -0.05, 0.0, 0.0))
#: Fig. 5's initial state (theta0 = 0, theta_dot0 = 1 rad/s).
FIG5_STATE = (0.0, 0.0, 0.0, 1.0)
#: Fig. 6's six initial states, as listed under the figure.
FIG6_STATES = ((0.01, 0.12, 0.01, 0.5), (0.01, 0.12, -0.01, -0.5), (0.01, 0.12, -0.02, -1.5),
               (-0.005, -0.15, 0.02, 1.5), (-0.005, -0.15, 0.01, 0.5),
               (-0.005, -0.15, -0.01, -0.5))
#: The paper's printed values.
PAPER_T = {'fig3': 0.496, 'fig5': 0.658}
#: Snapshot intervals of Figs. 7, 9, 11 [s].
STRIP_INTERVAL = {'STB': 0.08, 'ATB': 0.05, 'UTB': 0.08}
#: Controllers of part 2: label -> (controller name, config changes).
CONTROLLERS = {
    'open_loop': ('open_loop', {}),
    'open_loop_paper': ('open_loop', {'theta_max': None, 'torque_headroom': 1.0}),
    'closed_loop': ('closed_loop', {}),
    'lqr': ('lqr', {}),
    'pratt': ('pratt', {}),
}
#: Controllers also run with ideal actuators (no SEA), per scenario.
IDEAL = {'STB': ('open_loop', 'open_loop_paper', 'closed_loop', 'lqr'),
         'ATB': ('open_loop', 'closed_loop', 'lqr'),
         'UTB': ('open_loop', 'open_loop_paper', 'closed_loop', 'lqr')}
#: Which controllers run on which scenario.
PLAN = {'STB': ('open_loop', 'open_loop_paper', 'closed_loop', 'lqr', 'pratt'),
        'ATB': ('open_loop', 'closed_loop', 'lqr'),
        'UTB': ('open_loop', 'open_loop_paper', 'closed_loop', 'lqr')}
#: Plot colour key per controller label (hip_reflex.eval.plots.COLOURS).
#: (Pratt is not drawn, so its purple marks the open loop without the pitch limit.)
COLOUR_KEY = {'open_loop': 'primitive_lqr', 'open_loop_paper': 'pratt',
              'closed_loop': 'closed_loop', 'lqr': 'lqr', 'pratt': 'pratt'}


@dataclass(frozen=True)
class Solved:
    """One solved primitive of the pure model: the state, its Table 1 case, the primitive."""

    state: tuple
    case: int
    primitive: Primitive
    s0: float  # [m/s]
    peak_pitch: float  # [rad]
    end_error: float  # max |end state| under the exact propagation


def end_state(state, params, prim, T=None):
    """Exact LIPFM state at ``T`` (default the primitive's end) as an array."""
    return np.asarray(propagate(state, params, prim, prim.T if T is None else T).as_tuple(),
                      dtype=float)


def solve(state, params=PAPER, kind='auto') -> Solved:
    """Solve the primitive for ``state`` and check its end state by exact propagation."""
    prim = solve_primitive(state, params, kind)
    end = end_state(state, params, prim)
    s_end = params.omega * end[0] + end[1]
    case = classify_disturbance(state, params).case
    return Solved(tuple(float(v) for v in state), int(case), prim,
                  float(stable_offset(state, params)), float(pitch_peak(state, params, prim)),
                  float(max(abs(s_end), abs(end[2]), abs(end[3]))))


def stb_duration_closed_form(s0, params=PAPER) -> float:
    """
    STB duration from the corrected Eq. (17) as a polynomial root (independent of the solver).

    With y = e^{omega T / 4}, S(T) = 0 reads
    (|S0| / Phi) y^4 = y^4 - 2 y^3 + 2 y - 1 = (y - 1)^3 (y + 1):
    the real root y > 1 of (1 - r) y^4 - 2 y^3 + 2 y - 1 with r = |S0| / Phi.
    """
    r = abs(s0) / params.phi
    if not 0.0 < r < 1.0:
        raise ValueError(f'|S0| / Phi must be in (0, 1), got {r!r}')
    roots = np.roots([1.0 - r, -2.0, 0.0, 2.0, -1.0])
    real = [z.real for z in roots if abs(z.imag) < 1e-9 and z.real > 1.0]
    if len(real) != 1:
        raise ValueError(f'expected one real root > 1, got {roots!r}')
    return float(4.0 * math.log(real[0]) / params.omega)


def fixed_stb(state, params, T) -> Primitive:
    """STB primitive (a = 1/4, b = 3/4) of duration ``T`` with the sign of S0."""
    sign = 1 if stable_offset(state, params) >= 0.0 else -1
    return Primitive('STB', sign, float(T), 0.25, 0.75, params.tau_max)


def fixed_atb(state, params, T) -> Primitive:
    """ATB primitive of duration ``T`` (Eq. 20 fractions, posture sign)."""
    from hip_reflex import posture_sign, switch_fractions
    sign = posture_sign(state[2], state[3], params.sigma)
    a, b = switch_fractions(T, sign, state[2], state[3], params)
    return Primitive('ATB', sign, float(T), float(a), float(b), params.tau_max)


def trajectory(state, params, prim, n=200):
    """Sample the exact LIPFM trajectory over [0, T]: t, (n, 4) states, torque."""
    t = np.linspace(0.0, prim.T, n)
    s = np.asarray(propagate(state, params, prim, t), dtype=float).reshape(n, 4)
    tau = np.array([prim.torque(v) for v in t])
    return t, s, tau


def ivp_end_state(state, params, prim):
    """End state by scipy's solve_ivp over the primitive's segments (an independent check)."""
    from scipy.integrate import solve_ivp
    y = np.asarray(state, dtype=float)
    gain = 1.0 / (params.mass * params.com_height)
    for duration, tau in prim.segments():
        if duration <= 0.0:
            continue

        def rhs(_t, v, tau=tau):
            return [v[1], params.omega ** 2 * v[0] - gain * tau, v[3], tau / params.inertia]
        y = solve_ivp(rhs, (0.0, duration), y, rtol=1e-11, atol=1e-13).y[:, -1]
    return y


def pure_model():
    """Solve Figs. 3-6; return a dict of the numbers (and the data to draw)."""
    out = {}
    fig3 = solve(FIG3_STATE, kind='STB')
    finals = []
    for T in FIG3_DURATIONS:
        prim = fixed_stb(FIG3_STATE, PAPER, T)
        end = end_state(FIG3_STATE, PAPER, prim)
        finals.append(end)
    out['fig3'] = {'solved': fig3, 'closed_form_T': stb_duration_closed_form(fig3.s0),
                   'paper_T': PAPER_T['fig3'], 'finals': np.array(finals)}
    out['fig4'] = [solve(s, kind='STB') for s in FIG4_STATES]
    fig5 = solve(FIG5_STATE, kind='ATB')
    ivp = ivp_end_state(FIG5_STATE, PAPER, fig5.primitive)
    family = np.round(np.linspace(0.47, 0.53, 7), 3)
    finals5 = np.array([end_state(FIG5_STATE, PAPER, fixed_atb(FIG5_STATE, PAPER, T))
                        for T in family])
    paper5 = fixed_atb(FIG5_STATE, PAPER, PAPER_T['fig5'])
    paper5_end = end_state(FIG5_STATE, PAPER, paper5)
    j_for_paper = _inertia_for_duration(PAPER_T['fig5'])
    ivp_error = float(max(abs(PAPER.omega * ivp[0] + ivp[1]), abs(ivp[2]), abs(ivp[3])))
    out['fig5'] = {'solved': fig5, 'paper_T': PAPER_T['fig5'], 'ivp_end': ivp,
                   'ivp_error': ivp_error,
                   'family': family, 'finals': finals5, 'paper_end': paper5_end,
                   'paper_end_s': float(PAPER.omega * paper5_end[0] + paper5_end[1]),
                   'inertia_for_paper_T': j_for_paper}
    out['fig6'] = [solve(s) for s in FIG6_STATES]
    return out


def _inertia_for_duration(T):
    """Return the J [kg m^2] for which the Fig. 5 ATB duration is ``T`` (brentq)."""
    from scipy.optimize import brentq

    def f(j):
        p = LipfmParams(mass=PAPER.mass, com_height=PAPER.com_height, inertia=j,
                        tau_max=PAPER.tau_max, gravity=PAPER.gravity)
        return solve_primitive(FIG5_STATE, p, 'ATB').T - T
    return float(brentq(f, 0.9, 3.0, xtol=1e-6))


# ----------------------------------------------------------------------------- pictures


def _pyplot():
    from hip_reflex.eval.plots import _pyplot as get
    return get()


def _orbit(ax, omega, span):
    xs = np.linspace(-span, span, 20)
    ax.plot(xs, -omega * xs, color='red', ls=':', lw=1.2, label=r'stable orbit $\dot x=-\omega x$')


def draw_model(res, out_dir: Path):
    """Write repro_fig3.png ... repro_fig6.png; return the paths."""
    plt = _pyplot()
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    w = PAPER.omega
    # Fig. 3: the family and the landing trajectory.
    fig, ax = plt.subplots(figsize=(5.0, 3.8), dpi=75)
    for T in FIG3_DURATIONS:
        _t, s, _tau = trajectory(FIG3_STATE, PAPER, fixed_stb(FIG3_STATE, PAPER, T), 120)
        ax.plot(s[:, 0], s[:, 1], color='tab:blue', lw=0.7, ls='--')
    f = res['fig3']['finals']
    ax.plot(f[:, 0], f[:, 1], 'o-', color='tab:blue', ms=3, lw=1.0,
            label='end states, T = 0.36-0.56 s')
    sol = res['fig3']['solved']
    _t, s, _tau = trajectory(FIG3_STATE, PAPER, sol.primitive)
    ax.plot(s[:, 0], s[:, 1], color='tab:red', lw=1.8, label=f'T = {sol.primitive.T:.4f} s')
    ax.plot(FIG3_STATE[0], FIG3_STATE[1], '*', color='k', ms=10)
    _orbit(ax, w, 0.04)
    ax.set_xlabel('x [m]')
    ax.set_ylabel(r'$\dot x$ [m/s]')
    ax.set_title('Fig. 3: STB family from (0, -0.15 m/s)', fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(_save(fig, plt, out_dir / 'repro_fig3.png'))
    # Fig. 4: five STB trajectories.
    fig, ax = plt.subplots(figsize=(5.0, 3.8), dpi=75)
    for i, sv in enumerate(res['fig4']):
        _t, s, _tau = trajectory(sv.state, PAPER, sv.primitive)
        ax.plot(s[:, 0], s[:, 1], color=f'C{i}', lw=1.3,
                label=f'{sv.state[:2]}, T = {sv.primitive.T:.3f} s')
        ax.plot(s[0, 0], s[0, 1], '*', color=f'C{i}', ms=9)
        ax.plot(s[-1, 0], s[-1, 1], 's', color=f'C{i}', ms=5)
    _orbit(ax, w, 0.08)
    ax.set_xlabel('x [m]')
    ax.set_ylabel(r'$\dot x$ [m/s]')
    ax.set_title('Fig. 4: five STB recoveries (our initial states)', fontsize=9)
    ax.legend(fontsize=6)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(_save(fig, plt, out_dir / 'repro_fig4.png'))
    # Fig. 5: (a) family, (b) torque, rate, angle.
    r5 = res['fig5']
    fig, axes = plt.subplots(1, 2, figsize=(8.6, 3.8), dpi=75)
    ax = axes[0]
    for T in r5['family']:
        _t, s, _tau = trajectory(FIG5_STATE, PAPER, fixed_atb(FIG5_STATE, PAPER, T), 120)
        ax.plot(s[:, 0], s[:, 1], color='tab:blue', lw=0.6, ls='--')
    ax.plot(r5['finals'][:, 0], r5['finals'][:, 1], 'o-', color='tab:blue', ms=3, lw=1.0,
            label='end states, T = 0.47-0.53 s')
    sv = r5['solved']
    _t, s, _tau = trajectory(FIG5_STATE, PAPER, sv.primitive)
    ax.plot(s[:, 0], s[:, 1], color='tab:red', lw=1.8, label=f'ours T = {sv.primitive.T:.4f} s')
    span = 1.3 * float(np.max(np.abs(r5['finals'][:, 0])))
    _orbit(ax, w, span)
    ax.set_xlim(-span, span)
    ax.set_xlabel('x [m]')
    ax.set_ylabel(r'$\dot x$ [m/s]')
    ax.set_title(r'Fig. 5a: ATB family, $\theta_0=0$, $\dot\theta_0=1$ rad/s', fontsize=9)
    ax.legend(fontsize=6)
    ax.grid(alpha=0.3)
    t, s, tau = trajectory(FIG5_STATE, PAPER, sv.primitive, 400)
    ax = axes[1]
    ax.plot(t, tau / PAPER.tau_max, color='k', lw=1.2, label=r'$\tau/\tau_{max}$')
    ax.plot(t, s[:, 3], color='tab:green', lw=1.2, label=r'$\dot\theta$ [rad/s]')
    ax.plot(t, s[:, 2], color='tab:purple', lw=1.2, label=r'$\theta$ [rad]')
    for when in sv.primitive.switch_times():
        ax.axvline(when, color='0.5', ls=':', lw=0.8)
    ax.set_xlabel('t [s] (dotted: aT, bT, T)')
    ax.set_title(f'Fig. 5b: T = {sv.primitive.T:.4f} s, a = {sv.primitive.a:.4f}, '
                 f'b = {sv.primitive.b:.4f}', fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(_save(fig, plt, out_dir / 'repro_fig5.png'))
    # Fig. 6: six UTB recoveries, phase portrait + torque, rate, angle.
    fig, axes = plt.subplots(1, 4, figsize=(12.0, 3.4), dpi=70)
    for i, sv in enumerate(res['fig6']):
        t, s, tau = trajectory(sv.state, PAPER, sv.primitive, 300)
        c = f'C{i}'
        axes[0].plot(s[:, 0], s[:, 1], color=c, lw=1.2, label=f'{i + 1}: case {sv.case}')
        axes[0].plot(s[0, 0], s[0, 1], '*', color=c, ms=8)
        axes[0].plot(s[-1, 0], s[-1, 1], 's', color=c, ms=4)
        axes[1].plot(t, tau, color=c, lw=1.0)
        axes[2].plot(t, s[:, 3], color=c, lw=1.0)
        axes[3].plot(t, s[:, 2], color=c, lw=1.0)
    _orbit(axes[0], w, 0.03)
    axes[0].set_xlim(-0.03, 0.03)
    axes[0].legend(fontsize=6)
    for ax, label in zip(axes, (r'$\dot x$ [m/s] vs x [m]', r'$\tau$ [N m]',
                                r'$\dot\theta$ [rad/s]', r'$\theta$ [rad]')):
        ax.set_title(label, fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes[1:]:
        ax.set_xlabel('t [s]')
    fig.suptitle('Fig. 6: UTB from the six listed initial states', fontsize=9)
    fig.tight_layout()
    paths.append(_save(fig, plt, out_dir / 'repro_fig6.png'))
    return paths


def _save(fig, plt, path):
    try:
        fig.savefig(path)
    finally:
        plt.close(fig)
    return shrink_png(path)


def shrink_png(path, colours=64):
    """Re-write a PNG with an adaptive palette (keeps docs/img small); return the path."""
    from PIL import Image
    with Image.open(path) as img:
        small = img.convert('RGB').quantize(colors=colours, method=Image.Quantize.FASTOCTREE)
    small.save(path, optimize=True)
    return Path(path)


# ----------------------------------------------------------------------------- SEA simulation


def robot_predictions():
    """Model-predicted T, a, b, peak pitch of the section-5 pushes (nominal and identified)."""
    from hip_reflex.control.control_defaults import IDENTIFIED
    from hip_reflex.eval.evaluation import PAPER_SCENARIOS
    from hip_reflex.model.robot_model import RobotModel
    models = {'nominal': RobotModel().lipfm_params(), 'identified': IDENTIFIED}
    rows = {}
    for name, sc in PAPER_SCENARIOS.items():
        state = (sc.dx, sc.dx_dot, sc.pitch, sc.dtheta_dot)
        rows[name] = {label: solve(state, p) for label, p in models.items()}
    return rows, models


def _episode(result, scenario_name, label, omega, plan=None):
    from hip_reflex.eval.episode import Episode
    from hip_reflex.eval.evaluation import PAPER_SCENARIOS
    sc = PAPER_SCENARIOS[scenario_name]
    ep = Episode(scenario=scenario_name, controller=COLOUR_KEY[label],
                 push=sc,
                 omega=omega, plan=plan, fell=result.fallen)
    tr = result.truth
    ep.set_truth(result.time, tr[:, 0], tr[:, 1], tr[:, 2], tr[:, 3], np.zeros(len(result.time)))
    ep.set_commands(result.time, result.tau)
    return ep


def simulate(seeds, duration, out_dir: Path, pictures=True, log=print):
    """Run the section-5 scenarios on the SEA plant; return per-scenario results."""
    from hip_reflex.control.control_defaults import IDENTIFIED
    from hip_reflex.eval.demo import render_snapshots
    from hip_reflex.eval.episode import PlanInfo
    from hip_reflex.eval.evaluation import controller_config, PAPER_SCENARIOS, run_episode
    from hip_reflex.eval.plots import phase_portrait, time_series
    from sim_bridge.config import SimConfig
    from sim_bridge.plant import BipedPlant
    predicted, _models = robot_predictions()
    sea_config, ideal_config = SimConfig(), SimConfig(actuator_mode='ideal')
    plant = BipedPlant(sea_config)  # for the snapshot replays only
    results = {}
    try:
        for name, labels in PLAN.items():
            sc = PAPER_SCENARIOS[name]
            results[name] = {}
            seed0 = {}
            runs_of = [(lb, sea_config, lb) for lb in labels]
            runs_of += [(lb, ideal_config, lb + ' (ideal)') for lb in IDEAL[name]]
            for label, on, key in runs_of:
                controller, changes = CONTROLLERS[label]
                cfg = controller_config(controller, **changes)
                runs = []
                for seed in seeds:
                    t0 = time.perf_counter()
                    # A fresh plant per episode: a reused one carries history
                    # (contact state) that flips marginal episodes.
                    with BipedPlant(on) as fresh:
                        r = run_episode(cfg, sc, duration=duration, seed=seed, plant=fresh)
                    runs.append({'seed': seed, 'fell': bool(r.fallen),
                                 'recovery_time': r.recovery_time,
                                 'peak_pitch': float(r.peak_pitch),
                                 'peak_tau': float(np.max(np.abs(r.tau))),
                                 'wall': time.perf_counter() - t0})
                    if seed == seeds[0] and on is sea_config:
                        seed0[label] = r
                results[name][key] = summarise(runs)
                s = results[name][key]
                log(f'{name:4s} {key:27s} recovered {s["recovered"]}/{s["n"]} '
                    f'falls {s["falls"]} median {_fmt(s["median"])} s '
                    f'peak pitch {s["peak_pitch_median"]:.3f} rad')
            if pictures:
                prim = predicted[name]['identified'].primitive
                plan = PlanInfo(prim.kind, 0.0, prim.T, prim.a, prim.b)
                eps = [_episode(seed0[lb], name, lb, IDENTIFIED.omega,
                                plan if lb == 'open_loop_paper' or (
                                    lb == 'open_loop' and 'open_loop_paper' not in labels)
                                else None)
                       for lb in labels if lb != 'pratt']
                names = [lb for lb in labels if lb != 'pratt']
                shrink_png(phase_portrait(
                    eps, out_dir / f'repro_sea_{name.lower()}_phase.png',
                    title=f'{name} push on the SEA biped (seed {seeds[0]})', labels=names))
                shrink_png(time_series(
                    eps, out_dir / f'repro_sea_{name.lower()}_series.png',
                    title=f'{name}: dotted/dashed = model primitive aT, bT, T', labels=names))
                strips = ('closed_loop', 'open_loop') if name == 'STB' else ('closed_loop',)
                for lb in strips:
                    ep = _episode(seed0[lb], name, lb, IDENTIFIED.omega)
                    path = render_snapshots(ep, plant,
                                            out_dir / f'repro_strip_{name.lower()}_{lb}.png',
                                            STRIP_INTERVAL[name])
                    if path is not None:
                        shrink_png(path, colours=32)
    finally:
        plant.close()
    return results


def summarise(runs):
    """Median / worst recovery time (inf for a fall or no recovery), counts, peak pitch."""
    times = [r['recovery_time'] if r['recovery_time'] is not None else math.inf for r in runs]
    return {'n': len(runs), 'recovered': sum(t < math.inf for t in times),
            'falls': sum(r['fell'] for r in runs), 'median': statistics.median(times),
            'worst': max(times), 'peak_pitch_median': statistics.median(
                r['peak_pitch'] for r in runs),
            'peak_tau_max': max(r['peak_tau'] for r in runs), 'runs': runs}


def _fmt(value, digits=3):
    if value is None or (isinstance(value, float) and math.isinf(value)):
        return '∞'
    return f'{value:.{digits}f}'


# ----------------------------------------------------------------------------- tables


def model_tables(res) -> str:
    """Markdown of the pure-model part."""
    lines = []
    f3 = res['fig3']
    p = f3['solved'].primitive
    lines += ['| figure | quantity | paper | ours | check |', '|---|---|---|---|---|',
              f'| 3 | T_STB from (0, −0.15 m/s) [s] | {f3["paper_T"]} | {p.T:.4f} (a = {p.a}, '
              f'b = {p.b}) | closed form {f3["closed_form_T"]:.4f}; end error '
              f'{f3["solved"].end_error:.1e} |']
    f5 = res['fig5']
    p = f5['solved'].primitive
    lines += [f'| 5 | T_ATB, θ̇0 = 1 rad/s, J = 0.8 [s] | {f5["paper_T"]} | {p.T:.4f} '
              f'(a = {p.a:.4f}, b = {p.b:.4f}, sgn {p.sign:+d}) | solve_ivp end: max(abs(S), '
              f'abs(θ), abs(θ̇)) = {f5["ivp_error"]:.1e}; the paper\'s T leaves S = '
              f'{f5["paper_end_s"]:+.4f} m/s; T = 0.658 s needs J = '
              f'{f5["inertia_for_paper_T"]:.3f} kg m² |', '']
    lines += ['Fig. 4 (our five initial states):', '',
              '| x0 [m] | ẋ0 [m/s] | S0/Φ | T [s] | end error |', '|---|---|---|---|---|']
    for sv in res['fig4']:
        lines.append(f'| {sv.state[0]:g} | {sv.state[1]:g} | {sv.s0 / PAPER.phi:+.3f} | '
                     f'{sv.primitive.T:.4f} | {sv.end_error:.1e} |')
    lines += ['', 'Fig. 6 (the six listed states):', '',
              '| # | (x0, ẋ0, θ0, θ̇0) | S0 [m/s] | Table 1 case | sgn | T [s] | a | b | '
              'peak abs(θ) [rad] | end error |', '|---|---|---|---|---|---|---|---|---|---|']
    for i, sv in enumerate(res['fig6']):
        p = sv.primitive
        lines.append(f'| {i + 1} | {sv.state} | {sv.s0:+.4f} | {sv.case} | {p.sign:+d} | '
                     f'{p.T:.4f} | {p.a:.4f} | {p.b:.4f} | {sv.peak_pitch:.3f} | '
                     f'{sv.end_error:.1e} |')
    return '\n'.join(lines)


def model_lqr_recovery(state, params, duration=5.0, dt=0.001):
    """
    Recovery time [s] of the saturated tuned LQR on the exact LIPFM (zero-order hold at ``dt``).

    The same recovery test as the simulation (:func:`hip_reflex.eval.evaluation.recovery_time`):
    the paper's Fig. 12 vs 13 comparison inside its own model.
    """
    from hip_reflex import advance_constant_torque, as_state, lqr_torque
    from hip_reflex.control.control_defaults import tuned_gain
    from hip_reflex.eval.evaluation import recovery_time
    gain = tuned_gain(params)
    x = as_state(state)
    n = int(round(duration / dt))
    truth = np.empty((n, 4))
    for k in range(n):
        truth[k] = x.as_tuple()
        x = advance_constant_torque(x, params, lqr_torque(gain, x, params.tau_max), dt)
    return recovery_time(np.arange(n) * dt, truth, params.omega)


def robot_table() -> str:
    """Markdown of the model predictions for the section-5 robot."""
    rows, models = robot_predictions()
    lines = ['| push | model | S0/Φ | case | sgn | T [s] | a | b | peak abs(θ) [rad] | '
             'tuned LQR on the same model: recovery [s] | T / LQR |',
             '|---|---|---|---|---|---|---|---|---|---|---|']
    for name, by_model in rows.items():
        for label, sv in by_model.items():
            p = sv.primitive
            lqr = model_lqr_recovery(sv.state, models[label])
            lines.append(f'| {name} | {label} | {sv.s0 / models[label].phi:+.3f} | {sv.case} | '
                         f'{p.sign:+d} | {p.T:.4f} | {p.a:.4f} | {p.b:.4f} | '
                         f'{sv.peak_pitch:.3f} | {_fmt(lqr)} | {_fmt(p.T / lqr, 2)} |')
    return '\n'.join(lines)


def sea_table(results) -> str:
    """Markdown of the SEA results with ratios of medians to the tuned LQR."""
    lines = ['| push | controller | recovered | falls | median / worst recovery [s] | '
             'median / LQR (same actuators) | median peak abs(θ) [rad] | max abs(τ) [N m] |',
             '|---|---|---|---|---|---|---|---|']
    for name, by in results.items():
        for label, s in by.items():
            lqr = by['lqr (ideal)' if label.endswith('(ideal)') else 'lqr']['median']
            ratio = s['median'] / lqr if math.isfinite(s['median']) else math.inf
            lines.append(f'| {name} | {label} | {s["recovered"]}/{s["n"]} | {s["falls"]} | '
                         f'{_fmt(s["median"])} / {_fmt(s["worst"])} | {_fmt(ratio, 2)} | '
                         f'{s["peak_pitch_median"]:.3f} | {s["peak_tau_max"]:.1f} |')
    return '\n'.join(lines)


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, float) and math.isinf(obj):
        return None
    return obj


def main(argv=None) -> int:
    """Run the reproduction; print the tables."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    ap.add_argument('--quick', action='store_true', help='one seed, no pictures of the SEA part')
    ap.add_argument('--seeds', type=int, default=7, help='sensor-noise seeds 0..N-1 (default 7)')
    ap.add_argument('--duration', type=float, default=4.0, help='SEA episode length [s]')
    ap.add_argument('--out', default='docs/img', help='directory of the PNGs')
    ap.add_argument('--model-only', action='store_true', help='skip the SEA simulation')
    ap.add_argument('--json', help='also write the SEA numbers as JSON here')
    args = ap.parse_args(argv)
    if args.seeds < 1:
        raise ValueError(f'--seeds must be >= 1, got {args.seeds!r}')
    out_dir = Path(args.out)
    t0 = time.perf_counter()
    res = pure_model()
    draw_model(res, out_dir)
    print('## pure model (paper parameters)\n')
    print(model_tables(res))
    print('\n## section-5 robot, model predictions\n')
    print(robot_table())
    print(f'\n(pure model: {time.perf_counter() - t0:.1f} s)', file=sys.stderr)
    if args.model_only:
        return 0
    seeds = [0] if args.quick else list(range(args.seeds))
    results = simulate(seeds, args.duration, out_dir, pictures=not args.quick,
                       log=lambda s: print(s, file=sys.stderr))
    print(f'\n## SEA simulation, seeds {seeds[0]}-{seeds[-1]}\n')
    print(sea_table(results))
    if args.json:
        Path(args.json).write_text(json.dumps(_jsonable(results), indent=1))
    print(f'\n(total: {time.perf_counter() - t0:.1f} s)', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
