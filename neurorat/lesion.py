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
    learning(place_cells->amygdala)           stop a plastic projection's learning
    learning(place_cells->amygdala)=0.5@0:300 halve its weight change from 0 s to 300 s
    stn=0.5+gpe->gpi     several terms combined with '+'
    sham / intact        no lesion

This module is the grammar only: what the names refer to is resolved against a circuit, once,
by :func:`neurorat.circuits.resolve_lesion`.

Rules that keep a lesion from being a silent no-op or a silent surprise:

* **Windows act inside the run.** Step ``k`` of a run acts at its end, ``t = k dt``. A window
  that does not overlap the run ``[0, duration)`` (it starts at or after the end, or ends at or
  before t = 0), or that falls between two step times, would never act: every entry point
  (``simulate``, the selection experiments, the plus maze, studies) refuses it through
  :func:`check_windows` before anything is compiled, suggesting the nearest window that acts
  (the same numbers in steps, the same length moved inside the run, or the nearest step). A
  window that overlaps the run only in part acts where it overlaps.
* **Each target once per time.** Two terms acting on the same target at overlapping times are
  refused (:class:`LesionError`): their gains would multiply (``stn=0.5+stn=0.5`` keeps 25%), and
  a parameter would be set twice (``dopamine=0.3+dopamine=0.05``). Write one term (``stn=0.25``,
  one dopamine level) or windows that do not overlap (``stn@1:2+stn@3:4`` is fine). The rule
  holds for the same name written twice (checked when terms are parsed or added with ``+``, so
  repeated ``--lesion`` options are covered) and for different names reaching the same population
  (an area and one of its populations, ``stn`` and ``dorsal.stn``; checked against the circuit).
  Terms on *different* targets combine freely (``stn+gpe->stn``). A projection and its learning
  are different targets (``a->b+learning(a->b)`` cuts the projection and stops its learning).
"""

from __future__ import annotations

import dataclasses
import math
import re

from neurorat._core.names import unknown_name_message
from neurorat.errors import LesionError

SHAM_WORDS = ("", "sham", "intact", "none", "control")
MAX_TERMS = 1000
"""The most terms one lesion may have (the gain table holds one entry per window of a target;
a longer lesion is refused at once, before anything is resolved)."""
UNITS = {"s": 1.0, "ms": 1e-3, "steps": None, "step": None}
_NUMBER = r"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?"  # ASCII digits only
_TERM = re.compile(
    r"^\s*(?P<target>[^=@]+?)\s*"
    r"(?:=\s*(?P<gain>[^@]*?)\s*)?"
    r"(?:@\s*(?P<window>.*?)\s*)?$"
)
_WINDOW = re.compile(
    rf"^(?P<start>{_NUMBER})?\s*:\s*(?P<stop>{_NUMBER})?\s*(?P<unit>s|ms|steps|step)?$"
)
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.]*$")
_LEARNING = re.compile(r"^learning\s*\(\s*(?P<inner>.*?)\s*\)$")


@dataclasses.dataclass(frozen=True)
class LesionTerm:
    """One lesion term: ``target`` (``name`` or ``source->target``), a gain (or a parameter
    level), and an optional window ``[start, stop)`` in ``unit`` (``"s"``, ``"ms"`` or
    ``"steps"``). ``learning`` makes the gain act on the learning of the plastic projection
    ``target`` (written ``learning(target)``) instead of on its weight."""

    target: str
    value: float | None = None
    start: float | None = None
    stop: float | None = None
    unit: str = "s"
    learning: bool = False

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

    @property
    def key(self) -> str:
        """What the term acts on, as written: ``target``, or ``learning(target)``."""
        return f"learning({self.target})" if self.learning else self.target

    def __str__(self) -> str:
        text = self.key
        if self.value is not None:
            text += f"={_exact(self.value)}"
        if self.has_window:
            start = "" if self.start is None else _exact(self.start)
            stop = "" if self.stop is None else _exact(self.stop)
            unit = "" if self.unit == "s" else self.unit
            text += f"@{start}:{stop}{unit}"
        return text


def _exact(x: float) -> str:
    """``x`` as short text that reads back as the same number: ``0.5``, ``1e-05``, and
    ``0.1234567`` in full where ``:g`` would round it (so that two conditions differing in a
    late digit never share a label)."""
    short = f"{x:g}"
    return short if float(short) == float(x) else repr(float(x))


@dataclasses.dataclass(frozen=True)
class Lesion:
    """A combination of lesion terms; ``Lesion()`` is the intact (sham) brain.

    Build one from its string form with :meth:`parse` (``Lesion.parse("stn=0.5+gpe->gpi")``),
    with :meth:`silence`, or by adding lesions (``a + b``). Resolve it against a circuit (names,
    ranges, windows) with :func:`neurorat.circuits.resolve_lesion`, which gives the gain table
    the compiled step reads.
    """

    terms: tuple[LesionTerm, ...] = ()

    def __post_init__(self):
        if len(self.terms) > MAX_TERMS:
            raise LesionError(_too_many(len(self.terms)))
        groups: dict[str, list[LesionTerm]] = {}
        for term in self.terms:
            groups.setdefault(term.key, []).append(term)
        for terms in groups.values():
            pair = first_overlap(terms)
            if pair is not None:
                other, term = pair
                shown = "+".join(str(t) for t in self.terms)
                shown = shown if len(shown) <= 200 else shown[:200] + "..."
                raise LesionError(
                    f"lesion {shown!r} names "
                    f"{term.key!r} twice at overlapping times ({str(other)!r} and "
                    f"{str(term)!r}): gains would multiply and a parameter would be set "
                    "twice, so write each target once per time window (one gain, the "
                    "fraction kept overall, e.g. 'stn=0.25' for 'stn=0.5+stn=0.5'; one level "
                    "for a parameter such as dopamine), or windows that do not overlap"
                )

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
        if spec.count("+") >= MAX_TERMS:  # a quick bound before any parsing ('+' may be signs)
            n = len(_split_terms(spec))
            if n > MAX_TERMS:
                raise LesionError(_too_many(n))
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


_NUMBER_TEXT = re.compile(rf"\s*(?:{_NUMBER}|[-+]?(?:inf|infinity|nan))\s*", re.ASCII | re.I)


def ascii_float(text: str) -> float:
    """``float(text)`` for a number written in ASCII (``0.5``, ``-1e3``, ``inf``); other text,
    such as digits of other scripts that ``float`` would also read, is a ``ValueError``."""
    if not isinstance(text, str) or _NUMBER_TEXT.fullmatch(text) is None:
        raise ValueError(f"not a number: {text!r}")
    return float(text)


def _split_terms(spec: str) -> list[str]:
    """Split at '+', except a '+' that is a sign inside a number (``=+0.5``, ``@+1:2``,
    ``1e+3``): a '+' after '=', '@' or ':' is a sign only when a number follows it, so that an
    open window ends a term (``stn@1:+amygdala`` is ``stn@1:`` and ``amygdala``)."""
    parts, current = [], ""
    for i, ch in enumerate(spec):
        prev = spec[i - 1] if i else ""
        before = spec[i - 2] if i > 1 else ""
        after = spec[i + 1 : i + 2]
        exponent = prev in "eE" and (before in "0123456789." and before != "")
        sign = prev in "=@:" and prev != "" and after != "" and after in "0123456789. "
        if ch == "+" and not sign and not exponent and current.strip():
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
    learning = _LEARNING.match(target)
    if learning is not None:
        target = learning["inner"]
    value = None
    if match["gain"] is not None:
        try:
            value = ascii_float(match["gain"])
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
    term = LesionTerm(target, value, start, stop, unit, learning is not None)
    _check_term(term, part)
    return term


def _check_term(term: LesionTerm, text: str) -> None:
    names = term.target.split("->")
    if len(names) > 2 or not all(_NAME.match(n) for n in names):
        raise LesionError(
            f"bad lesion target {term.target!r} in {text!r}: expected a population, area or "
            "parameter name, a projection 'source->target', or 'learning(projection)'"
        )
    if term.value is not None and not math.isfinite(term.value):
        raise LesionError(f"lesion value in {text!r} must be finite, got {term.value}")
    if term.start is not None and term.stop is not None and not term.start < term.stop:
        raise LesionError(
            f"time window in {text!r} must have start < stop, got {term.start:g}:{term.stop:g}"
        )


def _too_many(n: int) -> str:
    return (
        f"a lesion has at most {MAX_TERMS} terms, this one has {n}: combine windows that "
        "follow each other into one, or split the condition"
    )


def first_overlap(terms, dt: float | None = None):
    """Two of ``terms`` (all acting on one target) that act at some common time, as
    :func:`windows_overlap` decides, or None. Sorting the windows makes this O(n log n): a
    lesion may have up to :data:`MAX_TERMS` terms."""
    classes: dict[str, list] = {}
    for term in terms:  # without dt a window in steps is compared with windows in steps only
        unit = "steps" if (dt is None and term.has_window and term.unit == "steps") else "time"
        classes.setdefault(unit, []).append(term)
    always = [t for t in terms if not t.has_window]
    if always and len(terms) > 1:  # a term without a window overlaps every other
        other = next(t for t in terms if t is not always[0])
        first, second = sorted((always[0], other), key=terms.index)
        return first, second
    for group in classes.values():
        spans = sorted(
            ((*t.window_seconds(dt or 1.0), t) for t in group), key=lambda x: (x[0], x[1])
        )
        reach, holder = -math.inf, None
        for start, stop, term in spans:
            if holder is not None and start < reach:
                first, second = sorted((holder, term), key=terms.index)
                return first, second
            if stop > reach:
                reach, holder = stop, term
    return None


def windows_overlap(a: LesionTerm, b: LesionTerm, dt: float | None = None) -> bool:
    """Whether two terms act at some common time (a term without a window acts always).

    Without ``dt`` a window in steps cannot be compared with one in seconds: that pair counts as
    not overlapping here and is checked again where ``dt`` is known."""
    units = {("steps" if t.unit == "steps" else "time") for t in (a, b) if t.has_window}
    if dt is None and len(units) > 1:
        return False
    (a0, a1), (b0, b1) = a.window_seconds(dt or 1.0), b.window_seconds(dt or 1.0)
    return a0 < b1 and b0 < a1


def check_repeats(resolved, dt: float | None = None) -> None:
    """Refuse two terms that act on the same resolved target at overlapping times.

    ``resolved`` pairs each term with what it acts on, ``(term, (kind, names))`` (as
    :func:`neurorat.circuits.resolve_lesion` finds them); see the module docstring for the
    rule."""
    seen: dict[str, list[LesionTerm]] = {}
    for term, (_, names) in resolved:
        for name in names:
            seen.setdefault(name, []).append(term)
    for name, terms in seen.items():
        pair = first_overlap(terms, dt)
        if pair is not None:
            other, term = pair
            raise LesionError(
                f"lesion terms {str(other)!r} and {str(term)!r} both act on {name!r} at "
                "overlapping times, so their gains would multiply: lesion each population or "
                "projection once per time window (one term with the fraction kept overall), "
                "or give the terms windows that do not overlap"
            )


def check_windows(lesion, duration: float, dt: float, *, steps: int | None = None,
                  what: str = "the run") -> Lesion:  # fmt: skip
    """Refuse every term of ``lesion`` whose window would never act in the run.

    ``duration`` is the run length in seconds, ``dt`` the length of one step (what a window in
    ``steps`` counts), ``steps`` the number of steps (default ``round(duration / dt)``) and
    ``what`` names the run in the message (``"the simulation"``). Step ``k`` (1 to ``steps``)
    acts at its end, ``t = k dt``, so a window must hold one of those times: one that does not
    overlap the run ``[0, duration)`` (it starts at or after the end, or ends at or before
    t = 0), or that falls between two steps, is refused with a :class:`LesionError` naming the
    term and the run length in seconds and steps, and suggesting the nearest window that acts
    (the same numbers read as steps, the same length moved inside the run, or the nearest step).
    A window that overlaps the run in part acts where it overlaps. Returns the parsed lesion."""
    lesion = Lesion.parse(lesion)
    duration, dt = float(duration), float(dt)
    steps = int(round(duration / dt)) if steps is None else int(steps)
    tol = 1e-6 * dt
    run = f"{duration:g} s = {steps} step{'s' * (steps != 1)} of {dt:g} s"
    for term in lesion.terms:
        if not term.has_window or _acts(term, duration, dt, steps):
            continue
        start, stop = term.window_seconds(dt)
        outside = start >= duration - tol or stop <= tol
        if start >= duration - tol:
            where = f"starts at {start:g} s, at or after the end of {what} ({run})"
        elif stop <= tol:
            where = f"ends at {stop:g} s, at or before the start of {what} ({run} from t = 0)"
        else:
            where = (
                f"({start:g} s to {stop:g} s) holds no step of {what} ({run}; step k acts at "
                f"t = k x {dt:g} s)"
            )
        raise LesionError(
            f"the window of {str(term)!r} {where}: the lesion would never act"
            + _window_hint(term, duration, dt, steps, outside)
        )
    return lesion


def _acts(term: LesionTerm, duration: float, dt: float, steps: int) -> bool:
    """Whether the term's window ``[start, stop)`` overlaps the run ``[0, duration)`` and holds a
    step time ``t_k = k dt`` (``k`` from 1 to ``steps``), computed in float32 as the compiled
    step and its gain table do."""
    import numpy as np

    start, stop = term.window_seconds(dt)
    tol = 1e-6 * dt
    if start >= duration - tol or stop <= tol:  # outside the run [0, duration)
        return False
    times = np.arange(1, steps + 1, dtype=np.float32) * np.float32(dt)
    inside = (times >= np.float32(start)) & (times < np.float32(stop))
    return bool(np.any(inside))


def _window_hint(term: LesionTerm, duration: float, dt: float, steps: int, outside: bool) -> str:
    """``; did you mean ...?`` with up to two nearby windows that act, or ``""``."""
    unit = {"s": dt, "ms": dt * 1e3, "steps": 1.0}[term.unit]
    candidates = []
    whole = all(x is None or float(x).is_integer() for x in (term.start, term.stop))
    if term.unit != "steps" and whole:  # '6:7' in seconds may be meant as steps
        as_steps = dataclasses.replace(term, unit="steps")
        candidates.append((as_steps, f"a window in steps of {dt:g} s"))
    if outside and term.start is not None and term.stop is not None:
        end = steps * unit
        length = min(term.stop - term.start, end)
        start = max(0.0, end - length) if term.start > 0 else 0.0
        moved = dataclasses.replace(term, start=start, stop=start + length)
        candidates.append((moved, "the same length inside the run"))
    start, stop = term.window_seconds(dt)
    middle = start if math.isinf(stop) else stop if math.isinf(start) else (start + stop) / 2
    k = min(max(round(middle / dt), 1), max(steps - 1, 1))
    for a, b in ((k, k + 1), (k - 0.5, k + 0.5), (k - 1, k + 1)):
        step = dataclasses.replace(term, start=a * unit, stop=b * unit)
        candidates.append((step, f"step {k}, t = {k * dt:g} s"))
    options = []
    for candidate, why in candidates:  # the nearest step only when nothing else acts
        text = str(candidate)  # what the user would type: check it acts as written
        if why.startswith("step") and options:
            break
        if _acts(_parse_term(text, text), duration, dt, steps):
            options.append(f"{text!r} ({why})")
            if why.startswith("step"):
                break
    return "; did you mean " + " or ".join(options) + "?" if options else ""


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
