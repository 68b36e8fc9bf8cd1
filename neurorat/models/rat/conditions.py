"""The brain's parameters under their dotted paths, and a run's condition resolved once.

:func:`brain_parameters` is every parameter of a brain (``brain.<field>`` of its
:class:`~neurorat.models.rat.config.BrainConfig`, ``<area>.<field>`` of each area's parameter
set, and the circuit's parameters such as ``dorsal.dopamine``); :func:`brain_condition` resolves
a condition (the lesion grammar with ``path=value`` settings) against it, once, into the
:class:`BrainCondition` every later stage reads.
"""

from __future__ import annotations

import dataclasses
import functools

from neurorat.circuits import resolve_lesion
from neurorat.circuits.resolution import ResolvedLesion, intact, parameter_names
from neurorat.lesion import Lesion
from neurorat.models.rat.anatomy import RAT_AREAS, area_parameters, brain_circuit
from neurorat.models.rat.config import BrainConfig
from neurorat.parameters import ParameterSpace, ParameterSpec
from neurorat.parameters import specs as declarations

ALIASES = {"hippocampus.capacity": ("brain.capacity",)}
"""Parameter paths that stand for others: the place-cell layer's size is the brain's."""


def brain_parameters(config: BrainConfig | None = None, circuit=None, areas=None):
    """Every parameter of the rat's brain under its dotted path, as a
    :class:`~neurorat.parameters.ParameterSpace`: ``brain.<field>`` (:class:`BrainConfig`, all
    static), ``<area>.<field>`` for each area's parameter set (``motor.fap_duration``; ``areas``
    default the rat's, :data:`~neurorat.models.rat.anatomy.RAT_AREAS`), and the circuit parameters
    ``dorsal.dopamine`` and ``ventral.dopamine`` (``dopamine`` sets both). Defaults are those of
    ``config`` (and of ``circuit``, default ``brain_circuit(config, areas)``). Built once per
    configuration, circuit and areas in a process."""
    config = BrainConfig() if config is None else config
    areas = RAT_AREAS if areas is None else tuple(areas)
    circuit = brain_circuit(config, areas) if circuit is None else circuit
    return _space(config, circuit, areas)


@functools.lru_cache(maxsize=32)
def _space(config: BrainConfig, circuit, areas: tuple) -> ParameterSpace:
    modules = area_parameters(areas)
    declared = {
        f"brain.{name}": dataclasses.replace(spec, default=getattr(config, name))
        for name, spec in declarations(BrainConfig).items()
    }
    for module, cls in modules.items():
        for name, spec in declarations(cls).items():
            if f"{module}.{name}" not in ALIASES:
                declared[f"{module}.{name}"] = spec
    aliases = dict(ALIASES)
    for name, p in circuit.parameters.items():
        declared[name] = ParameterSpec(
            name, "float", p.default, low=p.low, high=p.high, doc=p.doc,
            source="circuit parameter; default brain.dopamine (Gurney et al. 2001)",
        )  # fmt: skip
        short = name.rsplit(".", 1)[-1]
        if short != name and short not in circuit.parameters:
            aliases[short] = parameter_names(circuit, short)
    return ParameterSpace(declared, aliases, namespaces=("brain", *modules))


def configured(config: BrainConfig, settings) -> BrainConfig:
    """``config`` with the ``brain.*`` entries of checked ``settings`` applied."""
    changes = {p.split(".", 1)[1]: v for p, v in settings.items() if p.startswith("brain.")}
    return dataclasses.replace(config, **changes) if changes else config


def brain_condition(
    lesion, config: BrainConfig | None = None, *, circuit=None, space=None, steps=None,
    what: str = "the run", areas=None,
) -> ResolvedLesion:  # fmt: skip
    """A condition (the lesion grammar, with parameter settings ``path=value``) checked and
    resolved against the brain, once, before anything is built: a
    :class:`~neurorat.circuits.ResolvedLesion` whose ``settings`` are the parameters it sets
    (any path of :func:`brain_parameters`: an area's, a circuit parameter's), resolved by the
    brain's parameter space, the one resolver of every setting. A static parameter
    (``brain.*``, ``hippocampus.capacity``) cannot be set per run: it changes array shapes or
    the circuit, so it is refused here (give it to ``RatBrain(parameters=...)`` or ``neurorat
    run --set``). With the run's ``steps`` (control steps), a window that would never act is
    refused. A condition resolved already is reused as it is (checked against ``steps``; never
    resolved again). Raises :class:`~neurorat.lesion.LesionError`."""
    config = BrainConfig() if config is None else config
    areas = RAT_AREAS if areas is None else tuple(areas)
    circuit = brain_circuit(config, areas) if circuit is None else circuit
    if lesion is None:  # the brain's own values, no condition: nothing to resolve
        return intact(circuit, config.control_dt)
    if isinstance(lesion, ResolvedLesion):
        return lesion.reused(circuit, config.control_dt, steps=steps, what=what)
    space = brain_parameters(config, circuit, areas) if space is None else space
    return resolve_lesion(lesion, circuit, config.control_dt, steps=steps, what=what,
                          space=space, per_run=True)  # fmt: skip


def check_condition(lesion, config: BrainConfig | None = None, *, circuit=None, space=None):
    """A condition checked against the brain before anything is built: ``(lesion terms,
    settings)`` of :func:`brain_condition`. Raises :class:`~neurorat.lesion.LesionError`."""
    condition = brain_condition(lesion, config, circuit=circuit, space=space)
    terms = Lesion(tuple(r.term for r in condition.terms))
    return terms, dict(condition.settings)
