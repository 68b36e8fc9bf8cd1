"""The protocols a lesion study can run, each behind one small interface.

A study protocol knows its circuit (to validate lesions against), its parameters (recorded in the
study's manifest: a change is refused on resume), how many steps one run takes, and how to run a
batch of ``(lesion, seed)`` pairs as ONE vmapped program and turn each run into flat scalar
metrics (and, when asked, its recording).

* ``plus_maze``: the closed-loop plus-maze replication
  (:class:`neurorat.experiments.plus_maze.PlusMazeExperiment`); metrics from
  :func:`neurorat.experiments.plus_maze_metrics.plus_maze_metrics`, flattened.
* ``selection``: the five-phase basal ganglia selection experiment
  (:func:`neurorat.experiments.selection.standard_experiment`); metrics from its
  :func:`~neurorat.experiments.selection.phase_table`. The model is deterministic, so seeds only
  replicate (every seed of a condition gives the same numbers).
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
import xarray as xr

from neurorat._names import nearest, unknown_name_message
from neurorat.lesion import Lesion, check_windows

PHYSICS = ("kinematic", "brax")
RECORDING_PREFIX = "rec_"
"""Recorded variables of a ``record=True`` study are named ``rec_<name>`` (``rec_x``,
``rec_place_cells``, ``rec_ventral.gpi``) so they never clash with a metric."""


class StudyError(ValueError):
    """A study is misconfigured (protocol, physics, seeds, options) or its output folder holds a
    different study."""


def _check_options(options, allowed: dict, protocol: str) -> dict:
    """Merge ``options`` into the defaults ``allowed``; unknown keys name the nearest valid key."""
    if options is None:
        options = {}
    if dataclasses.is_dataclass(options) and not isinstance(options, type):
        options = dataclasses.asdict(options)
    if not isinstance(options, dict):
        raise StudyError(
            f"protocol_options must be a dict of {protocol} parameters, got {type(options).__name__}"
        )
    merged = dict(allowed)
    for key, value in options.items():
        if key not in allowed:
            raise StudyError(
                f"protocol {protocol!r}: " + unknown_name_message("option", str(key), allowed)
            )
        default = allowed[key]
        if isinstance(default, bool):
            if not isinstance(value, bool | np.bool_):
                raise StudyError(f"protocol option {key!r} must be true or false, got {value!r}")
            value = bool(value)
        elif isinstance(default, int):
            if isinstance(value, bool) or not float(value).is_integer():
                raise StudyError(f"protocol option {key!r} must be an integer, got {value!r}")
            value = int(value)
            if value < 1:
                raise StudyError(f"protocol option {key!r} must be at least 1, got {value}")
        elif isinstance(default, float):
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise StudyError(
                    f"protocol option {key!r} must be a number, got {value!r}"
                ) from None
            if not math.isfinite(value):
                raise StudyError(f"protocol option {key!r} must be finite, got {value!r}")
        else:
            value = str(value)
        merged[key] = value
    return merged


class StudyProtocol:
    """Interface of a study protocol (see the module docstring)."""

    name: str = ""
    metric_docs: dict[str, tuple[str, str]] = {}
    key_metrics: tuple[str, ...] = ()
    coords: dict[str, list] = {}
    recording_bytes_per_step: int = 0
    trace_bytes_per_step: int = 0
    """Memory one lane of a running batch holds per step without ``record`` (its traces)."""
    extra_values: int = 0
    """Numbers per run besides the scalar metrics (the per-run arrays)."""
    physics: str = "none"
    circuit = None
    dt: float = 1.0
    steps_per_run: int = 0

    @property
    def duration(self) -> float:
        """Simulated seconds of one run."""
        return self.steps_per_run * self.dt

    @property
    def run_bytes(self) -> int:
        """Bytes of one run's metrics (8 per number, and its coordinates), without recording:
        a bound on what it takes in a batch file, in study.nc and in memory."""
        return 8 * (len(self.metric_docs) + self.extra_values) + 256

    def lane_bytes(self, record: bool) -> int:
        """Memory one lane of a running batch holds (its recording with ``record``)."""
        per_step = self.recording_bytes_per_step if record else self.trace_bytes_per_step
        return self.steps_per_run * per_step

    def parameters(self) -> dict:
        """Everything that defines a run besides lesion and seed (JSON-able)."""
        raise NotImplementedError

    def prepare(self, lesions) -> None:
        """Called once with every lesion of the study before any batch (fixes array shapes)."""

    def run_batch(self, pairs, *, record: bool, progress: bool = False) -> list[dict]:
        """Run ``pairs`` of ``(Lesion, seed)`` as one vmapped batch; one dict per pair with
        ``metrics`` (name -> scalar), ``extra`` (name -> (dims, array)) and ``recording``
        (a Dataset, or None)."""
        raise NotImplementedError

    def validate_lesion(self, lesion: Lesion) -> None:
        """Check ``lesion`` against the circuit and the run length; :class:`LesionError`."""
        lesion.validate(self.circuit, self.dt)
        check_windows(lesion, self.duration, self.dt, steps=self.steps_per_run,
                      what=f"the {self.name} protocol")  # fmt: skip

    def settings(self, lesion: Lesion) -> dict:
        """The parameters a condition sets (its ``path=value`` terms), path -> value."""
        out = {}
        for term in lesion.terms:
            kind, names = self.circuit.resolve_lesion_term(term)
            if kind == "parameter":
                out |= dict.fromkeys(names, float(term.value))
        return out

    def parameter_values(self, lesion: Lesion) -> dict:
        """Every parameter a run of the condition ``lesion`` uses, path -> value (JSON)."""
        return self.circuit.parameter_values(lesion)


# ---------------------------------------------------------------------------------- plus maze
PLUS_MAZE_METRICS = {
    **{
        f"clean_selection_{s}": (f"fraction of control steps with a clean selection ({s})", "1")
        for s in ("pretraining", "training", "recall", "overall")
    },
    **{
        f"closely_fought_{s}": (
            f"fraction of control steps with a closely fought selection ({s})",
            "1",
        )  # fmt: skip
        for s in ("pretraining", "training", "recall", "overall")
    },
    "landmark_occluded_total": ("control steps with the landmark occluded", "steps"),
    "landmark_occluded_with_indecision": (
        "landmark-occluded steps without a clean selection",
        "steps",
    ),  # fmt: skip
    "landmark_occluded_with_dorsal_control": (
        "landmark-occluded steps under dorsal (fixed action) control",
        "steps",
    ),  # fmt: skip
    "pretraining_descending": ("1 if the first pre-training trial visited 7, 5, 3, 1", "1"),
    "pretraining_first_trial_visits": ("arms reached in the first pre-training trial", "arms"),
    "pretraining_trials": ("pre-training trials started", "trials"),
    "recall_descending": (
        "1 if the first recall trial visited 7, 5, 3, 1 (the paper's test)",
        "1",
    ),  # fmt: skip
    "recall_descending_fraction": (
        "fraction of complete recall trials in descending order of reward (NaN: none complete)",
        "1",
    ),
    "recall_first_trial_visits": ("arms reached in the first recall trial", "arms"),
    "recall_trials": ("recall trials started", "trials"),
    "recall_complete_trials": ("recall trials that reached all four arms", "trials"),
    "recall_visits": ("arm visits (lights turned off by a touch) over all recall trials", "arms"),
    "training_rewards": ("rewarded control steps in training", "steps"),
    "place_cells": ("place cells recruited", "cells"),
    "value_places": ("place cells associated with a reward value", "cells"),
    "drift_corrections": ("path-integration drift corrections", "count"),
}
PLUS_MAZE_KEY_METRICS = (
    "clean_selection_overall",
    "closely_fought_recall",
    "recall_descending",
    "recall_descending_fraction",
    "place_cells",
    "value_places",
    "landmark_occluded_total",
    "training_rewards",
)


def flatten_plus_maze_metrics(m: dict) -> tuple[dict, dict]:
    """Scalar metrics and per-run arrays from the nested :func:`plus_maze_metrics` dict."""
    from neurorat.experiments.plus_maze_metrics import is_descending

    out = {}
    for group in ("clean_selection", "closely_fought"):
        for stage, value in m[group].items():
            out[f"{group}_{stage}"] = float(value)
    for key, value in m["landmark_occluded_steps"].items():
        out[f"landmark_occluded_{key}"] = int(value)
    pre, rec = list(m["pretraining_order"]), list(m["recall_order"])
    out["pretraining_descending"] = int(is_descending(pre))
    out["pretraining_first_trial_visits"] = len(pre)
    out["pretraining_trials"] = len(m["pretraining_trials"])
    out["recall_descending"] = int(rec == [7, 5, 3, 1])
    out["recall_descending_fraction"] = float(m["recall_descending_fraction"])
    out["recall_first_trial_visits"] = len(rec)
    out["recall_trials"] = len(m["recall_trials"])
    out["recall_complete_trials"] = sum(len(t) == 4 for t in m["recall_trials"])
    out["recall_visits"] = sum(len(t) for t in m["recall_trials"])
    for key in ("training_rewards", "place_cells", "value_places", "drift_corrections"):
        out[key] = int(m[key])

    def padded(order):
        return np.array((list(order) + [0] * 4)[:4], np.int64)

    extra = {
        "recall_order": (("visit",), padded(rec)),
        "pretraining_order": (("visit",), padded(pre)),
        "arm_reward": (("arm",), np.asarray(m["arm_reward"], np.int64)),
    }
    return out, extra


@functools.lru_cache(maxsize=2)
def _plus_maze_experiment(physics: str, stages: tuple):
    """One compiled experiment per (physics, protocol), reused across studies in a process."""
    from neurorat.experiments.plus_maze import PlusMazeExperiment, PlusMazeProtocol

    protocol = PlusMazeProtocol(**dict(stages))
    return PlusMazeExperiment(physics, protocol=protocol)


class PlusMazeStudy(StudyProtocol):
    """The plus-maze replication as a study protocol (options: the
    :class:`~neurorat.experiments.plus_maze.PlusMazeProtocol` fields)."""

    name = "plus_maze"
    metric_docs = PLUS_MAZE_METRICS
    key_metrics = PLUS_MAZE_KEY_METRICS
    coords = {"arm": ["east", "north", "west", "south"], "visit": [1, 2, 3, 4]}
    recording_bytes_per_step = 1100  # a full recording: ~11 MB per 10,250-step run
    trace_bytes_per_step = 200  # 16 lanes of 10,250 steps: ~30 MB without record
    extra_values = 12  # recall_order, pretraining_order, arm_reward

    def __init__(self, physics: str, options=None):
        from neurorat.agent.brain import BrainConfig, brain_circuit, brain_parameters
        from neurorat.experiments.plus_maze import PlusMazeProtocol

        self.physics = physics
        defaults = dataclasses.asdict(PlusMazeProtocol())
        self.options = _check_options(options, defaults, self.name)
        # conditions are checked against the brain's description; the experiment (its
        # environment and compiled brain) is built when a batch first needs it
        self.config = BrainConfig()
        self.circuit = brain_circuit(self.config)
        self.space = brain_parameters(self.config, self.circuit)
        self.dt = float(self.config.control_dt)
        self.steps_per_run = int(PlusMazeProtocol(**self.options).total)
        self._entries = None

    @property
    def experiment(self):
        """The compiled closed loop (one per physics and stage lengths in a process)."""
        return _plus_maze_experiment(self.physics, tuple(sorted(self.options.items())))

    def parameters(self) -> dict:
        """The protocol's stage lengths, the brain configuration, the control step and the
        value of every brain parameter (path -> value) before the conditions' settings."""
        return {
            "protocol": dict(self.options),
            "brain": dataclasses.asdict(self.config),
            "control_dt": self.dt,
            "values": self.experiment.brain.parameter_values(),
        }

    def _split(self, lesion: Lesion):
        from neurorat.agent.brain import check_condition

        return check_condition(lesion, self.config, circuit=self.circuit, space=self.space)

    def validate_lesion(self, lesion: Lesion) -> None:
        """Check a condition against the brain (names, parameter settings: a static parameter
        is refused, since every condition shares one compile) and the run length."""
        self._split(lesion)
        check_windows(lesion, self.duration, self.dt, steps=self.steps_per_run,
                      what=f"the {self.name} protocol")  # fmt: skip

    def settings(self, lesion: Lesion) -> dict:
        """The parameters a condition sets, by declared path (``dopamine`` gives
        ``dorsal.dopamine`` and ``ventral.dopamine``)."""
        return {k: _plain(v) for k, v in self._split(lesion)[1].items()}

    def parameter_values(self, lesion: Lesion) -> dict:
        """Every brain parameter a run of the condition uses (path -> value)."""
        return self.experiment.brain.parameter_values(lesion)

    def prepare(self, lesions) -> None:
        """Size the lesion gain table for every lesion of the study (one compile)."""
        self._entries = self.experiment.brain.lesion_entries(list(lesions) or [Lesion()])

    def run_batch(self, pairs, *, record: bool, progress: bool = False) -> list[dict]:
        """One vmapped closed-loop batch; metrics from each run's own Dataset."""
        from neurorat.experiments.plus_maze_metrics import plus_maze_metrics

        exp = self.experiment
        records = exp.run_pairs(pairs, full=record, progress=progress, entries=self._entries)
        results = []
        for i, (lesion, seed) in enumerate(pairs):
            one = {k: v[i] for k, v in records.items()}
            ds = exp.to_dataset(one, seeds=[seed], lesions=[lesion], batched=False)
            metrics, extra = flatten_plus_maze_metrics(plus_maze_metrics(ds))
            recording = _strip(ds) if record else None
            results.append({"metrics": metrics, "extra": extra, "recording": recording})
        return results


# ---------------------------------------------------------------------------------- selection
SELECTION_PHASES = 5


def _selection_metric_docs():
    docs = {
        "resting_level": ("mean GPi output at the end of the resting phase 1", "a.u."),
        "clean_switch": (
            "1 if channel 1 is cleanly selected in phase 2 and channel 2 in phase 3",
            "1",
        ),  # fmt: skip
        "clean_phases": ("phases (of 5) with exactly one channel dis-inhibited", "phases"),
    }
    for p in range(1, SELECTION_PHASES + 1):
        docs[f"selected_phase{p}"] = (f"channel selected at the end of phase {p} (-1: none)", "")
        docs[f"clean_phase{p}"] = (f"1 if the selection at the end of phase {p} is clean", "1")
        for c in (1, 2):
            docs[f"efficiency_c{c}_phase{p}"] = (
                f"selection efficiency of channel {c} at the end of phase {p}", "1")  # fmt: skip
    return docs


class SelectionStudy(StudyProtocol):
    """The five-phase basal ganglia selection experiment as a study protocol (options:
    ``variant``, ``n_channels``, ``dopamine``, ``dt``, ``phase_duration``)."""

    name = "selection"
    metric_docs = _selection_metric_docs()
    key_metrics = (
        "efficiency_c1_phase2",
        "efficiency_c2_phase3",
        "efficiency_c1_phase4",
        "clean_switch",
        "clean_phases",
        "resting_level",
    )
    defaults = {
        "variant": "gpr2001",
        "n_channels": 6,
        "dopamine": 0.2,
        "dt": 0.001,
        "phase_duration": 1.0,
    }
    recording_bytes_per_step = 150  # five nuclei and the salience, 6 channels, float32
    trace_bytes_per_step = 150  # the experiment records every run to measure it

    def __init__(self, physics: str, options=None):
        from neurorat.circuits.basal_ganglia import basal_ganglia, check_variant
        from neurorat.experiments.selection import standard_schedule

        self.physics = "none"  # a circuit without a body
        self.options = _check_options(options, self.defaults, self.name)
        try:
            self.options["variant"] = check_variant(self.options["variant"])
            self.circuit = basal_ganglia(
                self.options["n_channels"], self.options["dopamine"], self.options["variant"]
            )
            salience, _ = standard_schedule(
                self.options["n_channels"], self.options["dt"], self.options["phase_duration"]
            )
        except (ValueError, TypeError) as error:
            raise StudyError(f"protocol 'selection': {error}") from None
        self.dt = float(self.options["dt"])
        self.steps_per_run = int(salience.shape[0])

    def parameters(self) -> dict:
        """The circuit variant, size, dopamine level, time step and phase length."""
        return dict(self.options)

    def run_batch(self, pairs, *, record: bool, progress: bool = False) -> list[dict]:
        """All pairs' lesions as one vmapped ``condition`` batch of the standard experiment."""
        from neurorat.experiments.selection import phase_table, standard_experiment

        o = self.options
        lesions = {f"run{i}": lesion for i, (lesion, _) in enumerate(pairs)}  # repeats allowed
        ds = standard_experiment(
            o["variant"], o["n_channels"], o["dopamine"], lesions,
            o["dt"], phase_duration=o["phase_duration"], circuit=self.circuit,
        )  # fmt: skip
        table = phase_table(ds)
        results = []
        for i in range(len(pairs)):
            t = table.isel(condition=i)
            selected = [int(v) for v in t.selected.values]
            clean = [bool(v) for v in t.clean.values]
            metrics = {"resting_level": float(t.resting_level.mean())}
            for p in range(SELECTION_PHASES):
                metrics[f"selected_phase{p + 1}"] = selected[p]
                metrics[f"clean_phase{p + 1}"] = int(clean[p])
                for c in (1, 2):
                    eff = t.efficiency.isel(phase=p).sel(channel=c)
                    metrics[f"efficiency_c{c}_phase{p + 1}"] = float(eff)
            metrics["clean_switch"] = int(
                selected[1] == 1 and selected[2] == 2 and clean[1] and clean[2]
            )
            metrics["clean_phases"] = int(sum(clean))
            recording = None
            if record:
                recording = _strip(ds.isel(condition=i, drop=True))
            results.append({"metrics": metrics, "extra": {}, "recording": recording})
        return results


def _plain(value):
    array = np.asarray(value)
    return array.tolist() if array.ndim else array.item()


def _strip(ds: xr.Dataset) -> xr.Dataset:
    """A run's recording with its variables renamed ``rec_<name>`` and its attrs dropped."""
    ds = ds.rename({name: RECORDING_PREFIX + str(name) for name in ds.data_vars})
    ds.attrs = {}
    return ds


PROTOCOLS = {"plus_maze": PlusMazeStudy, "selection": SelectionStudy}


def protocol_name(name: str) -> str:
    """Canonical protocol name ("plus-maze" -> "plus_maze"); unknown names suggest the nearest."""
    if not isinstance(name, str):
        raise StudyError(f"protocol must be a name, got {type(name).__name__}")
    key = name.strip().lower().replace("-", "_")
    if key not in PROTOCOLS:
        raise StudyError(unknown_name_message("protocol", name, PROTOCOLS))
    return key


def make_protocol(name: str, physics: str, options=None) -> StudyProtocol:
    """Build the study protocol ``name`` for ``physics`` (validated)."""
    key = protocol_name(name)
    if not isinstance(physics, str) or physics not in PHYSICS:
        guess = nearest(str(physics), PHYSICS)
        hint = f"; did you mean {guess!r}?" if guess else ""
        raise StudyError(f"unknown physics {physics!r}{hint} (valid: {', '.join(PHYSICS)})")
    return PROTOCOLS[key](physics, options)
