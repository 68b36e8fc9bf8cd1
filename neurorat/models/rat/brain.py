"""The rat's brain: the navigation system of Koene et al. (fig. 1) as one pure step function.

:class:`RatBrain` is a description: its areas (:data:`~neurorat.models.rat.anatomy.RAT_AREAS`,
each in a file of its own), the one circuit they make, and every parameter under its dotted
path. Data flow of one control step (:meth:`RatBrain.step`)::

    observation -> every area senses, in order (sensory processing, parahippocampus,
        hippocampus, amygdala): the circuit's inputs
        -> [circuit: touch, taste, vision, place_cells, amygdala, salience relays,
            dorsal basal ganglia (4 fixed action patterns), ventral basal ganglia
            (8 orienting sectors + the high-gain dorsal override)], its substeps
        -> [circuit, learning phase: parahippocampus->place_cells recruits,
            stimulus_ahead->place_cells associates, place_cells->amygdala learns]
        -> every area acts, in order (hippocampal mapping, motor processing): wheel speeds

The parts that are still algorithms rather than rate dynamics (the place estimates and drift
correction of the hippocampal map, distal recognition, sector pooling) compute the inputs of
the circuit's populations and read their (lesioned) outputs, so a lesion acts on everything
downstream of what it silences; where an algorithm stands for a circuit element (the
recognition a stored projection carries, the reward an amygdala senses), its area declares it
and the brain scales it by the element's gain (:mod:`neurorat.models.rat.area`).

Learning: one more circuit step after the control step's substeps, whose only kept result is
the learnt weights (``reward_size`` and ``stimulus_ahead`` are given to that step alone, so the
substeps learn nothing). ``place_cells->amygdala`` lesions the association while the place cells
fire; ``learning(place_cells->amygdala)@0:300steps`` stops its learning in a window.

The resting GPi levels (the selection threshold's reference) are the brain's calibration: they
are computed by :func:`neurorat.experiments.calibration.resting_levels` and given to the brain
(``RatBrain(..., resting=...)``), not computed when it is built.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from neurorat._core.modules import pytree_dataclass
from neurorat._core.names import unknown_name_message
from neurorat.circuits import CircuitParams, CircuitState, compile_circuit, lesion_gains
from neurorat.circuits.compiler import WEIGHTS_PREFIX
from neurorat.errors import ParameterError
from neurorat.models.rat import spike_times
from neurorat.models.rat.amygdala import PLACE_VALUE
from neurorat.models.rat.anatomy import RAT_AREAS, area_parameters, brain_circuit, check_areas
from neurorat.models.rat.area import Lesioned, Signals, gated, gated_params, step_of
from neurorat.models.rat.conditions import (
    brain_condition,
    brain_parameters,
    configured,
)
from neurorat.models.rat.config import BrainConfig, check_config, circuit_substeps
from neurorat.models.rat.hippocampus import PLACE_STIMULUS
from neurorat.parameters import values as declared_values


@pytree_dataclass
class BrainParams:
    """Every array the brain step reads: the circuit's parameters (weights, lesion gains,
    dopamine), each area's parameters (``areas``: area name -> its parameter set; also
    attributes, ``params.motor``), and the resting GPi output of the dorsal (4) and ventral (9)
    basal ganglia (the selection threshold is a fraction of it)."""

    circuit: CircuitParams
    areas: dict
    rest_dorsal: jax.Array
    rest_ventral: jax.Array

    def __getattr__(self, name):
        areas = self.__dict__.get("areas")
        if areas is not None and name in areas:
            return areas[name]
        raise AttributeError(f"'BrainParams' has no attribute or area {name!r}")


@pytree_dataclass
class BrainState:
    """The brain between control steps: the circuit's state, each area's state (``areas``:
    area name -> its state, ``None`` for an area without one; also attributes,
    ``state.motor``) and the noise key."""

    circuit: CircuitState
    areas: dict
    key: jax.Array

    def __getattr__(self, name):
        areas = self.__dict__.get("areas")
        if areas is not None and name in areas:
            return areas[name]
        raise AttributeError(f"'BrainState' has no attribute or area {name!r}")

    @property
    def place_value(self) -> jax.Array:
        """The value learnt for each place (cell,): the weights of the plastic projection
        ``place_cells->amygdala`` (its one row; batch dims kept)."""
        return self.circuit.weights[PLACE_VALUE][..., 0, :]

    @property
    def place_stimulus(self) -> jax.Array:
        """The landmark code of the stimulus associated with each place (cell, 4): the weights
        of the plastic projection ``stimulus_ahead->place_cells`` (zero rows: none)."""
        return self.circuit.weights[PLACE_STIMULUS]

    @property
    def has_stimulus(self) -> jax.Array:
        """Whether each place cell stores a place-stimulus association (cell,)."""
        return jnp.any(self.place_stimulus != 0, axis=-1)


@dataclasses.dataclass(frozen=True)
class RestingLevels:
    """The resting GPi output of the dorsal (4) and ventral (9) basal ganglia at zero salience
    (from :func:`neurorat.experiments.calibration.resting_levels`)."""

    dorsal: object
    ventral: object


class RatBrain:
    """The navigation system; ``step(params, state, observation) -> (state, wheels, record)``.

    ``params(lesion=...)`` gives the parameter pytree (a lesion in the string grammar of
    :mod:`neurorat.lesion`, windows in seconds or control ``steps``, which may also set
    parameters: ``"amygdala+motor.fap_duration=0.5"``); ``initial_state(key)`` the naive brain.
    Both are pytrees, so a batch of lesions, parameter values and seeds vmaps through one
    compiled closed loop.

    ``areas`` are the brain's areas, in order (default
    :data:`~neurorat.models.rat.anatomy.RAT_AREAS`; a new area is one file: an
    :class:`~neurorat.models.rat.area.Area` and its registered step, docs/architecture.md).
    ``parameters`` maps dotted paths to values (``{"motor.fap_duration": 0.5}``; every path is
    listed by :func:`~neurorat.models.rat.conditions.brain_parameters` and in
    ``docs/brain.md``): the brain's own values, which a lesion's settings override run by run.
    ``brain.*`` paths change the structure (:class:`~neurorat.models.rat.config.BrainConfig`).
    An area's parameter object may be given whole (``motor=MotorParams(...)``). ``resting``:
    the calibrated resting levels (:class:`RestingLevels`), which :meth:`params` needs. Unknown
    names and bad values are refused (:class:`~neurorat.parameters.ParameterError`) before
    anything is built.
    """

    def __init__(
        self, config: BrainConfig | None = None, robot=None, *, parameters=None,
        areas=RAT_AREAS, resting: RestingLevels | None = None, **modules,
    ):  # fmt: skip
        from neurorat.environments.maze import Robot

        config = BrainConfig() if config is None else config
        if not isinstance(config, BrainConfig):
            raise ParameterError(f"config must be a BrainConfig, got {type(config).__name__}")
        self.areas = check_areas(areas)
        classes = area_parameters(self.areas)
        for name, value in modules.items():
            if name not in classes:
                raise ParameterError(unknown_name_message("brain area", name, classes))
            if not isinstance(value, classes[name]):
                raise ParameterError(
                    f"{name}= must be a {classes[name].__name__}, got {type(value).__name__}"
                )
        settings = brain_parameters(config, areas=self.areas).check(parameters)
        config = configured(config, settings)
        given = modules.get("hippocampus")
        if given is not None and given.capacity != config.capacity:
            raise ParameterError(
                f"hippocampus= has capacity {given.capacity} but the brain has "
                f"{config.capacity} place-cell slots: set brain.capacity (BrainConfig.capacity)"
            )
        if resting is not None and not isinstance(resting, RestingLevels):
            raise ParameterError(f"resting must be RestingLevels, got {type(resting).__name__}")
        self.config = config
        self.robot = Robot() if robot is None else robot
        self.circuit = brain_circuit(config, self.areas)
        self.parameter_space = brain_parameters(config, self.circuit, self.areas)
        self.substeps = circuit_substeps(config)
        """Circuit steps per control step (:func:`~neurorat.models.rat.config.circuit_substeps`)."""
        self.dt = config.control_dt / self.substeps
        self.compiled = compile_circuit(self.circuit, self.dt)
        self._steps = tuple(step_of(area, config, self.robot) for area in self.areas)
        self._noisy = tuple(area.name for area in self.areas if area.noisy)
        defaults = {name: cls() for name, cls in classes.items()}
        if "hippocampus" in defaults:
            defaults["hippocampus"] = type(defaults["hippocampus"])(capacity=config.capacity)
        self._modules = {**defaults, **modules}
        self._settings = {p: v for p, v in settings.items() if not p.startswith("brain.")}
        self.resting = resting
        self._spikes = tuple(
            f"{name}_spikes" for name, spec in self.circuit.populations.items() if spec.spiking
        )
        self._learning_only = frozenset(n for s in self._steps for n in s.learning_inputs)
        timed = check_config(config).spike_record == "times"
        self._timed = spike_times.timed_trains(self.circuit, self._steps) if timed else {}
        self._slots = spike_times.slot_count(self._timed, self.substeps, self.dt) if timed else 0

    def calibrated(self, resting: RestingLevels) -> RatBrain:
        """The same brain with its resting levels (a shallow copy: the compiled circuit and the
        areas' steps are shared)."""
        if not isinstance(resting, RestingLevels):
            raise ParameterError(f"resting must be RestingLevels, got {type(resting).__name__}")
        brain = object.__new__(RatBrain)
        brain.__dict__.update(self.__dict__, resting=resting)
        return brain

    @property
    def resting_gpi(self):
        """The resting GPi output of the dorsal (4) and ventral (9) basal ganglia at zero
        salience: what the motor's selection threshold and the selection read-outs
        (:mod:`neurorat.experiments.plus_maze.selection`) are fractions of."""
        if self.resting is None:
            raise ParameterError("the brain's resting levels are not calibrated")
        return np.asarray(self.resting.dorsal), np.asarray(self.resting.ventral)

    def records(self) -> tuple:
        """Every variable the brain's areas record, in order (the circuit declares its
        populations)."""
        own = tuple(v for step in self._steps for v in step.records())
        if self._slots:  # spike_record = "times": each spike's circuit step
            own += spike_times.spike_time_records(self._timed, self.substeps, self.dt)
        return own

    # ----------------------------------------------------------------- parameters and state
    def condition(self, lesion=None, *, steps: int | None = None, what: str = "the run"):
        """``lesion`` (a condition of the lesion grammar, possibly with parameter settings)
        resolved once against the brain: a :class:`~neurorat.circuits.ResolvedLesion` (its
        settings too), which :meth:`params`, :meth:`parameter_values` and
        :meth:`lesion_entries` then read as it is. With the run's ``steps`` (control steps) a
        window that would never act is refused."""
        return brain_condition(
            lesion, self.config, circuit=self.circuit, space=self.parameter_space, steps=steps,
            what=what, areas=self.areas,
        )  # fmt: skip

    def _resolve(self, lesion, parameters):
        """The resolved condition and every non-static setting a run uses: the brain's own,
        overridden by ``parameters`` and by the condition's settings (the two may not both set
        one parameter)."""
        condition = self.condition(lesion)
        settings = condition.settings
        extra = self.parameter_space.check(parameters)
        for path in extra:
            if self.parameter_space[path].static:
                raise ParameterError(
                    f"parameter {path!r} is static: give it to RatBrain(parameters=...)"
                )
            if path in settings:
                raise ParameterError(
                    f"parameter {path!r} is set both by the lesion ({condition}) and by "
                    "parameters=: set it once"
                )
        return condition, {**self._settings, **extra, **settings}

    def _module_params(self, settings) -> dict:
        changes: dict[str, dict] = {}
        for path, value in settings.items():
            module, _, name = path.partition(".")
            if module in self._modules:
                changes.setdefault(module, {})[name] = value
        return {
            m: dataclasses.replace(obj, **changes[m]) if m in changes else obj
            for m, obj in self._modules.items()
        }

    def params(self, lesion=None, entries: int | None = None, parameters=None) -> BrainParams:
        """Parameters with ``lesion`` applied (validated against the brain's names) and its
        parameter settings, and the settings of ``parameters`` (path -> value) for this run.
        Needs the brain's resting levels (``RatBrain(..., resting=...)`` or
        :meth:`calibrated`)."""
        if self.resting is None:
            raise ParameterError(
                "the brain's resting levels are not calibrated: give RatBrain(..., resting="
                "resting_levels(config)) or use brain.calibrated(resting_levels(brain.config)) "
                "(neurorat.experiments.calibration)"
            )
        condition, settings = self._resolve(lesion, parameters)
        m = self._module_params(settings)
        circuit = {p: v for p, v in settings.items() if p in self.circuit.parameters}
        circuit_params = self.compiled.params(condition, entries=entries, **circuit)
        rules = dict(circuit_params.rules)
        for step in self._steps:
            rules |= step.rules(m)
        return BrainParams(
            circuit=dataclasses.replace(circuit_params, rules=rules),
            areas=m,
            rest_dorsal=jnp.asarray(self.resting.dorsal),
            rest_ventral=jnp.asarray(self.resting.ventral),
        )

    def resolve(self, lesion, **run):
        """The circuit terms of ``lesion`` (its parameter settings split off) resolved against the
        brain's circuit, windows in steps counting control steps (``run``: the ``steps`` and
        ``what`` of :func:`~neurorat.circuits.resolve_lesion`)."""
        return self.condition(lesion, **run)

    def parameter_values(self, lesion=None, parameters=None) -> dict:
        """Every parameter a run with ``lesion`` (and ``parameters``) uses, path -> value as
        plain JSON (arrays as nested lists), in the order of
        :func:`~neurorat.models.rat.conditions.brain_parameters`. For provenance: the
        ``parameters`` attr of a recording."""
        condition, settings = self._resolve(lesion, parameters)
        modules = self._module_params(settings)
        circuit = condition.parameter_values()
        used = {f"brain.{k}": v for k, v in declared_values(self.config).items()}
        for module, obj in modules.items():
            used |= {f"{module}.{k}": v for k, v in declared_values(obj).items()}
        used |= {k: float(settings.get(k, v)) for k, v in circuit.items()}
        return {path: used[path] for path in self.parameter_space}

    def lesion_entries(self, lesions) -> int:
        """Gain-table entries needed to stack ``lesions`` (for vmapped studies)."""
        return max(self.condition(x).entries for x in lesions)

    def initial_state(self, key) -> BrainState:
        """A naive brain: every area's initial state (no place cells, path integration at the
        origin, a calm motor system), no place values (the weights of ``place_cells->amygdala``
        are zero)."""
        k_circuit, k_brain = jax.random.split(key)
        return BrainState(
            circuit=self.compiled.initial_state(k_circuit),
            areas={s.area.name: s.initial_state() for s in self._steps},
            key=k_brain,
        )

    # ----------------------------------------------------------------- the step
    def step(self, params: BrainParams, state: BrainState, obs):
        """One control step from an environment ``Observation`` to wheel speeds (rad/s)."""
        key, *area_keys = jax.random.split(state.key, 1 + len(self._noisy))
        keys = dict(zip(self._noisy, area_keys, strict=True))
        t = (state.circuit.step + self.substeps).astype(jnp.float32) * self.dt
        gains = lesion_gains(params.circuit.lesion_table, t)
        index = self.compiled.index
        before = Lesioned(gains, index, state.circuit.weights)
        signals = {
            "obs": obs,
            "control_step": state.circuit.step // self.substeps,
            "rest_dorsal": params.rest_dorsal,
            "rest_ventral": params.rest_ventral,
        }
        areas = dict(state.areas)
        area_params = {s.area.name: self._params_of(s, params, before) for s in self._steps}
        for s in self._steps:  # every area senses, in order
            areas[s.area.name], produced = s.sense(
                area_params[s.area.name], areas[s.area.name],
                Signals(gated(s.area, "in", signals, before)), before, keys.get(s.area.name),
            )  # fmt: skip
            signals |= gated(s.area, "out", produced, before)

        circuit_state, out, areas = self._circuit_steps(params, state, signals, areas,
                                                        area_params)  # fmt: skip
        learning = {n: signals[n] for n in self.circuit.inputs if n in signals}
        learnt, _ = self.compiled.step(params.circuit, circuit_state, learning)
        circuit_state = dataclasses.replace(
            circuit_state, weights=learnt.weights, traces=learnt.traces
        )
        signals |= out
        after = Lesioned(gains, index, learnt.weights)
        for s in self._steps:  # every area acts, in order
            areas[s.area.name], produced = s.act(
                area_params[s.area.name], areas[s.area.name],
                Signals(gated(s.area, "in", signals, after)), after, keys.get(s.area.name),
            )  # fmt: skip
            signals |= gated(s.area, "out", produced, after)

        new = BrainState(circuit_state, areas, key)
        record = {k: v for k, v in out.items() if not k.startswith(WEIGHTS_PREFIX)}
        for variable in self.records():
            if variable.source.startswith("brain."):
                record[variable.name] = signals[variable.source[len("brain.") :]]
        return new, signals["wheels"], record

    def _params_of(self, step, params: BrainParams, lesioned: Lesioned) -> dict:
        """Every area's parameters, the area ``step``'s own with its gates applied."""
        name = step.area.name
        own = params.areas.get(name)
        return {**params.areas, name: gated_params(step.area, own, lesioned)}

    def _circuit_steps(self, params, state, signals, areas, area_params):
        """The control step's circuit steps (the inputs held over the control step, no
        learning in them): ``(circuit state, outputs the areas read, area states)``. With rate
        units only the last substep's outputs are read; with spiking pools see
        :meth:`_spiking_substeps`."""
        inputs = {
            n: signals[n]
            for n in self.circuit.inputs
            if n in signals and n not in self._learning_only
        }
        weights = state.circuit.weights
        if self._spikes:  # spiking pools: their spikes are counted over the control step
            circuit_state, out, areas = self._spiking_substeps(
                params, state, inputs, areas, area_params
            )
        else:

            def substep(circuit_state, _):
                # nothing is learnt in the substeps: the weights are those of the step's start
                new = self.compiled.step(params.circuit, circuit_state, inputs)[0]
                return dataclasses.replace(new, weights=weights), None

            circuit_state, _ = jax.lax.scan(substep, state.circuit, None, length=self.substeps - 1)
            circuit_state, out = self.compiled.step(params.circuit, circuit_state, inputs)
        circuit_state = dataclasses.replace(circuit_state, weights=weights)
        return circuit_state, out, areas

    def _spiking_substeps(self, params, state, inputs, areas, area_params):
        """The control step's circuit steps with spiking pools. A spiking pool's output is its
        decoded rate averaged over the control step's steps (read once per 50 ms, the decoded
        rate of a few regularly firing neurons would alias into slow sawtooth waves, and
        selection would follow the sampling phase), ``<name>_spikes`` is each neuron's spike
        count over the control step (a spike counts where the pool's output gain is above 0, as
        a spike train's ``> 0``: a silenced pool counts none) and ``<name>_spike_count`` their
        sum over the pool's neurons and channels (what a batch keeps for the mean firing rates).
        After each step every area observes the circuit (:meth:`~neurorat.models.rat.area.
        AreaStep.substep`: the place cells' spiking neurons), its counts summed over the control
        step. Every other output is the last step's."""
        pools = tuple(k[: -len("_spikes")] for k in self._spikes)
        weights, dt, step = state.circuit.weights, self.dt, self.compiled.step

        def observe(areas, out):
            counts = {}
            for s in self._steps:
                name = s.area.name
                areas[name], produced = s.substep(area_params[name], areas[name], out, dt)
                counts |= produced
            return areas, counts

        def timing(slots, sums, out, k):  # spike_record = "times": the step of each spike
            return {f"{p}_spike_steps": spike_times.record_spikes(
                slots[f"{p}_spike_steps"], out[f"{p}_spikes"] > 0, sums[f"{p}_spikes"], k)
                for p in self._timed}  # fmt: skip

        def substep(carry, index):
            circuit_state, areas, sums, slots = carry
            new, out = step(params.circuit, circuit_state, inputs)
            new = dataclasses.replace(new, weights=weights)
            areas, counts = observe(dict(areas), out)
            if self._slots:
                slots = timing(slots, sums, {**out, **counts}, index)
            sums = {**{k: sums[k] + (out[k] > 0) for k in self._spikes},
                    **{k: sums[k] + out[k] for k in pools},
                    **{k: sums[k] + counts[k] for k in counts}}  # fmt: skip
            return (new, areas, sums, slots), None

        shapes = jax.eval_shape(lambda: observe(dict(areas), step(params.circuit, state.circuit,
                                                                  inputs)[1])[1])  # fmt: skip
        zero = {k: jnp.zeros_like(state.circuit.populations[k[: -len("_spikes")]].spikes)
                for k in self._spikes}  # fmt: skip
        zero |= {k: jnp.zeros((self.circuit.populations[k].n,), jnp.float32) for k in pools}
        zero |= {k: jnp.zeros(v.shape, jnp.float32) for k, v in shapes.items()}
        slots = {f"{p}_spike_steps": spike_times.empty_slots(zero[f"{p}_spikes"].shape,
                                                             self._slots)
                 for p in self._timed}  # fmt: skip
        (circuit_state, areas, sums, slots), _ = jax.lax.scan(
            substep, (state.circuit, areas, zero, slots), jnp.arange(self.substeps - 1)
        )
        circuit_state, out = step(params.circuit, circuit_state, inputs)
        areas, counts = observe(dict(areas), out)
        if self._slots:
            out = {**out, **timing(slots, sums, {**out, **counts}, self.substeps - 1)}
        spikes = {k: sums[k] + (out[k] > 0) for k in self._spikes}
        spikes |= {k: sums[k] + counts[k] for k in counts}
        spike_counts = {f"{k}_spike_count": jnp.sum(spikes[f"{k}_spikes"]) for k in pools}
        rates = {k: (sums[k] + out[k]) / self.substeps for k in pools}
        return circuit_state, {**out, **spikes, **spike_counts, **rates}, areas


__all__ = [
    "BrainConfig",
    "BrainParams",
    "BrainState",
    "RatBrain",
    "RestingLevels",
    "brain_circuit",
    "brain_parameters",
]
