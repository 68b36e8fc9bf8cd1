"""Selection read-outs over a basal ganglia recording: selection is dis-inhibition.

The output nuclei (GPi/SNr) are tonically active at rest; an action is selected when its
channel's GPi output falls below the resting level (Gurney, Prescott & Redgrave 2001, part I;
``shared/reference/gpr-model.md``). Every function here takes xarray in and gives xarray out:
``gpi`` is a DataArray with dims ``(..., time, channel)`` (any leading dims such as
``condition`` or ``pair`` pass through), or any DataArray with a ``channel`` dim.

Definitions used throughout
---------------------------
resting level ``y_rest``
    the GPi output of each channel with zero salience, after it has settled
    (:func:`resting_level`).
dis-inhibited
    a channel is dis-inhibited when its GPi output is strictly below ``theta``; the default
    ``theta`` is ``DISINHIBITION_FRACTION * y_rest`` = 0.9 ``y_rest``. The 10 % margin keeps
    rounding and slow drift around the resting level from counting as selection, while even a
    weakly selected channel (e.g. both channels at c = 0.6 in the standard experiment,
    y = 0.72 y_rest) counts. The literature also uses ``theta = y_rest`` itself or a fixed
    threshold; pass ``theta=`` for those.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

DISINHIBITION_FRACTION = 0.9
"""Default ``theta / y_rest``: a channel below 90 % of its resting GPi output is dis-inhibited."""

CLOSELY_FOUGHT_FRACTION = 0.5
"""A decision is closely fought when the runner-up's GPi output is below half the resting level
(the seed paper's criterion, ``shared/reference/gpr-model.md``)."""

RULES = ("hard", "soft", "gated")
"""Selection rules of :func:`selected`."""

NO_WINNER = -1
"""The hard rule's value when no single channel wins (none below theta, or a tie)."""

CHANNEL = "channel"


def resting_level(source, *, until: float | None = None, dt: float = 0.001, duration=2.0):
    """The resting (tonic) GPi output of each channel with zero salience.

    ``source`` is either

    - a recording of GPi output (DataArray with a ``time`` dim): the value at the end of the
      resting phase, i.e. the last sample at or before ``until`` seconds; ``until`` defaults to
      the end of ``phase`` 1 when the recording has a ``phase`` coordinate (as
      :func:`neurorat.experiments.selection.standard_experiment` records, whose first second
      has zero salience); or
    - a basal ganglia :class:`~neurorat.circuits.Circuit`: it is simulated for ``duration``
      seconds at ``dt`` with zero salience and the final GPi output returned.

    Returns a DataArray over ``channel`` (plus any leading dims of the recording, e.g. one rest
    per lesion ``condition``).
    """
    if isinstance(source, xr.DataArray):
        if "time" not in source.dims:
            raise ValueError("resting_level needs a recording with a 'time' dim")
        if until is None:
            if "phase" not in source.coords:
                raise ValueError(
                    "give until= (the end of the zero-salience phase, in seconds): the "
                    "recording has no 'phase' coordinate"
                )
            until = float(source.time.where(source.phase == 1, drop=True).max())
        times = source.time.values
        if until < times[0] - 1e-12:
            raise ValueError(f"until={until} s is before the recording starts ({times[0]} s)")
        index = int(np.searchsorted(times, until + 1e-9, side="right")) - 1
        rest = source.isel(time=index, drop=True)
        return rest.drop_vars("phase", errors="ignore")
    from neurorat.simulation import simulate

    # zero salience, given explicitly (older simulate() could not scan with no inputs at all)
    zero = np.zeros(source.inputs["salience"].size, np.float32)
    ds = simulate(source, {"salience": zero}, dt, duration=duration, record=["gpi"])
    return ds.gpi.isel(time=-1, drop=True).rename("resting_level")


def threshold(rest, theta=None):
    """``theta`` if given, else ``DISINHIBITION_FRACTION * rest``."""
    if theta is not None:
        return theta
    if rest is None:
        raise ValueError("give rest= (the resting GPi level) or an explicit theta=")
    return DISINHIBITION_FRACTION * rest


def disinhibited(gpi: xr.DataArray, rest=None, theta=None) -> xr.DataArray:
    """Boolean mask: which channels' GPi output is below ``theta`` (default 0.9 ``rest``)."""
    return (gpi < threshold(rest, theta)).rename("disinhibited")


def selected(
    gpi: xr.DataArray, rule: str = "hard", theta=None, rest=None, *, tie_tolerance: float = 1e-4
) -> xr.DataArray:
    """The selected channel(s) under one of the rules of ``shared/reference/gpr-model.md``.

    - ``"hard"``: only the single lowest channel below ``theta`` is selected; returns its
      ``channel`` label (no ``channel`` dim), or :data:`NO_WINNER` (-1) when no channel is
      below ``theta`` or when two or more share the lowest value within ``tie_tolerance``;
    - ``"soft"``: boolean mask of every channel below ``theta``;
    - ``"gated"``: each channel released in proportion ``(theta - y) / theta``, clipped to
      [0, 1] (0 = fully inhibited, 1 = fully released).

    ``theta`` defaults to ``DISINHIBITION_FRACTION * rest``; ``rest`` defaults to
    :func:`resting_level` of ``gpi`` (which needs its ``phase`` coordinate).
    """
    if rule not in RULES:
        from neurorat._names import unknown_name_message

        raise ValueError(unknown_name_message("rule", rule, RULES))
    if theta is None and rest is None:
        rest = resting_level(gpi)
    theta = threshold(rest, theta)
    below = gpi < theta
    if rule == "soft":
        return below.rename("selected")
    if rule == "gated":
        return ((theta - gpi) / theta).clip(0.0, 1.0).rename("release")
    masked = gpi.where(below)
    lowest = masked.min(CHANNEL)
    n_lowest = (np.abs(masked - lowest) <= tie_tolerance).sum(CHANNEL)
    index = masked.fillna(np.inf).argmin(CHANNEL)
    labels = _channel_labels(gpi)
    winner = xr.DataArray(labels[index.values], dims=index.dims, coords=index.coords)
    return winner.where(n_lowest == 1, NO_WINNER).astype(int).rename("selected")


def efficiency(gpi: xr.DataArray, rest) -> xr.DataArray:
    """Selection efficiency ``e_i = min(1, max(0, 1 - y_i / y_rest))`` per channel (Prescott
    et al. 2006, as quoted in ``shared/reference/gpr-model.md``)."""
    return (1.0 - gpi / rest).clip(0.0, 1.0).rename("efficiency")


def clean_selection(gpi: xr.DataArray, rest=None, theta=None) -> xr.DataArray:
    """True where exactly one channel is dis-inhibited (below ``theta``, default 0.9 ``rest``)
    — the seed paper's "clean selection"; reduces over ``channel``."""
    return (disinhibited(gpi, rest, theta).sum(CHANNEL) == 1).rename("clean_selection")


def closely_fought(
    gpi: xr.DataArray, salience: xr.DataArray, rest, fraction: float = CLOSELY_FOUGHT_FRACTION
) -> xr.DataArray:
    """True where the second most salient channel's GPi output is below ``fraction * rest``
    (default half the resting inhibition) — the seed paper's "closely fought" decision. Ties
    in salience go to the lower channel index (stable sort). Reduces over ``channel``."""
    if not 0.0 <= float(fraction) <= 1.0:
        raise ValueError(f"fraction must be in [0, 1] (of the resting level), got {fraction!r}")
    if salience.sizes.get(CHANNEL, 0) < 2:
        raise ValueError("closely_fought needs at least two channels")
    values = np.asarray(salience.transpose(..., CHANNEL))
    order = np.argsort(-values, axis=-1, kind="stable")
    dims = [d for d in salience.transpose(..., CHANNEL).dims if d != CHANNEL]
    runner_up = xr.DataArray(order[..., 1], dims=dims)
    y2 = gpi.isel({CHANNEL: runner_up})
    if isinstance(rest, xr.DataArray) and CHANNEL in rest.dims:
        rest = rest.isel({CHANNEL: runner_up})
    fought = y2 < fraction * rest
    return fought.drop_vars(CHANNEL, errors="ignore").rename("closely_fought")


def _channel_labels(gpi: xr.DataArray) -> np.ndarray:
    if CHANNEL not in gpi.dims:
        raise ValueError(f"expected a {CHANNEL!r} dim, got dims {gpi.dims}")
    if CHANNEL in gpi.coords:
        return np.asarray(gpi[CHANNEL].values)
    return np.arange(gpi.sizes[CHANNEL])
