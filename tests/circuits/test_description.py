"""The circuit description: an immutable, hashable value with an exact JSON form, built by the
builder and compiled (and cached) by the compiler."""

import dataclasses
import pickle

import numpy as np
import pytest

import neurorat as nr
from neurorat.circuits import (
    Circuit,
    CircuitDescription,
    CircuitError,
    Hebbian,
    Recruitment,
    ThreeFactor,
    compile_circuit,
    register_type,
    with_population,
)
from neurorat.models.gpr import basal_ganglia
from neurorat.models.rat import brain_circuit
from neurorat.populations import LIF, LeakyIntegrator, Sigmoid


def plastic_circuit():
    c = Circuit("plastic")
    c.add_input("cue", 4, dim="feature", coords=["a", "b", "c", "d"])
    c.add_input("reward", 1, dim="reward_unit")
    c.add_parameter("gain", 0.1, low=0.0, doc="a modulator")
    c.add_population("cells", LeakyIntegrator(3, tau=np.array([0.01, 0.02, 0.03], np.float32)))
    c.add_population("value", LeakyIntegrator(2, output=Sigmoid(2.0, 0.1)), area="amygdala")
    c.add_population("spikes", LIF(2, rate_gain=0.01), area="amygdala", dim="value_unit")
    c.connect("cue", "cells", pattern=np.zeros((3, 4)), transfer="gaussian_match", width=0.2,
              rule=Recruitment(0.4, 0.2))  # fmt: skip
    c.connect("cells", "value", 0.0, "all_to_all", rule=ThreeFactor(0.5, 0.3), modulator="reward")
    c.connect("value", "spikes", np.array([1.0, 0.5]), modulation={"gain": 1.0})
    c.connect("value", "value", -0.1 / 3, "all_but_self", rule=Hebbian(0.1, 1.0), name="lateral")
    return c.build()


@pytest.mark.parametrize(
    "make",
    [plastic_circuit, lambda: basal_ganglia(6, variant="prescott2006"), brain_circuit],
    ids=["plastic", "prescott2006", "rat"],
)
def test_json_round_trips_exactly(make):
    d = make()
    back = CircuitDescription.from_json(d.to_json())
    assert back == d and hash(back) == hash(d)
    assert back.to_json() == d.to_json()
    for name, p in d.projections.items():
        q = back.projections[name]
        assert q == p and type(q.rule) is type(p.rule) and q.rule == p.rule
        np.testing.assert_array_equal(q.weight, p.weight)
        assert q.weight.dtype == p.weight.dtype
    for name, spec in d.populations.items():
        a, b = spec.population, back.populations[name].population
        assert type(a) is type(b)
        for f in dataclasses.fields(a):
            np.testing.assert_array_equal(getattr(a, f.name), getattr(b, f.name))
    assert back.included == d.included
    assert pickle.loads(pickle.dumps(d)) == d


def test_a_changed_value_is_a_different_description():
    d = basal_ganglia(6)
    assert basal_ganglia(6) == d  # built twice: equal values
    assert basal_ganglia(6, weights={"stn->gpi": 0.9000001}) != d
    assert basal_ganglia(6, thresholds={"gpi": -0.21}) != d
    assert with_population(d, "stn", LIF(6)) != d
    assert len({d, basal_ganglia(6), basal_ganglia(5)}) == 2


def test_the_description_is_immutable():
    d = plastic_circuit()
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.name = "other"
    with pytest.raises(ValueError, match="read-only"):
        d.weight("cells->value")[0, 0] = 1.0
    d.populations.pop("cells")  # a copy: the description keeps its population
    assert "cells" in d.populations


def test_unchained_builder_calls_are_kept_and_build_freezes_a_snapshot():
    c = Circuit("steps")
    c.add_input("x", 2)
    first = c.build()
    c.add_population("a", LeakyIntegrator(2))
    c.connect("x", "a", 0.5)
    second = c.build()
    assert list(first.populations) == [] and list(second.populations) == ["a"]
    assert c.build() is second  # unchanged builder, same value
    edited = Circuit.from_description(second).add_population("b", LeakyIntegrator(2)).build()
    assert list(edited.populations) == ["a", "b"] and list(second.populations) == ["a"]


def test_the_compiler_caches_on_the_description_and_dt():
    compiled = compile_circuit(basal_ganglia(4), 0.001)
    assert compile_circuit(basal_ganglia(4), 0.001) is compiled
    assert (
        compile_circuit(CircuitDescription.from_json(basal_ganglia(4).to_json()), 0.001) is compiled
    )
    assert compile_circuit(basal_ganglia(4), 0.002) is not compiled
    assert not hasattr(basal_ganglia(4), "_compiled")  # nothing cached in the description
    ds = nr.simulate(basal_ganglia(4), {"salience": [0.5, 0, 0, 0]}, 0.001, duration=0.01)
    assert ds.gpi.shape == (10, 4)


def test_describe_and_graph_show_plasticity_and_inclusions(capsys):
    d = plastic_circuit()
    text = d.describe()
    assert "plastic: ThreeFactor (modulator reward)" in text
    assert "gaussian_match(width=0.2)" in text
    edge = d.graph().get_edge_data("cells", "value")["cells->value"]
    assert edge["rule"] == "ThreeFactor" and edge["transfer"] == "linear"
    rat = brain_circuit().describe()
    assert "included:" in rat and "dorsal" in rat and "salience <- dorsal_salience" in rat
    assert d.lesion_targets[-3:] == (
        "learning(cue->cells)",
        "learning(cells->value)",
        "learning(lateral)",
    )


def test_unknown_types_are_refused_on_reading_and_can_be_registered():
    @dataclasses.dataclass(frozen=True)
    class Doubling:
        factor: float = 2.0

        def __call__(self, a):
            return self.factor * a

    c = Circuit("custom")
    c.add_population("a", LeakyIntegrator(2, output=Doubling()))
    text = c.to_json()
    with pytest.raises(CircuitError, match="register your own types"):
        CircuitDescription.from_json(text)
    register_type(Doubling)
    c2 = Circuit("custom").add_population("a", LeakyIntegrator(2, output=Doubling()))
    assert CircuitDescription.from_json(c2.to_json()) == c2.build()


def test_populations_must_be_dataclasses_and_bad_json_is_refused():
    class Bare:
        n = 2

        def initial_state(self):
            return None

        def update(self, s, d, dt, key=None):
            return s

        def output(self, s):
            return s

    with pytest.raises(CircuitError, match="must be a frozen dataclass"):
        Circuit().add_population("a", Bare())
    with pytest.raises(CircuitError, match="invalid JSON"):
        CircuitDescription.from_json("{not json")
    with pytest.raises(CircuitError, match="not a neurorat circuit description"):
        CircuitDescription.from_json('{"format": "other"}')
    with pytest.raises(CircuitError, match="coords of 'x' must be numbers or strings"):
        Circuit().add_input("x", 1, coords=[object()])
