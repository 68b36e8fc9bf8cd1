"""The differentially rewarded plus-maze task in closed loop (Koene et al., sec. 4 and 5).

The task's three stages (pre-training, training, recall; 10,250 control steps in all), its
lights and its rewards belong to the protocol wrapper
(:class:`~neurorat.environments.protocol.PlusMazeProtocol`); this module runs the brain in the
wrapped maze.

The arm-to-reward mapping (7, 5, 3, 1) is permuted per seed, so a descending recall order cannot
come from the start orientation or a geometric bias. The whole run -- environment step, sensors,
brain, wheels, protocol -- is one ``jax.lax.scan`` (run in chunks for a progress bar), and
vmaps over seeds and lesions.
"""

from __future__ import annotations

import dataclasses

import jax
import numpy as np
import xarray as xr

from neurorat._core.seeds import check_seed, check_seeds
from neurorat.environments import Maze, PlusMaze
from neurorat.environments.constants import DEFAULT_PHYSICS, DEFAULT_REWARDS, STAGES
from neurorat.environments.protocol import PlusMazeProtocol, TaskProtocol, maze_for_brain
from neurorat.experiments.calibration import resting_levels
from neurorat.experiments.plus_maze.records import plus_maze_schema
from neurorat.models.rat import BrainConfig, RatBrain
from neurorat.models.rat.anatomy import RAT_AREAS
from neurorat.models.rat.conditions import brain_parameters, configured
from neurorat.models.rat.modes import MODE_LABELS
from neurorat.recordings.netcdf import json_attr, provenance
from neurorat.runtime.export import Unstable, fingerprint
from neurorat.runtime.finite import FiniteWatch
from neurorat.runtime.kernels import carry_bytes
from neurorat.runtime.lanes import ONE_KERNEL_LANES, HostLanes, lane_groups, padded_lanes
from neurorat.runtime.loop import LANES, Program
from neurorat.runtime.loop import run as run_program
from neurorat.runtime.progress import ProgressMeter
from neurorat.runtime.recording import DEFAULT_CHUNK_STEPS, Recording
from neurorat.runtime.spool import spool_beside

METRICS = "metrics"
"""The recording a study's batch makes: only the variables its metrics read (those declared
``recorded="always"`` in :mod:`neurorat.experiments.plus_maze.records`). Such a batch runs the
closed loop as one CPU kernel (:func:`neurorat.runtime.kernels.one_kernel`: bit-identical
results, about 2x the throughput at 2 to 64 lanes on 2 cores, ``docs/benchmarks.md``) over
groups of at most :data:`~neurorat.runtime.lanes.ONE_KERNEL_LANES` lanes, run side by side on
a thread per core; any other recording keeps XLA's default runtime, which compiles faster,
and its traced program is kept on disk (:mod:`neurorat.runtime.export`); off the CPU a batch
runs whole."""


class PlusMazeExperiment:
    """The rat, its brain and the plus-maze protocol, compiled once.

    ``run(seed, lesion)`` gives one recording; ``run_batch(seeds, lesions)`` vmaps over both.
    A lesion may set parameters too (``"amygdala+motor.fap_duration=0.5"``, see
    :meth:`check_lesion`); ``parameters`` (dotted path -> value, as listed by
    :func:`~neurorat.models.rat.conditions.brain_parameters`) and ``module_params``
    (``motor=MotorParams(...)``) are the brain's own (:class:`~neurorat.models.rat.RatBrain`);
    ``brain.*`` paths change ``config``; ``areas`` are the brain's areas (default the rat's,
    :data:`~neurorat.models.rat.anatomy.RAT_AREAS`; an area of your own is one file,
    ``docs/architecture.md``).
    """

    def __init__(
        self,
        physics: str = DEFAULT_PHYSICS,
        protocol: PlusMazeProtocol | None = None,
        config: BrainConfig | None = None,
        maze: Maze | None = None,
        *,
        parameters=None,
        areas=RAT_AREAS,
        **module_params,
    ):
        protocol = PlusMazeProtocol() if protocol is None else protocol
        config = BrainConfig() if config is None else config
        config = configured(config, brain_parameters(config, areas=areas).check(parameters))
        self.protocol = protocol
        self.physics = physics
        maze_env = PlusMaze(
            physics,
            maze or maze_for_brain(),
            rewards=DEFAULT_REWARDS,
            control_dt=config.control_dt,
            shuffle_rewards=True,
        )
        self.env = TaskProtocol(maze_env, protocol)
        """The plus maze under the protocol (:class:`~neurorat.environments.protocol.
        TaskProtocol`: the lights, rewards and stages); the experiment only runs it."""
        self.brain = RatBrain(
            config, robot=self.env.maze.robot, parameters=parameters, areas=areas,
            resting=resting_levels(config), **module_params,
        )  # fmt: skip
        landmarks = [lm.name for lm in self.env.maze.landmarks]
        self.schema = plus_maze_schema(self.brain.circuit, protocol.total, landmarks,
                                       self.brain.records())  # fmt: skip
        """What a run records (:mod:`neurorat.experiments.plus_maze.records` and the brain's
        circuit populations)."""
        over_time = [v for v in self.schema.variables if "time" in v.dims]
        self._step_names = tuple(v.name for v in over_time)
        self._selections = {METRICS: tuple(v.name for v in over_time if v.recorded == "always")}
        self._final_names = tuple(v.name for v in self.schema.variables if "time" not in v.dims)
        self._record_keys = {
            v.source.split(".", 1)[1] for v in over_time if v.source.startswith("brain.")
        }
        self._initial_program = jax.jit(self._initial)
        self._programs: dict[tuple[str, ...], Program] = {}

    # ------------------------------------------------------------------ closed loop
    def initial(self, seed):
        """Environment, brain and protocol state for ``seed`` (start orientation, reward
        mapping, noise)."""
        # one compiled program, not ~100 eager operations
        return self._initial_program(jax.random.PRNGKey(seed))

    def _initial(self, key):
        k_env, k_brain = jax.random.split(key)
        return self.env.reset(k_env), self.brain.initial_state(k_brain)

    def _loop_step(self, params, carry, k, names: tuple[str, ...]):
        env_state, brain_state = carry
        obs = env_state.obs  # what the brain senses at this step
        brain_state, wheels, record = self.brain.step(params, brain_state, obs)
        env_state = self.env.step(env_state, wheels)
        self._check_record(record)
        sources = {
            "env": env_state,
            "task": env_state.info["task"],
            "protocol": env_state.info["protocol"],
            "obs": obs,
            "brain": record,
        }
        return (env_state, brain_state), {
            name: read_source(sources, self.schema.variable(name).source) for name in names
        }

    def _check_record(self, record) -> None:
        """Every key of the brain's record is declared (a variable, a population or an input)."""
        known = self._record_keys | set(self.brain.circuit.inputs)
        for key in record:
            if key not in known:
                raise KeyError(
                    f"the brain records {key!r}, which neither its areas (Area.records) nor "
                    "neurorat/experiments/plus_maze/records.py declare: declare it in its area "
                    "(name, dims, units, meaning, source)"
                )

    def recorded(self, recording: Recording) -> tuple[str, ...]:
        """The step variables ``recording`` asks for (None: every one; ``"metrics"``: what the
        metrics read; or names), checked against :attr:`schema`."""
        return recording.names(self._step_names, self._selections, what="plus-maze variable")

    def program(self, names: tuple[str, ...]) -> Program:
        """The closed loop recording ``names`` as a runtime program over one axis of lanes
        (``(lesion, seed)`` pairs: parameters and state both batched): one CPU kernel in lane
        groups for the metrics selection, else XLA's default runtime with the traced program
        kept on disk (see :data:`METRICS`). Made once per ``names`` for the experiment's life,
        so each is compiled once."""
        if names not in self._programs:
            self._programs[names] = self._program(names)
        return self._programs[names]

    def _program(self, names: tuple[str, ...]) -> Program:
        def step(params, carry, k, inputs, prepared):
            return self._loop_step(params, carry, k, names)

        if names == self._selections[METRICS]:
            lane_bytes = carry_bytes(self.initial(0))
            return Program(step, name="plus-maze", batch=LANES, outputs_axis=0,
                           kernel_bytes=(ONE_KERNEL_LANES + 1) * lane_bytes)  # fmt: skip
        return Program(step, name="plus-maze-recorded", batch=LANES, outputs_axis=0,
                       kernel=False, export=self._fingerprint(names))  # fmt: skip

    def _fingerprint(self, names) -> str | None:
        """What the traced closed loop depends on besides neurorat's sources and its arguments
        (:func:`neurorat.runtime.export.fingerprint`): physics, protocol, the brain's
        configuration (its structure: every ``brain.*`` parameter), maze, rewards, the Brax
        pipeline and the variables recorded. Not the brain's parameter values: they are
        arguments of the program (leaves of its parameter pytree), traced, never constants of
        it, so a run with other values reads the same exported program (static fields of a
        parameter set are in the arguments' tree structure, which the key holds too). None where
        some part has no stable description (the program is then traced in every process)."""
        try:
            env = self.env
            return fingerprint(
                self.physics,
                self.protocol,
                self.brain.config,
                self.brain.areas,
                env.maze,
                (env.rewards, env.control_dt, env.shuffle_rewards, env.initial_charge),
                getattr(env.rat, "_backend", None),  # the Brax pipeline
                names,
            )
        except Unstable:
            return None

    def run_pairs(
        self,
        pairs,
        *,
        recording: Recording | None = None,
        meter: ProgressMeter | None = None,
        entries: int | None = None,
        spool=None,
        failures: list | None = None,
    ) -> dict:
        """Run (lesion, seed) ``pairs`` as one vmapped batch; step records and the final place
        map as numpy arrays with a leading pair axis. ``recording`` says what to record (default
        the metrics selection, :data:`METRICS`). Every lesion and seed is checked first
        (:meth:`check_lesion`, :func:`~neurorat._core.seeds.check_seed`). With ``spool`` (a
        folder) each chunk's step records are written there as it finishes and the step records
        come back as lazy dask arrays reading those files, so memory does not grow with the
        protocol's length (:meth:`run` with a recording to a file).

        The batch always has at least :data:`~neurorat.runtime.lanes.MIN_LANES` lanes (padded
        with copies), and on the CPU a metrics batch runs in equal groups of lanes
        (:func:`~neurorat.runtime.lanes.lane_groups`), padded likewise: every run gives
        bit-identical results whatever else is in its batch, so a study equals its runs done
        alone.

        A lane whose state turns non-finite (:mod:`neurorat.runtime.finite`) stops the batch at
        the end of that chunk with :class:`~neurorat.runtime.finite.NonFiniteError`; with
        ``failures`` (a list) the batch runs on instead and the list receives each pair's
        failure (a :class:`~neurorat.runtime.finite.Failure`, or None).
        """
        recording = Recording(variables=METRICS) if recording is None else recording
        names = self.recorded(recording)
        pairs = [(self.check_lesion(lesion), check_seed(seed)) for lesion, seed in pairs]
        if not pairs:
            raise ValueError("no (lesion, seed) pairs to run")
        n = len(pairs)
        program = self.program(names)
        grouped = program.kernel and jax.default_backend() == "cpu"  # one-kernel groups
        groups = lane_groups(n) if grouped else 1
        padded = pairs + [pairs[-1]] * (padded_lanes(n, groups) - n)
        if entries is None:
            entries = self.brain.lesion_entries([lesion for lesion, _ in padded])
        params = self._lane_params([lesion for lesion, _ in padded], entries)
        carry = self._lane_initial([seed for _, seed in padded])

        def stage(stop):
            return STAGES[int(self.protocol.stage_of(stop - 1))]

        watch = FiniteWatch(len(padded), self.env.control_dt, real=n, stop=failures is None,
                            roots=("environment", "brain"), every=recording.every)  # fmt: skip
        final, records = run_program(
            program, params, carry, self.protocol.total, recording=recording, meter=meter,
            groups=groups, what="plus maze", note=stage, spool=spool,
            chunk_steps=DEFAULT_CHUNK_STEPS, watch=watch,
        )  # fmt: skip
        if failures is not None:
            failures.extend(watch.failures[:n])
        records |= self._final_records(final)
        return {k: v[:n] for k, v in records.items()}

    def _lane_params(self, conditions, entries) -> HostLanes:
        """Each lane's brain parameters, stacked on the host: computed once per distinct
        condition (a study's batch holds a few conditions over many seeds; conditions checked
        by :meth:`check_lesion` against this experiment are the same when their labels are)
        and copied to its lanes, the same values as stacking each lane's own."""
        distinct = {}
        for condition in conditions:
            distinct.setdefault(str(condition), condition)
        labels = list(distinct)
        computed = HostLanes.stack(
            [self.brain.params(distinct[label], entries=entries) for label in labels]
        )
        return computed.take([labels.index(str(condition)) for condition in conditions])

    def _lane_initial(self, seeds) -> HostLanes:
        """Each lane's initial state (:meth:`initial`, one compiled program), stacked on the
        host."""
        return HostLanes.stack([self.initial(seed) for seed in seeds])

    def check_lesion(self, lesion):
        """``lesion`` resolved once into a :class:`~neurorat.circuits.ResolvedLesion`:
        checked against the brain's names, its parameters (a term ``path=value`` sets a
        parameter for the run; a static one is refused, see
        :func:`~neurorat.models.rat.brain.brain_condition`) and the protocol's length (a window that
        would never act is refused, see :func:`neurorat.lesion.check_windows`); raises
        :class:`~neurorat.LesionError`. A condition resolved already is checked against the
        protocol's length and used as it is."""
        return self.brain.condition(
            lesion, steps=int(self.protocol.total), what="the plus-maze protocol"
        )

    def run(
        self,
        seed: int = 0,
        lesion=None,
        *,
        recording: Recording | None = None,
        meter: ProgressMeter | None = None,
    ) -> xr.Dataset:
        """One rat: the recording of the whole protocol (dims ``time``, ...). ``seed`` is an
        integer in ``[0, 2**32 - 1]``; ``lesion`` is checked as in :meth:`check_lesion`;
        ``recording`` says what to record (default: every variable, every step).

        With ``recording.file`` (a path), the recording is streamed to disk as it is made:
        each chunk is written to a temporary folder beside the file as it finishes, then they
        are copied into the NetCDF file (written atomically, as
        :func:`neurorat.recordings.netcdf.save` does) one chunk at a time, so memory stays flat
        however long the protocol. The file holds what ``save(run(...), file)`` would write;
        the Dataset returned is that file opened lazily (close it when done)."""
        recording = Recording() if recording is None else recording
        lesion, seed = self.check_lesion(lesion), check_seed(seed)
        if recording.file is None:
            return self._run_one(seed, lesion, recording, meter, None)
        from neurorat.recordings.netcdf import save

        with spool_beside(recording.file) as spool:
            save(self._run_one(seed, lesion, recording, meter, spool), recording.file)
        return xr.open_dataset(recording.file)

    def _run_one(self, seed, lesion, recording, meter, spool) -> xr.Dataset:
        records = self.run_pairs([(lesion, seed)], recording=recording, meter=meter, spool=spool)
        records = {k: v[0] for k, v in records.items()}
        return self.to_dataset(records, seeds=[seed], lesions=[lesion], batched=False,
                               every=recording.every)  # fmt: skip

    def run_batch(
        self, seeds, lesions, *, recording: Recording | None = None,
        meter: ProgressMeter | None = None,
    ) -> xr.Dataset:  # fmt: skip
        """Every (lesion, seed) pair as one vmapped batch; dims ``condition``, ``seed``.

        ``seeds`` are distinct integers in ``[0, 2**32 - 1]``; ``lesions`` distinct lesions, each
        checked as in :meth:`check_lesion`; ``recording`` (default the metrics selection,
        :data:`METRICS`) as in :meth:`run_pairs`."""
        recording = Recording(variables=METRICS) if recording is None else recording
        if recording.file is not None:
            raise ValueError("run_batch keeps its recording in memory: give no file")
        lesions = [self.check_lesion(x) for x in lesions]
        seeds = check_seeds(seeds)
        labels = [str(x) for x in lesions]
        for i, label in enumerate(labels):
            if label in labels[:i]:
                raise ValueError(f"lesion {label!r} is given twice: give each condition once")
        pairs = [(lesion, s) for lesion in lesions for s in seeds]
        records = self.run_pairs(pairs, recording=recording, meter=meter)
        return self.to_dataset(records, seeds=seeds, lesions=lesions, batched=True,
                               every=recording.every)  # fmt: skip

    def _final_records(self, carry) -> dict:
        """What the brain holds at the end (the place map and its values, dim ``cell``): the
        declared variables read from ``final.<field>``."""
        _, brain = carry
        return {
            name: np.asarray(read_source({"final": brain}, self.schema.variable(name).source))
            for name in self._final_names
        }

    # ------------------------------------------------------------------ recordings
    def time_coordinates(self, every: int = 1) -> dict[str, np.ndarray]:
        """The coordinates of a run over ``time`` (:meth:`to_dataset`'s): ``time`` (the end of
        each control step, s), ``step`` and ``stage`` (the protocol stage's name), of every
        ``every``-th step."""
        step = np.arange(every - 1, self.protocol.total, every)
        return {
            "time": (step + 1) * self.env.control_dt,
            "step": step,
            "stage": np.array(STAGES)[self.protocol.stage_of(step)],
        }

    def to_dataset(self, records, seeds, lesions, batched: bool, every: int = 1) -> xr.Dataset:
        """Stacked step records -> Dataset with dims (condition?, seed?, time, ...): each
        variable's dims, ``long_name`` and ``units`` from :attr:`schema`."""
        schema = self.schema
        lead = ("condition", "seed") if batched else ()
        data = {}
        for name, values in records.items():
            if batched:
                values = values.reshape(len(lesions), len(seeds), *values.shape[1:])
            var = schema.variable(name)
            data[name] = ((*lead, *var.dims), values, var.attrs)
        dt = self.env.control_dt
        coords = {name: ("time", values) for name, values in self.time_coordinates(every).items()}
        used_dims = {dim for dims, *_ in data.values() for dim in dims}
        for dim in schema.dims:
            if dim.coords is not None and dim.name in used_dims:
                coords[dim.name] = list(dim.coords)
        if batched:
            coords["condition"] = [str(x) for x in lesions]
            coords["seed"] = seeds
        ds = schema.annotate(xr.Dataset(data, coords=coords))
        used = [self.brain.parameter_values(x) for x in lesions]
        ds.attrs.update(
            dt=dt,
            physics=self.physics,
            parameters=json_attr(
                used[0] if not batched else dict(zip(coords["condition"], used, strict=True))
            ),
            lesion=str(lesions[0]) if not batched else json_attr([str(x) for x in lesions]),
            seed=int(seeds[0]) if not batched else json_attr(seeds),
            protocol=json_attr(dataclasses.asdict(self.protocol)),
            brain=json_attr(dataclasses.asdict(self.brain.config)),
            mode_labels=json_attr(list(MODE_LABELS)),
            gpi_rest=json_attr(
                dict(zip(("dorsal", "ventral"), self.brain.resting_gpi, strict=True))
            ),
            **provenance(),
        )
        return ds


def read_source(sources: dict, path: str):
    """The value at dotted ``path`` in ``sources``, as a variable's ``source`` declares it
    (:mod:`neurorat.experiments.plus_maze.records`): ``"obs.vision.panel_lit"`` is attribute
    (or key) ``vision``, then ``panel_lit``, of ``sources["obs"]``; in a dict the rest of the
    path is first tried as one key (``"brain.dorsal.gpi"``: the record's ``"dorsal.gpi"``)."""
    head, *rest = path.split(".")
    value = sources[head]
    while rest:
        if isinstance(value, dict):
            whole = ".".join(rest)
            if whole in value:
                return value[whole]
            value = value[rest[0]]
        else:
            value = getattr(value, rest[0])
        rest = rest[1:]
    return value
