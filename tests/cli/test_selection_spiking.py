"""`neurorat selection --neurons lif` and `selection-sweep --neurons lif`."""

import click
import numpy as np
import pytest
from click.testing import CliRunner

from neurorat.cli.selection import selection, selection_sweep
from neurorat.recordings.netcdf import load


@pytest.fixture(scope="module")
def cli():
    group = click.Group("neurorat")
    group.add_command(selection)
    group.add_command(selection_sweep)
    return group


def run(cli, *args):
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


def test_spiking_selection_writes_the_same_file(cli, tmp_path):
    result = run(cli, "selection", "--neurons", "lif", "--neurons-per-channel", "20",
                 "--tuning-seed", "3", "--out", str(tmp_path / "a"))  # fmt: skip
    assert result.exit_code == 0, result.output
    ds = load(tmp_path / "a" / "selection.nc")
    assert ds.gpi.dims == ("time", "channel") and ds.sizes["time"] == 50_000  # 5 s at 0.1 ms
    assert {"stn", "gpe", "striatum_d1", "striatum_d2", "salience"} <= set(ds.data_vars)
    assert not any(name.endswith("_spikes") for name in ds.data_vars)
    assert ds.attrs["neurons"] == "lif" and ds.attrs["neurons_per_channel"] == 20
    assert ds.attrs["tuning_seed"] == 3 and ds.attrs["dt"] == pytest.approx(1e-4)
    assert (tmp_path / "a" / "selection.png").stat().st_size > 10_000
    assert "20 LIF neurons per channel, tuning seed 3" in result.output
    assert any(line.startswith("2: c1=0.4") for line in result.output.splitlines())


def test_spiking_sweep_writes_the_grid(cli, tmp_path):
    result = run(cli, "selection-sweep", "--neurons", "lif", "--neurons-per-channel", "10",
                 "--step", "0.5", "--duration", "0.4", "--out", str(tmp_path / "s"))  # fmt: skip
    assert result.exit_code == 0, result.output
    grid = load(tmp_path / "s" / "sweep.nc")
    assert grid.efficiency.dims == ("salience_1", "salience_2", "channel")
    assert grid.sizes["salience_1"] == 3 and grid.attrs["neurons"] == "lif"
    assert np.all((grid.efficiency >= 0) & (grid.efficiency <= 1))


@pytest.mark.parametrize(
    "args, message",
    [
        (
            ["selection", "--neurons-per-channel", "10"],
            "--neurons-per-channel is for --neurons lif",
        ),
        (["selection", "--tuning-seed", "1"], "--tuning-seed is for --neurons lif"),
        (["selection", "--neurons", "lf"], "'lf' is not one of 'rate', 'lif'"),
        (["selection", "--neurons", "lif", "--neurons-per-channel", "0"], "0 is not in the range"),
        (["selection-sweep", "--neurons", "lif", "--duration", "0.3"], "two 0.2 s windows"),
    ],
)
def test_bad_spiking_options_fail_before_any_work(cli, tmp_path, args, message):
    out = tmp_path / "x"
    result = CliRunner().invoke(cli, [*args, "--out", str(out)])
    assert result.exit_code == 2 and message in result.output, result.output
    assert not out.exists()


def test_spike_trains_for_rasters_and_peths(cli, tmp_path):
    from neurorat.cli.plot import plot

    out = tmp_path / "spikes"
    result = run(cli, "selection", "--neurons", "lif", "--neurons-per-channel", "10",
                 "--spikes", "gpi", "--out", str(out))  # fmt: skip
    assert result.exit_code == 0, result.output
    ds = load(out / "selection.nc")
    assert ds.gpi_spikes.dims == ("time", "channel", "neuron")
    assert ds.gpi_spikes.dtype == np.uint8 and ds.gpi_spikes.shape == (50_000, 6, 10)
    assert int(ds.gpi_spikes.sum()) > 0 and "stn_spikes" not in ds
    recording = str(out / "selection.nc")
    for args in (
        ["--kind", "raster", "--population", "gpi", "--time", "0.5", "1.5"],
        ["--kind", "peth", "--event", "phase", "--population", "gpi_spikes", "--bin", "0.05"],
    ):
        image = tmp_path / f"{args[1]}.png"
        result = CliRunner().invoke(plot, [recording, *args, "--out", str(image)])
        assert result.exit_code == 0, result.output
        assert image.stat().st_size > 10_000


def test_spikes_option_is_checked_first(cli, tmp_path):
    out = tmp_path / "y"
    result = CliRunner().invoke(cli, ["selection", "--spikes", "gpi", "--out", str(out)])
    assert result.exit_code == 2 and "--spikes is for --neurons lif" in result.output
    result = CliRunner().invoke(cli, ["selection", "--neurons", "lif", "--neurons-per-channel",
                                      "2", "--spikes", "gpj", "--out", str(out)])  # fmt: skip
    assert result.exit_code == 2 and "did you mean 'gpi'" in result.output, result.output
    assert not out.exists()
