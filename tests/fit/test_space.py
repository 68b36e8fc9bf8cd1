"""The search space: the paper's open gains by default, --free adding or narrowing a range,
every range checked against the declared parameter space."""

from __future__ import annotations

import numpy as np
import pytest

from neurorat.errors import FitError
from neurorat.fit.space import DEFAULT_FREE, parse_free, search_space
from neurorat.models.rat.conditions import brain_parameters


def test_the_default_space_is_the_papers_open_gains_inside_their_declared_ranges():
    space = search_space()
    assert space.paths == list(DEFAULT_FREE)
    declared = brain_parameters()
    for p in space.parameters:
        spec = declared[p.path]
        assert spec.kind == "float" and not spec.static
        assert spec.low <= p.low < p.high <= spec.high
        assert p.default == spec.default
    # the search starts at the declared defaults
    start = space.values(space.start())
    for path, value in start.items():
        assert value == pytest.approx(np.clip(declared[path].default, *DEFAULT_FREE[path][:2]))


def test_unit_cube_round_trip():
    space = search_space()
    u = np.linspace(0, 1, space.dimension)
    values = space.values(u)
    assert values["sensory.panel_innate"] == pytest.approx(0.2)
    assert values["motor.disinhibition"] == pytest.approx(0.95)
    np.testing.assert_allclose(space.unit(values), u)
    assert space.values(np.full(space.dimension, 2.0))["amygdala.lit_value"] == 0.5  # clipped


def test_free_narrows_a_default_and_adds_another():
    space = search_space(["motor.disinhibition=0.3:0.8", "hippocampus.place_width=0.1:0.3"])
    ranges = {p.path: (p.low, p.high) for p in space.parameters}
    assert ranges["motor.disinhibition"] == (0.3, 0.8)
    assert ranges["hippocampus.place_width"] == (0.1, 0.3)
    assert space.dimension == len(DEFAULT_FREE) + 1
    only = search_space(["motor.disinhibition=0.3:0.8"], defaults=False)
    assert only.paths == ["motor.disinhibition"]


@pytest.mark.parametrize(
    ("free", "words"),
    [
        ("motor.disinhibition", ["PATH=LOW:HIGH"]),
        ("motor.disinhibition=0.3", ["PATH=LOW:HIGH"]),
        ("motor.disinhibition=a:b", ["PATH=LOW:HIGH"]),
        ("motor.disinhibiton=0.3:0.9", ["unknown parameter", "did you mean 'motor.disinhibition'"]),
        ("motor.disinhibition=0.9:0.3", ["low end must be below"]),
        ("motor.disinhibition=0.3:1.5", ["outside the declared range [0, 1]"]),
        ("hippocampus.place_width=0:0.3", ["outside the declared range [0.001, 10]"]),
        ("motor.disinhibition=0.3:inf", ["finite"]),
        ("brain.override_gain=1:20", ["static"]),
        ("dorsal.dopamine=0.1:0.5", ["cannot vary it", "resting output"]),
        ("motor.restless_turn=0:1", ["scalar float"]),
    ],
)
def test_bad_ranges_are_refused(free, words):
    with pytest.raises(FitError) as error:
        search_space([free])
    for word in words:
        assert word in str(error.value)


def test_a_parameter_freed_twice_or_nothing_free():
    with pytest.raises(FitError, match="given twice"):
        search_space(["motor.disinhibition=0.3:0.8", "motor.disinhibition=0.4:0.8"])
    with pytest.raises(FitError, match="nothing to fit"):
        search_space([], defaults=False)
    assert parse_free(" motor.forward = 0.1:0.5") == ("motor.forward", 0.1, 0.5)
