"""Lesions resolved once against a description: the resolved form, reused as it is everywhere,
and the explicit batch of ``simulate(conditions=...)``."""

import importlib

import numpy as np
import pytest

import neurorat as nr
from neurorat import Lesion, LesionError
from neurorat.circuits import ResolvedLesion, compile_circuit, plot_circuit, resolve_lesion
from neurorat.models.gpr import basal_ganglia
from neurorat.models.rat import brain_circuit

resolution = importlib.import_module("neurorat.circuits.resolution")


@pytest.fixture(scope="module")
def rat():
    return brain_circuit()


@pytest.fixture
def count_resolutions(monkeypatch):
    """How many lesion terms were resolved against a circuit."""
    calls = []
    original = resolution._resolve_term

    def counting(term, d):
        calls.append(str(term))
        return original(term, d)

    monkeypatch.setattr(resolution, "_resolve_term", counting)
    return calls


def test_terms_map_to_their_targets(rat):
    r = resolve_lesion("stn=0.5+gpe->stn+hippocampus+dopamine=0.05+vision@1:2", rat)
    assert r.mapping == {
        "stn=0.5": ("dorsal.stn", "ventral.stn"),
        "gpe->stn": ("dorsal.gpe->dorsal.stn", "ventral.gpe->ventral.stn"),
        "hippocampus": ("place_cells",),
        "dopamine=0.05": ("dorsal.dopamine", "ventral.dopamine"),
        "vision@1:2": ("vision",),
    }
    assert r.parameters == {"dorsal.dopamine": 0.05, "ventral.dopamine": 0.05} and r.windowed
    assert r.gains()["ventral.stn"] == 0.5 and r.gains()["vision"] == 0.0
    table = r.table()
    row = rat.lesion_targets.index("vision")
    np.testing.assert_array_equal(table[row, 0], [0.0, 1.0, 2.0])
    assert np.all(table[rat.lesion_targets.index("touch"), :, 0] == 1.0)
    assert str(r) == "stn=0.5+gpe->stn+hippocampus+dopamine=0.05+vision@1:2"


def test_a_resolved_lesion_is_used_as_it_is(count_resolutions):
    bg = basal_ganglia(3)
    r = resolve_lesion("stn+gpe->gpi=0.5", bg, 0.001, steps=100, what="the test")
    assert len(count_resolutions) == 2
    assert resolve_lesion(r, bg, 0.001, steps=100) is r  # same run: nothing done again
    assert resolve_lesion(r, basal_ganglia(3)) is r  # an equal circuit built again
    compile_circuit(bg, 0.001).params(r)
    nr.simulate(bg, {"salience": [0.5, 0.2, 0.0]}, 0.001, duration=0.1, lesion=r)
    plot_circuit(bg, lesion=r)
    assert len(count_resolutions) == 2
    with pytest.raises(LesionError, match="resolved against circuit 'basal_ganglia\\[gpr2001\\]'"):
        resolve_lesion(r, basal_ganglia(4))
    steps = resolve_lesion("stn@10:20steps", bg, 0.001)
    with pytest.raises(LesionError, match="steps of 0.001 s, but this run's steps are 0.002 s"):
        resolve_lesion(steps, bg, 0.002)


def test_simulate_resolves_each_condition_once(count_resolutions):
    bg = basal_ganglia(3)
    nr.simulate(bg, {"salience": [0.5, 0.2, 0.0]}, 0.001, duration=0.05,
                conditions=["sham", "stn", "gpe=0.5+gpi@0.01:0.02"])  # fmt: skip
    assert sorted(count_resolutions) == ["gpe=0.5", "gpi@0.01:0.02", "stn"]


def test_a_study_protocol_resolves_each_lesion_once(count_resolutions):
    from neurorat.studies.protocols import make_protocol

    protocol = make_protocol("selection", "kinematic", {"phase_duration": 0.02, "n_channels": 3})
    stn = Lesion.parse("stn")
    protocol.validate_lesion(stn)
    protocol.prepare([stn])
    protocol.run_batch([(stn, 0), (stn, 1), (Lesion(), 0)], record=False)
    assert count_resolutions == ["stn"]


def test_one_lesion_never_adds_a_dim_and_a_batch_is_explicit():
    bg = basal_ganglia(3)
    inputs = {"salience": [0.5, 0.2, 0.0]}
    one = nr.simulate(bg, inputs, 0.001, duration=0.02, lesion="stn")
    assert one.gpi.dims == ("time", "channel") and one.attrs["lesion"] == "stn"
    batch = nr.simulate(bg, inputs, 0.001, duration=0.02, conditions=["stn"])
    assert batch.gpi.dims == ("condition", "time", "channel")
    np.testing.assert_array_equal(batch.gpi.values[0], one.gpi.values)
    with pytest.raises(LesionError, match="lesion= takes one lesion.*conditions="):
        nr.simulate(bg, inputs, 0.001, duration=0.02, lesion=["sham", "stn"])
    with pytest.raises(ValueError, match="not both"):
        nr.simulate(bg, inputs, 0.001, duration=0.02, lesion="stn", conditions=["sham"])
    with pytest.raises(ValueError, match="conditions= is a list of lesions or a dict"):
        nr.simulate(bg, inputs, 0.001, duration=0.02, conditions="stn")
    with pytest.raises(LesionError, match="one lesion was expected.*conditions="):
        resolve_lesion({"a": "stn"}, bg)


def test_the_resolved_form_is_a_value():
    bg = basal_ganglia(3)
    a, b = resolve_lesion("stn", bg, 0.001), resolve_lesion("stn", basal_ganglia(3), 0.001)
    assert a == b and hash(a) == hash(b) and isinstance(a, ResolvedLesion)
    assert resolve_lesion(None, bg).is_sham and resolve_lesion("sham", bg).table().shape == (
        len(bg.lesion_targets), 1, 3,
    )  # fmt: skip
