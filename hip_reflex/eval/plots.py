"""
Pictures of push-recovery episodes, like the paper's figures (matplotlib, Agg).

- :func:`phase_portrait`: x against x_dot with the stable orbit
  ``x_dot = -omega x`` (paper Figs. 3-6, 8a, 10a, 12a, 13a), the start of
  each trajectory marked with a circle and its end with a square;
- :func:`time_series`: hip torque, trunk rate and trunk angle against time
  (Figs. 8b, 10b, 12b, 13b) with the primitive's switching times ``aT``,
  ``bT`` and its end ``T`` as dashed vertical lines.

Each takes one or several :class:`hip_reflex.eval.episode.Episode` (several are
drawn over each other, one colour per controller) and writes a PNG.
matplotlib is imported only when a picture is drawn.
"""

from pathlib import Path
from typing import Sequence

from hip_reflex.errors import InvalidInput
import numpy as np

#: One colour per controller key (others cycle through the default palette).
COLOURS = {'closed_loop': 'tab:green', 'primitive_lqr': 'tab:blue', 'lqr': 'tab:orange',
           'pratt': 'tab:purple'}


class PlotError(InvalidInput):
    """Nothing to draw, or a bad output path."""


def _pyplot():
    try:
        import matplotlib
        matplotlib.use('Agg', force=False)
        from matplotlib import pyplot
    except ImportError as exc:  # pragma: no cover - environment dependent
        raise ImportError('hip_reflex.eval.plots needs matplotlib: '
                          'pip install matplotlib') from exc
    return pyplot


def _check(episodes, path) -> Path:
    if not episodes:
        raise PlotError('no episodes to draw')
    if not any(e.t.size for e in episodes):
        raise PlotError('the episodes have no ground-truth samples')
    path = Path(path)
    if path.suffix.lower() != '.png':
        raise PlotError(f'pictures are written as PNG, got {str(path)!r}')
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def _colour(episode, index: int) -> str:
    return COLOURS.get(episode.controller, f'C{index % 10}')


def phase_portrait(episodes: Sequence, path, title: str = '', labels=None) -> Path:
    """
    Draw x [m] against x_dot [m/s] with the stable orbit x_dot = -omega x.

    Parameters
    ----------
    episodes : sequence of Episode
        Drawn over each other (episodes without samples are left out).
    path : str or Path
        The PNG to write.
    title : str
        Figure title.
    labels : sequence of str, optional
        Legend entries (default the controller keys).

    Returns
    -------
    Path

    """
    path = _check(episodes, path)
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.2, 4.2), dpi=110)
    try:
        xs = np.concatenate([e.x for e in episodes if e.t.size] + [np.zeros(1)])
        span = max(float(np.max(np.abs(xs))), 1e-3) * 1.3
        orbit_x = np.linspace(-span, span, 50)
        omega = episodes[0].omega
        ax.plot(orbit_x, -omega * orbit_x, color='0.55', lw=1.0, ls='--',
                label=r'stable orbit $\dot x = -\omega x$')
        for i, e in enumerate(episodes):
            if not e.t.size:
                continue
            colour = _colour(e, i)
            label = labels[i] if labels is not None else e.controller
            ax.plot(e.x, e.x_dot, color=colour, lw=1.4, label=label)
            ax.plot(e.x[0], e.x_dot[0], 'o', color=colour, ms=6, mfc='white')
            ax.plot(e.x[-1], e.x_dot[-1], 's', color=colour, ms=6)
            if e.fell:
                ax.plot(e.x[-1], e.x_dot[-1], 'x', color='red', ms=10, mew=2)
        ax.axhline(0.0, color='0.85', lw=0.8)
        ax.axvline(0.0, color='0.85', lw=0.8)
        ax.set_xlim(-span, span)
        ax.set_xlabel('x [m] (CoM relative to the foot)')
        ax.set_ylabel(r'$\dot x$ [m/s]')
        ax.set_title(title or 'phase portrait (o start, square end)', fontsize=10)
        ax.legend(fontsize=7, loc='best')
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(path)
    finally:
        plt.close(fig)
    return path


def time_series(episodes: Sequence, path, title: str = '', labels=None) -> Path:
    """
    Draw hip torque [N m], trunk rate [rad/s] and trunk angle [rad] against time.

    The primitive's switching times (``aT``, ``bT``) and end (``T``) of each
    episode with a plan are dashed vertical lines in the episode's colour.

    Returns
    -------
    Path

    """
    path = _check(episodes, path)
    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(6.4, 6.0), dpi=110, sharex=True)
    try:
        for i, e in enumerate(episodes):
            if not e.t.size:
                continue
            colour = _colour(e, i)
            label = labels[i] if labels is not None else e.controller
            if e.tau.size:
                axes[0].step(e.command_t, e.tau, where='post', color=colour, lw=1.1,
                             label=label)
            axes[1].plot(e.t, e.theta_dot, color=colour, lw=1.2, label=label)
            axes[2].plot(e.t, e.theta, color=colour, lw=1.2, label=label)
            if e.plan is not None:
                for k, when in enumerate(e.plan.switch_times()):
                    for ax in axes:
                        ax.axvline(when, color=colour, lw=0.8, ls=':' if k < 2 else '--',
                                   alpha=0.8)
        axes[0].set_ylabel(r'hip torque $\tau$ [N m]')
        axes[1].set_ylabel(r'$\dot\theta$ [rad/s]')
        axes[2].set_ylabel(r'$\theta$ [rad]')
        axes[2].set_xlabel('time from the push [s]  (dotted: aT, bT; dashed: T)')
        for ax in axes:
            ax.grid(alpha=0.3)
            ax.axhline(0.0, color='0.8', lw=0.8)
        axes[0].legend(fontsize=7, loc='upper right')
        axes[0].set_title(title or 'hip torque, trunk rate and trunk angle', fontsize=10)
        fig.tight_layout()
        fig.savefig(path)
    finally:
        plt.close(fig)
    return path
