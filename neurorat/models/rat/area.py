"""Brain areas of the rat: a description each, with its step registered for its type.

In the manner of Nengo's builder (``nengo/builder/builder.py``, ``Builder.register``): an area
is a description (an :class:`Area`: its name, its parameter set, what its signals and
parameters are carried by, what it records), and the functions that build and step it are
registered for its type (:func:`register`). The brain (:class:`~neurorat.models.rat.brain.
RatBrain`) is a list of areas: it builds one circuit from their parts, in order, and steps
them, in order, around that circuit's step. Adding an area is one new file: an :class:`Area`
subclass and a registered :class:`AreaStep`.

A control step of the brain runs, for each area in order, :meth:`AreaStep.sense` (before the
circuit: it computes the circuit's inputs and signals for the areas after it), then the
circuit's substeps and its learning phase, then, for each area in order, :meth:`AreaStep.act`
(after the circuit: it reads the circuit's outputs). Signals are named arrays in one mapping
(:class:`Signals`): the observation's fields, what the areas sensed and acted, and the circuit's
outputs (its populations, lesioned).

Lesions act through the circuit's gain table, never by hand in a step. An area reads the
circuit's learnt weights only through :class:`Lesioned`, which hands them out scaled by their
projection's gain; and an area that computes a signal on behalf of a circuit element (the
recognition a stored projection carries, the reward an amygdala senses) declares it in
:attr:`Area.gates`: the brain scales that signal, or parameter, by the element's gain where it
enters or leaves the area. An area's step never sees a gain.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import jax

from neurorat._core.names import unknown_name_message
from neurorat.errors import CircuitError
from neurorat.recordings.schema import Variable


@dataclasses.dataclass(frozen=True)
class Gate:
    """What a lesion target's gain scales in an area: the ``signal`` it reads (``"in"``), the
    ``signal`` it produces (``"out"``) or one of its parameters (``"param"``, ``signal`` the
    field's name)."""

    where: str
    signal: str
    target: str

    def __post_init__(self):
        if self.where not in ("in", "out", "param"):
            raise ValueError(f"a gate acts 'in', 'out' or on a 'param', got {self.where!r}")


@dataclasses.dataclass(frozen=True)
class Area:
    """The description of one brain area (a subclass per kind of area, its step registered
    with :func:`register`).

    ``name`` is the area's name: the first part of its parameters' paths
    (``amygdala.place_gain``) and of its state. :attr:`params` is its parameter set class
    (:func:`~neurorat.parameters.parameter_set`), :attr:`gates` what circuit elements carry its
    signals and parameters (:class:`Gate`), :attr:`records` the variables it records
    (``source="brain.<signal>"``), :attr:`noisy` whether it draws random numbers (its own key
    each step)."""

    name: str

    params = None
    """The area's parameter set class, or None for an area without parameters."""

    gates: tuple[Gate, ...] = ()
    records: tuple[Variable, ...] = ()
    noisy: bool = False


class AreaStep:
    """The functions that build and step an area (registered for its type with
    :func:`register`; made once per brain with the area, the brain's configuration and the
    robot's body). Every hook is optional: an area without a state, or that acts only before
    the circuit, leaves the others as they are."""

    learning_inputs: tuple[str, ...] = ()
    """Circuit inputs this area sets for the learning phase only (not for the substeps)."""

    def __init__(self, area: Area, config, robot):
        self.area, self.config, self.robot = area, config, robot

    def circuit(self, c) -> None:
        """Add the area's inputs, populations and projections to the brain's circuit ``c``
        (a :class:`~neurorat.circuits.Circuit` builder), in order."""

    def initial_state(self):
        """The area's state at the start (a pytree), or None."""
        return None

    def rules(self, params: Mapping) -> dict:
        """Learning rules of the area's plastic projections that read its parameters of this
        run (``params``: area name -> parameter set): projection name -> rule. None by
        default (a projection's rule is then the one the circuit was built with)."""
        return {}

    def sense(self, params, state, signals: Signals, lesioned: Lesioned, key):
        """Before the circuit: ``(state, signals)`` the area adds (circuit inputs among them)."""
        return state, {}

    def act(self, params, state, signals: Signals, lesioned: Lesioned, key):
        """After the circuit: ``(state, signals)`` the area adds."""
        return state, {}

    def substep(self, params, state, outputs: Mapping, dt: float):
        """In a spiking brain, after each circuit step of the control step (``outputs`` that
        step's): ``(state, counts)``, the area's state after it (an observer of the circuit,
        e.g. the place cells' spiking neurons) and arrays the brain sums over the control step
        into signals of the same names. Nothing by default."""
        return state, {}

    def records(self) -> tuple:
        """The variables the area records in this brain (default: :attr:`Area.records`)."""
        return self.area.records


_STEPS: dict[type, type] = {}


def register(area_type: type):
    """Register the decorated :class:`AreaStep` subclass as the step of ``area_type`` (an
    :class:`Area` subclass), as Nengo's ``Builder.register`` does for build functions."""
    if not (isinstance(area_type, type) and issubclass(area_type, Area)):
        raise TypeError(f"register takes an Area subclass, got {area_type!r}")

    def decorate(step_type):
        if not (isinstance(step_type, type) and issubclass(step_type, AreaStep)):
            raise TypeError(f"@register({area_type.__name__}) decorates an AreaStep subclass")
        _STEPS[area_type] = step_type
        return step_type

    return decorate


def step_of(area: Area, config, robot) -> AreaStep:
    """The registered step of ``area``'s type, made for ``config`` and ``robot``."""
    for kind in type(area).__mro__:
        if kind in _STEPS:
            return _STEPS[kind](area, config, robot)
    raise CircuitError(
        f"no step is registered for the area {area.name!r} ({type(area).__name__}): decorate "
        f"an AreaStep subclass with @register({type(area).__name__})"
    )


class Signals(Mapping):
    """The named signals of one control step, read-only for the areas; a missing name is an
    error naming the nearest one."""

    def __init__(self, values: Mapping):
        self._values = dict(values)

    def __getitem__(self, name: str):
        try:
            return self._values[name]
        except KeyError:
            raise KeyError(unknown_name_message("signal", str(name), self._values)) from None

    def __iter__(self):
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)


@dataclasses.dataclass(frozen=True)
class Lesioned:
    """What an area may read of the circuit's learnt weights at this step: each scaled by its
    projection's gain (:meth:`weights`), or, for a stored memory that an area matches against
    the present and whose result it declares gated (:class:`Gate`), as stored
    (:meth:`memory`). Built by the brain from the step's gains."""

    gains: jax.Array
    index: Mapping[str, int]
    learnt: Mapping[str, jax.Array]

    def gain(self, target: str) -> jax.Array:
        """The gain of lesion target ``target`` at this step (for the brain's gates)."""
        if target not in self.index:
            raise CircuitError(unknown_name_message("lesion target", target, self.index))
        return self.gains[self.index[target]]

    def weights(self, projection: str) -> jax.Array:
        """The learnt weights of the plastic ``projection`` as the lesioned projection carries
        them (its gain times its weights)."""
        return self.memory(projection) * self.gain(projection)

    def memory(self, projection: str) -> jax.Array:
        """The learnt weights of the plastic ``projection`` as stored: for an area whose
        result from them is gated by the projection (:class:`Gate`)."""
        if projection not in self.learnt:
            raise CircuitError(unknown_name_message("plastic projection", projection, self.learnt))
        return self.learnt[projection]


def gated(area: Area, where: str, values: Mapping, lesioned: Lesioned) -> dict:
    """``values`` (signals, or the fields of the area's parameters) with every gate of ``area``
    acting ``where`` applied: each gated value times its target's gain."""
    out = dict(values)
    for gate in area.gates:
        if gate.where == where and gate.signal in out:
            out[gate.signal] = lesioned.gain(gate.target) * out[gate.signal]
    return out


def gated_params(area: Area, params, lesioned: Lesioned):
    """The area's parameters with its ``"param"`` gates applied (a parameter carried by a
    circuit element: the weight of what that element sends, as its gain scales it)."""
    gates = [g for g in area.gates if g.where == "param"]
    if not gates or params is None:
        return params
    fields = {g.signal: getattr(params, g.signal) for g in gates}
    return dataclasses.replace(params, **gated(area, "param", fields, lesioned))


def check_gates(area: Area, targets, params_class) -> None:
    """Refuse a gate naming an unknown lesion target or parameter, before anything is built."""
    for gate in area.gates:
        if gate.target not in targets:
            raise CircuitError(
                f"area {area.name!r}: gate of {gate.signal!r}: "
                + unknown_name_message("lesion target", gate.target, targets)
            )
        if gate.where == "param":
            fields = [f.name for f in dataclasses.fields(params_class)] if params_class else []
            if gate.signal not in fields:
                raise CircuitError(
                    f"area {area.name!r}: " + unknown_name_message("parameter", gate.signal, fields)
                )
