"""A study's conditions and seeds as the user writes them, checked and normalised.

A condition is a lesion string (``"stn=0.5"``, ``"no-amy:amygdala"``, ``"wide:hippocampus.
place_width=0.25"``), a :class:`~neurorat.lesion.Lesion`, or, in a mapping, a dict of parameter
settings; seeds are a count, a ``range``, a list, or text (``"1000-1099"``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from neurorat._core.seeds import SeedError, check_seed, check_seeds, parse_seeds
from neurorat.errors import StudyError
from neurorat.lesion import Lesion, LesionError

DEFAULT_SEEDS = 20
"""Seeds (animals per group) of a new study when none are given."""


def split_condition(spec) -> tuple[str, object]:
    """``"name:spec"`` -> ``(name, spec)``; a plain spec (or a :class:`Lesion`) names itself.

    A ``':'`` before any ``'@'`` separates a group name from the spec (``"no-amy:amygdala"``);
    the colon of a time window (``"stn@1:2"``) does not.
    """
    if isinstance(spec, Lesion):
        return str(spec), spec
    if not isinstance(spec, str):
        raise StudyError(f"a condition is a lesion string or a Lesion, got {type(spec).__name__}")
    if not spec.strip():  # an empty spec is no lesion (docs/lesions.md): the sham group
        return str(Lesion()), spec
    name, sep, rest = spec.partition(":")
    if sep and "@" not in name:
        if not name.strip() or not rest.strip():
            raise StudyError(f"condition {spec!r}: expected 'name:spec' with both parts")
        return name.strip(), rest.strip()
    return spec.strip(), spec


def condition_from_settings(settings: Mapping) -> Lesion:
    """A condition given as parameter settings (``{"hippocampus.place_width": 0.25}``) as the
    :class:`Lesion` of its ``path=value`` terms (``"hippocampus.place_width=0.25"``)."""
    terms = []
    for path, value in settings.items():
        if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
            raise LesionError(
                f"parameter {path!r} of a condition must be a number, got {value!r} (a study "
                "varies scalar parameters; set others for the whole study)"
            )
        terms.append(f"{path}={float(value)!r}")
    if not terms:
        raise LesionError("a condition given as parameter settings needs at least one")
    return Lesion.parse("+".join(terms))


def normalise_conditions(conditions) -> dict[str, Lesion]:
    """Group name -> parsed :class:`Lesion` from a mapping, a list of specs or one spec. A
    spec is a lesion string, which may set parameters (``"wide:hippocampus.place_width=0.25"``,
    ``"amygdala+motor.fap_duration=0.5"``), a :class:`Lesion`, or, in a mapping, a dict of
    parameter settings (``{"wide": {"hippocampus.place_width": 0.25}}``)."""
    if isinstance(conditions, str | Lesion):
        conditions = [conditions]
    if isinstance(conditions, Mapping):
        items = [(str(k).strip(), v) for k, v in conditions.items()]
    elif isinstance(conditions, Sequence):
        items = [split_condition(c) for c in conditions]
    else:
        raise StudyError(
            "conditions must map group names to lesions, or be a list of lesion specs, got "
            f"{type(conditions).__name__}"
        )
    if not items:
        raise StudyError("a study needs at least one condition (e.g. ['sham', 'stn'])")
    out = {}
    for name, spec in items:
        if not name:
            raise StudyError(f"condition {spec!r} has an empty name")
        if name in out:
            raise StudyError(f"condition name {name!r} is given twice")
        try:
            out[name] = condition_from_settings(spec) if isinstance(spec, Mapping) else (
                Lesion.parse(spec))  # fmt: skip
        except LesionError as error:
            raise LesionError(f"condition {name!r}: {error}") from None
    return out


def shared_settings(parameters) -> Lesion:
    """The settings a study adds to every condition (``parameters``: a mapping path ->
    number, or a lesion string of ``path=value`` terms) as a :class:`Lesion`; ``None`` or an
    empty mapping or string is none."""
    if parameters is None or (isinstance(parameters, Mapping | str) and not parameters):
        return Lesion()
    try:
        if isinstance(parameters, Mapping):
            return condition_from_settings(parameters)
        if isinstance(parameters, str):
            return Lesion.parse(parameters)
    except LesionError as error:
        raise LesionError(f"the settings of every condition: {error}") from None
    raise StudyError(
        "parameters (the settings of every condition) map parameter paths to numbers, or are "
        f"a string of 'path=value' terms, got {type(parameters).__name__}"
    )


def with_shared_settings(groups: Mapping[str, Lesion], shared: Lesion) -> dict[str, Lesion]:
    """Each condition of ``groups`` with the terms of ``shared`` added (a condition that sets
    one of them too is refused by the lesion grammar, naming both)."""
    if shared.is_sham:
        return dict(groups)
    out = {}
    for name, lesion in groups.items():
        try:
            out[name] = lesion + shared
        except LesionError as error:
            raise LesionError(f"condition {name!r} with the settings of every condition: "
                              f"{error}") from None  # fmt: skip
    return out


def normalise_seeds(seeds) -> Sequence[int]:
    """A count ``n`` -> ``range(n)``; text ``"20"``, ``"1000-1099"`` or ``"3,5,8"`` -> what
    :func:`neurorat._core.seeds.parse_seeds` makes of it; a ``range`` -> itself (bounds checked,
    never expanded, so a huge count costs nothing here); another sequence -> a list of its
    distinct ints. Every seed must lie in ``[0, MAX_SEED]`` (:func:`neurorat._core.seeds.check_seed`:
    a larger seed would wrap to the same animal as a smaller one)."""
    if isinstance(seeds, bool | np.bool_):
        raise StudyError(f"seeds must be a count or a list of integers, got {seeds!r}")
    if isinstance(seeds, str):
        try:
            return parse_seeds(seeds)
        except SeedError as error:
            raise StudyError(str(error)) from None
    if isinstance(seeds, int | np.integer):
        seeds = range(max(int(seeds), 0))
    elif not isinstance(seeds, range):
        try:
            seeds = list(seeds)
        except TypeError:
            raise StudyError(
                f"seeds must be a count or a list of integers, got {seeds!r}"
            ) from None
    if len(seeds) == 0:
        raise StudyError("a study needs at least one seed (animal per group), got none")
    try:
        if isinstance(seeds, range):
            check_seed(seeds[0], "the first seed")
            check_seed(seeds[-1], "the last seed")
            return seeds
        return check_seeds(seeds)
    except SeedError as error:
        raise StudyError(str(error)) from None
