"""Selection read-outs and the selection experiments (standard five phases, lesions, sweep)."""

import numpy as np
import pytest
import xarray as xr

from neurorat.analysis.selection import (
    DISINHIBITION_FRACTION,
    NO_WINNER,
    clean_selection,
    closely_fought,
    disinhibited,
    efficiency,
    resting_level,
    selected,
)
from neurorat.experiments.calibration import simulated_rest
from neurorat.experiments.selection.experiment import (
    efficiency_sweep,
    format_phase_table,
    phase_table,
    plot_selection,
    plot_sweep,
    standard_experiment,
    standard_schedule,
)
from neurorat.models.gpr import basal_ganglia

LESIONS = {"intact": "sham", "stn": "stn", "d1": "striatum_d1", "low_da": "dopamine=0.05"}


@pytest.fixture(scope="module")
def ds():
    """The standard experiment of gpr2001 under four conditions, in one vmapped run."""
    return standard_experiment("gpr2001", conditions=LESIONS)


@pytest.fixture(scope="module")
def intact(ds):
    return ds.sel(condition="intact")


@pytest.fixture(scope="module")
def table(ds):
    return phase_table(ds)


def gpi_da(values):
    values = np.asarray(values, float)
    return xr.DataArray(
        values,
        dims=("time", "channel"),
        coords={"time": np.arange(len(values)), "channel": [1, 2, 3]},
    )


# ---------------------------------------------------------------- read-outs on known values
def test_rules_on_hand_made_values():
    rest = 0.2  # theta = 0.18
    g = gpi_da(
        [[0.2, 0.2, 0.2], [0.05, 0.17, 0.3], [0.1, 0.1, 0.3], [0.179, 0.181, 0.2], [0.19, 0.3, 0.4]]
    )
    np.testing.assert_array_equal(selected(g, "hard", rest=rest).values, [-1, 1, -1, 1, -1])
    np.testing.assert_array_equal(
        selected(g, "soft", rest=rest).values,
        [[0, 0, 0], [1, 1, 0], [1, 1, 0], [1, 0, 0], [0, 0, 0]],
    )
    gated = selected(g, "gated", rest=rest).values
    np.testing.assert_allclose(gated[1], [(0.18 - 0.05) / 0.18, (0.18 - 0.17) / 0.18, 0.0])
    assert gated.min() >= 0 and gated.max() <= 1
    np.testing.assert_array_equal(clean_selection(g, rest).values, [0, 0, 0, 1, 0])
    np.testing.assert_array_equal(selected(g, "hard", theta=0.5).values, [-1, 1, -1, 1, 1])
    assert NO_WINNER == -1
    assert DISINHIBITION_FRACTION == 0.9
    with pytest.raises(ValueError, match="did you mean 'hard'"):
        selected(g, "hrad", rest=rest)
    with pytest.raises(ValueError, match="rest="):
        disinhibited(g)


def test_efficiency_formula():
    g = gpi_da([[0.0, 0.1, 0.25]])
    np.testing.assert_allclose(efficiency(g, 0.2).values, [[1.0, 0.5, 0.0]])


def test_closely_fought_uses_the_runner_up():
    g = gpi_da([[0.0, 0.05, 0.3], [0.0, 0.15, 0.3], [0.0, 0.3, 0.05]])
    s = gpi_da([[0.9, 0.8, 0.0], [0.9, 0.8, 0.0], [0.9, 0.8, 0.0]])
    np.testing.assert_array_equal(closely_fought(g, s, 0.2).values, [True, False, False])


def test_resting_level_from_circuit_equals_first_phase(intact):
    rest_rec = resting_level(intact.gpi)
    rest_sim = simulated_rest(basal_ganglia(6), duration=1.0)
    np.testing.assert_allclose(rest_rec.values, rest_sim.values, atol=1e-6)
    np.testing.assert_allclose(resting_level(intact.gpi, until=1.0), rest_rec)
    with pytest.raises(ValueError, match="until="):
        resting_level(intact.gpi.drop_vars("phase"))


# ---------------------------------------------------------------- the standard experiment
def test_schedule():
    s, phase = standard_schedule(6, 0.001)
    assert s.shape == (5000, 6) and phase[999] == 1 and phase[1000] == 2
    assert s[999].sum() == 0 and s[1000, 0] == pytest.approx(0.4)
    np.testing.assert_allclose(s[3500, :2], [0.6, 0.6])
    np.testing.assert_allclose(s[4999, :3], [0.4, 0.6, 0.0])


def test_standard_experiment_phase_by_phase(intact, table):
    t = table.sel(condition="intact")
    g = t.gpi
    rest = float(t.resting_level.mean())
    assert set(intact.data_vars) >= {"striatum_d1", "striatum_d2", "stn", "gpe", "gpi", "salience"}
    # 1: tonic inhibition, all channels equal and above zero
    assert rest > 0.1 and np.ptp(g.sel(phase=1).values) < 1e-6
    # 2: channel 1 below rest, others at or above it; a clean hard selection of channel 1
    p2 = g.sel(phase=2)
    assert p2.sel(channel=1) < 0.9 * rest and (p2.sel(channel=[2, 3, 4, 5, 6]) >= rest).all()
    assert int(t.selected.sel(phase=2)) == 1 and bool(t.clean.sel(phase=2))
    # 3: a clean switch to channel 2, channel 1 back at or above rest
    p3 = g.sel(phase=3)
    assert p3.sel(channel=2) < p3.sel(channel=1) and p3.sel(channel=1) >= rest
    assert int(t.selected.sel(phase=3)) == 2 and bool(t.clean.sel(phase=3))
    # 4: both partly selected (below rest, above 0) and equal: a tie, no hard winner
    p4 = g.sel(phase=4)
    assert (p4.sel(channel=[1, 2]) < 0.9 * rest).all() and (p4.sel(channel=[1, 2]) > 0).all()
    assert abs(float(p4.sel(channel=1) - p4.sel(channel=2))) < 1e-5
    assert int(t.selected.sel(phase=4)) == NO_WINNER
    # 5: as in phase 3. The model has one stable fixed point per input (no memory), so after
    # 1 s = 25 time constants the difference is float32 rounding; 1e-5 leaves a margin.
    np.testing.assert_allclose(g.sel(phase=5), g.sel(phase=3), atol=1e-5)
    assert int(t.selected.sel(phase=5)) == 2


def test_phase_table_text(table):
    text = format_phase_table(table)
    assert "condition: intact" in text and "channel 2" in text and "tie" in text


def test_stn_lesion_lowers_gpi_and_removes_its_dependence_on_salience(table):
    intact, stn = table.gpi.sel(condition="intact"), table.gpi.sel(condition="stn")
    losers = [3, 4, 5, 6]  # channels that never get salience
    # intact: the diffuse STN drive raises the losers' inhibition as total salience rises
    assert np.ptp(intact.sel(channel=losers).values) > 0.3
    # lesioned: their inhibition is the same in every phase, whatever the saliences
    assert np.ptp(stn.sel(channel=losers).values) < 1e-5
    assert (stn < intact + 1e-6).all()  # GPi output falls (or stays) everywhere ...
    assert float(table.resting_level.sel(condition="stn").mean()) < float(
        table.resting_level.sel(condition="intact").mean()
    )  # ... including at rest
    # without the STN's off-centre inhibition, phase 3 is no longer a clean switch
    assert not bool(table.clean.sel(condition="stn", phase=3))


def test_closely_fought_on_the_recording(ds, table):
    rest = resting_level(ds.gpi)  # one resting level per condition
    ends = [999, 1999, 2999, 3999, 4999]
    fought = closely_fought(ds.gpi.isel(time=ends), ds.salience.isel(time=ends), rest)
    assert fought.dims == ("condition", "time")
    # intact: the runner-up is never pushed below half the resting inhibition
    assert not fought.sel(condition="intact").any()
    # without the STN both salient channels are fully released from phase 3 on
    np.testing.assert_array_equal(fought.sel(condition="stn").values, [0, 0, 1, 1, 1])


def test_d1_lesion_prevents_selection(table):
    d1 = table.sel(condition="d1")
    assert not d1.disinhibited.any()
    assert (d1.selected == NO_WINNER).all()


def test_low_dopamine_reduces_efficiency(table):
    e = table.efficiency
    for phase, channel in [(2, 1), (3, 2), (4, 1), (5, 2)]:
        assert (
            e.sel(condition="low_da", phase=phase, channel=channel)
            < e.sel(condition="intact", phase=phase, channel=channel) - 0.1
        )


def test_plot_selection(intact):
    fig, ax = plot_selection(intact)
    assert len(ax.lines) == 7  # six channels and the resting level
    np.testing.assert_allclose(ax.lines[1].get_ydata(), intact.gpi.sel(channel=1).values)
    import matplotlib.pyplot as plt

    plt.close(fig)


# ---------------------------------------------------------------- the two-channel sweep
@pytest.fixture(scope="module")
def sweep():
    return efficiency_sweep()


def test_sweep_grid_and_symmetry(sweep):
    assert sweep.efficiency.dims == ("salience_1", "salience_2", "channel")
    assert sweep.sizes["salience_1"] == sweep.sizes["salience_2"] == 21
    e1 = sweep.efficiency.sel(channel=1).values
    e2 = sweep.efficiency.sel(channel=2).values
    np.testing.assert_allclose(e1, e2.T, atol=1e-5)
    assert float(sweep.drift.max()) < 1e-4  # converged
    assert float(sweep.efficiency.sel(salience_1=0.0, salience_2=0.0).max()) == 0
    assert float(sweep.efficiency.sel(salience_1=1.0, salience_2=0.0, channel=1)) == 1.0
    assert (sweep.efficiency.values >= 0).all() and (sweep.efficiency.values <= 1).all()


def test_sweep_matches_single_runs(sweep):
    # the batched sweep equals the single-run standard experiment where they share an input
    single = standard_experiment("gpr2001")
    p2 = single.gpi.sel(time=2.0)  # c = (0.4, 0, ...)
    np.testing.assert_allclose(sweep.gpi.sel(salience_1=0.4, salience_2=0.0), p2, atol=1e-5)


def test_sweep_low_dopamine_lowers_efficiency(sweep):
    low = efficiency_sweep(lesion="dopamine=0.05", duration=1.0)
    assert (
        float(low.efficiency.sel(channel=[1, 2]).mean())
        < float(sweep.efficiency.sel(channel=[1, 2]).mean()) - 0.05
    )
    assert (low.efficiency.sel(channel=[1, 2]) <= sweep.efficiency.sel(channel=[1, 2]) + 1e-5).all()
    fig, axes = plot_sweep(low)
    assert len(axes) == 2
    import matplotlib.pyplot as plt

    plt.close(fig)
