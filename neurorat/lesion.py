"""Lesions as data: gains in [0, 1] on population outputs and projection weights.

A :class:`Lesion` is a set of terms, each silencing (gain 0) or partially silencing (gain in
(0, 1)) a population, an input, a projection ``source->target`` or a whole brain area, optionally
only inside a time window; or setting a circuit parameter such as the dopamine level. An intact
brain is all ones. The compiled circuit step always reads the gains, so a lesion can never be a
silent no-op and a stack of lesions vmaps through one compiled program.

The string form, shared by the Python API and the command line (see ``docs/lesions.md``)::

    stn                  silence the STN (gain 0)
    stn=0.5              keep half of the STN's output (gain = fraction kept)
    gpe->stn             cut the GPe -> STN projection
    stn@1.0:2.0          silence the STN from t = 1.0 s to t = 2.0 s (seconds by default)
    amygdala@5000:6500steps   the same with a window counted in simulation steps
    dopamine=0.05        set the dopamine parameter (lambda) to 0.05
    stn=0.5+gpe->gpi     several terms combined with '+'
    sham / intact        no lesion
"""

from __future__ import annotations

import dataclasses
import math
import re

from neurorat._names import unknown_name_message

SHAM_WORDS = ("", "sham", "intact", "none", "control")
UNITS = {"s": 1.0, "ms": 1e-3, "steps": None, "step": None}
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_TERM = re.compile(
    r"^\s*(?P<target>[^=@]+?)\s*"
    r"(?:=\s*(?P<gain>[^@]*?)\s*)?"
    r"(?:@\s*(?P<window>.*?)\s*)?$"
)
_WINDOW = re.compile(
    rf"^(?P<start>{_NUMBER})?\s*:\s*(?P<stop>{_NUMBER})?\s*(?P<unit>s|ms|steps|step)?$"
)
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.]*$")


class LesionError(ValueError):
    """A lesion is malformed, out of range, or names something the circuit does not have."""


@dataclasses.dataclass(frozen=True)
class LesionTerm:
    """One lesion term: ``target`` (``name`` or ``source->target``), a gain (or a parameter
    level), and an optional window ``[start, stop)`` in ``unit`` (``"s"``, ``"ms"`` or
    ``"steps"``)."""

    target: str
    value: float | None = None
    start: float | None = None
    stop: float | None = None
    unit: str = "s"

    @property
    def is_projection(self) -> bool:
        return "->" in self.target

    @property
    def has_window(self) -> bool:
        return self.start is not None or self.stop is not None

    def window_seconds(self, dt: float | None) -> tuple[float, float]:
        """The window as ``(start, stop)`` in seconds (``-inf``/``inf`` when open)."""
        scale = UNITS[self.unit]
        if scale is None:
            if dt is None:
                raise LesionError(
                    f"lesion {str(self)!r} has a window in steps; the time step dt is needed"
                )
            scale = dt
        start = -math.inf if self.start is None else self.start * scale
        stop = math.inf if self.stop is None else self.stop * scale
        return start, stop

    def __str__(self) -> str:
        text = self.target
        if self.value is not None:
            text += f"={self.value:g}"
        if self.has_window:
            start = "" if self.start is None else f"{self.start:g}"
            stop = "" if self.stop is None else f"{self.stop:g}"
            unit = "" if self.unit == "s" else self.unit
            text += f"@{start}:{stop}{unit}"
        return text


@dataclasses.dataclass(frozen=True)
class Lesion:
    """A combination of lesion terms; ``Lesion()`` is the intact (sham) brain.

    Build one from its string form with :meth:`parse` (``Lesion.parse("stn=0.5+gpe->gpi")``),
    with :meth:`silence`, or by adding lesions (``a + b``). Check it against a circuit with
    :meth:`validate`; turn it into gains with ``circuit.params(lesion=...)``.
    """

    terms: tuple[LesionTerm, ...] = ()

    @classmethod
    def parse(cls, spec: str | Lesion | None) -> Lesion:
        """Parse the string form (see the module docstring); a ``Lesion`` passes through."""
        if spec is None:
            return cls()
        if isinstance(spec, Lesion):
            return spec
        if not isinstance(spec, str):
            raise LesionError(f"a lesion is a string or a Lesion, got {type(spec).__name__}")
        if spec.strip().lower() in SHAM_WORDS:
            return cls()
        terms = []
        for part in _split_terms(spec):
            terms.append(_parse_term(part, spec))
        return cls(tuple(terms))

    @classmethod
    def silence(cls, *targets: str, gain: float = 0.0, window=None, unit: str = "s") -> Lesion:
        """Lesion each target to ``gain`` (0 = silent), optionally in ``window=(start, stop)``."""
        start, stop = (None, None) if window is None else window
        terms = tuple(LesionTerm(t, float(gain), start, stop, unit) for t in targets)
        for term in terms:
            _check_term(term, str(term))
        return cls(terms)

    def __add__(self, other: Lesion | str) -> Lesion:
        return Lesion(self.terms + Lesion.parse(other).terms)

    def __str__(self) -> str:
        return "+".join(str(t) for t in self.terms) if self.terms else "sham"

    @property
    def is_sham(self) -> bool:
        """True when the lesion changes nothing."""
        return not self.terms

    def validate(self, circuit) -> Lesion:
        """Check every target against ``circuit``; raise :class:`LesionError` naming the bad
        part and the nearest valid name. Returns ``self`` for chaining."""
        for term in self.terms:
            circuit.resolve_lesion_term(term)
        return self


def _split_terms(spec: str) -> list[str]:
    """Split at '+', except a '+' that is a sign inside a number (``=+0.5``, ``1e+3``)."""
    parts, current = [], ""
    for i, ch in enumerate(spec):
        prev = spec[i - 1] if i else ""
        before = spec[i - 2] if i > 1 else ""
        exponent = prev in "eE" and (before.isdigit() or before == ".")
        if ch == "+" and prev not in "=@:" and not exponent and current.strip():
            parts.append(current)
            current = ""
        else:
            current += ch
    parts.append(current)
    for part in parts:
        if not part.strip():
            raise LesionError(f"empty term in lesion {spec!r} (check the '+' signs)")
    return [p.strip() for p in parts]


def _parse_term(part: str, spec: str) -> LesionTerm:
    match = _TERM.match(part)
    if match is None:
        raise LesionError(f"cannot parse lesion term {part!r} in {spec!r}")
    target = re.sub(r"\s*->\s*", "->", match["target"].strip())
    value = None
    if match["gain"] is not None:
        try:
            value = float(match["gain"])
        except ValueError:
            raise LesionError(
                f"gain {match['gain']!r} in lesion term {part!r} is not a number "
                "(expected e.g. 'stn=0.5', a gain in [0, 1])"
            ) from None
    start = stop = None
    unit = "s"
    if match["window"] is not None:
        window = _WINDOW.match(match["window"])
        if window is None or (window["start"] is None and window["stop"] is None):
            raise LesionError(
                f"malformed time window {'@' + match['window']!r} in lesion term {part!r}; "
                "expected '@start:stop' in seconds (e.g. 'stn@1.0:2.0'), or with a unit "
                "'ms' or 'steps' (e.g. 'amygdala@5000:6500steps')"
            )
        start = None if window["start"] is None else float(window["start"])
        stop = None if window["stop"] is None else float(window["stop"])
        unit = window["unit"] or "s"
        if unit == "step":
            unit = "steps"
    term = LesionTerm(target, value, start, stop, unit)
    _check_term(term, part)
    return term


def _check_term(term: LesionTerm, text: str) -> None:
    names = term.target.split("->")
    if len(names) > 2 or not all(_NAME.match(n) for n in names):
        raise LesionError(
            f"bad lesion target {term.target!r} in {text!r}: expected a population, area or "
            "parameter name, or a projection 'source->target'"
        )
    if term.value is not None and not math.isfinite(term.value):
        raise LesionError(f"lesion value in {text!r} must be finite, got {term.value}")
    if term.start is not None and term.stop is not None and not term.start < term.stop:
        raise LesionError(
            f"time window in {text!r} must have start < stop, got {term.start:g}:{term.stop:g}"
        )


def check_gain(term: LesionTerm) -> float:
    """The gain of a population/projection term, checked to lie in [0, 1]."""
    gain = 0.0 if term.value is None else term.value
    if not 0.0 <= gain <= 1.0:
        raise LesionError(
            f"gain {gain:g} in lesion {str(term)!r} is outside [0, 1] "
            "(0 silences, 1 is intact, in between is a partial lesion)"
        )
    return gain


def unknown_target(term: LesionTerm, valid) -> LesionError:
    """The error for a term naming nothing in the circuit, with the nearest valid name."""
    kind = "projection" if term.is_projection else "population, area or parameter"
    return LesionError(
        f"in lesion {str(term)!r}: " + unknown_name_message(kind, term.target, valid)
    )
