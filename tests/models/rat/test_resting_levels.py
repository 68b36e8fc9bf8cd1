"""The brain's resting GPi levels, measured by one compiled program, equal those of simulating
each basal ganglia loop (``resting_level``) bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from neurorat.analysis.selection import resting_level
from neurorat.models.gpr import basal_ganglia
from neurorat.models.rat.brain import ORIENTING, REST_DURATION, BrainConfig, _resting_levels


@pytest.mark.parametrize(
    "config",
    [BrainConfig(), BrainConfig(dopamine=0.1), BrainConfig(substeps=3)],
    ids=["default", "dopamine", "substeps"],
)
def test_compiled_rests_equal_simulated_ones(config):
    dt = config.control_dt / config.substeps
    expected = [
        np.asarray(
            resting_level(
                basal_ganglia(n, dopamine=config.dopamine, variant=config.variant),
                dt=dt,
                duration=REST_DURATION,
            ).values,
            np.float32,
        )
        for n in (4, len(ORIENTING))
    ]
    rests = _resting_levels(config)
    assert [r.shape for r in rests] == [(4,), (len(ORIENTING),)]
    for got, want in zip(rests, expected, strict=True):
        assert got.dtype == np.float32
        np.testing.assert_array_equal(got, want)
    assert not np.array_equal(rests[0], np.zeros(4))  # a tonic output, not an empty one
