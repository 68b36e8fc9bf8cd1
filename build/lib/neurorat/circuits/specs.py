"""The static facts a circuit description holds about its inputs, populations, parameters and
included sub-circuits (frozen values; projections are in :mod:`neurorat.circuits.projection`)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from neurorat.circuits.errors import CircuitError


@dataclasses.dataclass(frozen=True)
class InputSpec:
    """A named external input of ``size`` values per step, its units labelled by ``dim``,
    optionally drawn in (and lesioned with) a brain ``area``: the signal an area computes
    outside the circuit's dynamics (the parahippocampal codes of the rat's brain)."""

    name: str
    size: int
    dim: str
    coords: tuple | None
    area: str | None = None


@dataclasses.dataclass(frozen=True)
class PopulationSpec:
    """A population of a circuit: its name, size, brain area, unit dim and coords, and the
    population object itself (``population``: its parameters and dynamics, e.g. a
    :class:`~neurorat.populations.LeakyIntegrator`)."""

    name: str
    n: int
    area: str | None
    dim: str
    coords: tuple | None
    population: object = dataclasses.field(default=None, compare=False, repr=False)

    @property
    def spiking(self) -> bool:
        """Whether the population emits spikes (``<name>_spikes`` in the outputs)."""
        return bool(getattr(self.population, "spiking", False))


@dataclasses.dataclass(frozen=True)
class ParameterSpec:
    """A named scalar circuit parameter (e.g. dopamine) with its allowed range."""

    name: str
    default: float
    low: float
    high: float
    doc: str


@dataclasses.dataclass(frozen=True)
class Inclusion:
    """A sub-circuit copied in by :meth:`~neurorat.circuits.Circuit.include`: its name, the
    prefix of its copied names, the inputs it was fed from (``(its input, source here)``
    pairs) and the area its populations were put in."""

    circuit: str
    prefix: str
    sources: tuple[tuple[str, str], ...]
    area: str


def check_size(name, size) -> int:
    """``size`` must be a positive integer number of units."""
    if not isinstance(size, int | np.integer) or isinstance(size, bool) or size < 1:
        raise CircuitError(f"size of {name!r} must be a positive integer, got {size!r}")
    return int(size)


def check_coords(coords, n: int, name: str) -> tuple | None:
    """Unit labels: ``n`` plain numbers or strings (NumPy scalars become Python ones), or
    ``None``."""
    if coords is None:
        return None
    labels = []
    for c in coords:
        if isinstance(c, np.generic):
            c = c.item()
        if isinstance(c, bool) or not isinstance(c, int | float | str):
            raise CircuitError(
                f"coords of {name!r} must be numbers or strings, got {c!r} ({type(c).__name__})"
            )
        labels.append(c)
    if len(labels) != n:
        raise CircuitError(f"coords of {name!r} must have {n} entries, got {len(labels)}")
    return tuple(labels)


def check_parameter(name: str, default, low, high) -> tuple[float, float, float]:
    """A parameter's default must lie in its range ``[low, high]``."""
    default, low, high = float(default), float(low), float(high)
    if math.isnan(low) or math.isnan(high) or not low <= default <= high:
        raise CircuitError(f"parameter {name!r} default {default} is outside [{low}, {high}]")
    return default, low, high
