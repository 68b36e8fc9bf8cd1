"""The differentially rewarded plus-maze task in closed loop (Koene et al., sec. 4 and 5).

Three stages, 10,250 control steps in all:

1. pre-training test (3000 steps): all lights lit; no reward (the amygdala holds only the
   pre-conditioned light value); the rat explores in an order set by its starting orientation
   while the hippocampus maps the maze; when every light is off and the rat is back on the centre
   sensor, all are lit again (a new trial);
2. training (3500 steps): guided trials -- only the light of the arm to visit next is lit, in
   descending order of reward; touching its end wall delivers the arm's reward; on return to the
   centre the next arm is lit; the amygdala learns place values;
3. recall (3750 steps): all lights lit, each turned off when visited (and rewarded); relit as in
   pre-training.

The arm-to-reward mapping (7, 5, 3, 1) is permuted per seed, so a descending recall order cannot
come from the start orientation or a geometric bias. The whole run -- environment step, sensors,
brain, wheels, protocol -- is one ``jax.lax.scan`` (run in chunks for a progress bar), and
vmaps over seeds and lesions.
"""

from __future__ import annotations

import dataclasses
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import xarray as xr

from neurorat._chunks import scan_in_chunks
from neurorat._cores import cores
from neurorat._export import Unstable, exported_runner, fingerprint
from neurorat._finite import FiniteWatch
from neurorat._jax_setup import exported_folder
from neurorat._kernels import argsort, carry_bytes, loop_runner
from neurorat._pytree import pytree_dataclass
from neurorat._seeds import check_seed, check_seeds
from neurorat.agent import BrainConfig, RatBrain
from neurorat.agent.brain import brain_parameters, configured
from neurorat.constants import DEFAULT_PHYSICS, DEFAULT_REWARDS, MODE_LABELS, STAGES
from neurorat.environments import Maze, PlusMaze, set_arm_rewards, set_lights
from neurorat.experiments.plus_maze_records import plus_maze_schema
from neurorat.recording import json_attr, provenance

MIN_LANES = 2

ONE_KERNEL_LANES = 64
"""A study's batch (``full=False``) runs the closed loop as one CPU kernel
(:func:`neurorat._kernels.one_kernel`: bit-identical results, about 2x the throughput at 2 to 64
lanes on 2 cores, ``docs/benchmarks.md``) over groups of at most this many lanes
(:func:`lane_groups`), run side by side on a thread per core (each call runs on one core): a
kernel over 256 lanes no longer fits the cache and runs at under half the speed of one over
64. A recorded run (``full=True``) keeps XLA's default runtime, which
compiles faster; off the CPU a batch runs whole."""


@dataclasses.dataclass(frozen=True)
class PlusMazeProtocol:
    """Stage lengths in control steps (the paper's 3000, 3500, 3750) and whether pre-training
    visits are rewarded (no: pre-training is the untrained control)."""

    pretraining: int = 3000
    training: int = 3500
    recall: int = 3750
    pretraining_rewards: bool = False

    @property
    def total(self) -> int:
        return self.pretraining + self.training + self.recall

    @property
    def boundaries(self) -> tuple[int, int]:
        """First step of training and of recall."""
        return self.pretraining, self.pretraining + self.training

    def stage_of(self, step: np.ndarray) -> np.ndarray:
        """Stage index (0, 1, 2) of each 0-based step."""
        a, b = self.boundaries
        return (np.asarray(step) >= a).astype(int) + (np.asarray(step) >= b).astype(int)


@pytree_dataclass
class ProtocolState:
    """The true arm-to-reward mapping (4,) and the index of the next guided arm."""

    arm_reward: jax.Array
    guide: jax.Array


def maze_for_brain() -> Maze:
    """The maze of the replication: arms 0.40 m wide (room for the 0.12 m robot and its whiskers
    to turn), a centre lamp 0.16 m across, and whisker-range touches -- a touch of the end wall's panel counts when the
    bumper is within 4 cm of it (whisker contact), before the collision reflex backs off."""
    return Maze(arm_width=0.40, panel_width=0.25, touch_margin=0.04, beacon_radius=0.08)


class PlusMazeExperiment:
    """The rat, its brain and the plus-maze protocol, compiled once.

    ``run(seed, lesion)`` gives one recording; ``run_batch(seeds, lesions)`` vmaps over both.
    A lesion may set parameters too (``"amygdala+motor.fap_duration=0.5"``, see
    :meth:`check_lesion`); ``parameters`` (dotted path -> value, as listed by
    :func:`~neurorat.agent.brain.brain_parameters`) and ``module_params``
    (``motor=MotorParams(...)``) are the brain's own (:class:`~neurorat.agent.RatBrain`);
    ``brain.*`` paths change ``config``.
    """

    def __init__(
        self,
        physics: str = DEFAULT_PHYSICS,
        protocol: PlusMazeProtocol = PlusMazeProtocol(),
        config: BrainConfig | None = None,
        maze: Maze | None = None,
        *,
        parameters=None,
        **module_params,
    ):
        config = BrainConfig() if config is None else config
        config = configured(config, brain_parameters(config).check(parameters))
        self.protocol = protocol
        self.physics = physics
        self.env = PlusMaze(
            physics,
            maze or maze_for_brain(),
            rewards=DEFAULT_REWARDS,
            control_dt=config.control_dt,
            shuffle_rewards=True,
        )
        self.brain = RatBrain(
            config, robot=self.env.maze.robot, parameters=parameters, **module_params
        )
        landmarks = [lm.name for lm in self.env.maze.landmarks]
        self.schema = plus_maze_schema(self.brain.circuit, protocol.total, landmarks)
        """What a run records (:mod:`neurorat.experiments.plus_maze_records` and the brain's
        circuit populations)."""
        over_time = [v for v in self.schema.variables if "time" in v.dims]
        self._step_names = {
            level: tuple(v.name for v in over_time if level == "full" or v.recorded == level)
            for level in ("always", "full")
        }
        self._final_names = tuple(v.name for v in self.schema.variables if "time" not in v.dims)
        self._record_keys = {
            v.source.split(".", 1)[1] for v in over_time if v.source.startswith("brain.")
        }
        self._compiled = {}

    # ------------------------------------------------------------------ closed loop
    def initial(self, seed):
        """Environment, brain and protocol state for ``seed`` (start orientation, reward
        mapping, noise)."""
        if "initial" not in self._compiled:  # one program, not ~100 eager operations
            self._compiled["initial"] = jax.jit(self._initial)
        return self._compiled["initial"](jax.random.PRNGKey(seed))

    def _initial(self, key):
        k_env, k_brain = jax.random.split(key)
        env_state = self.env.reset(k_env)
        mapping = env_state.info["task"].arm_reward
        if not self.protocol.pretraining_rewards:
            env_state = set_arm_rewards(env_state, jnp.zeros(4))
        protocol = ProtocolState(mapping, jnp.zeros((), jnp.int32))
        return env_state, self.brain.initial_state(k_brain), protocol

    def _loop_step(self, params, carry, k, full: bool):
        env_state, brain_state, pstate = carry
        obs = env_state.obs  # what the brain senses at this step
        brain_state, wheels, record = self.brain.step(params, brain_state, obs)
        env_state = self.env.step(env_state, wheels)
        env_state, pstate = self._protocol(env_state, pstate, k)
        self._check_record(record)
        sources = {
            "env": env_state,
            "task": env_state.info["task"],
            "protocol": pstate,
            "obs": obs,
            "brain": record,
        }
        names = self._step_names["full" if full else "always"]
        return (env_state, brain_state, pstate), {
            name: read_source(sources, self.schema.variable(name).source) for name in names
        }

    def _check_record(self, record) -> None:
        """Every key of the brain's record is declared (a variable, a population or an input)."""
        known = self._record_keys | set(self.brain.circuit.inputs)
        for key in record:
            if key not in known:
                raise KeyError(
                    f"the brain records {key!r}, which neurorat/experiments/plus_maze_records.py "
                    "does not declare: add it to RECORDING (name, dims, units, meaning, source)"
                )

    def _protocol(self, env_state, pstate, k):
        """Lights and rewards after step ``k`` (0-based).

        A stage starts with every light off, so the rat returns to the lit centre; its first
        trial begins when the rat enters the centre: all lights lit (pre-training, recall), or the
        next guided arm's light (training, in descending order of reward). A trial ends when no
        light is left and the rat is back on the centre sensor, which starts the next trial.
        """
        train_start, recall_start = self.protocol.boundaries
        nxt = k + 1
        task = env_state.info["task"]
        stage = (nxt >= train_start).astype(jnp.int32) + (nxt >= recall_start)
        stage_start = (nxt == train_start) | (nxt == recall_start)
        back = task.centre_entered & ~jnp.any(task.lit) & ~stage_start
        guide = jnp.where(nxt == train_start, -1, pstate.guide)
        guide = jnp.where(back & (stage == 1), (guide + 1) % 4, guide)
        guided = jax.nn.one_hot(argsort(-pstate.arm_reward)[guide], 4) > 0
        lit = jnp.where(stage_start, jnp.zeros(4, bool), task.lit)
        lit = jnp.where(back, jnp.where(stage == 1, guided, jnp.ones(4, bool)), lit)
        env_state = set_lights(env_state, lit)
        rewards = jnp.where(nxt >= train_start, pstate.arm_reward, task.arm_reward)
        env_state = set_arm_rewards(env_state, rewards)
        return env_state, ProtocolState(pstate.arm_reward, guide)

    def _runner(self, full: bool):
        if full not in self._compiled:

            def chunk(params, carry, ks):
                return jax.lax.scan(lambda c, k: self._loop_step(params, c, k, full), carry, ks)

            # one flat batch axis over (lesion, seed) pairs: params and carry both batched
            lanes = jax.vmap(chunk, in_axes=(0, 0, None))
            if full:
                # a recorded run (the CLI's) keeps XLA's default runtime; its traced program is
                # kept on disk, so a later process neither traces nor lowers it (_export)
                self._compiled[full] = exported_runner(
                    jax.jit(lanes),
                    name="plus-maze-recorded",
                    config=self._fingerprint(),
                    folder=exported_folder(),
                    carry_argument=1,
                )
            else:
                lane_bytes = carry_bytes(self.initial(0))
                self._compiled[full] = loop_runner(
                    lanes,
                    carry_argument=1,
                    max_bytes=(ONE_KERNEL_LANES + 1) * lane_bytes,
                )
        return self._compiled[full]

    def _fingerprint(self) -> str | None:
        """What the traced closed loop depends on besides neurorat's sources and its arguments
        (:func:`neurorat._export.fingerprint`): physics, protocol, brain configuration, maze,
        rewards and the brain's parameters; None where some part has no stable description (the
        program is then traced in every process)."""
        try:
            env = self.env
            return fingerprint(
                self.physics,
                self.protocol,
                self.brain.config,
                self.brain._modules,
                self.brain._settings,
                env.maze,
                (env.rewards, env.control_dt, env.shuffle_rewards, env.initial_charge),
                getattr(env.rat, "_backend", None),  # the Brax pipeline
            )
        except Unstable:
            return None

    def run_pairs(
        self,
        pairs,
        *,
        full: bool = False,
        progress: bool = False,
        chunk_steps: int = 1025,
        entries: int | None = None,
        spool=None,
        failures: list | None = None,
    ) -> dict:
        """Run (lesion, seed) ``pairs`` as one vmapped batch; step records and the final place
        map as numpy arrays with a leading pair axis. Every lesion and seed is checked first
        (:meth:`check_lesion`, :func:`~neurorat._seeds.check_seed`). With ``spool`` (a folder)
        each chunk's step records are written there as it finishes and the step records come
        back as lazy dask arrays reading those files, so memory does not grow with the
        protocol's length (:meth:`run` with ``out``).

        The batch always has at least ``MIN_LANES`` lanes (padded with copies), because XLA
        compiles a batch of one differently: with two or more lanes every run gives bit-identical
        results whatever else is in its batch, so a study equals its runs done alone. For the
        same reason a study's batch on the CPU can run in equal groups (:func:`lane_groups`,
        padded likewise), side by side on the cores.

        A lane whose state turns non-finite (:mod:`neurorat._finite`) stops the batch at the end
        of that chunk with :class:`~neurorat._finite.NonFiniteError`; with ``failures`` (a list)
        the batch runs on instead and the list receives each pair's failure (a
        :class:`~neurorat._finite.Failure`, or None).
        """
        pairs = [(self.check_lesion(lesion), check_seed(seed)) for lesion, seed in pairs]
        if not pairs:
            raise ValueError("no (lesion, seed) pairs to run")
        n = len(pairs)
        grouped = not full and jax.default_backend() == "cpu"  # one-kernel groups, equal sizes
        groups = lane_groups(n) if grouped else 1
        lanes = max(MIN_LANES, groups * -(-n // groups))
        padded = pairs + [pairs[-1]] * (lanes - n)
        if entries is None:
            entries = self.brain.lesion_entries([lesion for lesion, _ in padded])
        params = self._lane_params([lesion for lesion, _ in padded], entries)
        carry = self._lane_initial([seed for _, seed in padded])
        watch = FiniteWatch(lanes, self.env.control_dt, real=n, stop=failures is None,
                            roots=("environment", "brain", "protocol"))  # fmt: skip
        records, final = self._scan(
            self._runner(full), params, carry, groups, chunk_steps, progress, spool, watch
        )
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
        """``lesion`` resolved once into a :class:`~neurorat.agent.brain.BrainCondition`:
        checked against the brain's names, its parameters (a term ``path=value`` sets a
        parameter for the run; a static one is refused, see
        :func:`~neurorat.agent.brain.brain_condition`) and the protocol's length (a window that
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
        full: bool = True,
        progress: bool = False,
        chunk_steps: int = 1025,
        out=None,
    ) -> xr.Dataset:
        """One rat: the recording of the whole protocol (dims ``time``, ...). ``seed`` is an
        integer in ``[0, 2**32 - 1]``; ``lesion`` is checked as in :meth:`check_lesion`.

        With ``out`` (a path), the recording is streamed to disk as it is made: each chunk of
        ``chunk_steps`` steps is written to a temporary folder beside ``out`` as it finishes,
        then they are copied into the NetCDF file ``out`` (written atomically, as
        :func:`neurorat.recording.save` does) one chunk at a time, so memory stays flat however
        long the protocol. The file holds what ``save(run(...), out)`` would write; the Dataset
        returned is that file opened lazily (close it when done)."""
        lesion, seed = self.check_lesion(lesion), check_seed(seed)
        if out is None:
            return self._run_one(seed, lesion, full, progress, chunk_steps, None)
        from neurorat.recording import save

        out = Path(out)
        with tempfile.TemporaryDirectory(dir=out.parent, prefix=f".{out.name}.chunks-") as spool:
            save(self._run_one(seed, lesion, full, progress, chunk_steps, spool), out)
        return xr.open_dataset(out)

    def _run_one(self, seed, lesion, full, progress, chunk_steps, spool) -> xr.Dataset:
        records = self.run_pairs(
            [(lesion, seed)], full=full, progress=progress, chunk_steps=chunk_steps, spool=spool
        )
        records = {k: v[0] for k, v in records.items()}
        return self.to_dataset(records, seeds=[seed], lesions=[lesion], batched=False)

    def run_batch(
        self, seeds, lesions, *, full: bool = False, progress: bool = False, chunk_steps: int = 1025
    ) -> xr.Dataset:
        """Every (lesion, seed) pair as one vmapped batch; dims ``condition``, ``seed``.

        ``seeds`` are distinct integers in ``[0, 2**32 - 1]``; ``lesions`` distinct lesions, each
        checked as in :meth:`check_lesion`."""
        lesions = [self.check_lesion(x) for x in lesions]
        seeds = check_seeds(seeds)
        labels = [str(x) for x in lesions]
        for i, label in enumerate(labels):
            if label in labels[:i]:
                raise ValueError(f"lesion {label!r} is given twice: give each condition once")
        pairs = [(lesion, s) for lesion in lesions for s in seeds]
        records = self.run_pairs(pairs, full=full, progress=progress, chunk_steps=chunk_steps)
        return self.to_dataset(records, seeds=seeds, lesions=lesions, batched=True)

    def _scan(self, fn, params, carry, groups, chunk_steps, progress, spool=None, watch=None):
        """The protocol in chunks over ``groups`` equal groups of lanes (``params`` and ``carry``
        on the host, lanes first): each group is a compiled call of ``fn`` of its own, the
        groups of a chunk run at once on as many threads as there are cores (a one-kernel call
        runs on one core, and each lane's results do not depend on the others in its batch), and
        their step records are joined on the host. A chunk length not run before by this
        runner starts with its first group alone, so that its program compiles (or loads) once,
        not on every thread at the same time. Returns the step records (NumPy) and the final
        carry."""
        total = self.protocol.total
        size = carry.lanes // groups

        def part(lanes: HostLanes, g):
            return lanes.device_tree(slice(g * size, (g + 1) * size))

        params = [part(params, g) for g in range(groups)]
        carries = [part(carry, g) for g in range(groups)]
        workers = min(groups, cores())
        pool = ThreadPoolExecutor(workers) if workers > 1 else None

        def run_group(g, c, ks):
            c, out = fn(params[g], c, ks)
            return c, jax.tree.map(np.asarray, out)

        compiled = self._compiled.setdefault("group shapes", set())

        def run_chunk(cs, begin, stop):
            ks = jnp.arange(begin, stop, dtype=jnp.int32)
            if pool is None:
                results = [run_group(g, c, ks) for g, c in enumerate(cs)]
            else:
                shape = (id(fn), size, stop - begin)
                first = [] if shape in compiled else [run_group(0, cs[0], ks)]
                compiled.add(shape)
                rest = range(len(first), groups)
                results = first + list(
                    pool.map(run_group, rest, cs[len(first) :], [ks] * len(rest))
                )
            cs = [c for c, _ in results]
            outs = [out for _, out in results]
            return cs, jax.tree.map(lambda *xs: np.concatenate(xs), *outs)

        def stage(stop):
            return STAGES[int(self.protocol.stage_of(stop - 1))]

        keep = None if spool is None else (lambda begin, _, out: _spill(spool, begin, out))
        try:
            carries, pieces = scan_in_chunks(
                run_chunk,
                carries,
                total,
                chunk_steps,
                progress=progress,
                desc="plus maze",
                postfix=stage,
                keep=keep,
                watch=watch,
            )
        finally:
            if pool is not None:
                pool.shutdown()
        join = np.concatenate if spool is None else _concatenate_on_disk
        records = {k: join([p[k] for p in pieces], axis=1) for k in pieces[0]}
        final = (
            carries[0] if groups == 1 else jax.tree.map(lambda *xs: jnp.concatenate(xs), *carries)
        )
        return records, final

    def _final_records(self, carry) -> dict:
        """What the brain holds at the end (the place map and its values, dim ``cell``): the
        declared variables read from ``final.<field>``."""
        _, brain, _ = carry
        return {
            name: np.asarray(read_source({"final": brain}, self.schema.variable(name).source))
            for name in self._final_names
        }

    # ------------------------------------------------------------------ recordings
    def time_coordinates(self) -> dict[str, np.ndarray]:
        """The coordinates of a run over ``time`` (:meth:`to_dataset`'s): ``time`` (the end of
        each control step, s), ``step`` and ``stage`` (the protocol stage's name)."""
        step = np.arange(self.protocol.total)
        return {
            "time": (step + 1) * self.env.control_dt,
            "step": step,
            "stage": np.array(STAGES)[self.protocol.stage_of(step)],
        }

    def to_dataset(self, records, seeds, lesions, batched: bool) -> xr.Dataset:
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
        coords = {name: ("time", values) for name, values in self.time_coordinates().items()}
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
            **provenance(),
        )
        return ds


def read_source(sources: dict, path: str):
    """The value at dotted ``path`` in ``sources``, as a variable's ``source`` declares it
    (:mod:`neurorat.experiments.plus_maze_records`): ``"obs.vision.panel_lit"`` is attribute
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


def _spill(folder, begin: int, records: dict) -> dict:
    """Write one chunk's step records to ``folder`` (one ``.npz`` file); return, for each
    record, where it is and its shape and dtype (what :func:`_concatenate_on_disk` reads)."""
    path = Path(folder) / f"chunk-{begin:010d}.npz"
    np.savez(path, **records)
    return {name: (path, name, value.shape, value.dtype) for name, value in records.items()}


def _load_record(path, name) -> np.ndarray:
    with np.load(path) as chunk:
        return chunk[name]


def _concatenate_on_disk(pieces, axis: int):
    """One lazy dask array of the chunks :func:`_spill` wrote, joined along ``axis``: each chunk
    is read from its file only when that part is computed."""
    import dask
    import dask.array as da

    return da.concatenate(
        [
            da.from_delayed(dask.delayed(_load_record, pure=True)(path, name), shape, dtype)
            for path, name, shape, dtype in pieces
        ],
        axis=axis,
    )


def lane_groups(lanes: int) -> int:
    """How many equal groups a study's batch of ``lanes`` lanes runs in on the CPU: enough that
    none holds more than :data:`ONE_KERNEL_LANES`, and one per core (each group is a one-kernel
    call on one core) as long as each keeps at least :data:`MIN_LANES` lanes, rounded up to a
    multiple of the cores so that they share the groups evenly."""
    needed = -(-lanes // ONE_KERNEL_LANES)
    side_by_side = max(1, min(cores(), lanes // MIN_LANES))
    return max(1, side_by_side * -(-needed // side_by_side))


def _host(x) -> np.ndarray:
    """``x`` as a NumPy array of the dtype JAX gives it (a Python float becomes float32)."""
    return np.asarray(jnp.asarray(x))


@dataclasses.dataclass(frozen=True)
class HostLanes:
    """A pytree's leaves stacked on the host, lanes first, with its structure: a batch's
    parameters or states before they go to the device, group by group (kept as flat NumPy
    leaves, so that no pytree node is rebuilt around NumPy arrays: some check those). The
    arrays are strongly typed on the device: a weakly typed float32 parameter becomes a float32
    one, which gives the same results bit for bit (the brain computes in float32;
    ``benchmarks/check_closed_loop_identity.py``)."""

    treedef: object
    leaves: tuple

    @classmethod
    def stack(cls, trees) -> HostLanes:
        """Equal-structured ``trees`` stacked leaf by leaf (the values of ``jnp.stack``)."""
        flat = [jax.tree_util.tree_flatten(tree) for tree in trees]
        treedef = flat[0][1]
        leaves = tuple(np.stack([_host(f[0][i]) for f in flat]) for i in range(len(flat[0][0])))
        return cls(treedef, leaves)

    @property
    def lanes(self) -> int:
        return self.leaves[0].shape[0]

    def take(self, index) -> HostLanes:
        """The lanes ``index`` (a sequence of lane indices), in that order."""
        index = np.asarray(index)
        return HostLanes(self.treedef, tuple(x[index] for x in self.leaves))

    def device_tree(self, lanes: slice = slice(None)):
        """The pytree of the lanes ``lanes``, its leaves on the device."""
        leaves = jax.device_put([x[lanes] for x in self.leaves])
        return jax.tree_util.tree_unflatten(self.treedef, leaves)
