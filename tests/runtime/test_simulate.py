"""simulate(): recordings, batching, NetCDF round trip, input validation."""

import numpy as np
import pytest
import xarray as xr

import neurorat as nr
from neurorat.circuits import Circuit, CircuitError
from neurorat.populations import LeakyIntegrator, Ramp


@pytest.fixture(scope="module")
def circuit():
    c = Circuit("pair")
    c.add_input("salience", 3, dim="channel", coords=[1, 2, 3])
    c.add_population("striatum", LeakyIntegrator(3, output=Ramp(0.2)), dim="channel")
    c.add_population("output", LeakyIntegrator(3, output=Ramp(-0.2), noise=0.05), dim="channel")
    c.connect("salience", "striatum", 1.0)
    c.connect("striatum", "output", -1.0)
    return c


def test_dataset_layout(circuit):
    ds = nr.simulate(circuit, {"salience": [0.5, 0.2, 0.0]}, dt=0.002, duration=0.5, seed=3)
    assert set(ds.data_vars) == {"striatum", "output"}
    assert ds.striatum.dims == ("time", "channel")
    assert list(ds.channel.values) == [1, 2, 3]
    np.testing.assert_allclose(ds.time.values[[0, -1]], [0.002, 0.5])
    assert ds.time.attrs["units"] == "s"
    assert ds.attrs["dt"] == 0.002 and ds.attrs["seed"] == 3 and ds.attrs["lesion"] == "sham"


def test_time_series_input(circuit):
    x = np.zeros((200, 3), np.float32)
    x[100:, 0] = 0.8
    ds = nr.simulate(circuit, {"salience": x}, dt=0.001, recording=["striatum", "salience"])
    assert ds.striatum.values[99, 0] == 0 and ds.striatum.values[-1, 0] > 0.2
    np.testing.assert_array_equal(ds.salience.values, x)


def test_netcdf_round_trip(circuit, tmp_path):
    ds = nr.simulate(
        circuit,
        {"salience": [0.5, 0.2, 0.0]},
        dt=0.002,
        duration=0.2,
        conditions=["sham", "striatum=0.5"],
        seed=[0, 1],
    )
    path = nr.save(ds, tmp_path / "rec.nc")
    back = nr.load(path)
    xr.testing.assert_identical(back, ds)
    assert not list(tmp_path.glob("*.tmp"))


def test_batched_dims_are_labelled(circuit):
    ds = nr.simulate(
        circuit,
        {"salience": [0.5, 0.2, 0.0]},
        dt=0.002,
        duration=0.2,
        conditions={"sham": None, "no striatum": "striatum"},
        seed=[0, 1, 2],
    )
    assert ds.output.dims == ("condition", "seed", "time", "channel")
    assert list(ds.condition.values) == ["sham", "no striatum"]
    assert list(ds.seed.values) == [0, 1, 2]
    # Noise differs between seeds, and is reproducible for the same seed.
    assert not np.allclose(ds.output.values[0, 0], ds.output.values[0, 1])
    again = nr.simulate(circuit, {"salience": [0.5, 0.2, 0.0]}, dt=0.002, duration=0.2, seed=1)
    np.testing.assert_allclose(ds.output.values[0, 1], again.output.values, atol=1e-6)


def test_batch_dim_over_inputs(circuit):
    saliences = np.array([[0.0, 0.0, 0.0], [0.6, 0.0, 0.0], [0.0, 0.0, 0.9]], np.float32)
    ds = nr.simulate(circuit, {"salience": saliences}, dt=0.002, duration=0.3, batch_dim="trial")
    assert ds.striatum.dims == ("trial", "time", "channel")
    for i in range(3):
        alone = nr.simulate(circuit, {"salience": saliences[i]}, dt=0.002, duration=0.3)
        np.testing.assert_allclose(ds.striatum.values[i], alone.striatum.values, atol=1e-6)


def test_progress_chunks_give_same_result(circuit):
    a = nr.simulate(circuit, {"salience": [0.5, 0.2, 0.0]}, dt=0.002, duration=0.5)
    b = nr.simulate(
        circuit,
        {"salience": [0.5, 0.2, 0.0]},
        dt=0.002,
        duration=0.5,
        meter=nr.runtime.TqdmProgressMeter(),
        recording=nr.runtime.Recording(chunk_steps=60),
    )
    np.testing.assert_allclose(a.output.values, b.output.values, atol=1e-6)


class TestBadInput:
    def test_wrong_shape(self, circuit):
        with pytest.raises(ValueError, match=r"must have shape \(time, 3\).*got \(2,\)"):
            nr.simulate(circuit, {"salience": [0.1, 0.2]}, duration=0.1)

    def test_unknown_input_suggests(self, circuit):
        with pytest.raises(CircuitError, match="did you mean 'salience'"):
            nr.simulate(circuit, {"saliance": [0.1, 0.2, 0.3]}, duration=0.1)

    @pytest.mark.parametrize("dt", [-0.001, 0.0, float("nan"), "fast"])
    def test_bad_dt(self, circuit, dt):
        with pytest.raises(ValueError, match="dt must be a positive number"):
            nr.simulate(circuit, {"salience": [0.1, 0.2, 0.3]}, dt=dt, duration=0.1)

    def test_nan_input(self, circuit):
        with pytest.raises(ValueError, match="NaN"):
            nr.simulate(circuit, {"salience": [0.1, np.nan, 0.3]}, duration=0.1)

    def test_constant_needs_duration(self, circuit):
        with pytest.raises(ValueError, match="give duration"):
            nr.simulate(circuit, {"salience": [0.1, 0.2, 0.3]})

    def test_unknown_record(self, circuit):
        with pytest.raises(CircuitError, match="did you mean 'striatum'"):
            nr.simulate(
                circuit, {"salience": [0.1, 0.2, 0.3]}, duration=0.1, recording=["striatun"]
            )

    def test_empty_seed_list(self, circuit):
        with pytest.raises(ValueError, match="non-empty"):
            nr.simulate(circuit, {"salience": [0.1, 0.2, 0.3]}, duration=0.1, seed=[])
