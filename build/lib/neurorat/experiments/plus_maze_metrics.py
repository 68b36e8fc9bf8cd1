"""Read-outs of a plus-maze recording: selection quality, visit orders, the place map.

All functions take one run: the Dataset of :meth:`PlusMazeExperiment.run` (dims ``time``, ...),
or the same run as a plain mapping ``name -> numpy array`` (what a study's batch holds per
lane: its step records, with the ``stage`` and ``time`` coordinates, see
:meth:`~neurorat.experiments.plus_maze.PlusMazeExperiment.time_coordinates`), which gives the
same numbers without building a Dataset. They use only what every run records
(:data:`~neurorat.experiments.plus_maze_records.METRIC_INPUTS`): lights, the arm-to-reward
mapping, selection flags, modes, true pose, the final place map.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import xarray as xr

from neurorat._names import nearest
from neurorat.constants import ARM_NAMES, PRETRAINING, RECALL, STAGES, TRAINING, MotorMode
from neurorat.experiments.plus_maze_records import METRIC_INPUTS

PAPER = {
    # The replication's figures as the seed paper reports them (Koene et al., sec. 5): fractions
    # of control steps with a clean / closely fought selection, and landmark-occluded steps.
    "clean_selection": {"overall": 0.962, PRETRAINING: 0.945, RECALL: 0.983},
    "closely_fought": {PRETRAINING: 0.37, RECALL: 0.22},
    "landmark_occluded_steps": {"total": 1841, "with_indecision": 78, "with_dorsal_control": 498},
}

COORDINATES = ("stage", "time")
"""The coordinates the metrics read besides :data:`METRIC_INPUTS` (a mapping holds them as
arrays over ``time``)."""


def _values(run, name: str) -> np.ndarray:
    """The numpy array of variable or coordinate ``name`` of a run (Dataset or mapping)."""
    return np.asarray(run[name])


def _touches(run) -> tuple[np.ndarray, np.ndarray]:
    """Steps and arms of every light turned off by a touch, in time order (then arm order)."""
    lit = _values(run, "lit").astype(bool)
    touching = _values(run, "touching").astype(bool)
    previous = np.vstack([np.ones((1, lit.shape[1]), bool), lit[:-1]])
    return np.nonzero(previous & touching)


def visits(ds) -> list[tuple[int, int]]:
    """(step, arm) of every light turned off by a touch, in time order."""
    steps, arms = _touches(ds)
    return [(int(s), int(a)) for s, a in zip(steps, arms, strict=True)]


def trials(ds, stage: str) -> list[list[int]]:
    """Arms in the order first reached in each trial of ``stage`` (a trial starts when its lights
    are lit on the rat's return to the centre; pre-training's first starts at step 0)."""
    return _trials(ds, stage, _values(ds, "stage"), _touches(ds))


def _trials(run, stage: str, stage_of: np.ndarray, touches) -> list[list[int]]:
    lit = _values(run, "lit").astype(bool)
    in_stage = np.nonzero(stage_of == stage)[0]
    if len(in_stage) == 0:
        return []
    first, last = in_stage[0], in_stage[-1]
    n_lit = lit.sum(axis=1)
    before = np.concatenate([[0 if stage != PRETRAINING else -1], n_lit[:-1]])
    arms = lit.shape[1]
    # a trial starts where every light is lit and was not on the step before
    span = slice(first, last + 1)
    onsets = (n_lit[span] == arms) & (before[span] < arms)
    starts = (first + np.nonzero(onsets)[0]).tolist()
    if stage == PRETRAINING and (not starts or starts[0] != first):
        starts = [int(first), *starts]
    bounds = [*starts, int(last) + 1]
    steps, touched = touches  # in time order: each trial's touches are one slice
    edges = np.searchsorted(steps, bounds, side="left")
    first_reached = [  # each arm once, in the order first touched
        list(dict.fromkeys(touched[a:b].tolist()))
        for a, b in zip(edges[:-1], edges[1:], strict=True)
    ]
    return first_reached


STALL_SECONDS = 60.0
"""A rat has stalled when it goes this long, while a light is lit, without a visit or a return
to the centre. A rat that does the task returns or visits every ~10-30 s; its longest such
period on the development seeds (0-99) is at most ~62 s in the rats that complete recall, and
most stalled rats stay stalled for the rest of the run (minutes)."""


def idle_periods(ds) -> list[tuple[int, int]]:
    """``(first step, length in steps)`` of every period between task events (a visit, a return
    to the centre; the run's start and end bound the first and last) during which a light was
    lit on most of its steps, in time order."""
    return _idle_periods(ds, _touches(ds)[0])


def _idle_periods(run, visit_steps: np.ndarray) -> list[tuple[int, int]]:
    lit = _values(run, "lit").astype(bool).any(axis=1)
    entered = np.nonzero(_values(run, "centre_entered"))[0]
    events = np.union1d(visit_steps, entered).astype(int)  # sorted, each step once
    bounds = np.concatenate([[0], events, [len(lit)]])
    lit_steps = np.concatenate([[0], np.cumsum(lit)])
    starts, ends = bounds[:-1], bounds[1:]
    lengths = ends - starts
    idle = lengths > 0
    starts, ends, lengths = starts[idle], ends[idle], lengths[idle]
    # the fraction of lit steps, as lit[a:b].mean(): their count over the period's length
    lit_fraction = (lit_steps[ends] - lit_steps[starts]) / lengths
    keep = lit_fraction > 0.5
    return list(zip(starts[keep].tolist(), lengths[keep].tolist(), strict=True))


def stall(ds, seconds: float = STALL_SECONDS) -> dict:
    """The stall measure of a run: its longest idle period (:func:`idle_periods`) in seconds
    and where it starts, and whether it lasts ``seconds`` or more (``stalled``)."""
    return _stall(_values(ds, "time"), idle_periods(ds), seconds)


def _stall(time: np.ndarray, periods, seconds: float) -> dict:
    dt = float(time[1] - time[0]) if len(time) > 1 else 1.0
    start, length = max(periods, key=lambda p: p[1]) if periods else (0, 0)
    return {
        "stalled": bool(length * dt >= seconds),
        "longest_idle_s": round(length * dt, 6),
        "longest_idle_start_s": round(start * dt, 6),
        "stall_threshold_s": float(seconds),
    }


def reward_order(ds, arms: list[int]) -> list[int]:
    """Reward magnitudes (the true mapping) of ``arms``."""
    return _rewards(_values(ds, "arm_reward")[-1], arms)


def _rewards(mapping: np.ndarray, arms) -> list[int]:
    return [int(round(mapping[a])) for a in arms]


def is_descending(order: list[int]) -> bool:
    """True for a complete trial visited in descending order of reward (7, 5, 3, 1)."""
    return len(order) == len(ARM_NAMES) and all(
        a > b for a, b in zip(order[:-1], order[1:], strict=True)
    )


def stage_fraction(flag, ds) -> dict[str, float]:
    """Fraction of steps with ``flag`` (a DataArray or array over ``time``) per stage and
    overall."""
    stage_of = _values(ds, "stage")
    return _stage_fractions(np.asarray(flag), {s: stage_of == s for s in STAGES})


def _stage_fractions(flag: np.ndarray, in_stage: dict) -> dict[str, float]:
    values = flag.astype(bool)
    out = {s: float(values[steps].mean()) for s, steps in in_stage.items()}
    out["overall"] = float(values.mean())
    return out


def place_map(ds) -> xr.Dataset:
    """Recruited place cells: where the rat truly was when each was recruited (analysis only),
    whether it is associated with a value, and its path-integration estimate."""
    at = _values(ds, "place_recruited_at").astype(int)
    used = at >= 0
    x = np.where(used, _values(ds, "x")[np.clip(at, 0, None)], np.nan)
    y = np.where(used, _values(ds, "y")[np.clip(at, 0, None)], np.nan)
    cells = np.nonzero(used)[0]
    return xr.Dataset(
        {
            "x": ("cell", x[cells]),
            "y": ("cell", y[cells]),
            "value": ("cell", _values(ds, "place_value")[cells]),
            "recruited_at": ("cell", at[cells]),
        },
        coords={"cell": cells},
    )


def check_inputs(ds) -> None:
    """Raise a ``KeyError`` naming the first input of the metrics (:data:`METRIC_INPUTS`, and
    the coordinates :data:`COORDINATES`) that ``ds`` (a Dataset, or a mapping of arrays) lacks,
    and the nearest name it has."""
    if isinstance(ds, xr.Dataset):
        names = [str(name) for name in ds.variables]
        if "time" in ds.dims:  # without a coordinate, xarray reads the dim as its index
            names.append("time")
    elif isinstance(ds, Mapping):
        names = [str(name) for name in ds]
    else:
        raise TypeError(
            "the metrics read a plus-maze Dataset (or a mapping of its arrays), got "
            f"{type(ds).__name__}"
        )
    for name in (*METRIC_INPUTS, *COORDINATES):
        if name not in names:
            guess = nearest(name, names)
            hint = f"; did you mean {guess!r}?" if guess else ""
            raise KeyError(
                f"the plus-maze metrics read {name!r}, which the recording lacks{hint} (every "
                "run records it: is this a plus-maze recording?)"
            )


def plus_maze_metrics(ds) -> dict:
    """The replication's metrics (the keys promised by ``metrics.json``) of one run: a Dataset,
    or a mapping ``name -> array`` of :data:`METRIC_INPUTS` and :data:`COORDINATES` (the same
    numbers); the inputs are checked first (:func:`check_inputs`)."""
    check_inputs(ds)
    run = {name: _values(ds, name) for name in (*METRIC_INPUTS, *COORDINATES)}
    stage_of = run["stage"]
    in_stage = {s: stage_of == s for s in STAGES}
    mode = run["mode"].astype(int)
    clean = run["clean_selection"].astype(bool)
    occluded = run["landmark_occluded"].astype(bool)
    touches = _touches(run)
    pre = _trials(run, PRETRAINING, stage_of, touches)
    rec = _trials(run, RECALL, stage_of, touches)
    mapping = run["arm_reward"][-1]
    rec_orders = [_rewards(mapping, t) for t in rec]
    complete = [o for o in rec_orders if len(o) == len(ARM_NAMES)]
    recruited = run["place_recruited_at"].astype(int) >= 0  # the cells of place_map
    return {
        "clean_selection": _stage_fractions(clean, in_stage),
        "closely_fought": _stage_fractions(run["closely_fought"], in_stage),
        "landmark_occluded_steps": {
            "total": int(occluded.sum()),
            "with_indecision": int((occluded & ~clean).sum()),
            "with_dorsal_control": int((occluded & (mode == MotorMode.FIXED_ACTION)).sum()),
        },
        "pretraining_order": _rewards(mapping, pre[0]) if pre else [],
        "recall_order": rec_orders[0] if rec_orders else [],
        "recall_trials": rec_orders,
        "recall_descending_fraction": (
            float(np.mean([is_descending(o) for o in complete])) if complete else float("nan")
        ),
        "pretraining_trials": [_rewards(mapping, t) for t in pre],
        "training_rewards": int((run["reward"][in_stage[TRAINING]] > 0).sum()),
        "place_cells": int(recruited.sum()),
        "value_places": int((run["place_value"][recruited] > 0).sum()),
        "drift_corrections": int(run["corrected"].sum()),
        "stall": _stall(run["time"], _idle_periods(run, touches[0]), STALL_SECONDS),
        "arm_reward": [int(round(v)) for v in mapping],
    }


def selection_read_outs(
    ds: xr.Dataset,
    rest_dorsal,
    rest_ventral,
    disinhibition: float,
    closely_fought: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Clean selection and closely fought per control step, recomputed from a full recording's
    GPi outputs (``dorsal.gpi``, ``ventral.gpi``) and ventral saliences with the read-out
    thresholds given (fractions of the resting levels ``rest_dorsal`` (4,), ``rest_ventral``
    (9,)), by the definitions the brain uses (:meth:`~neurorat.agent.RatBrain.step`): a
    channel is selected below ``disinhibition * rest``; the selection is clean when exactly one
    action is selected over both loops (:func:`neurorat.agent.motor.is_clean`); closely fought
    when the second most salient ventral channel is below ``closely_fought * rest``."""
    from neurorat.agent.motor import is_clean

    for name in ("dorsal.gpi", "ventral.gpi", "ventral_salience"):
        if name not in ds.variables:
            raise KeyError(f"the selection read-outs need {name!r}: give a full recording")
    gpi_d = ds["dorsal.gpi"].values
    gpi_v = ds["ventral.gpi"].values
    rest_d, rest_v = np.asarray(rest_dorsal), np.asarray(rest_ventral)
    n_dorsal = (gpi_d < disinhibition * rest_d).sum(-1)
    n_ventral = (gpi_v < disinhibition * rest_v)[..., :-1].sum(-1)
    clean = is_clean(n_dorsal, n_ventral)
    runner_up = np.argsort(-ds["ventral_salience"].values, axis=-1, kind="stable")[..., 1]
    y2 = np.take_along_axis(gpi_v, runner_up[..., None], axis=-1)[..., 0]
    fought = y2 < closely_fought * rest_v[runner_up]
    return clean, fought


def selection_sensitivity(
    ds: xr.Dataset,
    rest_dorsal,
    rest_ventral,
    disinhibition=(0.9, 0.75, 0.5, 0.4, 0.25, 0.1),
    closely_fought=(1.0, 0.75, 0.5),
) -> xr.Dataset:
    """Clean selection and closely fought per stage (fractions of control steps) as the
    read-out thresholds vary, from full recordings (:func:`selection_read_outs`); any dims in
    front of ``time`` (``seed``) are averaged over. Dims ``disinhibition``, ``closely_fought``,
    ``stage``."""
    stage = ds.stage.values
    clean_out = np.zeros((len(disinhibition), len(closely_fought), len(STAGES)))
    fought_out = np.zeros_like(clean_out)
    for i, d in enumerate(disinhibition):
        for j, f in enumerate(closely_fought):
            clean, fought = selection_read_outs(ds, rest_dorsal, rest_ventral, d, f)
            for k, s in enumerate(STAGES):
                clean_out[i, j, k] = clean[..., stage == s].mean()
                fought_out[i, j, k] = fought[..., stage == s].mean()
    dims = ("disinhibition", "closely_fought", "stage")
    coords = {"disinhibition": list(disinhibition), "closely_fought": list(closely_fought),
              "stage": list(STAGES)}  # fmt: skip
    return xr.Dataset(
        {"clean_selection": (dims, clean_out), "closely_fought_fraction": (dims, fought_out)},
        coords=coords,
    )
