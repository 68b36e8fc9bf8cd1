"""The place-value association as the plastic projection ``place_cells->amygdala``: it can be
lesioned while the place cells fire, its learning can be switched off in a window, and its
learnt weights are recorded (issue 11, item 4)."""

import numpy as np
import pytest

from neurorat.circuits.plasticity import RewardMax
from neurorat.experiments.calibration import calibrated
from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment
from neurorat.experiments.plus_maze.metrics import plus_maze_metrics
from neurorat.models.rat import RatBrain
from neurorat.models.rat import amygdala as amy
from neurorat.runtime.recording import Recording

WINDOW = (3500, 5000)  # control steps, inside training
CONDITIONS = [
    "sham",
    "place_cells->amygdala",
    f"learning(place_cells->amygdala)@{WINDOW[0]}:{WINDOW[1]}steps",
]
SEED = 2  # a development seed that learns inside WINDOW (at step 4939)


def test_the_association_is_a_plastic_projection_of_the_brain():
    brain = calibrated(RatBrain())
    p = brain.circuit.projections[amy.PLACE_VALUE]
    assert (p.source, p.modulator) == ("place_cells", "reward_size")
    assert isinstance(p.rule, RewardMax) and p.plastic
    assert brain.circuit.populations[p.target].area == "amygdala"
    assert p.weight.shape == (1, brain.config.capacity) and not p.weight.any()
    for lesion in CONDITIONS[1:]:
        brain.resolve(lesion)  # both names resolve
    state = brain.initial_state(np.zeros(2, np.uint32))
    assert state.place_value.shape == (brain.config.capacity,)


@pytest.fixture(scope="module")
def runs():
    ds = PlusMazeExperiment("kinematic").run_batch([SEED], CONDITIONS, recording=Recording())
    return {c: ds.isel(condition=i, seed=0) for i, c in enumerate(CONDITIONS)}


@pytest.mark.slow
def test_projection_lesion_removes_the_association_while_place_cells_fire(runs):
    sham, cut = runs["sham"], runs["place_cells->amygdala"]
    first_reward = int(np.flatnonzero(sham.reward.values > 0)[0])
    # identical until the association would first be used; the place cells keep firing
    np.testing.assert_array_equal(
        cut.place_cells.values[: first_reward + 1], sham.place_cells.values[: first_reward + 1]
    )
    stage = cut.stage.values
    for name in ("pretraining", "training", "recall"):
        assert float(cut.place_cells.values[stage == name].max()) > 0.9
    # the amygdala's values of the lit stimuli stay at the un-associated (pre-training) level
    naive = float(sham.amygdala.values[stage == "pretraining"].max())
    assert float(cut.amygdala.values[stage == "recall"].max()) == pytest.approx(naive)
    assert float(sham.amygdala.values[stage == "recall"].max()) > 5 * naive
    assert plus_maze_metrics(sham)["recall_order"] == [7, 5, 3, 1]
    assert plus_maze_metrics(cut)["recall_order"] != [7, 5, 3, 1]


@pytest.mark.slow
def test_learning_window_stops_learning_only_inside_the_window(runs):
    sham = runs["sham"].learnt_place_value.values
    windowed = runs[CONDITIONS[2]].learnt_place_value.values
    begin, end = WINDOW
    inside = slice(begin, end - 1)
    assert np.any(sham[inside] != sham[begin])  # the sham learns in the window ...
    assert np.all(windowed[inside] == windowed[begin])  # ... the lesioned brain does not
    np.testing.assert_array_equal(windowed[:begin], sham[:begin])  # before: the same learning
    assert np.any(windowed[end:] != windowed[end - 1])  # after: it learns again


@pytest.mark.slow
def test_learnt_weights_are_in_the_recording(runs, tmp_path):
    import xarray as xr

    for ds in runs.values():
        np.testing.assert_array_equal(ds.place_value.values, ds.learnt_place_value.values[-1])
    path = tmp_path / "recording.nc"
    runs["sham"].to_netcdf(path)
    with xr.open_dataset(path) as back:
        assert back.place_value.dims == ("cell",)
        assert "place_cells->amygdala" in back.place_value.attrs["long_name"]
        assert int((back.place_value > 0).sum()) == plus_maze_metrics(runs["sham"])["value_places"]
