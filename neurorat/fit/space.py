"""The search space of a fit: which brain parameters it varies, and over what ranges.

Every free parameter is a declared parameter of the brain
(:func:`~neurorat.models.rat.conditions.brain_parameters`): a scalar ``float`` that is not
static, so that every candidate of a generation runs in one vmapped study (one compile). Its
range lies inside the declared one. :data:`DEFAULT_FREE` are the paper's open gains (the
saliences of the lit objects, the amygdala's values, the motor's threshold); ``--free
path=lo:hi`` adds one or narrows a default one.

The optimiser works in the unit cube: a candidate ``u`` in ``[0, 1]^d`` is the parameter values
``low + u * (high - low)``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from neurorat._core.names import unknown_name_message
from neurorat.errors import FitError, ParameterError

DEFAULT_FREE = {
    # path: (low, high, why it is open)
    "sensory.panel_innate": (0.2, 1.0, "the innate salience of a lit goal panel: the paper "
                             "gives no value"),
    "sensory.centre_innate": (0.2, 1.0, "the innate salience of the lit centre lamp"),
    "sensory.size_weight": (0.0, 1.0, "how much of a stimulus's salience grows with its "
                            "apparent size (the paper's 'number of pixels')"),
    "sensory.frontal_bias": (0.0, 1.0, "how much less salient a stimulus behind is than one "
                             "ahead"),
    "amygdala.lit_value": (0.0, 0.5, "the pre-conditioned value of a lit light: 'a strong "
                           "value for lit objects' (sec. 4), its size open"),
    "amygdala.preconditioned_light": (0.0, 1.0, "the share of the light seeking held in the "
                                      "amygdala (the paper's form at 1)"),
    "amygdala.place_gain": (0.2, 2.0, "the value a place associated with the largest reward "
                            "adds"),
    "motor.disinhibition": (0.1, 0.95, "the GPi level (x rest) at which the motor acts on a "
                            "channel: the paper's read-out is 0.1 x rest, the motor's threshold "
                            "is open"),
}  # fmt: skip
"""The default free parameters (the paper's open gains) and their search ranges, each inside
its declared range (``docs/fit.md`` says why each is open)."""

REFUSED = {
    "dorsal.dopamine": "the selection read-outs are fractions of the resting output computed at "
    "brain.dopamine, so a candidate's own dopamine level would be judged against another "
    "level's rest",
    "ventral.dopamine": "the selection read-outs are fractions of the resting output computed at "
    "brain.dopamine, so a candidate's own dopamine level would be judged against another "
    "level's rest",
    "motor.closely_fought": "it is a read-out of the motor's labelled statistics, which the "
    "motor does not act on (the paper's read-outs are fixed: read_out.*)",
}
"""Declared per-run parameters a fit may not vary, and why."""


@dataclasses.dataclass(frozen=True)
class FreeParameter:
    """One free parameter: its declared ``path`` and search range ``[low, high]``."""

    path: str
    low: float
    high: float
    default: float

    def value(self, u: float) -> float:
        """The parameter value at ``u`` in ``[0, 1]``."""
        return float(self.low + float(np.clip(u, 0.0, 1.0)) * (self.high - self.low))

    def unit(self, value: float) -> float:
        """``value`` in the unit interval (clipped)."""
        return float(np.clip((value - self.low) / (self.high - self.low), 0.0, 1.0))


@dataclasses.dataclass(frozen=True)
class SearchSpace:
    """The free parameters, in order."""

    parameters: tuple[FreeParameter, ...]

    @property
    def paths(self) -> list[str]:
        """The free parameters' paths."""
        return [p.path for p in self.parameters]

    @property
    def dimension(self) -> int:
        """How many parameters are free."""
        return len(self.parameters)

    def values(self, u) -> dict[str, float]:
        """The settings of a candidate ``u`` in the unit cube: path -> value."""
        return {p.path: p.value(x) for p, x in zip(self.parameters, np.asarray(u), strict=True)}

    def unit(self, values: dict) -> np.ndarray:
        """Settings (path -> value) as a point of the unit cube."""
        return np.array([p.unit(values[p.path]) for p in self.parameters])

    def start(self) -> np.ndarray:
        """The declared defaults as a point of the unit cube (clipped into the ranges): where
        the search starts."""
        return np.array([p.unit(p.default) for p in self.parameters])

    def to_dict(self) -> dict:
        """The space as JSON (what a fit's manifest records)."""
        return {p.path: [p.low, p.high] for p in self.parameters}


def parse_free(text: str) -> tuple[str, float, float]:
    """``"path=lo:hi"`` -> ``(path, lo, hi)`` (a :class:`FitError` for anything else)."""
    path, sep, rest = str(text).partition("=")
    low, colon, high = rest.partition(":")
    path = path.strip()
    try:
        if not (sep and colon and path):
            raise ValueError
        lo, hi = float(low), float(high)
    except ValueError:
        raise FitError(
            f"--free expects PATH=LOW:HIGH (e.g. 'motor.disinhibition=0.3:0.95'), got {text!r}"
        ) from None
    return path, lo, hi


def search_space(free=(), *, defaults: bool = True, space=None) -> SearchSpace:
    """The search space: :data:`DEFAULT_FREE` (unless ``defaults`` is false) with the ranges
    ``free`` adds or narrows (``"path=lo:hi"`` texts, or ``(path, lo, hi)`` tuples), checked
    against the brain's declared parameters ``space`` (default the default brain's): an unknown
    path names the nearest one; a static, non-float or refused parameter, or a range that is
    empty, not finite or outside the declared one is a :class:`FitError`."""
    if space is None:
        from neurorat.models.rat.conditions import brain_parameters

        space = brain_parameters()
    ranges = {p: (lo, hi) for p, (lo, hi, _) in DEFAULT_FREE.items()} if defaults else {}
    given = set()
    for item in free:
        path, lo, hi = parse_free(item) if isinstance(item, str) else item
        try:
            paths = space.resolve(path)
        except ParameterError:
            raise FitError(f"--free {path}: " + unknown_name_message(
                "parameter", path, [p for p, s in space.items() if _searchable(s)]
            )) from None  # fmt: skip
        if len(paths) != 1:
            raise FitError(
                f"--free {path} names {len(paths)} parameters ({', '.join(paths)}): free each "
                "by its own path"
            )
        (path,) = paths
        if path in given:
            raise FitError(f"--free {path} is given twice: give each parameter one range")
        given.add(path)
        ranges[path] = (lo, hi)
    if not ranges:
        raise FitError("nothing to fit: no free parameter (give --free PATH=LOW:HIGH)")
    out = []
    for path, (lo, hi) in ranges.items():
        spec = space[path]
        _check(path, spec, lo, hi)
        out.append(FreeParameter(path, float(lo), float(hi), float(spec.default)))
    return SearchSpace(tuple(out))


def _searchable(spec) -> bool:
    return spec.kind == "float" and not spec.static and spec.name not in REFUSED


def _check(path: str, spec, lo: float, hi: float) -> None:
    if path in REFUSED:
        raise FitError(f"--free {path}: a fit cannot vary it: {REFUSED[path]}")
    if spec.static:
        raise FitError(
            f"--free {path}: it is static (it changes array shapes or the compiled program), so "
            "the candidates of a generation could not share one compile; set it for the whole "
            "fit instead"
        )
    if spec.kind != "float":
        raise FitError(
            f"--free {path}: a fit varies scalar float parameters; {path} is {spec.kind}"
        )
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise FitError(f"--free {path}={lo:g}:{hi:g}: the range must be finite")
    if not lo < hi:
        raise FitError(f"--free {path}={lo:g}:{hi:g}: the low end must be below the high end")
    below = lo <= 0 if spec.positive else lo < spec.low
    if below or hi > spec.high:
        raise FitError(
            f"--free {path}={lo:g}:{hi:g} is outside the declared range {spec.range_text()} of "
            f"{path}" + (f" ({spec.doc})" if spec.doc else "")
        )
