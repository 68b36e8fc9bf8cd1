"""The stall measure and the selection read-outs on hand-built recordings, checked against
counts made by hand."""

import numpy as np
import pytest
import xarray as xr

from neurorat.experiments.plus_maze.metrics import (
    idle_periods,
    selection_read_outs,
    selection_sensitivity,
    stall,
)
from neurorat.models.rat.motor import is_clean

DT = 0.05


def task(steps=2000, visits=(), entries=(), dark=()):
    """A recording with all lights lit except in ``dark`` steps, touches (a visit turns the
    touched arm's light off for the rest of the run) at ``visits`` and centre entries."""
    lit = np.ones((steps, 4), bool)
    touching = np.zeros((steps, 4), bool)
    for step, arm in visits:
        touching[step, arm] = True
        lit[step:, arm] = False
    lit[list(dark)] = False
    entered = np.zeros(steps, bool)
    entered[list(entries)] = True
    return xr.Dataset(
        {"lit": (("time", "arm"), lit), "touching": (("time", "arm"), touching),
         "centre_entered": ("time", entered)},
        coords={"time": (np.arange(steps) + 1) * DT},
    )  # fmt: skip


def test_the_longest_idle_period_is_found_between_visits_and_returns():
    ds = task(visits=[(100, 0), (300, 1)], entries=[200, 1500])
    assert idle_periods(ds) == [(0, 100), (100, 100), (200, 100), (300, 1200), (1500, 500)]
    s = stall(ds)
    assert s == {"stalled": True, "longest_idle_s": 60.0, "longest_idle_start_s": 15.0,
                 "stall_threshold_s": 60.0}  # fmt: skip
    assert not stall(task(visits=[(100, 0), (300, 1)], entries=[200, 1100]))["stalled"]


def test_an_idle_period_with_the_lights_off_is_not_a_stall():
    ds = task(entries=[100], dark=range(100, 2000))
    assert idle_periods(ds) == [(0, 100)]
    assert not stall(ds)["stalled"]


def test_clean_means_exactly_one_action_over_both_loops():
    assert is_clean(1, 0) and is_clean(0, 1)
    assert not is_clean(0, 0) and not is_clean(1, 1) and not is_clean(0, 2)
    np.testing.assert_array_equal(is_clean(np.array([1, 0, 1]), np.array([0, 0, 1])),
                                  [True, False, False])  # fmt: skip


def selection_recording():
    rest_d, rest_v = np.full(4, 0.2), np.full(9, 0.1)
    gpi_d = np.array([[0.2] * 4, [0.1, 0.2, 0.2, 0.2], [0.2] * 4, [0.1, 0.2, 0.2, 0.2]])
    gpi_v = np.full((4, 9), 0.1)
    gpi_v[1:, 0] = 0.06  # below 0.9 rest, not below 0.5 rest
    gpi_v[2, 1] = 0.07  # the runner-up of step 2 (salience below), below rest
    gpi_v[3, 1] = 0.04  # ... below half rest
    salience = np.zeros((4, 9))
    salience[:, 0], salience[:, 1] = 0.8, 0.6
    ds = xr.Dataset(
        {"dorsal.gpi": (("time", "dorsal_channel"), gpi_d),
         "ventral.gpi": (("time", "ventral_channel"), gpi_v),
         "ventral_salience": (("time", "ventral_channel"), salience)},
        coords={"stage": ("time", ["pretraining", "training", "recall", "recall"])},
    )  # fmt: skip
    return ds, rest_d, rest_v


def test_selection_read_outs_count_by_hand():
    ds, rest_d, rest_v = selection_recording()
    clean, fought = selection_read_outs(ds, rest_d, rest_v, 0.9, 1.0)
    # step 0: nothing; 1: dorsal and ventral channel 0 (two actions); 2: ventral 0 and 1;
    # 3: dorsal, ventral 0 and 1
    np.testing.assert_array_equal(clean, [False, False, False, False])
    np.testing.assert_array_equal(fought, [False, False, True, True])
    clean, fought = selection_read_outs(ds, rest_d, rest_v, 0.5, 0.5)
    # at 0.5 rest only ventral 1 of step 3 and dorsal 0 (0.1 < 0.5 x 0.2 is false) count
    np.testing.assert_array_equal(clean, [False, False, False, True])
    np.testing.assert_array_equal(fought, [False, False, False, True])
    with pytest.raises(KeyError, match="full recording"):
        selection_read_outs(ds.drop_vars("ventral.gpi"), rest_d, rest_v, 0.9, 1.0)


def test_the_sensitivity_table_averages_each_stage():
    ds, rest_d, rest_v = selection_recording()
    table = selection_sensitivity(ds, rest_d, rest_v, disinhibition=(0.9, 0.5),
                                  closely_fought=(1.0, 0.5))  # fmt: skip
    t = table.sel(disinhibition=0.5, closely_fought=0.5)
    assert float(t.clean_selection.sel(stage="recall")) == 0.5
    assert float(t.closely_fought_fraction.sel(stage="recall")) == 0.5
    assert float(table.closely_fought_fraction.sel(disinhibition=0.9, closely_fought=1.0,
                                                   stage="pretraining")) == 0.0  # fmt: skip
