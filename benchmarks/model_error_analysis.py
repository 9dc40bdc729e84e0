"""
Why a fixed LQR gain cannot cover +-20 % model error (docs/robustness.md section 2.1).

An independent, linear computation (no simulator, no hip_reflex controller
code beyond the LQR design): the identified LIPFM with the mass, trunk inertia
and CoM height of the *robot* off by the factors ``(c_m, c_J, c_z)`` drawn
uniformly in ``[0.8, 1.2]^3`` (the Monte Carlo's box), the estimator's ``x``
scaled by ``1/s`` (``s = (z0 c_z - r) / (z0 - r)``, :mod:`hip_reflex.eval.faults`),
1 kHz zero-order hold (``scipy.linalg.expm``) and a command delay of 3 ticks
(the SEA) plus the 1-5 ticks of sensing delay.  For a gain ``K`` it reports

* the share of draws whose closed loop is unstable (spectral radius > 1),
* the recovery rate of CoM pushes of 0.5 and 0.8 of the reflex's fault-free
  limit (saturated at 20 N m, the recovery test of hip_reflex.eval.recovery for 0.5 s within 4 s),

for the tuned gain, for gains designed to be robust (the best worst-case decay
over the box's corners found by Nelder-Mead on the LQR weights), and for the
LQR re-designed on each draw's true torque gains (what online identification
can reach).

    PYTHONPATH=. .venv/bin/python benchmarks/model_error_analysis.py [--draws 300]
"""

import argparse
import math

from hip_reflex.control.control_defaults import IDENTIFIED, lqr_gain, tuned_gain, TUNED_Q, TUNED_R
from hip_reflex.model.lipfm import LipfmParams
import numpy as np
from scipy.linalg import expm
from scipy.optimize import minimize

DT = 0.001  # [s]
FOOT_RADIUS = 0.02  # [m] (RobotModel().foot_radius)
SEA_TICKS = 3  # effective SEA lag [ticks] (control_defaults.IDENTIFIED_DELAY)
LIMIT = 0.2687  # [m/s] the reflex's fault-free limit (docs/robustness.md)


def draw_box(n, seed):
    """Return ``(factors (n, 3) as (c_m, c_z, c_J), delays (n,) [ticks])``; corners first."""
    rng = np.random.default_rng(seed)
    factors = rng.uniform(0.8, 1.2, (n, 3))
    corners = [(a, b, c) for a in (0.8, 1.2) for b in (0.8, 1.2) for c in (0.8, 1.2)]
    factors[:len(corners)] = corners
    return factors, SEA_TICKS + rng.integers(1, 6, n)


def plant(cm, cz, cj, p=IDENTIFIED):
    """Return ``(F, G, s)``: ZOH step of the true LIPFM and the estimator's x scale."""
    m, z, inertia = p.mass * cm, p.com_height * cz, p.inertia * cj
    a = np.array([[0, 1, 0, 0], [p.gravity / z, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 0.0]])
    b = np.array([0.0, -1.0 / (m * z), 0.0, 1.0 / inertia])
    big = expm(np.block([[a, b[:, None]], [np.zeros((1, 5))]]) * DT)
    return big[:4, :4], big[:4, 4], (z - FOOT_RADIUS) / (p.com_height - FOOT_RADIUS)


def spectral_radius(gain, f, g, s, delay):
    """Spectral radius of the sampled closed loop with a ``delay``-tick command buffer."""
    n = 4 + delay
    acl = np.zeros((n, n))
    acl[:4, :4] = f
    acl[:4, n - 1] = g  # the oldest buffered command is applied
    acl[4, :4] = -np.asarray(gain) * np.array([1 / s, 1 / s, 1.0, 1.0])
    for i in range(1, delay):
        acl[4 + i, 3 + i] = 1.0
    return float(max(abs(np.linalg.eigvals(acl))))


def recovery(gains, plants, delays, x_dot0, seconds=4.0, hold=0.5):
    """Recovered share of a CoM push ``x_dot0`` (gains: one per draw, shape (n, 4))."""
    f = np.array([p[0] for p in plants])
    g = np.array([p[1] for p in plants])
    scale = np.array([[1 / p[2], 1 / p[2], 1.0, 1.0] for p in plants])
    n = len(plants)
    state = np.zeros((n, 4))
    state[:, 1] = x_dot0
    buffer = np.zeros((n, delays.max() + 1))
    rows = np.arange(n)
    fell = np.zeros(n, bool)
    since = np.full(n, np.nan)
    omega = IDENTIFIED.omega
    for k in range(int(seconds / DT)):
        tau = np.clip(-np.einsum('ni,ni->n', state * scale, gains), -20.0, 20.0)
        buffer = np.roll(buffer, 1, axis=1)
        buffer[:, 0] = tau
        state = np.einsum('nij,nj->ni', f, state) + g * buffer[rows, delays][:, None]
        fell |= np.abs(state[:, 2]) > 1.4
        ok = ((np.abs(omega * state[:, 0] + state[:, 1]) < 0.01)
              & (np.abs(state[:, 2]) < 0.01) & (np.abs(state[:, 3]) < 0.05))
        t = (k + 1) * DT
        since = np.where(ok, np.where(np.isnan(since), t, since), np.nan)
    return float(np.mean(~fell & ~np.isnan(since) & (seconds - since >= hold)))


def robust_gain(corner_plants):
    """LQR weights maximising the worst decay rate over the corners (delay 8 ticks)."""
    def worst(z):
        try:
            gain = lqr_gain(IDENTIFIED, np.exp(z[:4]) * np.array(TUNED_Q), math.exp(z[4]))
        except ValueError:
            return 1e3
        rho = max(spectral_radius(gain, *cp, 8) for cp in corner_plants)
        return math.log(rho) / DT  # minus the decay rate [1/s]
    best = min((minimize(worst, np.array(start), method='Nelder-Mead',
                         options={'maxiter': 300, 'xatol': 1e-3, 'fatol': 1e-3})
                for start in ([2, 1, 0, 0, 0], [1, 0, 0, 0, 0], [3, 2, 1, 0, 0])),
               key=lambda r: r.fun)
    return lqr_gain(IDENTIFIED, np.exp(best.x[:4]) * np.array(TUNED_Q), math.exp(best.x[4])), \
        -best.fun


def main():
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--draws', type=int, default=300)
    parser.add_argument('--seed', type=int, default=7)
    args = parser.parse_args()
    factors, delays = draw_box(args.draws, args.seed)
    plants = [plant(*c) for c in factors]
    corners = [plant(a, b, c) for a in (0.8, 1.2) for b in (0.8, 1.2) for c in (0.8, 1.2)]
    robust, decay = robust_gain(corners)
    per_draw = []
    for (cm, cz, cj), (_, _, s) in zip(factors, plants):
        p = IDENTIFIED
        true = LipfmParams(mass=p.mass * cm * cz * s, com_height=p.com_height,
                           inertia=p.inertia * cj,
                           tau_max=p.tau_max)  # the true a, c in the estimator's coordinates
        per_draw.append(lqr_gain(true, TUNED_Q, TUNED_R))
    rows = [('tuned LQR (fixed)', np.tile(tuned_gain(), (args.draws, 1))),
            (f'robust fixed gain (worst corner decay {decay:.2f} 1/s)',
             np.tile(robust, (args.draws, 1))),
            ('LQR re-designed on the true a, c', np.array(per_draw))]
    print(f'{args.draws} draws (seed {args.seed}), delay 4-8 ticks\n')
    print('| gain | K | unstable | recovered at 0.5 limit | at 0.8 limit |')
    print('|---|---|---|---|---|')
    for name, gains in rows:
        unstable = np.mean([spectral_radius(k, *pl, int(d)) > 1.0
                            for k, pl, d in zip(gains, plants, delays)])
        shown = ', '.join(f'{v:.1f}' for v in gains[0]) if name != rows[2][0] else 'per draw'
        print(f'| {name} | {shown} | {unstable:.3f} | '
              f'{recovery(gains, plants, delays, 0.5 * LIMIT):.3f} | '
              f'{recovery(gains, plants, delays, 0.8 * LIMIT):.3f} |', flush=True)


if __name__ == '__main__':
    main()
