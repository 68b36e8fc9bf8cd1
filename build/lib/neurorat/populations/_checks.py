"""Constructor checks shared by the populations (skipped for traced or placeholder values)."""

from __future__ import annotations

import numbers

import numpy as np


def check_size(n) -> None:
    """``n`` must be a positive integer number of units."""
    if not isinstance(n, numbers.Integral) or isinstance(n, bool) or n < 1:
        raise ValueError(f"n must be a positive integer number of units, got {n!r}")


def check_positive(name: str, value) -> None:
    """A time constant must be positive; only concrete numbers and arrays are checked."""
    if isinstance(value, numbers.Real | np.ndarray) and not np.all(np.asarray(value) > 0):
        raise ValueError(f"{name} must be positive (seconds), got {value!r}")
