"""The rat's brain areas, in order, and the one circuit they make.

:data:`RAT_AREAS` are the areas of Koene et al.'s navigation system (fig. 1): sensory
processing, parahippocampus, hippocampus, amygdala, the dorsal and ventral basal ganglia and
motor processing. Each lives in a file of its own (its description, parameters, circuit part,
records and registered step, :mod:`neurorat.models.rat.area`); :func:`brain_circuit` builds one
:class:`~neurorat.circuits.CircuitDescription` from their parts, in order, so every module's
output is a named population of one circuit (recordable and lesionable by name: ``"amygdala"``,
``"place_cells"``, ``"ventral.stn"``, ``"stn"`` for both basal ganglia,
``"amygdala->ventral_salience"``...).
"""

from __future__ import annotations

import functools

from neurorat._core.names import unknown_name_message
from neurorat.circuits import Circuit
from neurorat.errors import CircuitError
from neurorat.models.rat.amygdala import Amygdala
from neurorat.models.rat.area import Area, check_gates, step_of
from neurorat.models.rat.basal_ganglia import BasalGanglia
from neurorat.models.rat.config import BrainConfig
from neurorat.models.rat.hippocampus import Hippocampus
from neurorat.models.rat.motor import Motor
from neurorat.models.rat.parahippocampus import Parahippocampus
from neurorat.models.rat.sensory import Sensory

RAT_AREAS = (Sensory(), Parahippocampus(), Hippocampus(), Amygdala(), BasalGanglia(), Motor())
"""The areas of the rat's brain, in the order they are built and stepped."""


def check_areas(areas) -> tuple[Area, ...]:
    """``areas`` as a tuple of :class:`~neurorat.models.rat.area.Area` with distinct names, each
    with a registered step; refused (``CircuitError``) otherwise."""
    areas = tuple(areas)
    names = []
    for area in areas:
        if not isinstance(area, Area):
            raise CircuitError(f"a brain is made of Area descriptions, got {area!r}")
        if area.name in names or area.name == "brain":
            raise CircuitError(f"area name {area.name!r} is used twice: give each area its own")
        names.append(area.name)
        step_of(area, BrainConfig(), None)  # refuses an area without a registered step
    return areas


def area_parameters(areas) -> dict[str, type]:
    """Area name -> its parameter set class, for the areas that have parameters."""
    return {area.name: area.params for area in areas if area.params is not None}


def brain_circuit(config: BrainConfig | None = None, areas=RAT_AREAS):
    """The circuit of the rat's brain (populations grouped by area) as a
    :class:`~neurorat.circuits.CircuitDescription`: every area's part, in order. ``config``
    default ``BrainConfig()``; ``areas`` default :data:`RAT_AREAS`. A gate naming something the
    circuit does not have is refused. Built once per configuration and areas in a process (the
    description is immutable: every part of the library that asks for it shares one)."""
    config = BrainConfig() if config is None else config
    return _build_circuit(config, check_areas(areas))


@functools.lru_cache(maxsize=32)
def _build_circuit(config: BrainConfig, areas: tuple):
    c = Circuit("rat brain")
    for area in areas:
        step_of(area, config, None).circuit(c)
    description = c.build()
    targets = description.lesion_targets
    params = area_parameters(areas)
    for area in areas:
        check_gates(area, targets, params.get(area.name))
    return description


def brain_records(config: BrainConfig | None = None, areas=RAT_AREAS) -> tuple:
    """Every variable the ``areas`` of a brain built with ``config`` record, in order (the
    circuit declares its populations)."""
    config = BrainConfig() if config is None else config
    return tuple(v for area in check_areas(areas) for v in step_of(area, config, None).records())


def area_named(areas, name: str) -> Area:
    """The area called ``name``; an unknown name suggests the nearest."""
    for area in areas:
        if area.name == name:
            return area
    raise CircuitError(unknown_name_message("area", name, [a.name for a in areas]))
