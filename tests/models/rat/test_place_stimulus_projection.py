"""The place-stimulus associations as the plastic projection ``stimulus_ahead->place_cells``
(rule Imprint, transfer "stored"), and the parahippocampus as an area of the brain's circuit
(issue 11, item 4)."""

import numpy as np
import pytest

from neurorat.circuits import Imprint
from neurorat.experiments.calibration import calibrated
from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment
from neurorat.models.rat import RatBrain
from neurorat.models.rat import hippocampus as hip
from neurorat.runtime.recording import Recording

NO_ASSOCIATION = f"learning({hip.PLACE_STIMULUS})"


def test_the_associations_are_a_stored_plastic_projection_gated_by_the_place_cells():
    brain = calibrated(RatBrain())
    p = brain.circuit.projections[hip.PLACE_STIMULUS]
    assert (p.source, p.target, p.transfer, p.modulator) == (
        "stimulus_ahead", "place_cells", "stored", "place_cells",
    )  # fmt: skip
    assert isinstance(p.rule, Imprint)
    assert p.weight.shape == (brain.config.capacity, 4) and not p.weight.any()
    rules = brain.params(parameters={"hippocampus.match_threshold": 0.6}).circuit.rules
    assert float(rules[hip.PLACE_STIMULUS].threshold) == pytest.approx(0.3)
    # the parahippocampus is an area: its two codes, lesioned together by the area's name
    assert brain.circuit.areas["parahippocampus"] == ["place_configuration", "stimulus_ahead"]
    resolved = brain.resolve("parahippocampus")
    assert resolved.gains() == {"place_configuration": 0.0, "stimulus_ahead": 0.0}


def test_distal_recognition_matches_the_stored_codes_and_ignores_empty_rows():
    params = hip.HippocampalParams(capacity=3)
    stored = np.array([[1, 0, 0, 1], [0, 0, 0, 0], [0, 1, 1, 0]], np.float32)
    codes = np.array([[1, 0, 0, 1], [0.5, 0.5, 0.5, 0.5]], np.float32)
    match = np.asarray(hip.distal_recognition(params, stored, codes, np.array([True, False])))
    d2 = np.sum((codes[0] - stored[2]) ** 2)
    np.testing.assert_allclose(match[0], [1.0, 0.0, np.exp(-d2 / (2 * 0.6**2))], rtol=1e-6)
    assert not match[1].any()  # an invalid code recognises nothing


@pytest.mark.slow
def test_the_association_projection_lesions_recognition_while_the_map_is_kept():
    ds = PlusMazeExperiment("kinematic").run_batch(
        [1], ["sham", hip.PLACE_STIMULUS, NO_ASSOCIATION], recording=Recording()
    )
    sham, cut, unlearnt = (ds.isel(condition=i, seed=0) for i in range(3))
    assert sham.place_has_stimulus.values.any()
    np.testing.assert_array_equal(
        sham.place_has_stimulus.values, np.any(sham.place_stimulus.values != 0, axis=-1)
    )
    # the projection cut: associations are still stored (learning intact), place cells fire,
    # but nothing is recognised from afar, so the rat behaves as one that learnt none
    assert cut.place_has_stimulus.values.any() and cut.recruited.values.any()
    assert not unlearnt.place_has_stimulus.values.any() and unlearnt.recruited.values.any()
    np.testing.assert_array_equal(cut.x.values, unlearnt.x.values)
    assert not np.array_equal(cut.x.values, sham.x.values)
