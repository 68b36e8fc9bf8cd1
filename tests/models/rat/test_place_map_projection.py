"""Place-cell recruitment as the plastic projection ``parahippocampus->place_cells``: its
weights are the stored configurations, and stopping its learning leaves the rat without a map
(issue 11, item 4)."""

import numpy as np
import pytest

from neurorat.circuits.plasticity import Recruitment
from neurorat.experiments.calibration import calibrated
from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment
from neurorat.models.rat import RatBrain
from neurorat.models.rat import hippocampus as hip
from neurorat.runtime.recording import Recording

NO_MAP = f"learning({hip.PLACE_MAP})"


def test_recruitment_is_a_plastic_projection_of_the_brain():
    brain = calibrated(RatBrain())
    p = brain.circuit.projections[hip.PLACE_MAP]
    assert (p.source, p.target, p.transfer) == (
        "place_configuration",
        "place_cells",
        "gaussian_match",
    )
    assert brain.circuit.inputs[p.source].area == "parahippocampus"
    assert isinstance(p.rule, Recruitment) and p.plastic
    assert brain.circuit.populations[p.target].area == "hippocampus"
    assert p.weight.shape == (brain.config.capacity, 4) and not p.weight.any()
    brain.resolve(NO_MAP)
    rule = brain.params(parameters={"hippocampus.recruit_threshold": 0.3}).circuit.rules
    assert float(rule[hip.PLACE_MAP].threshold) == pytest.approx(0.3)


@pytest.mark.slow
def test_no_recruitment_learning_leaves_no_place_cell_like_a_hippocampus_without_a_map():
    ds = PlusMazeExperiment("kinematic").run_batch(
        [0], ["sham", NO_MAP, "hippocampus"], recording=Recording()
    )
    sham, none, silenced = (ds.isel(condition=i, seed=0) for i in range(3))
    assert sham.recruited.values.any()
    assert not none.recruited.values.any()
    assert not none.place_cells.values.any()
    assert not none.place_value.values.any()
    # no map behaves as a silenced hippocampus: no place-cell output reaches anything
    np.testing.assert_array_equal(none.x.values, silenced.x.values)
    np.testing.assert_array_equal(none.y.values, silenced.y.values)
