"""Seeds: one checked range, so two different recorded seeds are never the same animal.

A seed becomes a JAX key through ``jax.random.PRNGKey(seed)``, which keeps only 32 bits: seeds
``2**32`` apart would silently give the same animal. neurorat therefore accepts seeds in
``[0, MAX_SEED]`` only and refuses anything else before any computation.

The text form shared by every command that takes seeds (``--seeds``):

* a count ``20`` means seeds ``0..19``;
* a range ``1000-1099`` means seeds ``1000..1099`` (both ends included);
* a list ``3,5,8`` means those seeds (items may themselves be ranges: ``0-4,10``).
"""

from __future__ import annotations

import numbers
import re

from neurorat.errors import SeedError

MAX_SEED = 2**32 - 1
"""The largest seed: ``jax.random.PRNGKey`` keeps 32 bits of its seed."""

_RANGE = re.compile(r"^\s*([0-9]+)\s*-\s*([0-9]+)\s*$", re.ASCII)
_DIGITS = re.compile(r"[0-9]+", re.ASCII)


def is_digits(text: str) -> bool:
    """Whether ``text`` is one or more ASCII digits 0-9 (``str.isdigit`` also accepts
    superscripts such as '²' and other scripts' digits, which ``int`` then refuses or reads
    differently)."""
    return _DIGITS.fullmatch(text) is not None


def check_seed(seed, what: str = "seed") -> int:
    """``seed`` as a Python int, refused unless it is an integer in ``[0, MAX_SEED]``."""
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise SeedError(f"{what} must be an integer in [0, {MAX_SEED}], got {seed!r}")
    value = int(seed)
    if not 0 <= value <= MAX_SEED:
        raise SeedError(
            f"{what} {value} is outside [0, {MAX_SEED}] (2**32 - 1): JAX keys keep 32 bits, so "
            "a larger seed would be the same animal as a smaller one"
        )
    return value


def check_seeds(seeds, what: str = "seeds") -> list[int]:
    """A non-empty sequence of distinct checked seeds."""
    values = [check_seed(s, "seed") for s in seeds]
    if not values:
        raise SeedError(f"{what}: at least one seed is needed, got an empty list")
    seen = set()
    for value in values:
        if value in seen:
            raise SeedError(f"{what}: seed {value} is given twice")
        seen.add(value)
    return values


def parse_seeds(text: str, max_count: int | None = None) -> range | list[int]:
    """Parse ``"20"`` (a count), ``"1000-1099"`` (a range) or ``"3,5,8"`` (a list).

    A count or a single range is returned as a lazy ``range`` (a huge count costs nothing until
    it is used); a list as a list of distinct seeds. ``max_count`` bounds the number of seeds a
    list may expand to. Raises :class:`SeedError` naming the bad part.
    """
    if not isinstance(text, str):
        raise SeedError(f"seeds must be text such as '20', '1000-1099' or '3,5,8', got {text!r}")
    spec = text.strip()
    if not spec:
        raise SeedError("seeds are empty: expected a count ('20'), a range ('1000-1099') or a "
                        "list ('3,5,8')")  # fmt: skip
    if is_digits(spec):
        count = int(spec)
        if count < 1:
            raise SeedError(f"seed count must be at least 1, got {spec!r}")
        if count - 1 > MAX_SEED:
            raise SeedError(f"seed count {count} would go past the largest seed {MAX_SEED}")
        return range(count)
    parts = [p.strip() for p in spec.split(",")]
    if len(parts) == 1:
        return _parse_range(parts[0], text)
    out: list[int] = []
    seen: set[int] = set()
    for part in parts:
        if not part:
            raise SeedError(f"empty item in seed list {text!r} (check the commas)")
        if is_digits(part):
            items = [check_seed(int(part))]
        else:
            items = _parse_range(part, text)
        if max_count is not None and len(out) + len(items) > max_count:
            raise SeedError(f"seed list {text!r} has more than {max_count} seeds")
        for seed in items:
            if seed in seen:
                raise SeedError(f"seed {seed} is given twice in {text!r}")
            seen.add(seed)
            out.append(seed)
    return out


def _parse_range(part: str, text: str) -> range:
    match = _RANGE.match(part)
    if match is None:
        raise SeedError(
            f"cannot read seeds {part!r} in {text!r}: expected a count ('20'), a range "
            "('1000-1099', both ends included) or a list ('3,5,8')"
        )
    start, stop = int(match[1]), int(match[2])
    check_seed(start)
    check_seed(stop)
    if stop < start:
        raise SeedError(f"seed range {part!r} runs backwards; did you mean '{stop}-{start}'?")
    return range(start, stop + 1)
