"""Read-outs of a plus-maze recording: selection quality, visit orders, the place map.

All functions take the Dataset of :meth:`PlusMazeExperiment.run` (dims ``time``, ...) and use
only what every run records (:data:`~neurorat.experiments.plus_maze_records.METRIC_INPUTS`):
lights, the arm-to-reward mapping, selection flags, modes, true pose, the final place map.
"""

from __future__ import annotations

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


def visits(ds: xr.Dataset) -> list[tuple[int, int]]:
    """(step, arm) of every light turned off by a touch, in time order."""
    lit = ds.lit.values.astype(bool)
    touching = ds.touching.values.astype(bool)
    previous = np.vstack([np.ones((1, lit.shape[1]), bool), lit[:-1]])
    off = previous & touching
    steps, arms = np.nonzero(off)
    return [(int(s), int(a)) for s, a in zip(steps, arms, strict=True)]


def trials(ds: xr.Dataset, stage: str) -> list[list[int]]:
    """Arms in the order first reached in each trial of ``stage`` (a trial starts when its lights
    are lit on the rat's return to the centre; pre-training's first starts at step 0)."""
    lit = ds.lit.values.astype(bool)
    stage_of = ds.stage.values
    in_stage = np.nonzero(stage_of == stage)[0]
    if len(in_stage) == 0:
        return []
    first, last = in_stage[0], in_stage[-1]
    n_lit = lit.sum(axis=1)
    before = np.concatenate([[0 if stage != PRETRAINING else -1], n_lit[:-1]])
    arms = lit.shape[1]
    starts = [k for k in range(first, last + 1) if n_lit[k] == arms and before[k] < arms]
    if stage == PRETRAINING and (not starts or starts[0] != first):
        starts = [first, *starts]
    bounds = [*starts, last + 1]
    touched = visits(ds)
    out = []
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        order = []
        for step, arm in touched:
            if a <= step < b and arm not in order:
                order.append(arm)
        out.append(order)
    return out


def reward_order(ds: xr.Dataset, arms: list[int]) -> list[int]:
    """Reward magnitudes (the true mapping) of ``arms``."""
    mapping = ds.arm_reward.values[-1]
    return [int(round(mapping[a])) for a in arms]


def is_descending(order: list[int]) -> bool:
    """True for a complete trial visited in descending order of reward (7, 5, 3, 1)."""
    return len(order) == len(ARM_NAMES) and all(
        a > b for a, b in zip(order[:-1], order[1:], strict=True)
    )


def stage_fraction(flag: xr.DataArray, ds: xr.Dataset) -> dict[str, float]:
    """Fraction of steps with ``flag`` per stage and overall."""
    values = flag.values.astype(bool)
    out = {s: float(values[ds.stage.values == s].mean()) for s in STAGES}
    out["overall"] = float(values.mean())
    return out


def place_map(ds: xr.Dataset) -> xr.Dataset:
    """Recruited place cells: where the rat truly was when each was recruited (analysis only),
    whether it is associated with a value, and its path-integration estimate."""
    at = ds.place_recruited_at.values.astype(int)
    used = at >= 0
    x = np.where(used, ds.x.values[np.clip(at, 0, None)], np.nan)
    y = np.where(used, ds.y.values[np.clip(at, 0, None)], np.nan)
    cells = np.nonzero(used)[0]
    return xr.Dataset(
        {
            "x": ("cell", x[cells]),
            "y": ("cell", y[cells]),
            "value": ("cell", ds.place_value.values[cells]),
            "recruited_at": ("cell", at[cells]),
        },
        coords={"cell": cells},
    )


def check_inputs(ds: xr.Dataset) -> None:
    """Raise a ``KeyError`` naming the first input of the metrics (:data:`METRIC_INPUTS`, and
    the ``stage`` coordinate) that ``ds`` lacks, and the nearest variable it has."""
    if not isinstance(ds, xr.Dataset):
        raise TypeError(f"the metrics read a plus-maze Dataset, got {type(ds).__name__}")
    for name in (*METRIC_INPUTS, "stage"):
        if name not in ds.variables:
            guess = nearest(name, map(str, ds.variables))
            hint = f"; did you mean {guess!r}?" if guess else ""
            raise KeyError(
                f"the plus-maze metrics read {name!r}, which the recording lacks{hint} (every "
                "run records it: is this a plus-maze recording?)"
            )


def plus_maze_metrics(ds: xr.Dataset) -> dict:
    """The replication's metrics (the keys promised by ``metrics.json``); the inputs are
    checked first (:func:`check_inputs`)."""
    check_inputs(ds)
    mode = ds["mode"].values.astype(int)
    clean = ds.clean_selection.values.astype(bool)
    occluded = ds.landmark_occluded.values.astype(bool)
    pre = trials(ds, PRETRAINING)
    rec = trials(ds, RECALL)
    rec_orders = [reward_order(ds, t) for t in rec]
    complete = [o for o in rec_orders if len(o) == len(ARM_NAMES)]
    pm = place_map(ds)
    return {
        "clean_selection": stage_fraction(ds.clean_selection, ds),
        "closely_fought": stage_fraction(ds.closely_fought, ds),
        "landmark_occluded_steps": {
            "total": int(occluded.sum()),
            "with_indecision": int((occluded & ~clean).sum()),
            "with_dorsal_control": int((occluded & (mode == MotorMode.FIXED_ACTION)).sum()),
        },
        "pretraining_order": reward_order(ds, pre[0]) if pre else [],
        "recall_order": rec_orders[0] if rec_orders else [],
        "recall_trials": rec_orders,
        "recall_descending_fraction": (
            float(np.mean([is_descending(o) for o in complete])) if complete else float("nan")
        ),
        "pretraining_trials": [reward_order(ds, t) for t in pre],
        "training_rewards": int((ds.reward.values[ds.stage.values == TRAINING] > 0).sum()),
        "place_cells": int(pm.sizes["cell"]),
        "value_places": int((pm.value > 0).sum()),
        "drift_corrections": int(ds.corrected.values.sum()),
        "arm_reward": [int(round(v)) for v in ds.arm_reward.values[-1]],
    }
