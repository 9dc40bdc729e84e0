"""
Snapshot strips: frames at a fixed interval tiled into one PNG.

Like the paper's Figs. 7, 9 and 11 (time-elapsed snapshots, left to right at
0.08 s or 0.05 s intervals). Frames come from ``BipedPlant.render`` (PyBullet's
TinyRenderer, works headless). Writing the PNG needs matplotlib (Pillow).
"""

from pathlib import Path
from typing import Callable, List, Optional, Sequence

import numpy as np
from sim_bridge.errors import InvalidSimInput


class SnapshotError(InvalidSimInput):
    """Bad frames or strip parameters."""


def tile_frames(frames: Sequence[np.ndarray], columns: Optional[int] = None,
                gap: int = 0, background: int = 255) -> np.ndarray:
    """
    Tile equally sized RGB frames row-major into one image.

    Parameters
    ----------
    frames : sequence of (H, W, 3) uint8 arrays
        In time order (left to right, then top to bottom).
    columns : int, optional
        Frames per row; default all in one row.
    gap : int
        Pixels of ``background`` between frames.
    background : int
        Grey level of the gaps and of unused cells.

    Returns
    -------
    numpy.ndarray
        (rows*H + (rows-1)*gap, cols*W + (cols-1)*gap, 3) uint8.

    """
    if len(frames) == 0:
        raise SnapshotError('frames is empty')
    first = np.asarray(frames[0])
    if first.ndim != 3 or first.shape[2] != 3:
        raise SnapshotError(f'frames must be (H, W, 3) images, got shape {first.shape}')
    for i, f in enumerate(frames):
        if np.asarray(f).shape != first.shape:
            raise SnapshotError(
                f'frames[{i}] has shape {np.asarray(f).shape}, expected {first.shape}')
    n = len(frames)
    cols = n if columns is None else int(columns)
    if cols < 1:
        raise SnapshotError(f'columns must be >= 1, got {columns!r}')
    if gap < 0:
        raise SnapshotError(f'gap must be >= 0, got {gap!r}')
    cols = min(cols, n)
    rows = -(-n // cols)
    h, w, _ = first.shape
    out = np.full((rows * h + (rows - 1) * gap, cols * w + (cols - 1) * gap, 3),
                  background, dtype=np.uint8)
    for i, f in enumerate(frames):
        r, c = divmod(i, cols)
        y, x = r * (h + gap), c * (w + gap)
        out[y:y + h, x:x + w] = np.asarray(f, dtype=np.uint8)
    return out


def save_png(image: np.ndarray, path) -> Path:
    """Write an (H, W, 3) uint8 image as PNG; return the path."""
    try:
        import matplotlib
        matplotlib.use('Agg', force=False)
        from matplotlib import image as mpl_image
    except ImportError as exc:  # pragma: no cover - environment dependent
        raise ImportError('writing PNGs needs matplotlib: pip install matplotlib') from exc
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mpl_image.imsave(str(path), np.asarray(image, dtype=np.uint8), format='png')
    return path


class SnapshotRecorder:
    """
    Capture a frame every ``interval`` seconds of simulated time.

    Call :meth:`capture_due` after each step (and once after reset); frames
    are taken at t = 0, interval, 2 interval, ...

    Parameters
    ----------
    interval : float
        [s] between frames (paper: 0.08 s for Figs. 7 and 11, 0.05 s for Fig. 9).
    width, height : int
        Frame size [px].

    """

    def __init__(self, interval: float, width: int = 160, height: int = 240):
        if not np.isfinite(interval) or interval <= 0.0:
            raise SnapshotError(f'interval must be > 0, got {interval!r}')
        self.interval = float(interval)
        self.width = int(width)
        self.height = int(height)
        self.frames: List[np.ndarray] = []
        self.times: List[float] = []
        self._next = 0.0

    def capture_due(self, plant) -> bool:
        """Render a frame if the plant's time reached the next capture time."""
        eps = 0.25 * plant.time_step
        if plant.time + eps < self._next:
            return False
        self.frames.append(plant.render(self.width, self.height))
        self.times.append(plant.time)
        self._next += self.interval
        return True

    def strip(self, columns: Optional[int] = None, gap: int = 0) -> np.ndarray:
        """Return the tiled image of the captured frames."""
        return tile_frames(self.frames, columns=columns, gap=gap)

    def save(self, path, columns: Optional[int] = None, gap: int = 0) -> Path:
        """Write the strip PNG; return the path."""
        return save_png(self.strip(columns, gap), path)


def record_strip(plant, controller: Callable, duration: float, interval: float, path,
                 width: int = 160, height: int = 240, columns: Optional[int] = None) -> Path:
    """
    Run ``controller(observation) -> efforts`` for ``duration`` and save a strip.

    The plant is stepped from its current state; frames every ``interval``.
    Stops early if the robot falls (the last frame shows it).
    """
    if not np.isfinite(duration) or duration <= 0.0:
        raise SnapshotError(f'duration must be > 0, got {duration!r}')
    rec = SnapshotRecorder(interval, width, height)
    obs = plant.observe()
    rec.capture_due(plant)
    for _ in range(int(round(duration / plant.time_step))):
        obs = plant.step(controller(obs))
        rec.capture_due(plant)
        if obs.truth.fallen:
            rec.frames.append(plant.render(width, height))
            break
    return rec.save(path, columns=columns)
