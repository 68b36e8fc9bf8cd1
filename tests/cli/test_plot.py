"""`neurorat plot`: every kind on small plus-maze, selection and spiking recordings."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

import neurorat as nr
from neurorat.cli import main
from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment, PlusMazeProtocol
from neurorat.experiments.selection.experiment import standard_experiment
from neurorat.populations import LIF, LeakyIntegrator


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    folder = tmp_path_factory.mktemp("recordings")
    protocol = PlusMazeProtocol(pretraining=300, training=300, recall=300)
    maze = PlusMazeExperiment("kinematic", protocol=protocol).run(0)
    nr.save(maze, folder / "maze.nc")
    nr.save(standard_experiment(phase_duration=0.3), folder / "selection.nc")
    circuit = nr.Circuit("spiking")
    circuit.add_input("drive", 3)
    circuit.add_population("lif", LIF(3, rate_gain=0.01))
    circuit.add_population("rate", LeakyIntegrator(3))
    circuit.connect("drive", "lif", weight=1.0)
    circuit.connect("lif", "rate", weight=1.0)
    spikes = nr.simulate(circuit, {"drive": [2.0, 3.0, 4.0]}, dt=0.0005, duration=0.3)
    nr.save(spikes, folder / "spikes.nc")
    return folder, maze


def plot(*args):
    return CliRunner().invoke(main, ["plot", *map(str, args)], catch_exceptions=False)


@pytest.mark.parametrize(
    "kind, extra",
    [
        ("rate-maps", []),
        ("heatmap", []),
        ("heatmap", ["--population", "ventral.gpi", "--time", "5", "20"]),
        ("peth", ["--event", "light-off", "--population", "vision"]),
        ("peth", ["--event", "centre"]),
        ("peth", ["--event", "light-on", "--population", "vision"]),
        ("peth", ["--event", "arm-entry", "--population", "ventral.gpi"]),
        ("selection", []),
        ("selection", ["--population", "dorsal"]),
    ],
)
def test_plus_maze_kinds(recordings, tmp_path, kind, extra):
    folder, _ = recordings
    out = tmp_path / "fig.png"
    result = plot(folder / "maze.nc", "--kind", kind, *extra, "--out", out)
    assert result.exit_code == 0, result.output
    assert out.stat().st_size > 10_000 and not list(tmp_path.glob(".*.tmp"))


def test_rate_maps_show_only_recruited_cells(recordings):
    _, maze = recordings
    assert 0 < int((maze.place_recruited_at >= 0).sum()) < maze.sizes["cell"]


def test_peth_around_reward_needs_an_event(recordings, tmp_path):
    folder, maze = recordings
    result = plot(folder / "maze.nc", "--kind", "peth", "--event", "reward", "--out",
                  tmp_path / "p.png")  # fmt: skip
    if float(maze.reward.max()) > 0:
        assert result.exit_code == 0, result.output
    else:
        assert result.exit_code == 2 and "no reward event" in result.output


def test_selection_recording_and_raster(recordings, tmp_path):
    folder, _ = recordings
    sel = plot(folder / "selection.nc", "--kind", "selection", "--out", tmp_path / "s.png")
    assert sel.exit_code == 0, sel.output
    heat = plot(folder / "selection.nc", "--kind", "heatmap", "--population", "stn", "--out",
                tmp_path / "h.png")  # fmt: skip
    assert heat.exit_code == 0, heat.output
    ras = plot(folder / "spikes.nc", "--kind", "raster", "--population", "lif", "--out",
               tmp_path / "r.png")  # fmt: skip
    assert ras.exit_code == 0, ras.output
    assert (tmp_path / "r.png").stat().st_size > 5_000


def test_errors_name_what_exists(recordings, tmp_path):
    folder, _ = recordings
    out = tmp_path / "x.png"
    bad = plot(folder / "maze.nc", "--kind", "heatmap", "--population", "amygdla", "--out", out)
    assert bad.exit_code == 2 and "did you mean 'amygdala'" in bad.output
    none = plot(folder / "maze.nc", "--kind", "raster", "--out", out)
    assert none.exit_code == 2 and "no spiking population" in none.output
    assert "place_cells" in none.output  # the variables that do exist are listed
    wrong = plot(folder / "spikes.nc", "--kind", "raster", "--population", "rate", "--out", out)
    assert wrong.exit_code == 2 and "lif_spikes" in wrong.output
    maps = plot(folder / "selection.nc", "--kind", "rate-maps", "--out", out)
    assert maps.exit_code == 2 and "'x', 'y'" in maps.output
    assert not out.exists()


def test_study_recording_selects_one_run(tmp_path):
    ds = nr.study("selection", ["sham", "stn"], 2, record=True,
                  protocol_options={"phase_duration": 0.2})  # fmt: skip
    nr.save(ds, tmp_path / "study.nc")
    result = plot(tmp_path / "study.nc", "--kind", "selection", "--condition", "stn", "--seed",
                  "1", "--out", tmp_path / "s.png")  # fmt: skip
    assert result.exit_code == 0, result.output
    bad = plot(tmp_path / "study.nc", "--kind", "selection", "--condition", "stm", "--out",
               tmp_path / "t.png")  # fmt: skip
    assert bad.exit_code == 2 and "did you mean 'stn'" in bad.output
    assert np.isfinite(ds.rec_gpi.values).all()


def test_a_study_without_record_says_how_to_keep_the_populations(tmp_path):
    ds = nr.study("selection", ["sham", "stn"], 2,
                  protocol_options={"phase_duration": 0.2})  # fmt: skip
    nr.save(ds, tmp_path / "study.nc")
    for kind in ("selection", "heatmap"):
        result = plot(tmp_path / "study.nc", "--kind", kind, "--out", tmp_path / "s.png")
        assert result.exit_code == 2, result.output
        assert "made without --record" in result.output
        assert "--record to keep the populations" in result.output
    assert not (tmp_path / "s.png").exists()


def test_a_file_that_is_not_netcdf_is_named_so(tmp_path):
    fake = tmp_path / "metrics.nc"
    fake.write_text('{"clean_selection": 0.9}')
    result = plot(fake, "--kind", "heatmap", "--out", tmp_path / "h.png")
    assert result.exit_code == 2, result.output
    assert "is not a NetCDF file (it looks like JSON)" in result.output
    assert "backend" not in result.output  # not xarray's advice on IO backends
    with pytest.raises(ValueError, match="not a NetCDF file"):
        nr.load(fake)
    (tmp_path / "empty.nc").write_bytes(b"")
    with pytest.raises(ValueError, match=r"not a NetCDF file \(it is empty\)"):
        nr.load(tmp_path / "empty.nc")


def test_other_image_formats_by_extension(recordings, tmp_path):
    folder, _ = recordings
    for name, magic in (("s.svg", b"<?xml"), ("s.pdf", b"%PDF")):
        result = plot(folder / "selection.nc", "--kind", "selection", "--out", tmp_path / name)
        assert result.exit_code == 0, result.output
        assert (tmp_path / name).read_bytes().startswith(magic)
    bad = plot(folder / "selection.nc", "--kind", "selection", "--out", tmp_path / "s.jpeg")
    assert bad.exit_code == 2 and "expected one of .png, .svg, .pdf" in bad.output


def test_a_spiking_rats_spikes_aligned_to_task_events(tmp_path):
    protocol = PlusMazeProtocol(pretraining=100, training=100, recall=100)
    spiking = {"brain.neurons": "lif", "brain.neurons_per_channel": 10}
    ds = PlusMazeExperiment("kinematic", protocol=protocol, parameters=spiking).run(1)
    nr.save(ds, tmp_path / "rat.nc")
    lit = ds.lit.values.any(axis=1)
    assert (~lit[:-1] & lit[1:]).any()  # a light went on
    out = tmp_path / "r.png"
    ras = plot(tmp_path / "rat.nc", "--kind", "raster", "--population", "ventral.gpi",
               "--event", "light-on", "--window", "-1", "1", "--channel", "forward",
               "--out", out)  # fmt: skip
    assert ras.exit_code == 0, ras.output
    assert out.stat().st_size > 10_000
    bad = plot(tmp_path / "rat.nc", "--kind", "raster", "--population", "ventral.gpi",
               "--event", "light-on", "--channel", "forwards", "--out", out)  # fmt: skip
    assert bad.exit_code == 2 and "'forward'" in bad.output
    peth = plot(tmp_path / "rat.nc", "--kind", "peth", "--population", "dorsal.gpi_spikes",
                "--event", "light-on", "--window", "-1", "1", "--out", tmp_path / "p.png")  # fmt: skip
    assert peth.exit_code == 0, peth.output
