"""``neurorat plot RECORDING.nc --kind ... --out FILE.png``: figures of a saved recording.

Kinds:

* ``rate-maps``: occupancy-normalised, smoothed rate maps of ``place_cells`` over the true
  position ``x``, ``y`` (recruited cells only), with the maze's walls drawn over them; of a
  spike train ``<name>_spikes`` (a spiking rat's ``place_cells_spikes``) in spikes/s;
* ``heatmap``: any population as unit x time (default ``place_cells``, recruited cells only);
* ``raster``: a spiking population's ``<name>_spikes`` (written by ``neurorat.simulate`` for LIF
  populations, and by a spiking rat, ``--set brain.neurons=lif``, as counts per control step;
  the pools of a spiking basal ganglia one row per neuron, grouped by channel); with
  ``--event`` given, aligned to the events instead: the neurons of one ``--channel`` (default
  the first), one group of rows per event, over ``--window``;
* ``peth``: a population around task events: ``reward`` (``reward > 0``), ``light-off`` (an
  arm's light going from lit to off), ``light-on`` (an arm's light going on), ``centre``
  (``centre_entered``), ``arm-entry`` (the rat leaving the centre square into an arm) or
  ``phase`` (the start of each phase after the first of a ``neurorat selection`` recording); a
  spike train ``<name>_spikes`` of pools (``neurorat selection --neurons lif --spikes gpi``, a
  spiking rat's recording) is drawn as its population rate in spikes/s
  (:func:`neurorat.analysis.population_rate`), binned by ``--bin`` (default 20 ms, or the
  recording's step if longer), the mean over the events with its 95% confidence interval
  (Student t over the events, :func:`neurorat.analysis.peth`);
* ``selection``: GPi output per channel over time with the selected channel marked: the
  ventral (default) or ``--population dorsal`` basal ganglia of a plus-maze recording, or
  ``gpi`` of a ``neurorat selection`` recording.

A recording with ``condition`` / ``seed`` dims (a study run with ``--record``, or a batched
recording) is reduced to one run with ``--condition`` and ``--seed`` (default: the first).
"""

from __future__ import annotations

from pathlib import Path

import click

from neurorat._core.atomic import atomic_path
from neurorat.cli._common import Finite
from neurorat.cli._output import OutputPath, check_output_file

FORMATS = (".png", ".svg", ".pdf")
KINDS = ("rate-maps", "heatmap", "raster", "peth", "selection")
EVENTS = ("reward", "light-off", "light-on", "centre", "arm-entry", "phase")
SPIKE_BIN = 0.02
"""Default PETH bin (s) of a spike train's population rate."""


@click.command("plot")
@click.argument("recording", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--kind", type=click.Choice(KINDS), required=True, help="What to draw.")
@click.option("--population", default=None, help="Population (variable) to draw.")
@click.option(
    "--event",
    type=click.Choice(EVENTS),
    default="reward",
    show_default=True,
    help="Task event of the PETH.",
)
@click.option(
    "--window",
    nargs=2,
    type=Finite(),
    default=(-1.0, 2.0),
    show_default=True,
    help="PETH window around each event, seconds.",
)
@click.option("--bin", "bin_size", type=Finite(1e-6, 10.0), default=None,
              help=f"PETH bin width, seconds (default: one sample; {SPIKE_BIN:g} s for spike "
              "trains).")  # fmt: skip
@click.option("--time", "time_range", nargs=2, type=Finite(), default=None,
              help="Only this time range, seconds (START STOP).")  # fmt: skip
@click.option("--max-units", default=16, show_default=True, type=click.IntRange(min=1),
              help="At most this many cells in rate maps.")  # fmt: skip
@click.option(
    "--channel",
    default=None,
    help="Channel (its label) of an event-aligned raster; default the first.",
)
@click.option("--condition", default=None, help="Condition of a study recording.")
@click.option("--seed", default=None, type=int, help="Seed of a study recording.")
@click.option(
    "--out",
    type=OutputPath(dir_okay=False, path_type=Path),
    required=True,
    help="Image file to write (.png, .svg or .pdf, by extension).",
)
@click.pass_context
def plot(ctx, recording, kind, population, event, window, bin_size, time_range, max_units,
         channel, condition, seed, out):  # fmt: skip
    """Plot a recording (RECORDING.nc from `neurorat run`, `neurorat selection`, or a study run
    with --record): rate maps, heat map, raster, PETH or basal ganglia selection."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from neurorat.recordings.netcdf import load

    out = check_output_file(out, FORMATS)
    try:
        ds = load(recording)
    except Exception as error:  # any unreadable file is a usage error
        raise click.BadParameter(
            f"cannot read {recording}: {error}", param_hint="RECORDING"
        ) from None
    _check_study_recording(ds, recording)
    ds = _one_run(ds, condition, seed)
    if time_range is not None:
        if not time_range[0] < time_range[1]:
            raise click.BadParameter("START must be before STOP", param_hint="'--time'")
        if "time" not in ds.dims:
            raise click.UsageError(f"{recording} has no time dim")
        ds = ds.sel(time=slice(*time_range))
        if ds.sizes["time"] < 2:
            raise click.BadParameter("fewer than 2 samples in that range", param_hint="'--time'")
    draw = {
        "rate-maps": _rate_maps,
        "heatmap": _heatmap,
        "raster": _raster,
        "peth": _peth,
        "selection": _selection,
    }[kind]
    aligned = ctx.get_parameter_source("event") is not click.core.ParameterSource.DEFAULT
    fig = draw(ds, population, event=event, window=tuple(window), max_units=max_units,
               bin_size=bin_size, aligned=aligned, channel=channel)  # fmt: skip
    try:
        with atomic_path(out) as tmp:
            fig.savefig(tmp, format=out.suffix[1:].lower(), dpi=110, bbox_inches="tight")
    finally:
        plt.close(fig)
    click.echo(f"wrote {out}")


# ------------------------------------------------------------------------------ helpers
def _check_study_recording(ds, recording):
    """A study written without ``--record`` holds per-animal metrics only: say how to keep the
    populations instead of failing later on a missing variable."""
    if "study_protocol" in ds.attrs and not any(str(v).startswith("rec_") for v in ds.data_vars):
        raise click.UsageError(
            f"{recording} is a lesion study made without --record: it holds per-animal metrics "
            "only, no populations over time. Rerun 'neurorat lesion' with --record to keep the "
            "populations (or plot a 'neurorat run' or 'neurorat selection' recording)."
        )


def _one_run(ds, condition, seed):
    """Reduce a study / batched recording to one run and drop the ``rec_`` prefix."""
    rec = [str(v) for v in ds.data_vars if str(v).startswith("rec_")]
    if rec:
        ds = ds[rec].rename({v: v[len("rec_") :] for v in rec})
    for dim, value, option in (("condition", condition, "--condition"), ("seed", seed, "--seed")):
        if dim in ds.dims:
            labels = [v.item() for v in ds[dim].values] if dim in ds.coords else None
            if value is None:
                ds = ds.isel({dim: 0})
            elif labels is not None and value in labels:
                ds = ds.isel({dim: labels.index(value)})
            else:
                from neurorat._core.names import unknown_name_message

                raise click.BadParameter(
                    unknown_name_message(dim, str(value), [str(v) for v in labels or []]),
                    param_hint=f"'{option}'",
                )
        elif value is not None:
            raise click.BadParameter(f"the recording has no {dim!r} dim", param_hint=f"'{option}'")
    return ds


def _timed(ds):
    return [str(v) for v, da in ds.data_vars.items() if "time" in da.dims]


def _resolve(ds, name, default, what="population", among=None):
    """A variable name: ``name`` exactly, or as the suffix of one (``gpi`` -> ``ventral.gpi``
    when unique), else a usage error naming the nearest valid name."""
    from neurorat._core.names import unknown_name_message

    valid = among if among is not None else _timed(ds)
    if name is None:
        for candidate in default:
            if candidate in valid:
                return candidate
        if not valid:
            raise click.UsageError(f"the recording has no {what} to plot")
        return valid[0]
    if name in valid:
        return name
    suffixed = [v for v in valid if v.endswith("." + name)]
    if len(suffixed) == 1:
        return suffixed[0]
    raise click.BadParameter(unknown_name_message(what, name, valid), param_hint="'--population'")


def _recruited(ds, da):
    """Place cells that were recruited (``place_recruited_at >= 0``), else active units."""
    import numpy as np

    unit = [d for d in da.dims if d != "time"]
    if not unit:
        return da
    unit = unit[0]
    if unit == "cell" and "place_recruited_at" in ds and ds.place_recruited_at.dims == ("cell",):
        keep = np.flatnonzero(ds.place_recruited_at.values >= 0)
    else:
        keep = np.flatnonzero(np.nan_to_num(np.abs(da.values)).max(axis=da.dims.index("time")) > 0)
    if keep.size == 0:
        raise click.UsageError(f"no unit of {da.name!r} was ever active")
    return da.isel({unit: keep}).assign_coords({unit: keep})


def _rate_maps(ds, population, *, max_units, **_):
    from neurorat.analysis import rate_map
    from neurorat.plots import rate_maps

    if "x" not in ds or "y" not in ds:
        raise click.UsageError("rate maps need the true position 'x', 'y' (a plus-maze recording)")
    name = _resolve(ds, population, ["place_cells"])
    da = ds[name]
    if da.ndim != 2:
        raise click.UsageError(f"{name!r} has dims {da.dims}; rate maps need (time, cell)")
    da = _recruited(ds, da)
    unit = [d for d in da.dims if d != "time"][0]
    da = da.isel({unit: slice(0, max_units)})
    spikes = name.endswith("_spikes")  # counts per sample: the maps are in spikes/s
    maps = rate_map(da, ds.x, ds.y, bin_size=0.05, sigma=1.0, unit_dim=unit, spikes=spikes)
    fig, _ = rate_maps(maps, maze=_maze_walls())
    what = "spike rate maps" if spikes else "rate maps"
    fig.suptitle(f"{name}: occupancy-normalised {what} ({maps.sizes[unit]} cells)")
    return fig


def _maze_walls():
    """The replication's maze walls as polylines (metres), or None if unavailable."""
    try:
        import numpy as np

        from neurorat.environments.maze import wall_segments
        from neurorat.environments.protocol import maze_for_brain

        return [np.array([a, b], float)[:, :2] for a, b in wall_segments(maze_for_brain())]
    except Exception:  # an outline is decoration; never fail the plot for it
        return None


def _heatmap(ds, population, **_):
    from neurorat.plots import heatmap

    name = _resolve(ds, population, ["place_cells", "gpi", "ventral.gpi"])
    da = ds[name]
    if da.ndim > 2:
        raise click.UsageError(f"{name!r} has dims {da.dims}; a heat map needs (time, unit)")
    if name == "place_cells":
        da = _recruited(ds, da)
    fig, ax = heatmap(da)
    ax.set_title(name)
    return fig


def _raster(ds, population, *, event, window, aligned=False, channel=None, **_):
    from neurorat.plots import raster

    spiking = [v for v in _timed(ds) if v.endswith("_spikes")]
    if not spiking:
        raise click.UsageError(
            "the recording has no spiking population (no '<name>_spikes' variable; "
            "neurorat.simulate writes one for each LIF population). Variables with a time dim: "
            + ", ".join(_timed(ds))
        )
    if population is not None and not population.endswith("_spikes"):
        population = population + "_spikes"
    name = _resolve(ds, population, spiking, "spiking population", among=spiking)
    if aligned:
        return _aligned_raster(ds, name, event, window, channel)
    fig, ax = raster(ds[name])
    ax.set_title(name)
    return fig


def _aligned_raster(ds, name, event, window, channel):
    """The spikes of one channel's pool around each event: one group of rows per event."""
    import numpy as np

    from neurorat._core.names import unknown_name_message
    from neurorat.analysis import events_from_mask, peth
    from neurorat.plots import raster

    da = ds[name]
    if not window[0] < window[1]:
        raise click.BadParameter("START must be before STOP", param_hint="'--window'")
    group = next((d for d in da.dims if d not in ("time", "neuron")), None)
    if group is not None:
        labels = [str(v) for v in (da[group].values if group in da.coords else
                                   range(da.sizes[group]))]  # fmt: skip
        if channel is None:
            channel = labels[0]
        if channel not in labels:
            raise click.BadParameter(unknown_name_message("channel", channel, labels),
                                     param_hint="'--channel'")  # fmt: skip
        da = da.isel({group: labels.index(channel)}, drop=True)
    events = events_from_mask(_event_mask(ds, event))
    if events.size == 0:
        raise click.UsageError(f"no {event} event in the recording")
    trials = peth(da, events, window=window, return_trials=True)["trials"]
    trials = trials.fillna(0.0).rename(lag="time").transpose("time", "event", ...)
    if "neuron" not in trials.dims:
        trials = trials.expand_dims(neuron=[0], axis=-1)
    fig, ax = raster(trials.assign_coords(event=np.arange(trials.sizes["event"]) + 1))
    ax.axvline(0.0, color="tab:red", linewidth=0.8, linestyle="--")
    ax.set_xlabel(f"time from {event} (s)")
    where = f", {group} {channel}" if group is not None else ""
    ax.set_title(f"{name}{where} around {event} ({events.size} events)")
    return fig


def _event_mask(ds, event):
    import numpy as np
    import xarray as xr

    if event == "phase":
        if "phase" not in ds.coords:
            raise click.UsageError("--event phase needs a 'phase' coordinate (a selection run)")
        phase = np.asarray(ds.phase.values)
        mask = np.zeros(phase.shape, bool)
        mask[1:] = phase[1:] != phase[:-1]  # the first sample of each later phase
        return xr.DataArray(mask, dims=("time",), coords={"time": ds.time.values})
    if event == "reward":
        need = "reward"
    elif event in ("light-off", "light-on"):
        need = "lit"
    elif event == "arm-entry":
        need = "x"
    else:
        need = "centre_entered"
    if need not in ds:
        raise click.UsageError(f"the recording has no {need!r} variable for --event {event}")
    values = ds[need]
    if event == "reward":
        mask = (values > 0).values
        mask = mask.any(axis=tuple(range(1, mask.ndim))) if mask.ndim > 1 else mask
    elif event in ("light-off", "light-on"):
        lit = values.values.astype(bool).reshape(values.sizes["time"], -1)
        prev = np.vstack([lit[:1], lit[:-1]])
        mask = (prev & ~lit).any(axis=1) if event == "light-off" else (~prev & lit).any(axis=1)
    elif event == "arm-entry":
        from neurorat.environments.protocol import maze_for_brain

        half = maze_for_brain().arm_width / 2  # the centre square where the arms cross
        inside = (np.abs(ds.x.values) < half) & (np.abs(ds.y.values) < half)
        mask = np.zeros(inside.shape, bool)
        mask[1:] = inside[:-1] & ~inside[1:]
    else:
        mask = values.values.astype(bool)
    return xr.DataArray(mask, dims=("time",), coords={"time": ds.time.values})


def _peth(ds, population, *, event, window, bin_size=None, **_):
    import numpy as np

    from neurorat.analysis import events_from_mask, peth, population_rate
    from neurorat.plots import peth as plot_peth

    name = _resolve(ds, population, ["amygdala", "place_cells", "gpi"])
    if not window[0] < window[1]:
        raise click.BadParameter("START must be before STOP", param_hint="'--window'")
    events = events_from_mask(_event_mask(ds, event))
    if events.size == 0:
        raise click.UsageError(f"no {event} event in the recording")
    da = ds[name]
    if name == "place_cells":
        da = _recruited(ds, da)
    if name.endswith("_spikes") and "neuron" in da.dims:
        da = population_rate(da)
        step = float(np.median(np.diff(da.time.values))) if da.sizes["time"] > 1 else SPIKE_BIN
        bin_size = max(SPIKE_BIN, step) if bin_size is None else bin_size
    result = peth(da, events, window=window, bin_size=bin_size)
    result["mean"].attrs.update({k: v for k, v in da.attrs.items() if k == "units"})
    result.attrs.setdefault("signal", str(da.name))
    fig, ax = plot_peth(result, label=event)
    ax.set_title(f"{name} around {event}: mean and 95% CI over {events.size} events")
    return fig


def _selection(ds, population, **_):
    import json

    import numpy as np
    import xarray as xr

    from neurorat.plots import selection

    gpis = [v for v in _timed(ds) if v == "gpi" or v.endswith(".gpi")]
    if not gpis:
        raise click.UsageError(
            "the recording has no GPi output ('gpi', 'ventral.gpi' or 'dorsal.gpi')"
        )
    choice = population
    if choice in ("ventral", "dorsal"):
        choice = f"{choice}.gpi"
    name = _resolve(ds, choice, ["ventral.gpi", "gpi", "dorsal.gpi"], "GPi output", among=gpis)
    gpi = ds[name]
    channel = [d for d in gpi.dims if d != "time"][0]
    selected, phases = None, None
    side = name.split(".")[0] if "." in name else None
    if side is not None and f"{side}_selected" in ds:
        sel = ds[f"{side}_selected"]
        sel_dim = [d for d in sel.dims if d != "time"][0]
        labels = [str(v) for v in sel[sel_dim].values] if sel_dim in sel.coords else []
        channels = [str(v) for v in gpi[channel].values] if channel in gpi.coords else []
        mask = np.zeros(gpi.shape, bool)
        values = sel.transpose("time", sel_dim).values.astype(bool)
        for k, label in enumerate(channels):
            if label in labels:
                mask[:, k] = values[:, labels.index(label)]
        selected = xr.DataArray(mask, dims=("time", channel), coords={"time": gpi.time.values})
    elif "phase" in gpi.coords:
        from neurorat.analysis.selection import selected as hard_selected

        winner = hard_selected(gpi.rename({channel: "channel"}) if channel != "channel" else gpi)
        labels = list(gpi[channel].values)
        index = [labels.index(w) if w in labels else -1 for w in winner.values.tolist()]
        selected = xr.DataArray(np.asarray(index), dims=("time",))
        names = json.loads(ds.attrs["phases"]) if "phases" in ds.attrs else None
        phase = np.asarray(gpi.phase.values)
        t = np.asarray(gpi.time.values, float)
        dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
        phases = []
        for p in np.unique(phase):
            idx = np.flatnonzero(phase == p)
            label = names[int(p) - 1] if names and 0 < int(p) <= len(names) else str(p)
            phases.append((t[idx[0]] - dt, t[idx[-1]], label))
    fig, ax = selection(gpi, selected, phases, channel_dim=channel)
    ax.set_title(f"{name}: basal ganglia output, selected channel marked above", pad=24)
    return fig
