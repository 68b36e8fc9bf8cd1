"""The protocols a lesion study can run, each behind one small interface.

A study protocol knows its circuit (to validate lesions against), its parameters (recorded in the
study's manifest: a change is refused on resume), how many steps one run takes, and how to run a
batch of ``(lesion, seed)`` pairs as ONE vmapped program and turn each run into flat scalar
metrics (and, when asked, its recording).

* ``plus_maze``: the closed-loop plus-maze replication
  (:class:`neurorat.experiments.plus_maze.experiment.PlusMazeExperiment`); metrics from
  :func:`neurorat.experiments.plus_maze.metrics.plus_maze_metrics`, flattened.
* ``selection``: the five-phase basal ganglia selection experiment
  (:func:`neurorat.experiments.selection.experiment.standard_experiment`); metrics from its
  :func:`~neurorat.experiments.selection.experiment.phase_table`. The model is deterministic, so seeds only
  replicate (every seed of a condition gives the same numbers).
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
import xarray as xr

from neurorat._core.names import unknown_name_message
from neurorat.environments.constants import STAGES, check_physics
from neurorat.errors import StudyError
from neurorat.experiments.plus_maze.records import METRICS, RUN_ARRAYS, STAGE_FRACTIONS
from neurorat.experiments.plus_maze.records import metric_docs as docs_of
from neurorat.lesion import Lesion
from neurorat.recordings.schema import Schema, Variable

RECORDING_PREFIX = "rec_"
"""Recorded variables of a ``record=True`` study are named ``rec_<name>`` (``rec_x``,
``rec_place_cells``, ``rec_ventral.gpi``) so they never clash with a metric."""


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
    metrics: Schema = Schema("none")
    """The declaration of a run's scalar metrics (:mod:`neurorat.recordings.schema`)."""
    metric_docs: dict[str, tuple[str, str]] = {}
    """``name -> (meaning, units)`` of each metric, from :attr:`metrics`."""
    key_metrics: tuple[str, ...] = ()
    coords: dict[str, list] = {}
    recording_bytes_per_step: int = 0
    trace_bytes_per_step: int = 0
    """Memory one lane of a running batch holds per step without ``record`` (its traces)."""
    extra_values: int = 0
    """Numbers per run besides the scalar metrics (the per-run arrays)."""
    physics: str = "none"
    cost_factor: float = 1.0
    """How many times slower than the measured rate of its kind a run is (the estimate)."""
    circuit = None
    dt: float = 1.0
    steps_per_run: int = 0
    steps_per_second: float = 1000.0
    """Steps per second (one run advanced by one step) of a vmapped batch of 16 after the
    compile, measured on the 2-core development CPU: only for the printed estimate."""
    compile_seconds: float = 0.0
    """The compile before the first batch, s (the estimate's)."""

    def estimate_seconds(self, steps: int) -> float:
        """Rough wall time of ``steps`` run-steps, the compile included."""
        return self.compile_seconds + steps * self.cost_factor / self.steps_per_second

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

    def run_batch(self, pairs, *, record: bool, meter=None) -> list[dict]:
        """Run ``pairs`` of ``(Lesion, seed)`` as one vmapped batch; one dict per pair with
        ``metrics`` (name -> scalar), ``extra`` (name -> (dims, array)) and ``recording``
        (a Dataset, or None)."""
        raise NotImplementedError

    def validate_lesion(self, lesion: Lesion) -> None:
        """Check ``lesion`` against the circuit and the run length; :class:`LesionError`."""
        self.resolve(lesion)

    def resolve(self, lesion):
        """``lesion`` resolved against the circuit and checked against the run length, once per
        lesion for the protocol's life (a :class:`~neurorat.circuits.ResolvedLesion`)."""
        from neurorat.circuits import resolve_lesion

        cache = self.__dict__.setdefault("_resolved", {})
        if lesion not in cache:
            cache[lesion] = resolve_lesion(lesion, self.circuit, self.dt,
                                           steps=self.steps_per_run,
                                           what=f"the {self.name} protocol")  # fmt: skip
        return cache[lesion]

    def settings(self, lesion: Lesion) -> dict:
        """The parameters a condition sets (its ``path=value`` terms), path -> value."""
        return dict(self.resolve(lesion).parameters)

    def parameter_values(self, lesion: Lesion) -> dict:
        """Every parameter a run of the condition ``lesion`` uses, path -> value (JSON)."""
        return self.resolve(lesion).parameter_values()


# ---------------------------------------------------------------------------------- plus maze
PLUS_MAZE_KEY_METRICS = (
    "clean_selection_overall",
    "indecision_recall",
    "closely_fought_recall",
    "recall_descending",
    "recall_descending_fraction",
    "place_cells",
    "value_places",
    "stalled",
    "landmark_occluded_total",
    "training_rewards",
)


def flatten_plus_maze_metrics(m: dict) -> tuple[dict, dict]:
    """Scalar metrics and per-run arrays from the nested :func:`plus_maze_metrics` dict: the
    variables that :data:`~neurorat.experiments.plus_maze.records.METRICS` and
    :data:`~neurorat.experiments.plus_maze.records.RUN_ARRAYS` declare (a mismatch is a
    ``RuntimeError``)."""
    from neurorat.experiments.plus_maze.metrics import is_descending

    out = {}
    for group in STAGE_FRACTIONS:
        for stage in (*STAGES, "overall"):
            out[f"{group}_{stage}"] = float(m[group][stage])
    for key, value in m["landmark_occluded_steps"].items():
        out[f"landmark_occluded_{key}"] = int(value)
    pre, rec = list(m["pretraining_order"]), list(m["recall_order"])
    out["pretraining_descending"] = int(is_descending(pre))
    out["pretraining_first_trial_visits"] = len(pre)
    out["pretraining_trials"] = len(m["pretraining_trials"])
    out["recall_descending"] = int(is_descending(rec))
    out["recall_descending_fraction"] = float(m["recall_descending_fraction"])
    out["recall_first_trial_visits"] = len(rec)
    out["recall_trials"] = len(m["recall_trials"])
    out["recall_complete_trials"] = sum(len(t) == 4 for t in m["recall_trials"])
    out["recall_visits"] = sum(len(t) for t in m["recall_trials"])
    for key in ("training_rewards", "place_cells", "value_places", "drift_corrections"):
        out[key] = int(m[key])
    out["stalled"] = int(m["stall"]["stalled"])
    out["longest_idle"] = float(m["stall"]["longest_idle_s"])

    def padded(order):
        return np.array((list(order) + [0] * 4)[:4], np.int64)

    arrays = {
        "recall_order": padded(rec),
        "pretraining_order": padded(pre),
        "arm_reward": np.asarray(m["arm_reward"], np.int64),
    }
    if list(out) != list(METRICS.names()) or list(arrays) != list(RUN_ARRAYS.names()):
        raise RuntimeError(
            "the flattened plus-maze metrics differ from their declaration in "
            "neurorat/experiments/plus_maze/records.py: "
            f"{sorted(set(out) ^ set(METRICS.names()) | set(arrays) ^ set(RUN_ARRAYS.names()))}"
        )
    extra = {name: (RUN_ARRAYS.variable(name).dims, value) for name, value in arrays.items()}
    return out, extra


@functools.lru_cache(maxsize=2)
def _plus_maze_experiment(physics: str, stages: tuple, brain: tuple = ()):
    """One compiled experiment per (physics, protocol, brain), reused across studies in a
    process; ``brain``: the ``BrainConfig`` fields that differ from the default."""
    from neurorat.experiments.plus_maze.experiment import (
        PlusMazeExperiment,
        PlusMazeProtocol,
    )
    from neurorat.models.rat.brain import BrainConfig

    protocol = PlusMazeProtocol(**dict(stages))
    return PlusMazeExperiment(physics, protocol=protocol, config=BrainConfig(**dict(brain)))


BRAIN_OPTIONS = {"neurons": "rate", "neurons_per_channel": 100, "place_code": "landmarks",
                 "override_copy": "sum"}  # fmt: skip
"""The plus-maze study's options that build its brain (``BrainConfig`` fields, checked as the
parameters ``brain.<option>``): ``neurons="lif"`` makes every rat a spiking rat, whose study
also reports each pool's firing rate (:mod:`neurorat.studies.firing_rates`); ``place_code`` and
``override_copy`` choose the paper's forms of two mechanisms (``docs/replication.md``)."""

SPIKING_SLOWDOWN = 90.0
"""How many times fewer rat-steps/s a batch of spiking rats (50 neurons per channel) runs than
the kinematic rate: 306 and 196 rat-steps/s at 16 lanes, at load 1.2-1.6 and 4-5
(``benchmarks/profile_brain_step.py --neurons lif``, docs/benchmarks.md), against the 22,000 of
:data:`PlusMazeStudy.STEPS_PER_SECOND` (72x and 112x); the estimate scales it with the pool size
(the compile, a few minutes, is not in it)."""


class PlusMazeStudy(StudyProtocol):
    """The plus-maze replication as a study protocol (options: the
    :class:`~neurorat.experiments.plus_maze.experiment.PlusMazeProtocol` fields, and
    :data:`BRAIN_OPTIONS`)."""

    name = "plus_maze"
    metrics = METRICS
    metric_docs = docs_of(METRICS)
    key_metrics = PLUS_MAZE_KEY_METRICS
    coords = {d.name: list(d.coords) for d in RUN_ARRAYS.dims}
    recording_bytes_per_step = 1100  # a full recording: ~11 MB per 10,250-step run
    STEPS_PER_SECOND = {"kinematic": 22000.0, "brax": 130.0}
    """Rat-steps per second per physics, in vmapped batches of 16 after the compile, on the
    2-core development CPU (``benchmarks/bench_study.py``; Brax: 16 lanes x 200 steps in 24 s
    after a ~90 s compile)."""
    COMPILE_SECONDS = {"kinematic": 30.0, "brax": 90.0}
    # without record a lane keeps every run's variables, the selection read-outs' GPi and
    # saliences among them: 16 lanes of 10,250 steps add ~58 MB at their peak (~23 MB before
    # those were kept; benchmarks/read_out_memory.py, docs/benchmarks.md)
    trace_bytes_per_step = 360
    extra_values = sum(
        math.prod(RUN_ARRAYS.dim(d).size for d in v.dims) for v in RUN_ARRAYS.variables
    )  # recall_order, pretraining_order, arm_reward: 12
    run_arrays = {
        v.name: (v.dims, tuple(RUN_ARRAYS.dim(d).size for d in v.dims))
        for v in RUN_ARRAYS.variables
    }
    """Each per-run array's dims and shape (what a failed run holds NaN in)."""

    def __init__(self, physics: str, options=None):
        from neurorat.experiments.plus_maze.experiment import PlusMazeProtocol
        from neurorat.experiments.plus_maze.records import spiking_pools
        from neurorat.models.rat.brain import BrainConfig, brain_circuit, brain_parameters
        from neurorat.parameters import ParameterError

        from .firing_rates import firing_rate_metrics

        self.physics = physics
        self.steps_per_second = self.STEPS_PER_SECOND.get(physics, 1000.0)
        self.compile_seconds = self.COMPILE_SECONDS.get(physics, 0.0)
        defaults = {**dataclasses.asdict(PlusMazeProtocol()), **BRAIN_OPTIONS}
        merged = _check_options(options, defaults, self.name)
        brain = {k: merged.pop(k) for k in BRAIN_OPTIONS}
        try:
            checked = brain_parameters().check({f"brain.{k}": v for k, v in brain.items()})
        except ParameterError as error:
            raise StudyError(f"protocol {self.name!r}: {error}") from None
        self.stages = merged
        """The protocol's stage lengths."""
        self.brain_options = {k: v for k, v in brain.items() if v != BRAIN_OPTIONS[k]}
        """The :data:`BRAIN_OPTIONS` that differ from the default (empty: the rate rat)."""
        self.options = {**self.stages, **self.brain_options}
        """The options that rebuild this protocol (a distributed worker's)."""
        # conditions are checked against the brain's description; the experiment (its
        # environment and compiled brain) is built when a batch first needs it
        self.config = BrainConfig(**{p.split(".", 1)[1]: v for p, v in checked.items()})
        self.circuit = brain_circuit(self.config)
        self.space = brain_parameters(self.config, self.circuit)
        self.dt = float(self.config.control_dt)
        self.steps_per_run = int(PlusMazeProtocol(**self.stages).total)
        self._entries = None
        self.pools = spiking_pools(self.circuit)
        """Each spiking pool and its neurons (empty for a rate-coded rat)."""
        if self.pools:  # a spiking rat: its pools' firing rates are metrics too
            rates = firing_rate_metrics(self.pools)
            self.metrics = METRICS.extended(variables=rates.variables)
            self.metric_docs = {**docs_of(METRICS), **docs_of(rates)}
            neurons = int(self.config.neurons_per_channel)
            self.cost_factor = SPIKING_SLOWDOWN * max(1.0, neurons / 50)
            self.trace_bytes_per_step = PlusMazeStudy.trace_bytes_per_step + 4 * len(self.pools)

    @property
    def experiment(self):
        """The compiled closed loop (one per physics and stage lengths in a process)."""
        return _plus_maze_experiment(
            self.physics,
            tuple(sorted(self.stages.items())),
            tuple(sorted(self.brain_options.items())),
        )

    def parameters(self) -> dict:
        """The protocol's stage lengths, the brain configuration, the control step and the
        value of every brain parameter (path -> value) before the conditions' settings."""
        return {
            "protocol": dict(self.options),
            "brain": dataclasses.asdict(self.config),
            "control_dt": self.dt,
            "values": self.experiment.brain.parameter_values(),
        }

    def condition(self, lesion: Lesion):
        """The condition resolved once for the study's life against the brain's description
        and the run length (a :class:`~neurorat.circuits.ResolvedLesion`: its circuit
        terms, and its parameter settings checked); the brain runs it as it is."""
        from neurorat.models.rat.brain import brain_condition

        cache = self.__dict__.setdefault("_conditions", {})
        if lesion not in cache:
            cache[lesion] = brain_condition(
                lesion, self.config, circuit=self.circuit, space=self.space,
                steps=self.steps_per_run, what=f"the {self.name} protocol",
            )  # fmt: skip
        return cache[lesion]

    def validate_lesion(self, lesion: Lesion) -> None:
        """Check a condition against the brain (names, parameter settings: a static parameter
        is refused, since every condition shares one compile) and the run length."""
        self.condition(lesion)

    def resolve(self, lesion):
        """The condition's circuit terms, resolved (once) against the brain's circuit."""
        return self.condition(lesion)

    def settings(self, lesion: Lesion) -> dict:
        """The parameters a condition sets, by declared path (``dopamine`` gives
        ``dorsal.dopamine`` and ``ventral.dopamine``)."""
        return {k: _plain(v) for k, v in self.condition(lesion).settings.items()}

    def parameter_values(self, lesion: Lesion) -> dict:
        """Every brain parameter a run of the condition uses (path -> value)."""
        return self.experiment.brain.parameter_values(self.condition(lesion))

    def prepare(self, lesions) -> None:
        """Size the lesion gain table for every lesion of the study (one compile)."""
        conditions = [self.condition(x) for x in lesions] or [self.condition(Lesion())]
        self._entries = self.experiment.brain.lesion_entries(conditions)

    def run_batch(self, pairs, *, record: bool, meter=None) -> list[dict]:
        """One vmapped closed-loop batch; metrics from each lane's arrays (the same numbers as
        from its Dataset), which is built only for a recording (``record``)."""
        from neurorat.experiments.plus_maze.experiment import METRICS
        from neurorat.experiments.plus_maze.metrics import plus_maze_metrics
        from neurorat.runtime.recording import Recording

        from .failures import failed_result
        from .firing_rates import mean_firing_rates

        exp = self.experiment  # conditions keep their parameter settings: the brain applies them
        pairs = [(self.condition(Lesion.parse(lesion)), seed) for lesion, seed in pairs]
        recording = Recording() if record else Recording(variables=METRICS)
        failures = []  # a lane that turns non-finite is a failed run; the others run on
        records = exp.run_pairs(pairs, recording=recording, meter=meter, entries=self._entries,
                                failures=failures)  # fmt: skip
        over_time = exp.time_coordinates()  # one run's time, step and stage: every lane's
        rest = exp.brain.resting_gpi  # the selection read-outs are fractions of it
        results = []
        for i, (lesion, seed) in enumerate(pairs):
            one = {k: v[i] for k, v in records.items()}
            if failures[i] is not None:
                recording = None
                if record:
                    ds = exp.to_dataset(one, seeds=[seed], lesions=[lesion], batched=False)
                    recording = _strip(ds)
                results.append(failed_result(self, failures[i], recording))
                continue
            run = {**one, **over_time}
            metrics, extra = flatten_plus_maze_metrics(plus_maze_metrics(run, rest=rest))
            if self.pools:
                metrics |= mean_firing_rates(run, self.pools, dt=exp.env.control_dt)
            recording = None
            if record:
                ds = exp.to_dataset(one, seeds=[seed], lesions=[lesion], batched=False)
                recording = _strip(ds)
            results.append({"metrics": metrics, "extra": extra, "recording": recording})
        return results


# ---------------------------------------------------------------------------------- selection
SELECTION_PHASES = 5


def _selection_metrics() -> Schema:
    variables = [
        Variable(
            "resting_level",
            (),
            "a.u.",
            "mean GPi output at the end of the resting phase 1",
            "float64",
        ),
        Variable(
            "clean_switch",
            (),
            "1",
            "1 if channel 1 is cleanly selected in phase 2 and channel 2 in phase 3",
            "int64",
        ),
        Variable(
            "clean_phases",
            (),
            "phases",
            "phases (of 5) with exactly one channel dis-inhibited",
            "int64",
        ),
    ]
    for p in range(1, SELECTION_PHASES + 1):
        variables += [
            Variable(
                f"selected_phase{p}",
                (),
                "",
                f"channel selected at the end of phase {p} (-1: none)",
                "int64",
            ),
            Variable(
                f"clean_phase{p}",
                (),
                "1",
                f"1 if the selection at the end of phase {p} is clean",
                "int64",
            ),
        ]
        for c in (1, 2):
            variables.append(
                Variable(
                    f"efficiency_c{c}_phase{p}",
                    (),
                    "1",
                    f"selection efficiency of channel {c} at the end of phase {p}",
                    "float64",
                )
            )
    return Schema("selection_metrics", variables=variables)


SELECTION_METRICS = _selection_metrics()
"""The scalar metrics of one run of the selection experiment in a study."""


class SelectionStudy(StudyProtocol):
    """The five-phase basal ganglia selection experiment as a study protocol (options:
    ``variant``, ``n_channels``, ``dopamine``, ``dt``, ``phase_duration``)."""

    name = "selection"
    metrics = SELECTION_METRICS
    metric_docs = docs_of(SELECTION_METRICS)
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
    steps_per_second = 2.0e6  # circuit steps of the vmapped five-phase experiment
    compile_seconds = 2.0

    def __init__(self, physics: str, options=None):
        from neurorat.experiments.selection.experiment import standard_schedule
        from neurorat.models.gpr import basal_ganglia, check_variant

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

    def run_batch(self, pairs, *, record: bool, meter=None) -> list[dict]:
        """All pairs' lesions as one vmapped ``condition`` batch of the standard experiment."""
        from neurorat.experiments.selection.experiment import (
            phase_table,
            standard_experiment,
        )

        o = self.options
        # one condition per pair, labelled apart so that repeated lesions are allowed
        lesions = {f"run{i}": self.resolve(lesion) for i, (lesion, _) in enumerate(pairs)}
        ds = standard_experiment(
            o["variant"], o["n_channels"], o["dopamine"], dt=o["dt"], conditions=lesions,
            phase_duration=o["phase_duration"], circuit=self.circuit,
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
    try:
        check_physics(physics)
    except ValueError as error:
        raise StudyError(str(error)) from None
    return PROTOCOLS[key](physics, options)
