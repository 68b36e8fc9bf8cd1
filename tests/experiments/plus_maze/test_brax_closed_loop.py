"""The brain drives the Brax (MJX) rat: a short protocol stays physical and gets somewhere."""

import numpy as np
import pytest

from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment, PlusMazeProtocol
from neurorat.experiments.plus_maze.metrics import visits
from neurorat.runtime.recording import Recording

pytestmark = pytest.mark.slow


def test_brain_drives_the_brax_rat():
    experiment = PlusMazeExperiment("brax", protocol=PlusMazeProtocol(300, 100, 100))
    ds = experiment.run(0, recording=Recording(variables="metrics"))
    pose = np.stack([ds.x.values, ds.y.values, ds.yaw.values])
    assert np.all(np.isfinite(pose))
    travelled = np.sum(np.hypot(np.diff(ds.x.values), np.diff(ds.y.values)))
    assert travelled > 1.0  # metres: it goes down an arm and back at least
    assert len(visits(ds)) >= 1  # and reaches a lit arm end within 15 s of pre-training
    # the rat stays inside the maze walls (bumper radius 0.06 m, arms 0.40 m wide)
    maze = experiment.env.maze
    inside = np.minimum(np.abs(ds.x.values), np.abs(ds.y.values)) <= maze.arm_width / 2
    assert inside.all()
