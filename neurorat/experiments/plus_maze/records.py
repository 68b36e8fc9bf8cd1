"""What a plus-maze run records, and the metrics a study keeps of it: declared once.

:data:`RECORDING` declares ``recording.nc`` (the Dataset of
:meth:`~neurorat.experiments.plus_maze.experiment.PlusMazeExperiment.run`) except the brain's circuit
populations, which the circuit declares itself (:func:`plus_maze_schema` adds them). Each
variable's ``source`` says where the closed loop reads it:

* ``env.<field>``: the environment's ``State`` (``env.metrics.x``: the true pose, for analysis);
* ``task.<field>``: the task state (lights, touches, the centre sensor);
* ``protocol.<field>``: the protocol state (the seed's arm-to-reward mapping);
* ``obs.<field>``: the observation the brain sensed at the step;
* ``brain.<key>``: the record of :meth:`~neurorat.models.rat.RatBrain.step` (the brain's
  areas declare these, each in its own file: :attr:`~neurorat.models.rat.area.Area.records`);
* ``final.<field>``: the brain state at the end of the run (no ``time`` dim; declared by the
  areas too).

``recorded="always"`` marks what every run keeps, also without a full recording (the metrics'
inputs, :data:`METRIC_INPUTS`, and the trajectory); the rest only a full recording.

:data:`METRICS` declares the per-run metrics of a plus-maze lesion study (``study.nc``): one
scalar per metric, and per-run arrays over ``visit`` and ``arm``.

Only the constants and :mod:`neurorat.recordings.schema` are imported (no JAX).
"""

from __future__ import annotations

import dataclasses

from neurorat.environments.constants import ARM_NAMES, STAGES
from neurorat.models.rat.modes import MODE_LABELS, MotorMode
from neurorat.models.rat.spike_times import SLOT_DIM, SLOT_DIM_DECLARATION
from neurorat.recordings.schema import STRING, Attr, Dim, Schema, Variable

_STAGE_LIST = ", ".join(STAGES)
_MODES = ", ".join(f"{m.value}: {m.label}" for m in MotorMode)


def _v(name, dims, units, meaning, source, dtype="float32", always=False):
    return Variable(name, dims, units, meaning, dtype, source, "always" if always else "full")


T = ("time",)

# fmt: off
_VARIABLES = (
    # the rat and the task (true state, for analysis only)
    _v("x", T, "m", "true position of the rat, east", "env.metrics.x", always=True),
    _v("y", T, "m", "true position of the rat, north", "env.metrics.y", always=True),
    _v("yaw", T, "rad", "true heading, counter-clockwise from east", "env.metrics.yaw",
       always=True),
    _v("lit", T + ("arm",), "", "which arm lights are lit", "task.lit", "bool", True),
    _v("touching", T + ("arm",), "", "the rat touches the arm's end wall", "task.touching",
       "bool", True),
    _v("reward", T, "1", "reward delivered by the task this step", "env.reward", always=True),
    _v("centre_entered", T, "", "the rat entered the maze centre this step",
       "task.centre_entered", "bool", True),
    _v("arm_reward", T + ("arm",), "1", "reward of each arm in this protocol",
       "protocol.arm_reward", always=True),
    # what the brain sensed at the step
    _v("sensor_whiskers", T + ("whisker",), "1", "whisker touch salience in [0, 1]",
       "obs.whiskers"),
    _v("sensor_odometry", T + ("wheel",), "rad", "wheel rotation during the previous step",
       "obs.odometry"),
    _v("sensor_gyro", T, "rad/s", "yaw rate", "obs.gyro"),
    _v("sensor_battery", T, "1", "battery charge (the voltmeter)", "obs.battery"),
    _v("sensor_centre_floor", T, "", "the centre floor touch sensor", "obs.centre_floor",
       "bool"),
    _v("sensor_landmark_direction", T + ("landmark",), "rad",
       "egocentric direction of each landmark (positive left)", "obs.vision.landmark_direction"),
    _v("sensor_landmark_visible", T + ("landmark",), "", "visibility of each landmark",
       "obs.vision.landmark_visible", "bool"),
    _v("sensor_panel_direction", T + ("panel_slot",), "rad",
       "egocentric direction of the goal panels", "obs.vision.panel_direction"),
    _v("sensor_panel_size", T + ("panel_slot",), "rad", "apparent size of the goal panels",
       "obs.vision.panel_size"),
    _v("sensor_panel_lit", T + ("panel_slot",), "", "the goal panels are lit",
       "obs.vision.panel_lit", "bool"),
)
# fmt: on

RECORDING = Schema(
    "plus_maze",
    dims=(
        Dim("time", "control steps of the three stages, 50 ms each"),
        Dim("arm", "the maze's arms, in arm order", ARM_NAMES),
        Dim("wheel", "the robot's two wheels", ("left", "right")),
        Dim("xy", "planar position components (m)", ("x", "y")),
        Dim("whisker", "the whisker groups"),
        Dim("sector", "egocentric direction sectors, counter-clockwise from ahead"),
        Dim("dorsal_channel", "the dorsal basal ganglia's fixed action patterns"),
        Dim("ventral_channel", "the 8 sectors and `dorsal_override`"),
        Dim("cell", "place-cell slots"),
        Dim(
            "code",
            "landmark-relative code of a stimulus: cos and sin of the angle to each landmark",
            ("cos_1", "cos_2", "sin_1", "sin_2"),
        ),
        Dim("taste_unit", "the taste relay"),
        Dim("value_unit", "the value of the current place (`place_reward`, `reward_size`)"),
        Dim("copy_unit", "the high-gain dorsal copy (`dorsal_copy`)"),
        Dim("landmark", "the external landmarks, in `Maze.landmarks` order"),
        Dim(
            "panel_slot",
            "unlabeled goal panels as the eyes report them (sorted by direction, unseen last)",
            size=len(ARM_NAMES),
        ),
    ),
    coords=(
        Variable("time", T, "s", "end of each control step, (step + 1) * dt", "float64"),
        Variable("step", T, "", "control step index, from 0", "int64"),
        Variable("stage", T, "", f"stage of the protocol: {_STAGE_LIST}", STRING),
    ),
    variables=_VARIABLES,
    attrs=(
        Attr("dt", "control step (s)"),
        Attr("physics", "the physics backend (`kinematic` or `brax`)"),
        Attr("lesion", "the lesion string (a JSON list of them for a batch)"),
        Attr("seed", "the seed (a JSON list for a batch)"),
        Attr(
            "parameters",
            "JSON: every parameter path of the brain (docs/brain.md) and the value the run used, "
            'e.g. `"motor.fap_duration": 0.4` (per condition for a batch)',
        ),
        Attr("protocol", "JSON: steps per stage and whether pre-training is rewarded"),
        Attr("brain", "JSON of `BrainConfig`"),
        Attr(
            "mode_labels",
            f"JSON list of the motor modes' labels, indexed by `mode` ({', '.join(MODE_LABELS)})",
        ),
        Attr(
            "gpi_rest",
            'JSON: the resting GPi output of each loop, `{"dorsal": [4], "ventral": [9]}` (the '
            "selection read-outs are fractions of it)",
        ),
        Attr("neurorat_version", "the neurorat version that wrote it"),
        Attr("command_line", "the command that wrote it (`-` from Python)"),
    ),
)

SELECTION_INPUTS = ("dorsal.gpi", "ventral.gpi", "dorsal_salience", "ventral_salience")
"""The circuit populations the paper's selection read-outs are computed from
(:mod:`neurorat.experiments.plus_maze.selection`): the GPi output and the salience input of both
basal ganglia loops. Every run keeps them (``recorded="always"``, :func:`plus_maze_schema`), also
a study's batch without a full recording, so the read-outs' definitions can change without a new
run (16 + 36 + 16 + 36 = 104 bytes per control step and lane, ``benchmarks/read_out_memory.py``)."""

METRIC_INPUTS = (
    *(v.name for v in RECORDING.variables if v.recorded == "always"),
    "wheels", "mode", "clean_selection", "closely_fought", "landmark_occluded", "recruited",
    "corrected", "place_recruited_at", "place_estimate", "place_value", "place_has_stimulus",
    "place_stimulus", *SELECTION_INPUTS,
)  # fmt: skip
"""The variables the metrics read (:func:`~neurorat.experiments.plus_maze.metrics.plus_maze_metrics`):
the task's, those the brain's areas declare (``recorded="always"``: every run records them; a
test checks that the rat's areas declare each) and :data:`SELECTION_INPUTS`."""


def plus_maze_schema(circuit, steps: int | None = None, landmarks=None, brain=()) -> Schema:
    """:data:`RECORDING` completed for one experiment: the variables the ``brain``'s areas
    record (:meth:`~neurorat.models.rat.brain.RatBrain.records`), the populations of its
    ``circuit`` (and its unit dims' sizes and labels), ``steps`` control steps and the names of
    the maze's ``landmarks``."""
    timed = any(SLOT_DIM in v.dims for v in brain)  # brain.spike_record = "times"
    schema = RECORDING.with_circuit(circuit).extended(
        dims=(SLOT_DIM_DECLARATION,) if timed else (),
        variables=(*brain, *spike_count_variables(circuit)),
    )
    schema = dataclasses.replace(schema, variables=tuple(
        dataclasses.replace(v, recorded="always") if v.name in SELECTION_INPUTS else v
        for v in schema.variables
    ))  # fmt: skip
    dims = []
    if steps is not None:
        dims.append(Dim("time", "", size=int(steps)))
    if landmarks is not None:
        dims.append(Dim("landmark", "", tuple(str(name) for name in landmarks)))
    return schema.extended(dims=dims)


def spiking_pools(circuit) -> dict[str, int]:
    """Each pool of spiking neurons of ``circuit`` (``dorsal.gpi``, ``ventral.stn``, ...) and
    its number of neurons (channels x neurons per channel); empty for a rate-coded brain."""
    return {
        name: int(spec.n) * int(spec.population.neurons)
        for name, spec in circuit.populations.items()
        if getattr(spec, "spiking", False) and getattr(spec.population, "neurons", None)
    }


def spike_count_variables(circuit) -> tuple[Variable, ...]:
    """``<pool>_spike_count`` for each spiking pool of ``circuit``: the spikes of all its neurons
    over each control step, kept by every run (``recorded="always"``), also a study's batch
    without a full recording, for the pools' mean firing rates
    (:mod:`neurorat.studies.firing_rates`)."""
    return tuple(
        _v(f"{name}_spike_count", T, "spikes",
           f"spikes of all {n} neurons of {name} over the control step",
           f"brain.{name}_spike_count", always=True)
        for name, n in spiking_pools(circuit).items()
    )  # fmt: skip


def default_plus_maze_schema() -> Schema:
    """:func:`plus_maze_schema` of the default experiment (the paper's protocol, the default
    brain and the replication's maze); builds the circuit, compiles nothing."""
    from neurorat.environments.protocol import PlusMazeProtocol, maze_for_brain
    from neurorat.models.rat.anatomy import brain_circuit, brain_records

    landmarks = [lm.name for lm in maze_for_brain().landmarks]
    return plus_maze_schema(brain_circuit(), PlusMazeProtocol().total, landmarks,
                            brain_records())  # fmt: skip


# ---------------------------------------------------------------------------------- metrics
_ALL = (*STAGES, "overall")


def _metric(name, units, meaning, dtype="int64", dims=()):
    return Variable(name, dims, units, meaning, dtype)


STAGE_FRACTIONS = {
    # the paper's definitions (neurorat.experiments.plus_maze.selection), first
    "clean_selection": "fraction of control steps with a clean selection: exactly one action "
    "selected (the paper's definitions)",
    "indecision": "fraction of control steps with indecision: none or more than one action "
    "selected (the paper's definitions)",
    "closely_fought": "fraction of control steps with a closely fought decision: the runner-up's "
    "GPi below 0.5 x its rest (the paper's definitions)",
    "landmark_occluded": "fraction of control steps with a landmark occluded",
    "occluded_indecision": "fraction of the landmark-occluded steps with indecision (the paper's "
    "definitions; NaN: none occluded)",
    "occluded_dorsal_control": "fraction of the landmark-occluded steps with a fixed action "
    "pattern cleanly selected (the paper's definitions; NaN: none occluded)",
    # the definitions the motor module acts by, labelled
    "clean_selection_motor": "fraction of control steps with a clean selection at the motor's "
    "threshold (motor.disinhibition x rest: motor threshold)",
    "closely_fought_loosened": "fraction of control steps whose ventral runner-up is below 1.0 x "
    "rest (motor.closely_fought: loosened)",
}
"""The per-stage fractions of a run (``<name>_<stage>`` for each stage and ``overall``): the
paper's selection statistics first, then the motor's, labelled."""

METRICS = Schema(
    "plus_maze_metrics",
    dims=(
        Dim("visit", "the visits of a trial, in order", (1, 2, 3, 4)),
        Dim("arm", "the maze's arms, in arm order", ARM_NAMES),
    ),
    variables=(
        *(
            _metric(f"{group}_{s}", "1", f"{meaning} ({s})", "float64")
            for group, meaning in STAGE_FRACTIONS.items()
            for s in _ALL
        ),
        _metric("landmark_occluded_total", "steps", "control steps with the landmark occluded"),
        _metric(
            "landmark_occluded_with_indecision",
            "steps",
            "landmark-occluded steps with indecision (the paper's definitions)",
        ),
        _metric(
            "landmark_occluded_with_dorsal_control",
            "steps",
            "landmark-occluded steps with a fixed action pattern cleanly selected (the paper's "
            "definitions)",
        ),
        _metric(
            "pretraining_descending", "1", "1 if the first pre-training trial visited 7, 5, 3, 1"
        ),
        _metric(
            "pretraining_first_trial_visits", "arms", "arms reached in the first pre-training trial"
        ),
        _metric("pretraining_trials", "trials", "pre-training trials started"),
        _metric(
            "recall_descending",
            "1",
            "1 if the first recall trial visited 7, 5, 3, 1 (the paper's test)",
        ),
        _metric(
            "recall_descending_fraction",
            "1",
            "fraction of complete recall trials in descending order of reward (NaN: none complete)",
            "float64",
        ),
        _metric("recall_first_trial_visits", "arms", "arms reached in the first recall trial"),
        _metric("recall_trials", "trials", "recall trials started"),
        _metric("recall_complete_trials", "trials", "recall trials that reached all four arms"),
        _metric(
            "recall_visits",
            "arms",
            "arm visits (lights turned off by a touch) over all recall trials",
        ),
        _metric("training_rewards", "steps", "rewarded control steps in training"),
        _metric("place_cells", "cells", "place cells recruited"),
        _metric("value_places", "cells", "place cells associated with a reward value"),
        _metric("drift_corrections", "count", "path-integration drift corrections"),
        _metric(
            "stalled",
            "1",
            "1 if the rat went 60 s or more, while a light was lit, without a visit or a return "
            "to the centre (the stall measure)",
        ),
        _metric(
            "longest_idle",
            "s",
            "the longest time, while a light was lit, without a visit or a return to the centre",
            "float64",
        ),
    ),
)
"""The scalar metrics of one plus-maze run in a study (each a variable over ``condition``,
``seed`` of ``study.nc``, with these ``long_name`` and ``units``)."""

RUN_ARRAYS = Schema(
    "plus_maze_run_arrays",
    dims=METRICS.dims,
    variables=(
        _metric(
            "recall_order",
            "1",
            "rewards of the first recall trial's visits (0: no visit)",
            dims=("visit",),
        ),
        _metric(
            "pretraining_order",
            "1",
            "rewards of the first pre-training trial's visits (0: no visit)",
            dims=("visit",),
        ),
        _metric("arm_reward", "1", "the seed's arm-to-reward mapping", dims=("arm",)),
    ),
)
"""The per-run arrays a plus-maze study keeps beside the scalar metrics."""


def metric_docs(schema: Schema) -> dict[str, tuple[str, str]]:
    """``name -> (meaning, units)`` of every variable of ``schema`` (a study protocol's
    ``metric_docs``)."""
    return {v.name: (v.meaning, v.units) for v in schema.variables}
