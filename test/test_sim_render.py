"""Rendering (TinyRenderer, headless) and the snapshot strip PNG."""

import numpy as np
import pytest

from sim_bridge.plant import BipedPlant, PlantInputError
from sim_bridge.snapshot import (record_strip, save_png, SnapshotError, SnapshotRecorder,
                                 tile_frames)

pytestmark = pytest.mark.sim


@pytest.fixture(scope='module')
def plant():
    with BipedPlant() as p:
        yield p


def test_render_is_non_blank_and_shows_the_pose(plant):
    plant.reset()
    img = plant.render(96, 128)
    assert img.shape == (128, 96, 3) and img.dtype == np.uint8
    assert img.std() > 10.0  # not a flat colour
    # The trunk is blue-ish (rgba 0.25 0.45 0.8) somewhere in the middle.
    blue = (img[:, :, 2].astype(int) - img[:, :, 0] > 60) & (img[:, :, 1] < 120)
    assert blue.sum() > 50
    plant.reset(theta=0.7)
    tilted = plant.render(96, 128)
    assert np.abs(tilted.astype(int) - img.astype(int)).sum() > 1000


def test_render_rejects_bad_size(plant):
    with pytest.raises(PlantInputError, match='width'):
        plant.render(0, 100)
    with pytest.raises(PlantInputError, match='height'):
        plant.render(100, 2.5)


def test_tile_frames_layout():
    frames = [np.full((4, 3, 3), i, dtype=np.uint8) for i in range(5)]
    out = tile_frames(frames, columns=2, gap=1, background=200)
    assert out.shape == (3 * 4 + 2, 2 * 3 + 1, 3)
    assert out[0, 0, 0] == 0 and out[0, 4, 0] == 1 and out[5, 0, 0] == 2
    assert out[0, 3, 0] == 200  # gap column
    assert out[10, 4, 0] == 200  # unused cell
    with pytest.raises(SnapshotError, match=r'frames\[1\]'):
        tile_frames([frames[0], np.zeros((2, 2, 3), np.uint8)])
    with pytest.raises(SnapshotError, match='empty'):
        tile_frames([])


def test_snapshot_strip_png_has_the_expected_size(plant, tmp_path):
    from matplotlib import image as mpl_image
    plant.reset(x_dot=0.05)
    base = plant.standing_efforts
    path = record_strip(plant, lambda obs: base, duration=0.2, interval=0.05,
                        path=tmp_path / 'strip.png', width=40, height=60)
    # Frames at t = 0, 0.05, 0.10, 0.15, 0.20 -> 5 frames side by side.
    img = mpl_image.imread(str(path))
    assert img.shape[:2] == (60, 5 * 40)
    assert img[..., :3].std() > 0.02


def test_recorder_interval_and_save(plant, tmp_path):
    plant.reset()
    rec = SnapshotRecorder(0.01, 32, 24)
    rec.capture_due(plant)
    for _ in range(30):
        plant.step(plant.standing_efforts)
        rec.capture_due(plant)
    np.testing.assert_allclose(rec.times, [0.0, 0.01, 0.02, 0.03], atol=1e-9)
    out = save_png(rec.strip(columns=2), tmp_path / 'sub' / 'grid.png')
    assert out.exists() and out.stat().st_size > 100
    with pytest.raises(SnapshotError, match='interval'):
        SnapshotRecorder(0.0)
