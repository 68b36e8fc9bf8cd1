"""The lanes of a batch (neurorat.runtime.lanes): how many groups they run in, side by side on
how many cores."""

import pytest

from neurorat.runtime import cores as cores_module
from neurorat.runtime import lanes as lane_module


@pytest.mark.parametrize(
    ("cores", "lanes", "groups"),
    [
        (2, 2, 1),  # a single run, padded to two lanes: one kernel
        (2, 4, 2),  # one group per core
        (2, 64, 2),
        (2, 129, 4),  # three groups of at most 64 needed, rounded up to share 2 cores evenly
        (1, 129, 3),  # one core: only as many as the lane limit needs
        (16, 64, 16),
        (16, 6, 3),  # each group keeps at least two lanes
    ],
)
def test_lane_groups(monkeypatch, cores, lanes, groups):
    monkeypatch.setattr(lane_module, "cores", lambda: cores)
    assert lane_module.lane_groups(lanes) == groups
    assert -(-lanes // groups) <= lane_module.ONE_KERNEL_LANES


def test_cores_follow_the_environment(monkeypatch):
    monkeypatch.setenv("NEURORAT_CORES", "3")
    assert cores_module.cores() == 3
    monkeypatch.setenv("NEURORAT_CORES", "1")
    assert lane_module.lane_groups(64) == 1
    for bad in ("0", "two", "-1"):
        monkeypatch.setenv("NEURORAT_CORES", bad)
        with pytest.raises(ValueError, match=rf"NEURORAT_CORES='{bad}': expected a whole number"):
            cores_module.cores()
    monkeypatch.delenv("NEURORAT_CORES")
    assert cores_module.cores() >= 1
