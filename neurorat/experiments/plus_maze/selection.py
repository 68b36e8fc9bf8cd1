"""The paper's selection statistics of a plus-maze run, read out apart from the motor module.

Koene et al. report how cleanly the basal ganglia select (sec. 5): clean selection on 94.5% of the
pre-training steps and 98.3% of the recall steps, closely fought decisions on 37% and 22%, and,
of the 1841 steps with a landmark occluded, 78 with indecision and 498 under dorsal control.
This module computes those statistics by the paper's own definitions from what every run keeps
(:data:`~neurorat.experiments.plus_maze.records.SELECTION_INPUTS`: the GPi output and the
salience input of both loops) and the loops' resting GPi output. The motor module acts at its
own threshold (``motor.disinhibition``, whatever works behaviourally); the definitions here are
parameters of the read-out (:class:`ReadOutParams`), not of the brain, so changing them needs no
new simulation.

The definitions (``docs/replication.md``, selection definitions):

actions
    The paper's two loops together: the dorsal loop's 4 fixed action patterns and the ventral
    loop's 8 orienting sectors, 12 actions. The ventral loop's ninth channel, the dorsal
    override, is no action: it is "a high gain copy of the most salient signal to the dorsal
    pathway" (sec. 2.1) whose winning means that "the navigation behavior is overridden". The
    loops are judged as one because the paper judges them so: the motor stops when "the basal
    ganglia modules produce no clear action selection (none or more than one action is
    disinhibited)", and the override exists "to insure that the dorsal and ventral basal ganglia
    do not simultaneously disinhibit competing actions"; the saliences of both loops share "a
    common normalized range of values across all modalities", so they can be ranked together.
selected
    An action whose GPi output is at most ``selected`` times its resting output (default 0.1).
    The paper's winner "is the only channel that is not active" (an inverse winner-takes-all):
    in GPR's units the output of a channel that is not active is at its floor, zero; the
    default allows a tenth of the tonic output for the decoded rate of a spiking loop and a ramp
    that has not quite reached its floor. The paper's own figures require a criterion stricter
    than half the resting level: 94.5% clean and 37% closely fought in the same pre-training
    steps means at least 31.5% of them had a runner-up below half its rest that was *not*
    selected (``shared/reference/gpr-model.md``). ``selected=0`` is the literal reading.
clean
    Exactly one action selected.
indecision
    Not clean: none, or more than one action selected.
runner-up
    The second most salient action (ties go to the lower action index); there is none when no
    second action has any salience.
closely fought
    A runner-up exists and its GPi output is below ``closely_fought`` times its resting output
    (default 0.5: "the level of inhibition on the second most salience action was less than half
    the resting level inhibition", sec. 5).
dorsal control
    A clean selection whose action is a fixed action pattern ("responding to a collision or
    feeding impulse with action selection being processed by the dorsal basal ganglia").
"""

from __future__ import annotations

import json
from collections.abc import Mapping

import numpy as np

from neurorat.environments.constants import STAGES
from neurorat.experiments.plus_maze.records import SELECTION_INPUTS
from neurorat.parameters import ParameterSpace, field, parameter_set
from neurorat.parameters import specs as declarations

N_DORSAL = 4
"""The dorsal loop's channels, all actions (the fixed action patterns)."""
N_ORIENTING = 8
"""The ventral loop's orienting sectors (its channels but the last, the dorsal override)."""
N_ACTIONS = N_DORSAL + N_ORIENTING

REST_ATTR = "gpi_rest"
"""The recording attr holding the resting GPi output of both loops (JSON ``{"dorsal": [4],
"ventral": [9]}``), which the read-outs are relative to."""


@parameter_set(pytree=False)
class ReadOutParams:
    """The definitions of the paper's selection statistics (see the module docstring): fractions
    of each action's resting GPi output."""

    selected: float = field(
        0.1, low=0.0, high=1.0,
        doc="an action is selected when its GPi output is at most this fraction of its resting "
        "output (0: the literal 'not active', output at zero)",
        source="Koene et al. sec. 2.1: the winner 'is the only channel that is not active'; "
        "their sec. 5 figures need a criterion below 0.5 (docs/replication.md)",
    )  # fmt: skip
    closely_fought: float = field(
        0.5, low=0.0, high=1.0,
        doc="a decision is closely fought when the runner-up's GPi output is below this "
        "fraction of its resting output",
        source="Koene et al. sec. 5: 'the level of inhibition on the second most salience action "
        "was less than half the resting level inhibition'",
    )  # fmt: skip


READ_OUT = ReadOutParams()
"""The paper's definitions, the default of every read-out."""


def read_out_parameters() -> ParameterSpace:
    """The read-out's parameters under ``read_out.<field>`` (``read_out.selected``,
    ``read_out.closely_fought``), with their ranges: a space apart from the brain's."""
    declared = {f"read_out.{name}": spec for name, spec in declarations(ReadOutParams).items()}
    return ParameterSpace(declared, namespaces=("read_out",))


def read_out_params(read_out=None) -> ReadOutParams:
    """``read_out`` as :class:`ReadOutParams`: ``None`` (the paper's), an instance, or a mapping
    of fields or ``read_out.*`` paths to values (checked against the declared ranges)."""
    if read_out is None:
        return READ_OUT
    if isinstance(read_out, ReadOutParams):
        return read_out
    if not isinstance(read_out, Mapping):
        raise TypeError(
            "read_out must be ReadOutParams or a mapping of its fields, got "
            f"{type(read_out).__name__}"
        )
    paths = {k if str(k).startswith("read_out.") else f"read_out.{k}": v for k, v in
             read_out.items()}  # fmt: skip
    checked = read_out_parameters().check(paths)
    return ReadOutParams(**{p.split(".", 1)[1]: v for p, v in checked.items()})


def resting_levels(run, rest=None) -> tuple[np.ndarray, np.ndarray]:
    """The resting GPi output of the dorsal (4) and ventral (9) loops: ``rest`` when given (a
    pair, e.g. :attr:`~neurorat.models.rat.RatBrain.resting_gpi`), else the recording's
    :data:`REST_ATTR` attr."""
    if rest is None:
        attrs = getattr(run, "attrs", None)
        if attrs is None or REST_ATTR not in attrs:
            raise KeyError(
                f"the selection read-outs are relative to the resting GPi output: give rest= "
                f"(RatBrain.resting_gpi) or a recording with the {REST_ATTR!r} attr"
            )
        levels = json.loads(attrs[REST_ATTR])
        rest = (levels["dorsal"], levels["ventral"])
    dorsal, ventral = (np.asarray(r, np.float32) for r in rest)
    if dorsal.shape != (N_DORSAL,) or ventral.shape != (N_ORIENTING + 1,):
        raise ValueError(
            f"resting levels must have shapes ({N_DORSAL},) and ({N_ORIENTING + 1},), got "
            f"{dorsal.shape} and {ventral.shape}"
        )
    if np.any(~np.isfinite(dorsal)) or np.any(~np.isfinite(ventral)):
        raise ValueError("resting levels must be finite")
    return dorsal, ventral


def _inputs(run) -> dict[str, np.ndarray]:
    out = {}
    for name in SELECTION_INPUTS:
        try:
            out[name] = np.asarray(run[name])
        except KeyError:
            raise KeyError(
                f"the selection read-outs read {name!r}, which the run lacks (every plus-maze "
                "run keeps it)"
            ) from None
    return out


def selection_steps(run, rest=None, read_out=None) -> dict[str, np.ndarray]:
    """The read-outs of every control step of ``run`` (a Dataset or a mapping holding
    :data:`~neurorat.experiments.plus_maze.records.SELECTION_INPUTS` over ``(..., time,
    channel)``), relative to the resting levels (``rest``, see :func:`resting_levels`) by the
    definitions ``read_out`` (:func:`read_out_params`; default the paper's).

    Returns arrays over the run's leading dims and ``time``: ``selected`` (..., 12) which
    actions are selected (4 fixed action patterns, then the 8 orienting sectors), ``n_selected``,
    ``clean``, ``indecision``, ``winner`` (the selected action of a clean step, else -1),
    ``dorsal_control`` (clean, and the action a fixed action pattern), ``runner_up`` (the second
    most salient action, -1: none) and ``closely_fought``."""
    params = read_out_params(read_out)
    rest_d, rest_v = resting_levels(run, rest)
    x = _inputs(run)
    gpi = np.concatenate([x["dorsal.gpi"], x["ventral.gpi"][..., :N_ORIENTING]], axis=-1)
    salience = np.concatenate(
        [x["dorsal_salience"], x["ventral_salience"][..., :N_ORIENTING]], axis=-1
    )
    # thresholds in float32, as the brain computes its own (motor.disinhibition x rest): at the
    # motor's threshold the read-out then judges a step exactly as the motor did
    rest = np.concatenate([rest_d, rest_v[:N_ORIENTING]]).astype(np.float32)
    if gpi.shape[-1] != N_ACTIONS or salience.shape != gpi.shape:
        raise ValueError(
            f"expected {N_DORSAL} dorsal and {N_ORIENTING + 1} ventral channels, got GPi of "
            f"shape {gpi.shape} and salience of shape {salience.shape}"
        )
    selected = gpi <= np.float32(params.selected) * rest
    n_selected = selected.sum(axis=-1)
    clean = n_selected == 1
    winner = np.where(clean, np.argmax(selected, axis=-1), -1)
    order = np.argsort(-salience, axis=-1, kind="stable")
    second = order[..., 1]
    exists = np.take_along_axis(salience, second[..., None], axis=-1)[..., 0] > 0
    runner_up = np.where(exists, second, -1)
    y2 = np.take_along_axis(gpi, second[..., None], axis=-1)[..., 0]
    return {
        "selected": selected,
        "n_selected": n_selected,
        "clean": clean,
        "indecision": ~clean,
        "winner": winner,
        "dorsal_control": clean & (winner >= 0) & (winner < N_DORSAL),
        "runner_up": runner_up,
        "closely_fought": exists & (y2 < np.float32(params.closely_fought) * rest[second]),
    }


def stage_fractions(flag: np.ndarray, stage_of: np.ndarray, among=None) -> dict[str, float]:
    """Fraction of steps with ``flag`` (over ``time``, the last axis) per stage of ``stage_of``
    and ``"overall"``; with ``among`` (a flag of the same shape), the fraction of the steps with
    ``among`` (NaN where a stage has none)."""
    flag = np.asarray(flag, bool)
    among = np.ones_like(flag) if among is None else np.asarray(among, bool)
    masks = {s: stage_of == s for s in STAGES}
    masks["overall"] = np.ones_like(stage_of, bool)
    out = {}
    for name, mask in masks.items():
        base = among & mask
        n = int(base.sum())
        out[name] = float((flag & base).sum() / n) if n else float("nan")
    return out


def selection_fractions(run, rest=None, read_out=None, stage=None) -> dict:
    """The paper's statistics of one run per stage and overall (fractions of control steps):
    ``clean_selection``, ``indecision``, ``closely_fought``, and, of the steps with a landmark
    occluded, ``landmark_occluded`` (their fraction of all steps), ``occluded_indecision`` and
    ``occluded_dorsal_control`` (fractions of the occluded steps); ``stage`` defaults to the
    run's ``stage`` coordinate."""
    steps = selection_steps(run, rest, read_out)
    stage_of = np.asarray(run["stage"]) if stage is None else np.asarray(stage)
    occluded = np.asarray(run["landmark_occluded"], bool)
    return {
        "clean_selection": stage_fractions(steps["clean"], stage_of),
        "indecision": stage_fractions(steps["indecision"], stage_of),
        "closely_fought": stage_fractions(steps["closely_fought"], stage_of),
        "landmark_occluded": stage_fractions(occluded, stage_of),
        "occluded_indecision": stage_fractions(steps["indecision"], stage_of, among=occluded),
        "occluded_dorsal_control": stage_fractions(
            steps["dorsal_control"], stage_of, among=occluded
        ),
    }


SENSITIVITY_SELECTED = (0.0, 0.1, 0.25, 0.4, 0.5, 0.75, 0.9)
"""The ``selected`` values of :func:`read_out_sensitivity` by default (fractions of rest)."""
SENSITIVITY_CLOSELY_FOUGHT = (0.5, 0.75, 1.0)
"""The ``closely_fought`` values of :func:`read_out_sensitivity` by default."""


def read_out_sensitivity(
    run, rest=None, selected=SENSITIVITY_SELECTED, closely_fought=SENSITIVITY_CLOSELY_FOUGHT
):
    """Clean selection, indecision and closely fought per stage (fractions of control steps,
    any dims in front of ``time`` pooled) as the read-out's definitions vary, from one run or a
    batch's kept arrays (no new simulation): an ``xarray.Dataset`` over ``selected``,
    ``closely_fought`` and ``stage``."""
    import xarray as xr

    stage_of = np.asarray(run["stage"])
    shape = (len(selected), len(closely_fought), len(STAGES))
    out = {name: np.zeros(shape) for name in ("clean_selection", "indecision", "closely_fought")}
    for i, s in enumerate(selected):
        for j, f in enumerate(closely_fought):
            steps = selection_steps(run, rest, {"selected": s, "closely_fought": f})
            for k, stage in enumerate(STAGES):
                within = stage_of == stage
                out["clean_selection"][i, j, k] = steps["clean"][..., within].mean()
                out["indecision"][i, j, k] = steps["indecision"][..., within].mean()
                out["closely_fought"][i, j, k] = steps["closely_fought"][..., within].mean()
    dims = ("selected", "closely_fought_below", "stage")
    coords = {"selected": list(selected), "closely_fought_below": list(closely_fought),
              "stage": list(STAGES)}  # fmt: skip
    return xr.Dataset({k: (dims, v) for k, v in out.items()}, coords=coords)
