"""Targets and the loss: what a fit aims at, each target with its source.

A target file is TOML (``neurorat/fit/targets/koene.toml`` is the paper's; users write their
own)::

    title = "Koene et al., sec. 5: the selection signature"     # optional
    reference = "Koene et al., Hippocampus, Amygdala and ..."    # optional

    [[targets]]
    measure = "clean_selection_pretraining"   # neurorat.fit.measures: a metric, or a named one
    kind = "within"                           # within (default) | at_least | at_most
    target = 0.945
    tolerance = 0.05
    source = "During the pre-training test phase clear selection occurred 94.5% of the time"
    weight = 1.0                              # optional, default 1

The **loss** of a candidate is the weighted sum over targets of a penalty of each target's
*excess*: how far its measure lies outside what the target accepts, in units of the tolerance.
The penalty is the squared excess up to :data:`EXCESS_CAP` tolerances and grows linearly beyond
(a Huber penalty), so that a candidate far off on one target is not drowned out by it while the
search still sees which of two far-off candidates is nearer (a flat cap would make every
candidate beyond it look alike). A measure that cannot be computed (NaN) has the excess
:data:`NAN_EXCESS`:

* ``within``: accepted when ``|measure - target| <= tolerance``; excess
  ``max(0, |measure - target| - tolerance) / tolerance``;
* ``at_least``: accepted when ``measure >= target``; excess ``max(0, target - measure) /
  tolerance`` (the tolerance is the shortfall that costs one unit);
* ``at_most``: accepted when ``measure <= target``; excess ``max(0, measure - target) /
  tolerance``.

A target is *met* when its excess is 0. :func:`load_targets` checks a file completely before
any work (unknown keys and measures name the nearest valid one) and raises
:class:`~neurorat.errors.FitError` with one line.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

from neurorat._core.names import unknown_name_message
from neurorat.errors import FitError
from neurorat.fit import measures

KINDS = ("within", "at_least", "at_most")
EXCESS_CAP = 10.0
"""The excess (in tolerances) beyond which a target's penalty grows linearly, not
quadratically."""
NAN_EXCESS = 2 * EXCESS_CAP
"""The excess of a measure that cannot be computed (NaN, or infinite on the wrong side)."""


def penalty(excess):
    """The loss term of an excess ``e >= 0`` (tolerances): ``e**2`` up to :data:`EXCESS_CAP`,
    then linear with the same slope (``cap**2 + 2 cap (e - cap)``); works on arrays."""
    import numpy as np

    e = np.asarray(excess, float)
    c = EXCESS_CAP
    return np.where(e <= c, e**2, c**2 + 2 * c * (e - c))


KOENE = Path(__file__).parent / "targets" / "koene.toml"
"""The paper's targets (Koene et al., sec. 5 and 6, and the task's own criteria)."""

_TOP_KEYS = ("title", "reference", "targets")
_TARGET_KEYS = ("measure", "kind", "target", "tolerance", "source", "weight")


@dataclasses.dataclass(frozen=True)
class Target:
    """One target: ``measure`` (a name of :mod:`neurorat.fit.measures`), ``kind``
    (:data:`KINDS`), ``target`` value, ``tolerance`` (> 0), ``source`` (the sentence it comes
    from) and ``weight`` (>= 0) in the loss."""

    measure: str
    target: float
    tolerance: float
    source: str
    kind: str = "within"
    weight: float = 1.0

    def excess(self, value: float) -> float:
        """How far ``value`` lies outside what the target accepts, in tolerances (0: met;
        :data:`NAN_EXCESS` for a measure that cannot be computed)."""
        if not math.isfinite(value):
            if value == math.inf and self.kind == "at_least":
                return 0.0
            if value == -math.inf and self.kind == "at_most":
                return 0.0
            return NAN_EXCESS
        if self.kind == "within":
            off = abs(value - self.target) - self.tolerance
        elif self.kind == "at_least":
            off = self.target - value
        else:
            off = value - self.target
        return max(0.0, off) / self.tolerance

    def loss(self, value: float) -> float:
        """The target's term of the loss: ``weight * penalty(excess)``."""
        return self.weight * float(penalty(self.excess(value)))

    def describe(self) -> str:
        """The target as text: ``clean_selection_recall within 0.05 of 0.983``."""
        if self.kind == "within":
            return f"{self.measure} within {self.tolerance:g} of {self.target:g}"
        word = "at least" if self.kind == "at_least" else "at most"
        return f"{self.measure} {word} {self.target:g} (tolerance {self.tolerance:g})"

    def to_dict(self) -> dict:
        """The target as the file writes it."""
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class TargetSet:
    """The targets of a fit, and the file's title and reference."""

    targets: tuple[Target, ...]
    title: str = ""
    reference: str = ""
    path: str = ""

    @property
    def names(self) -> list[str]:
        """Each target's label: its measure (with ``#2``... for a measure targeted twice)."""
        out, seen = [], {}
        for t in self.targets:
            seen[t.measure] = seen.get(t.measure, 0) + 1
            out.append(t.measure if seen[t.measure] == 1 else f"{t.measure}#{seen[t.measure]}")
        return out

    def label(self) -> str:
        """Where the targets come from, for outputs: the paper's file as its path in the
        package (``neurorat/fit/targets/koene.toml``), another file as given."""
        if not self.path:
            return "the given targets"
        if Path(self.path).resolve() == KOENE.resolve():
            return "neurorat/fit/targets/koene.toml"
        return self.path

    @property
    def measures(self) -> list[str]:
        """The distinct measures the targets read, in order."""
        return list(dict.fromkeys(t.measure for t in self.targets))

    def groups(self) -> list[str]:
        """The groups of rats the targets need (``sham`` first)."""
        return measures.groups_of(self.measures)

    def loss(self, values: dict) -> float:
        """The loss of measure values (measure -> value)."""
        return float(sum(t.loss(values[t.measure]) for t in self.targets))

    def to_dict(self) -> dict:
        """The set as JSON (what a fit's manifest records)."""
        return {"title": self.title, "reference": self.reference,
                "targets": [t.to_dict() for t in self.targets]}  # fmt: skip


def _number(value, what: str, *, positive=False, non_negative=False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise FitError(f"{what} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise FitError(f"{what} must be finite, got {value!r}")
    if positive and value <= 0:
        raise FitError(f"{what} must be above 0, got {value:g}")
    if non_negative and value < 0:
        raise FitError(f"{what} must be at least 0, got {value:g}")
    return value


def parse_targets(data: dict, where: str = "the target file") -> TargetSet:
    """A :class:`TargetSet` from the parsed TOML ``data`` (checked; :class:`FitError`)."""
    if not isinstance(data, dict):
        raise FitError(f"{where}: expected a table of targets")
    for key in data:
        if key not in _TOP_KEYS:
            raise FitError(f"{where}: " + unknown_name_message("key", str(key), _TOP_KEYS))
    entries = data.get("targets")
    if not isinstance(entries, list) or not entries:
        raise FitError(
            f"{where}: no targets; write each as a [[targets]] table with measure, target, "
            "tolerance and source"
        )
    targets = []
    for i, entry in enumerate(entries, 1):
        label = f"{where}, target {i}"
        if not isinstance(entry, dict):
            raise FitError(f"{label}: expected a [[targets]] table, got {entry!r}")
        for key in entry:
            if key not in _TARGET_KEYS:
                raise FitError(f"{label}: " + unknown_name_message("key", str(key), _TARGET_KEYS))
        missing = [k for k in ("measure", "target", "tolerance", "source") if k not in entry]
        if missing:
            raise FitError(f"{label}: missing {', '.join(missing)}")
        measure = entry["measure"]
        try:
            measures.parse(measure)
        except FitError as error:
            raise FitError(f"{label}: {error}") from None
        label = f"{where}, target {i} ({measure})"
        kind = entry.get("kind", "within")
        if kind not in KINDS:
            raise FitError(f"{label}: " + unknown_name_message("kind", str(kind), KINDS))
        source = entry["source"]
        if not isinstance(source, str) or not source.strip():
            raise FitError(f"{label}: source must be the sentence the target comes from")
        targets.append(Target(
            measure=measure.strip(), kind=kind,
            target=_number(entry["target"], f"{label}: target"),
            tolerance=_number(entry["tolerance"], f"{label}: tolerance", positive=True),
            source=source.strip(),
            weight=_number(entry.get("weight", 1.0), f"{label}: weight", non_negative=True),
        ))  # fmt: skip
    if not any(t.weight > 0 for t in targets):
        raise FitError(f"{where}: every target has weight 0, so the loss is always 0")
    for key in ("title", "reference"):
        if not isinstance(data.get(key, ""), str):
            raise FitError(f"{where}: {key} must be text")
    return TargetSet(tuple(targets), data.get("title", ""), data.get("reference", ""), where)


def load_targets(path=None) -> TargetSet:
    """Read and check a target file (default :data:`KOENE`, the paper's); a missing file, bad
    TOML, an unknown key or measure, a tolerance that is not above 0 ... is a
    :class:`FitError` naming the file, the target and the problem."""
    if isinstance(path, TargetSet):
        return path
    path = KOENE if path is None else Path(path)
    if path.is_dir():
        raise FitError(f"target file {path} is a folder; expected a .toml file")
    try:
        text = path.read_text()
    except OSError as error:
        raise FitError(f"cannot read the target file {path}: {error.strerror or error}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise FitError(f"target file {path} is not valid TOML: {error}") from None
    return parse_targets(data, str(path))
