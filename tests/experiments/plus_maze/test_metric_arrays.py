"""The plus-maze metrics of a run given as a mapping of arrays (a study's lane) equal those of
its Dataset, exactly; the vectorised trial and idle-period read-outs equal their definitions
written as loops; and a study's batch keeps the metrics of each run's own Dataset."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import xarray as xr

from neurorat.environments.constants import PRETRAINING, RECALL, STAGES, TRAINING
from neurorat.experiments.plus_maze.metrics import (
    COORDINATES,
    check_inputs,
    idle_periods,
    place_map,
    plus_maze_metrics,
    stage_fraction,
    stall,
    trials,
    visits,
)
from neurorat.experiments.plus_maze.records import METRIC_INPUTS
from neurorat.studies.firing_rates import mean_firing_rates

DT = 0.05
REST_D = np.full(4, 0.17, np.float32)
REST_V = np.linspace(0.15, 0.17, 9).astype(np.float32)


def synthetic_run(seed: int, steps: int = 600) -> xr.Dataset:
    """A plus-maze-shaped run with random lights (blocks of all lit, arms switched off by
    touches, dark gaps), touches, centre entries, flags and a place map."""
    rng = np.random.default_rng(seed)
    lit = np.zeros((steps, 4), bool)
    touching = rng.random((steps, 4)) < 0.02
    k = 0
    while k < steps:  # a trial: every light on, then one off at each touch, then dark
        length = int(rng.integers(20, 120))
        block = np.ones((min(length, steps - k), 4), bool)
        for arm in range(4):
            off = int(rng.integers(1, length + 10))
            block[off:, arm] = False
        lit[k : k + len(block)] = block
        k += len(block) + int(rng.integers(0, 15))
    third = steps // 3
    stage = np.array([PRETRAINING] * third + [TRAINING] * third + [RECALL] * (steps - 2 * third))
    at = np.where(rng.random(20) < 0.6, rng.integers(0, steps, 20), -1).astype(np.int32)
    data = {
        "x": ("time", rng.normal(size=steps)),
        "y": ("time", rng.normal(size=steps)),
        "yaw": ("time", rng.normal(size=steps)),
        "lit": (("time", "arm"), lit),
        "touching": (("time", "arm"), touching),
        "reward": ("time", np.where(rng.random(steps) < 0.05, 1.0, 0.0)),
        "centre_entered": ("time", rng.random(steps) < 0.03),
        "arm_reward": (("time", "arm"), np.tile(rng.permutation([1.0, 3.0, 5.0, 7.0]), (steps, 1))),
        "wheels": (("time", "wheel"), rng.normal(size=(steps, 2))),
        "mode": ("time", rng.integers(0, 4, steps).astype(np.int32)),
        "clean_selection": ("time", rng.random(steps) < 0.9),
        "closely_fought": ("time", rng.random(steps) < 0.3),
        "landmark_occluded": ("time", rng.random(steps) < 0.2),
        "recruited": ("time", rng.random(steps) < 0.01),
        "corrected": ("time", rng.random(steps) < 0.02),
        "place_recruited_at": ("cell", at),
        "place_estimate": (("cell", "xy"), rng.normal(size=(20, 2))),
        "place_value": ("cell", np.where(rng.random(20) < 0.5, rng.random(20), 0.0)),
        "place_has_stimulus": ("cell", rng.random(20) < 0.5),
        "place_stimulus": (("cell", "code"), rng.random((20, 3))),
        "dorsal.gpi_spike_count": ("time", rng.integers(0, 9, steps).astype(np.int32)),
        # the selection read-outs' inputs: GPi outputs from 0 to 1.5 x rest, some saliences 0
        "dorsal.gpi": (("time", "dorsal_channel"),
                       (REST_D * rng.uniform(0, 1.5, (steps, 4))).astype(np.float32)),
        "ventral.gpi": (("time", "ventral_channel"),
                        (REST_V * rng.uniform(0, 1.5, (steps, 9))).astype(np.float32)),
        "dorsal_salience": (("time", "dorsal_channel"),
                            np.where(rng.random((steps, 4)) < 0.8, 0, rng.random((steps, 4)))),
        "ventral_salience": (("time", "ventral_channel"), rng.random((steps, 9))),
    }  # fmt: skip
    coords = {"time": (np.arange(steps) + 1) * DT, "stage": ("time", stage)}
    rest = json.dumps({"dorsal": REST_D.tolist(), "ventral": REST_V.tolist()})
    return xr.Dataset(data, coords=coords, attrs={"dt": DT, "gpi_rest": rest})


def arrays(ds: xr.Dataset) -> dict:
    """The run as a study's lane holds it: name -> numpy array."""
    return {str(name): ds[name].values for name in ds.variables}


def reference_trials(ds, stage):
    """:func:`trials` as the loops that define it."""
    lit = ds.lit.values.astype(bool)
    in_stage = np.nonzero(ds.stage.values == stage)[0]
    if len(in_stage) == 0:
        return []
    first, last = in_stage[0], in_stage[-1]
    n_lit = lit.sum(axis=1)
    before = np.concatenate([[0 if stage != PRETRAINING else -1], n_lit[:-1]])
    starts = [k for k in range(first, last + 1) if n_lit[k] == 4 and before[k] < 4]
    if stage == PRETRAINING and (not starts or starts[0] != first):
        starts = [first, *starts]
    bounds = [*starts, last + 1]
    out = []
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        order = []
        for step, arm in visits(ds):
            if a <= step < b and arm not in order:
                order.append(arm)
        out.append(order)
    return out


def reference_idle_periods(ds):
    """:func:`idle_periods` as the loop that defines it."""
    lit = ds.lit.values.astype(bool).any(axis=1)
    events = sorted({s for s, _ in visits(ds)} | set(np.nonzero(ds.centre_entered.values)[0]))
    bounds = [0, *[int(s) for s in events], len(lit)]
    return [(a, b - a) for a, b in zip(bounds[:-1], bounds[1:], strict=True)
            if b > a and lit[a:b].mean() > 0.5]  # fmt: skip


def same(a, b) -> bool:
    """Exactly equal, the types of the numbers too (NaN equals NaN)."""
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return type(a) is type(b) and a == b


@pytest.mark.parametrize("seed", range(6))
def test_the_read_outs_equal_their_definitions(seed):
    ds = synthetic_run(seed)
    for stage in STAGES:
        expected = reference_trials(ds, stage)
        assert same(trials(ds, stage), expected) and same(trials(arrays(ds), stage), expected)
    assert any(len(t) > 1 for t in trials(ds, RECALL))  # the runs have trials to order
    assert same(idle_periods(ds), reference_idle_periods(ds))
    assert same(idle_periods(arrays(ds)), reference_idle_periods(ds))


@pytest.mark.parametrize("seed", range(6))
def test_the_metrics_of_a_mapping_equal_those_of_its_dataset(seed):
    ds = synthetic_run(seed)
    run = arrays(ds)
    assert same(plus_maze_metrics(run, rest=(REST_D, REST_V)), plus_maze_metrics(ds))
    assert same(stall(run), stall(ds)) and same(visits(run), visits(ds))
    assert same(stage_fraction(run["mode"] > 1, run), stage_fraction(ds["mode"] > 1, ds))
    assert place_map(run).identical(place_map(ds))
    pools = {"dorsal.gpi": 6}
    assert same(mean_firing_rates(run, pools, dt=DT), mean_firing_rates(ds, pools))
    assert same(mean_firing_rates(run, pools, dt=DT, stage=RECALL),
                mean_firing_rates(ds, pools, stage=RECALL))  # fmt: skip


def test_a_dataset_without_a_time_coordinate_counts_in_steps():
    ds = synthetic_run(1).drop_vars("time")  # xarray reads the dim as 0, 1, 2, ...
    longest = max(length for _, length in reference_idle_periods(ds))
    assert plus_maze_metrics(ds)["stall"]["longest_idle_s"] == longest


def test_a_mapping_without_an_input_is_refused_with_the_nearest_name():
    run = arrays(synthetic_run(0))
    assert set(METRIC_INPUTS) | set(COORDINATES) <= set(run)
    with pytest.raises(KeyError, match="give rest="):  # a mapping has no gpi_rest attr
        plus_maze_metrics(run)
    run["stages"] = run.pop("stage")
    with pytest.raises(KeyError, match="'stage'.*did you mean 'stages'"):
        check_inputs(run)
    with pytest.raises(TypeError, match="got list"):
        plus_maze_metrics([1, 2])
    with pytest.raises(ValueError, match="needs dt"):
        mean_firing_rates(arrays(synthetic_run(0)), {"dorsal.gpi": 6})


TINY = {"pretraining": 100, "training": 100, "recall": 100}


def test_a_study_batch_keeps_the_metrics_of_each_runs_dataset():
    from neurorat.experiments.plus_maze.metrics import plus_maze_metrics as metrics_of
    from neurorat.lesion import Lesion
    from neurorat.studies.protocols import flatten_plus_maze_metrics, make_protocol

    protocol = make_protocol("plus_maze", "kinematic", TINY)
    lesions = [Lesion.parse(x) for x in ("sham", "hippocampus", "amygdala@40:160steps")]
    protocol.prepare(lesions)
    pairs = [(lesion, seed) for seed in (3, 4) for lesion in lesions]
    results = protocol.run_batch(pairs, record=False)
    exp = protocol.experiment
    conditions = [(protocol.condition(lesion), seed) for lesion, seed in pairs]
    records = exp.run_pairs(conditions, entries=protocol._entries)
    differs = False
    for i, (lesion, seed) in enumerate(conditions):
        one = {k: v[i] for k, v in records.items()}
        ds = exp.to_dataset(one, seeds=[seed], lesions=[lesion], batched=False)
        for name, values in exp.time_coordinates().items():  # what each lane's arrays share
            assert ds[name].dims == ("time",) and np.array_equal(ds[name].values, values)
        metrics, extra = flatten_plus_maze_metrics(metrics_of(ds))
        assert same(results[i]["metrics"], metrics), pairs[i]
        for name, (dims, value) in extra.items():
            assert results[i]["extra"][name][0] == dims
            assert np.array_equal(results[i]["extra"][name][1], value)
        assert results[i]["recording"] is None
        sham = results[3 * (i // 3)]["metrics"]  # the same seed's sham run
        differs |= not same(results[i]["metrics"], sham)
    assert differs, "no lesion changed a metric"
