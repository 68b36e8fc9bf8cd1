"""A study run's identity is the whole condition: distinct conditions never share a run, equal
ones do, and a study written with the older key resumes without rerunning what it holds."""

from __future__ import annotations

import itertools
import json

import pytest
from click.testing import CliRunner

from neurorat.cli import main
from neurorat.lesion import Lesion
from neurorat.recordings.netcdf import load
from neurorat.studies import batch, plan_study, store, study

TINY = {"pretraining": 100, "training": 100, "recall": 100}

# every term form of the grammar: population, area, gain, projection, learning (with and
# without a gain, with a window), windows in each unit and open at either end, parameters
DISTINCT = [
    "sham",
    "amygdala",
    "amygdala=0.5",
    "amygdala=0.25",
    "stn",
    "dorsal.stn",
    "place_cells->amygdala",
    "place_cells->amygdala=0.5",
    "learning(place_cells->amygdala)",
    "learning(place_cells->amygdala)=0.5",
    "learning(place_cells->amygdala)@0:1",
    "amygdala@1:2",
    "amygdala@1:2ms",
    "amygdala@1:2steps",
    "amygdala@1000:2000ms",
    "amygdala@:2",
    "amygdala@1:",
    "amygdala=0.5@1:2",
    "hippocampus.place_width=0.25",
    "hippocampus.place_width=0.2500001",
    "dopamine=0.05",
    "dorsal.dopamine=0.05",
    "amygdala+place_cells->amygdala",
    "place_cells->amygdala+learning(place_cells->amygdala)",
    "amygdala+hippocampus.place_width=0.25",
    "amygdala@1:2+amygdala@3:4",
]
EQUAL = [
    ("sham", "intact", "none", "control", ""),
    ("stn=0.5", "stn=0.50", "stn = 5e-1", "stn=+0.5"),
    ("stn", "stn=0", "stn=0.0", "stn=-0"),
    ("amygdala+stn", "stn+amygdala"),
    ("amygdala@20:40step", "amygdala@20:40steps", "amygdala @ 20 : 40 steps"),
    ("learning(place_cells -> amygdala)", "learning(place_cells->amygdala)=0"),
    ("amygdala@1:2+amygdala@3:4", "amygdala@3:4+amygdala@1:2"),
]


def key(spec) -> str:
    return store.lesion_key(Lesion.parse(spec))


def test_every_distinct_condition_has_its_own_key():
    keys = {spec: key(spec) for spec in DISTINCT}
    for a, b in itertools.combinations(DISTINCT, 2):
        assert keys[a] != keys[b], (a, b)


@pytest.mark.parametrize("forms", EQUAL)
def test_equal_conditions_share_one_key(forms):
    assert len({key(f) for f in forms}) == 1, forms


def test_the_key_holds_every_field_of_every_term():
    term = Lesion.parse("learning(place_cells->amygdala)=0.5@1:2ms").terms[0]
    (entry,) = json.loads(key("learning(place_cells->amygdala)=0.5@1:2ms"))
    assert set(entry) == {f for f in term.__dataclass_fields__}
    assert entry == {"target": "place_cells->amygdala", "value": 0.5, "start": 1.0,
                     "stop": 2.0, "unit": "ms", "learning": True}  # fmt: skip


def test_a_cut_and_its_learning_off_form_are_two_runs_of_a_plan():
    plan = plan_study(
        "plus_maze",
        ["sham", "cut:place_cells->amygdala", "nolearn:learning(place_cells->amygdala)"],
        1,
        protocol_options=TINY,
    )
    assert plan.n_runs == 3 and len(plan.lesions) == 3
    # equal conditions under two names share their runs
    same = plan_study("plus_maze", ["a:stn=0.5", "b:stn=5e-1", "c:stn=0.5+amygdala",
                                    "d:amygdala+stn=0.5"], 2, protocol_options=TINY)  # fmt: skip
    assert same.n_cells == 8 and same.n_runs == 4


def test_labels_are_exact_so_close_values_are_not_one_condition():
    a, b = Lesion.parse("stn=0.1234567"), Lesion.parse("stn=0.1234568")
    assert str(a) != str(b) and Lesion.parse(str(a)) == a
    assert key(a) != key(b)
    assert str(Lesion.parse("stn=0.5@1:2")) == "stn=0.5@1:2"  # short numbers stay short


def test_legacy_keys_are_upgraded_from_the_condition_text():
    from neurorat.studies import identity

    for spec in DISTINCT:
        lesion = Lesion.parse(spec)
        assert identity.upgrade_legacy_key(identity.legacy_key(lesion), str(lesion)) == key(spec)
    cut, off = "place_cells->amygdala", "learning(place_cells->amygdala)"
    assert identity.legacy_key(Lesion.parse(cut)) == identity.legacy_key(Lesion.parse(off))
    with pytest.raises(ValueError, match="does not match"):
        identity.upgrade_legacy_key(identity.legacy_key(Lesion.parse("stn")), "gpe")


def test_a_study_of_the_older_format_resumes_without_rerunning(tmp_path, monkeypatch):
    from neurorat.studies import identity

    out = tmp_path / "old"
    conditions = {"sham": "sham", "stn": "stn=0.123456789", "cut": "stn->gpi"}
    options = {"phase_duration": 0.05}
    with monkeypatch.context() as old:  # write it as the previous version did
        old.setattr(store, "lesion_key", identity.legacy_key)
        old.setattr(store, "FORMAT", "neurorat-study/1")
        old.setattr(identity, "IDENTITY", 1)
        first = study("selection", conditions, 2, out=out,
                      protocol_options=options)  # fmt: skip
    assert json.loads((out / store.MANIFEST).read_text())["format"] == "neurorat-study/1"
    monkeypatch.setattr(batch, "_run_batch", lambda *a, **k: pytest.fail("ran a batch"))
    again = study("selection", conditions, 2, out=out, protocol_options=options)
    for name in first.data_vars:
        assert first[name].equals(again[name]), name
    manifest = json.loads((out / store.MANIFEST).read_text())
    assert manifest["format"] == store.FORMAT
    assert manifest["conditions"]["stn"]["key"] == key("stn=0.123456789")


def lesion_cli(*args):
    return CliRunner().invoke(main, ["lesion", *args], catch_exceptions=False)


def test_cli_a_cut_and_learning_off_in_one_folder_are_run_apart(tmp_path):
    out = tmp_path / "D"
    tiny = ["--seeds", "1", "--steps-per-stage", "40", "--resamples", "99", "--quiet",
            "--out", str(out)]  # fmt: skip
    cut = ["--condition", "sham", "--condition", "cut:place_cells->amygdala"]
    first = lesion_cli(*cut, *tiny)
    assert first.exit_code == 0, first.output
    nolearn = ["--condition", "nolearn:learning(place_cells->amygdala)"]
    second = lesion_cli(*cut, *nolearn, *tiny)
    assert second.exit_code == 0, second.output
    assert "nothing to run" not in second.output
    assert "to run: 1 runs" in second.output
    ds = load(out / "study.nc")
    assert list(ds.condition.values) == ["sham", "cut", "nolearn"]
    assert list(ds.lesion.values) == ["sham", "place_cells->amygdala",
                                      "learning(place_cells->amygdala)"]  # fmt: skip
    ran = set()
    for path in store.batch_files(out):
        ran |= {str(x) for x in load(path).lesion.values}
    assert ran == {"sham", "place_cells->amygdala", "learning(place_cells->amygdala)"}
