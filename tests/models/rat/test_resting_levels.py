"""The brain's calibration (neurorat.experiments.calibration): its resting GPi levels equal
those of simulating each basal ganglia loop bit for bit, and a brain is built without it."""

from __future__ import annotations

import numpy as np
import pytest

from neurorat.experiments import calibration
from neurorat.experiments.calibration import REST_DURATION, resting_levels, simulated_rest
from neurorat.models.gpr import basal_ganglia
from neurorat.models.rat import RatBrain
from neurorat.models.rat.basal_ganglia import ORIENTING
from neurorat.models.rat.config import BrainConfig
from neurorat.parameters import ParameterError


@pytest.mark.parametrize(
    "config",
    [BrainConfig(), BrainConfig(dopamine=0.1), BrainConfig(substeps=3)],
    ids=["default", "dopamine", "substeps"],
)
def test_compiled_rests_equal_simulated_ones(config):
    dt = config.control_dt / config.substeps
    expected = [
        np.asarray(
            simulated_rest(
                basal_ganglia(n, dopamine=config.dopamine, variant=config.variant),
                dt=dt,
                duration=REST_DURATION,
            ).values,
            np.float32,
        )
        for n in (4, len(ORIENTING))
    ]
    levels = resting_levels(config)
    rests = [levels.dorsal, levels.ventral]
    assert [r.shape for r in rests] == [(4,), (len(ORIENTING),)]
    for got, want in zip(rests, expected, strict=True):
        assert got.dtype == np.float32
        np.testing.assert_array_equal(got, want)
    assert not np.array_equal(rests[0], np.zeros(4))  # a tonic output, not an empty one


def test_a_brain_is_built_without_calibrating_and_needs_its_levels_to_run(monkeypatch):
    # calibration is not part of building a brain: it runs once per configuration, apart
    monkeypatch.setattr(calibration, "_rate_rest", lambda *a: pytest.fail("calibrated"))
    brain = RatBrain(BrainConfig(substeps=4))
    with pytest.raises(ParameterError, match="resting levels are not calibrated"):
        brain.params()
    monkeypatch.undo()
    params = calibration.calibrated(brain).params()
    levels = resting_levels(BrainConfig(substeps=4))
    np.testing.assert_array_equal(params.rest_ventral, levels.ventral)
