"""Lesion studies: batched runs equal runs alone, resume after a crash, validation up front."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

import neurorat
from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment
from neurorat.experiments.plus_maze.metrics import plus_maze_metrics
from neurorat.lesion import Lesion, LesionError
from neurorat.studies import StudyError, batch, plan_study, run_study, store, study
from neurorat.studies import plan as plan_module
from neurorat.studies.protocols import _plus_maze_experiment, flatten_plus_maze_metrics

TINY = {"pretraining": 100, "training": 100, "recall": 100}
TINY_KEY = tuple(sorted({**TINY, "pretraining_rewards": False}.items()))
WINDOWED = "amygdala@40:160steps"


def tiny(conditions, seeds, **kw):
    kw.setdefault("batch_size", 2)
    return study("plus_maze", conditions, seeds, protocol_options=TINY, **kw)


def metrics_alone(lesion: str, seed: int) -> dict:
    exp = _plus_maze_experiment("kinematic", TINY_KEY)
    parsed = Lesion.parse(lesion)
    records = exp.run_pairs([(parsed, seed)])
    one = {k: v[0] for k, v in records.items()}
    ds = exp.to_dataset(one, seeds=[seed], lesions=[parsed], batched=False)
    return flatten_plus_maze_metrics(plus_maze_metrics(ds))[0]


def scalar_metrics(ds):
    """The study's metrics (its ``failure`` reasons are text, not a metric)."""
    return [v for v in json.loads(ds.attrs["metrics"]) if ds[v].dims == ("condition", "seed")]


@pytest.fixture(scope="module")
def reference():
    """An uninterrupted in-memory study: sham and a windowed lesion, 3 seeds."""
    return tiny({"sham": "sham", "amy": WINDOWED}, 3)


def test_study_is_exported_and_shaped(reference):
    assert neurorat.study is study
    ds = reference
    assert dict(ds.sizes)["condition"] == 2 and dict(ds.sizes)["seed"] == 3
    assert list(ds.condition.values) == ["sham", "amy"]
    assert list(ds.lesion.values) == ["sham", WINDOWED]
    for name in ("clean_selection_overall", "closely_fought_recall", "recall_descending",
                 "recall_descending_fraction", "place_cells", "value_places",
                 "landmark_occluded_total", "recall_visits", "pretraining_descending"):  # fmt: skip
        assert ds[name].dims == ("condition", "seed"), name
        assert "long_name" in ds[name].attrs
    assert ds.recall_order.dims == ("condition", "seed", "visit")
    assert json.loads(ds.attrs["conditions"]) == {"sham": "sham", "amy": WINDOWED}
    assert json.loads(ds.attrs["seeds"]) == [0, 1, 2]
    assert json.loads(ds.attrs["protocol_parameters"])["protocol"]["recall"] == 100
    assert ds.attrs["physics"] == "kinematic" and ds.attrs["neurorat_version"]
    assert "command_line" in ds.attrs and ds.attrs["control"] == "sham"
    # the reward mapping is permuted per seed, identically in every group
    assert (ds.arm_reward.sel(condition="sham") == ds.arm_reward.sel(condition="amy")).all()
    assert len({tuple(r) for r in ds.arm_reward.sel(condition="sham").values}) > 1


def test_batched_study_equals_each_run_alone():
    # 4 seeds x 2 conditions in batches of 3: every run shares its batch with other lesions
    ds = tiny({"sham": "sham", "amy": WINDOWED}, 4, batch_size=3)
    differs = False
    for condition, spec in (("sham", "sham"), ("amy", WINDOWED)):
        for seed in range(4):
            alone = metrics_alone(spec, seed)
            for name, value in alone.items():
                got = ds[name].sel(condition=condition, seed=seed).item()
                assert got == value or (np.isnan(got) and np.isnan(value)), (condition, seed, name)
    for name in scalar_metrics(ds):
        a, b = ds[name].sel(condition="sham").values, ds[name].sel(condition="amy").values
        differs |= not np.array_equal(a, b, equal_nan=True)
    assert differs, "the amygdala lesion changed no metric"


def test_resume_after_a_crash_equals_an_uninterrupted_run(reference, tmp_path, monkeypatch):
    out = tmp_path / "study"
    real = batch._run_batch
    calls = []

    def crash_after_two(protocol, pairs, **kw):
        if len(calls) == 2:
            raise RuntimeError("simulated crash")
        calls.append([seed for _, seed in pairs])
        return real(protocol, pairs, **kw)

    monkeypatch.setattr(batch, "_run_batch", crash_after_two)
    with pytest.raises(RuntimeError, match="simulated crash"):
        tiny({"sham": "sham", "amy": WINDOWED}, 3, out=out)
    batches = sorted((out / "batches").iterdir())
    assert [p.name for p in batches] == ["batch-00000.nc", "batch-00001.nc"]
    assert (out / "manifest.json").exists() and not (out / "study.nc").exists()
    assert not list(out.rglob("*.tmp"))

    calls.clear()
    monkeypatch.setattr(batch, "_run_batch", lambda p, pairs, **kw: calls.append(pairs) or
                        real(p, pairs, **kw))  # fmt: skip
    resumed = tiny({"sham": "sham", "amy": WINDOWED}, 3, out=out)
    assert len(calls) == 1  # 6 runs, 4 done: one batch of 2 left
    xr.testing.assert_identical(resumed.drop_attrs(), reference.drop_attrs())
    on_disk = neurorat.load(out / "study.nc")
    for name in scalar_metrics(reference):
        np.testing.assert_array_equal(on_disk[name].values, reference[name].values)
    assert list(on_disk.condition.values) == ["sham", "amy"]
    assert not list(out.rglob("*.tmp"))

    # everything done: nothing runs, the result is reassembled
    calls.clear()
    again = tiny({"sham": "sham", "amy": WINDOWED}, 3, out=out)
    assert calls == []
    xr.testing.assert_identical(again.drop_attrs(), reference.drop_attrs())


def test_a_crash_while_writing_leaves_no_partial_file(tmp_path, monkeypatch):
    out = tmp_path / "study"
    real = xr.Dataset.to_netcdf

    def half_written(self, path, *args, **kw):
        with open(path, "wb") as handle:
            handle.write(b"CDF\x01 partial")
        raise OSError("disk full")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", half_written)
    with pytest.raises(OSError, match="disk full"):
        tiny(["sham"], 2, out=out)
    monkeypatch.setattr(xr.Dataset, "to_netcdf", real)
    assert not list(out.rglob("*.nc")) and not list(out.rglob("*.tmp"))
    # a stale temporary of a killed process is cleaned up on resume
    (out / "batches").mkdir(exist_ok=True)
    (out / "batches" / ".batch-00000.nc.abcd.tmp").write_bytes(b"junk")
    ds = tiny(["sham"], 2, out=out)
    assert ds.sizes["seed"] == 2 and not list(out.rglob("*.tmp"))


def test_changed_configuration_is_refused_and_additions_allowed(tmp_path, monkeypatch):
    out = tmp_path / "study"
    tiny({"sham": "sham"}, 2, out=out)
    manifest = (out / "manifest.json").read_text()
    with pytest.raises(StudyError, match=r"parameters\.protocol\.recall: 100 -> 120"):
        study("plus_maze", ["sham"], 2, out=out,
              protocol_options={**TINY, "recall": 120})  # fmt: skip
    with pytest.raises(StudyError, match="record"):
        tiny({"sham": "sham"}, 2, out=out, record=True)
    with pytest.raises(StudyError, match="condition 'sham' was 'sham'.*now 'stn'"):
        tiny({"sham": "stn"}, 2, out=out)
    assert (out / "manifest.json").read_text() == manifest  # refusals write nothing

    pairs = []
    real = batch._run_batch
    monkeypatch.setattr(batch, "_run_batch", lambda p, batch, **kw: pairs.extend(batch) or
                        real(p, batch, **kw))  # fmt: skip
    ds = tiny({"sham": "sham"}, 3, out=out)  # one more seed: only it runs (padded to 2 lanes)
    assert {seed for _, seed in pairs} == {2}
    assert list(ds.seed.values) == [0, 1, 2]
    assert json.loads((out / "manifest.json").read_text())["seeds"] == {"start": 0, "stop": 3}


def no_simulation(monkeypatch):
    def boom(*args, **kwargs):
        raise AssertionError("a simulation was started")

    monkeypatch.setattr(batch, "_run_batch", boom)
    monkeypatch.setattr(PlusMazeExperiment, "run_pairs", boom)


@pytest.mark.parametrize(
    "conditions, seeds, error, message",
    [
        (["sham", "amygdla"], 2, LesionError, "condition 'amygdla'.*did you mean 'amygdala'"),
        (["stn@1:x"], 2, LesionError, "malformed time window"),
        (["stn@2:1"], 2, LesionError, "start < stop"),
        (["stn=1.5"], 2, LesionError, r"outside \[0, 1\]"),
        (["stn=-0.1"], 2, LesionError, r"outside \[0, 1\]"),
        (["dopamine=3"], 2, LesionError, "outside the allowed range"),
        (["amygdala@400:500steps"], 2, LesionError, "after the end"),
        (["amygdala@100:150"], 2, LesionError, "did you mean 'amygdala@100:150steps'"),
        (["sham"], 0, StudyError, "at least one seed"),
        (["sham"], [], StudyError, "at least one seed"),
        (["sham"], [1, 1], StudyError, "given twice"),
        ([], 2, StudyError, "at least one condition"),
        ({"a": "sham", "b": "stn", "c": "gpe->stm"}, 2, LesionError, "condition 'c'.*projection"),
    ],
)
def test_bad_input_fails_before_anything_runs(conditions, seeds, error, message, tmp_path,
                                              monkeypatch):  # fmt: skip
    no_simulation(monkeypatch)
    out = tmp_path / "never"
    with pytest.raises(error, match=message):
        tiny(conditions, seeds, out=out)
    assert not out.exists()


def test_bad_protocol_physics_and_options_suggest_names(monkeypatch):
    no_simulation(monkeypatch)
    with pytest.raises(StudyError, match="did you mean 'plus_maze'"):
        study("plus_maz", ["sham"], 1)
    with pytest.raises(StudyError, match="did you mean 'kinematic'"):
        study("plus-maze", ["sham"], 1, physics="kinematc")
    with pytest.raises(StudyError, match="did you mean 'recall'"):
        study("plus-maze", ["sham"], 1, protocol_options={"recal": 10})
    with pytest.raises(StudyError, match="at least 1"):
        study("plus-maze", ["sham"], 1, protocol_options={"recall": 0})
    with pytest.raises(StudyError, match="batch_size"):
        study("plus-maze", ["sham"], 1, batch_size=0, protocol_options=TINY)


def test_plan_counts_work_and_names_groups():
    plan = plan_study("plus-maze", ["sham", "no-amy:amygdala", "stn@1.0:2.0", "intact"], 5,
                      protocol_options=TINY, batch_size=4)  # fmt: skip
    assert list(plan.conditions) == ["sham", "no-amy", "stn@1.0:2.0", "intact"]
    assert str(plan.conditions["no-amy"]) == "amygdala"
    assert plan.control == "sham" and plan.control_is_sham
    assert plan.n_todo == 15  # 'intact' is the same lesion as 'sham': its runs are shared
    assert plan.n_batches == 4 and plan.lanes == 4
    assert plan.steps_left == 4 * 4 * 300
    text = plan.describe()
    assert "4 conditions x 5 seeds" in text and "4 batches" in text
    no_sham = plan_study("plus-maze", ["stn", "gpe"], 2, protocol_options=TINY)
    assert no_sham.control == "stn" and "no sham condition" in no_sham.describe()


def test_settings_of_every_condition_keep_the_sham_control_and_the_keys():
    shared = {"motor.disinhibition": 0.6}
    plan = plan_study("plus-maze", ["stn", "sham", "no-amy:amygdala"], 2, protocol_options=TINY,
                      parameters=shared)  # fmt: skip
    assert plan.control == "sham" and plan.control_is_sham
    assert str(plan.conditions["sham"]) == "motor.disinhibition=0.6"
    assert str(plan.conditions["no-amy"]) == "amygdala+motor.disinhibition=0.6"
    # the same study written out condition by condition: the same runs, by their keys
    by_hand = plan_study("plus-maze", ["stn+motor.disinhibition=0.6",
                                       "sham:motor.disinhibition=0.6",
                                       "no-amy:amygdala+motor.disinhibition=0.6"], 2,
                         protocol_options=TINY)  # fmt: skip
    assert [store.lesion_key(x) for x in plan.lesions] == [
        store.lesion_key(x) for x in by_hand.lesions]  # fmt: skip
    assert not by_hand.control_is_sham  # written out, nothing says which group is the control
    assert plan_study("plus-maze", ["sham"], 1, protocol_options=TINY,
                      parameters="motor.disinhibition=0.6").conditions == {"sham": plan.conditions["sham"]}  # fmt: skip
    with pytest.raises(LesionError, match="condition 'both' with the settings of every"):
        plan_study("plus-maze", ["both:motor.disinhibition=0.5"], 1, protocol_options=TINY,
                   parameters=shared)  # fmt: skip
    with pytest.raises(StudyError, match="got list"):
        plan_study("plus-maze", ["sham"], 1, protocol_options=TINY, parameters=[0.6])


def test_seed_sets_stay_ranges_when_merged_and_old_lists_are_read():
    merge, encode, decode = store.merge_seeds, store.encode_seeds, store.decode_seeds
    assert merge(range(20), range(40)) == range(40)  # a study grown from 20 to 40 seeds
    assert merge(range(100), range(50, 10**9)) == range(10**9)
    assert merge([3, 5], [5, 8]) == [3, 5, 8]
    chain = merge(range(100, 200), range(0, 300))
    assert list(chain) == [*range(100, 200), *range(100), *range(200, 300)]
    assert 150 in chain and 300 not in chain and chain[100] == 0 and len(chain) == 300
    cut = merge([7, 1000], range(10**6))  # a range cut at the listed seeds, never expanded
    assert len(cut) == 10**6 and all(isinstance(p, range) for p in cut.parts[1:])
    assert encode(range(5, 10)) == {"start": 5, "stop": 10}
    assert encode(merge(range(10), [3, 50])) == [{"start": 0, "stop": 10}, 50]
    for seeds in (range(5, 10), [4, 2, 9], chain, cut):
        assert list(decode(json.loads(json.dumps(encode(seeds))))) == list(seeds)
    assert decode([0, 1, 2]) == [0, 1, 2]  # the manifests of older versions
    with pytest.raises(StudyError, match="cannot read the seeds"):
        decode({"start": "a"})


def test_a_huge_study_is_planned_lazily_and_refused_before_any_work(monkeypatch, tmp_path):
    no_simulation(monkeypatch)
    plan = plan_study("plus-maze", ["sham", "amygdala"], 10**8, protocol_options=TINY,
                      out=tmp_path / "huge")  # fmt: skip
    assert plan.seeds == range(10**8) and plan.n_todo == 2 * 10**8
    assert plan.manifest["seeds"] == {"start": 0, "stop": 10**8}
    first = next(plan.batches())
    assert [seed for _, seed in first] == list(range(16))
    assert plan.estimate_memory() > 10**11 and plan.estimate_disk() > 10**11
    assert "to run: 200,000,000 runs" in plan.describe()
    monkeypatch.setattr(plan_module, "available_memory", lambda: 8 * 10**9)
    with pytest.raises(StudyError, match=r"refusing the study: 2 conditions x 100,000,000 seeds"
                       r".*of memory \(available: 8\.0 GB\)"):  # fmt: skip
        run_study(plan)
    assert not (tmp_path / "huge").exists()


@pytest.mark.parametrize(
    "seeds, message",
    [
        ("5-2", "runs backwards"),
        (2**32 + 1, "the last seed 4294967296 is outside"),
        (range(2**32 - 1, 2**32 + 1), "outside"),
        ("1,x", "cannot read seeds 'x'"),
        (1.5, "count or a list"),
    ],
)
def test_bad_seeds_are_refused(seeds, message, monkeypatch):
    no_simulation(monkeypatch)
    with pytest.raises(StudyError, match=message):
        plan_study("plus-maze", ["sham"], seeds, protocol_options=TINY)
