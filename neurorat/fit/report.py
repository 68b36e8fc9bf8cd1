"""What a fit tells: the best candidate, the targets it meets, the ones that conflict, and the
parameters that bind.

* :func:`conflicts`: two targets *conflict* when no candidate of the fit meets both while their
  front (the candidates no other one beats on both excesses) has more than one point: getting
  closer to one costs the other. Ranked by how far the best compromise stays from meeting both
  (the smallest, over candidates, of the larger of the two excesses).
* :func:`binding`: for each target the best candidate does not meet, the free parameters that
  move its measure (Spearman's rank correlation over every candidate of the fit) and whether the
  best candidate sits at the end of the parameter's range on the side that would help (the
  range binds), or not (another target holds it back).
* :func:`plot_convergence`, :func:`plot_tradeoffs`, :func:`write_report`, :func:`write_best`:
  the outputs a fit writes after every generation.

The fronts are those of the candidates the fit evaluated, an empirical front over the searched
ranges: a front the search never reached is not drawn.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import scipy.stats
import xarray as xr

from neurorat._core.atomic import atomic_path

EDGE = 0.02
"""A parameter within this fraction of its range from an end sits at that end."""
MAX_PAIRS = 6
"""The most conflicting pairs the trade-off plot draws."""


def _flat(ds: xr.Dataset, name: str) -> np.ndarray:
    values = ds[name].values
    return values.reshape(-1, *values.shape[2:])


def front(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Indices of the points not dominated on ``(a, b)`` (both minimised), sorted by ``a``:
    a point is dominated when another is no worse on both and better on one."""
    order = np.lexsort((b, a))
    keep, best_b = [], math.inf
    for i in order:
        if b[i] < best_b:
            keep.append(int(i))
            best_b = b[i]
    return np.array(keep, int)


@dataclasses.dataclass(frozen=True)
class Conflict:
    """Two targets no candidate meets together, and their front."""

    first: str
    second: str
    gap: float
    """The best compromise's larger excess (tolerances): 0 would meet both."""
    front: tuple[int, ...]
    """Flat candidate indices (generation-major) of the front, by the first target's excess."""


def conflicts(ds: xr.Dataset) -> list[Conflict]:
    """The pairs of targets that conflict over the fit's candidates (see the module
    docstring), the closest to being met together first."""
    excess = _flat(ds, "excess")
    names = [str(t) for t in ds["target"].values]
    weights = ds["weight"].values
    found = []
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            if weights[i] == 0 or weights[j] == 0:
                continue
            a, b = excess[:, i], excess[:, j]
            if np.any((a == 0) & (b == 0)):
                continue
            points = front(a, b)
            if len(np.unique(np.column_stack([a[points], b[points]]), axis=0)) < 2:
                continue
            gap = float(np.min(np.maximum(a, b)))
            found.append(Conflict(names[i], names[j], gap, tuple(points.tolist())))
    return sorted(found, key=lambda c: c.gap)


@dataclasses.dataclass(frozen=True)
class Binding:
    """What holds one unmet target: the parameters that move its measure, with the direction
    that helps, and whether the best candidate is at that end of the range."""

    target: str
    parameter: str
    rho: float
    """Spearman's correlation of the parameter with the target's excess over all candidates."""
    at_edge: bool
    """The best candidate sits at the end of the range that would lower the excess."""


def binding(ds: xr.Dataset, top: int = 2) -> list[Binding]:
    """For each target the best candidate misses, its ``top`` parameters by ``|rho|``."""
    loss = ds["loss"].values
    g, c = np.unravel_index(int(np.nanargmin(loss)), loss.shape)
    best_excess = ds["excess"].values[g, c]
    best_unit = ds["unit"].values[g, c]
    unit = _flat(ds, "unit")
    excess = _flat(ds, "excess")
    out = []
    for t, name in enumerate(ds["target"].values):
        if best_excess[t] == 0 or np.ptp(excess[:, t]) == 0:
            continue
        rows = []
        for k, path in enumerate(ds["parameter"].values):
            if np.ptp(unit[:, k]) == 0:
                continue
            rho = float(scipy.stats.spearmanr(unit[:, k], excess[:, t]).statistic)
            if not math.isfinite(rho):
                continue
            helps_up = rho < 0  # a larger value lowers the excess
            edge = best_unit[k] >= 1 - EDGE if helps_up else best_unit[k] <= EDGE
            rows.append(Binding(str(name), str(path), rho, bool(edge)))
        rows.sort(key=lambda b: -abs(b.rho))
        out += rows[:top]
    return out


def at_edges(ds: xr.Dataset) -> list[tuple[str, str]]:
    """The best candidate's parameters at an end of their range: ``(path, "low"|"high")``."""
    loss = ds["loss"].values
    g, c = np.unravel_index(int(np.nanargmin(loss)), loss.shape)
    out = []
    for path, u in zip(ds["parameter"].values, ds["unit"].values[g, c], strict=True):
        if u <= EDGE:
            out.append((str(path), "low"))
        elif u >= 1 - EDGE:
            out.append((str(path), "high"))
    return out


# ------------------------------------------------------------------------------ outputs
def _measure_text(value: float, units: str) -> str:
    if not math.isfinite(value):
        return "n/a" if value != value else ("inf" if value > 0 else "-inf")
    return f"{100 * value:.1f}%" if units == "1" else f"{value:.3g}"


def write_best(result, plan) -> Path:
    """``best.toml``: the best candidate so far, a parameter file for ``--params``."""
    from neurorat.fit.parameter_file import write_parameters

    g, c = result.best
    seeds = result.history.attrs.get("seeds", "")
    targets = plan.targets.label()
    source = (f"fitted to {targets} on seeds {seeds} ({plan.physics}) by neurorat fit, "
              f"generation {g}, candidate {c}")  # fmt: skip
    fit = {"loss": result.best_loss, "generation": g, "candidate": c,
           "generations_done": result.generations, "seeds": seeds}  # fmt: skip
    comment = ("The best candidate of a neurorat fit (fit.nc beside this file). Use it with\n"
               "neurorat run/lesion/replicate --params best.toml")  # fmt: skip
    return write_parameters(plan.out / "best.toml", result.best_parameters, source=source,
                            fit=fit, comment=comment)  # fmt: skip


def report_text(ds: xr.Dataset) -> str:
    """The fit's report as Markdown: the best candidate, each target met or not, the binding
    parameters and the conflicting pairs."""
    loss = ds["loss"].values
    g, c = np.unravel_index(int(np.nanargmin(loss)), loss.shape)
    names = [str(m) for m in ds["measure_name"].values]
    units = dict(zip(names, [str(u) for u in ds["units"].values], strict=True))
    measured = ds["measure"].values[g, c]
    lines = [
        f"# Fit: {ds.sizes['generation']} generations of {ds.sizes['candidate']} candidates "
        f"({ds.attrs.get('optimiser', '')}), seeds {ds.attrs.get('seeds', '')}, "
        f"{ds.attrs.get('physics', '')} physics",
        "",
        f"Best: generation {g}, candidate {c}, loss {loss[g, c]:.4g} (the first generation's "
        f"best: {np.nanmin(loss[0]):.4g}; step size now {float(ds['sigma'].values[-1]):.3g} of "
        "each range).",
        "",
        "| parameter | search range | default | best |",
        "|---|---|---|---|",
    ]
    for k, p in enumerate(ds["parameter"].values):
        lines.append(f"| `{p}` | [{float(ds['low'][k]):g}, {float(ds['high'][k]):g}] | "
                     f"{float(ds['default'][k]):g} | {float(ds['value'].values[g, c, k]):.4g} |")  # fmt: skip
    lines += ["", "| target | kind | target | tolerance | best candidate | excess | met |",
              "|---|---|---|---|---|---|---|"]  # fmt: skip
    for t, name in enumerate(ds["target"].values):
        measure = str(ds["target_measure"].values[t])
        value = measured[names.index(measure)]
        e = float(ds["excess"].values[g, c, t])
        lines.append(
            f"| {name} | {ds['kind'].values[t]} | "
            f"{_measure_text(float(ds['target_value'][t]), units[measure])} | "
            f"{float(ds['tolerance'][t]):g} | {_measure_text(float(value), units[measure])} | "
            f"{e:.3g} | {'yes' if e == 0 else 'no'} |"
        )
    edges = at_edges(ds)
    lines += ["", "Parameters of the best candidate at an end of their range: "
              + (", ".join(f"`{p}` ({side})" for p, side in edges) or "none") + "."]  # fmt: skip
    binds = binding(ds)
    if binds:
        lines += ["", "What moves each unmet target (Spearman's rho of the parameter with the "
                  "target's excess over all candidates; negative: a larger value helps) and "
                  "whether the range binds (the best candidate at the end that would help):",
                  "", "| target | parameter | rho | the range binds |", "|---|---|---|---|"]  # fmt: skip
        for b in binds:
            lines.append(f"| {b.target} | `{b.parameter}` | {b.rho:+.2f} | "
                         f"{'yes' if b.at_edge else 'no'} |")  # fmt: skip
    found = conflicts(ds)
    lines += ["", f"Conflicting targets (no candidate meets both; {len(found)} pairs): the "
              "smaller of the two excesses' maximum over candidates, the best compromise."]  # fmt: skip
    if found:
        lines += ["", "| targets | best compromise (larger excess) | front points |",
                  "|---|---|---|"]  # fmt: skip
        for f in found:
            lines.append(f"| {f.first} / {f.second} | {f.gap:.3g} | {len(f.front)} |")
    return "\n".join(lines) + "\n"


def write_report(result, plan) -> Path:
    """``report.md``: :func:`report_text`, atomically."""
    path = plan.out / "report.md"
    with atomic_path(path) as tmp:
        tmp.write_text(report_text(result.history))
    return path


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt

    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", dpi=110)
    finally:
        plt.close(fig)
    return path


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_convergence(ds: xr.Dataset, path) -> Path:
    """Convergence: every candidate's loss, the generation's median and the best so far (log
    scale), the step size, and the best-so-far candidate's excess on each target."""
    plt = _pyplot()
    gens = ds["generation"].values
    loss = ds["loss"].values
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), layout="constrained")
    ax = axes[0]
    floor = 1e-3
    for k in range(loss.shape[1]):
        ax.scatter(gens, np.maximum(loss[:, k], floor), s=6, color="0.7", zorder=1)
    ax.plot(gens, np.maximum(np.nanmedian(loss, axis=1), floor), color="C0", label="median")
    ax.plot(gens, np.maximum(ds["best_loss"].values, floor), color="C3", label="best so far")
    ax.set(yscale="log", xlabel="generation", ylabel="loss", title="loss per candidate")
    ax.legend()
    axes[1].plot(gens, ds["sigma"].values, color="C2")
    axes[1].set(yscale="log", xlabel="generation", ylabel="step size (unit cube)",
                title="CMA-ES step size")  # fmt: skip
    best_index = [np.unravel_index(int(np.nanargmin(loss[: g + 1])), loss[: g + 1].shape)
                  for g in range(len(gens))]  # fmt: skip
    excess = np.array([ds["excess"].values[g, c] for g, c in best_index])
    ax = axes[2]
    for t, name in enumerate(ds["target"].values):
        ax.plot(gens, excess[:, t], label=str(name), color=f"C{t % 10}",
                linestyle="-" if t < 10 else "--")  # fmt: skip
    ax.set(xlabel="generation", ylabel="excess (tolerances)",
           title="the best candidate's excess per target")  # fmt: skip
    ax.legend(fontsize="x-small", ncols=2)
    fig.suptitle(f"neurorat fit: {ds.attrs.get('optimiser', '')}, seeds {ds.attrs.get('seeds')}")
    return _save(fig, Path(path))


def plot_tradeoffs(ds: xr.Dataset, path, pairs: int = MAX_PAIRS) -> Path:
    """The trade-off of each conflicting pair of targets (at most ``pairs``, closest first):
    every candidate's two measures (coloured by generation), their front, the region each target
    accepts and the best candidate. Without a conflict, one panel says so."""
    plt = _pyplot()
    found = conflicts(ds)[:pairs]
    n = max(1, len(found))
    cols = min(3, n)
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 4.4 * rows), squeeze=False,
                             layout="constrained")  # fmt: skip
    names = [str(m) for m in ds["measure_name"].values]
    measured = _flat(ds, "measure")
    generation = np.repeat(ds["generation"].values, ds.sizes["candidate"])
    loss = ds["loss"].values
    g, c = np.unravel_index(int(np.nanargmin(loss)), loss.shape)
    best = g * ds.sizes["candidate"] + c
    targets = [str(t) for t in ds["target"].values]
    if not found:
        axes[0, 0].text(0.5, 0.5, "no two targets conflict\nover the candidates evaluated",
                        ha="center", va="center")  # fmt: skip
        axes[0, 0].set_axis_off()
    for ax, f in zip(axes.flat, found, strict=False):
        xs = []
        for name in (f.first, f.second):
            t = targets.index(name)
            xs.append((t, names.index(str(ds["target_measure"].values[t]))))
        (ta, ma), (tb, mb) = xs
        x, y = measured[:, ma], measured[:, mb]
        sc = ax.scatter(x, y, c=generation, s=10, cmap="viridis", zorder=2)
        points = np.array(f.front)
        ax.plot(x[points], y[points], color="C3", marker="o", markersize=4, zorder=3,
                label="front")  # fmt: skip
        ax.scatter([x[best]], [y[best]], marker="*", s=160, color="C1", zorder=4, label="best")
        for t, axis in ((ta, "x"), (tb, "y")):
            _accepted(ax, ds, t, axis)
        ax.set(xlabel=f.first, ylabel=f.second,
               title=f"best compromise: excess {f.gap:.2g}")  # fmt: skip
        ax.legend(fontsize="small")
        fig.colorbar(sc, ax=ax, label="generation")
    for ax in axes.flat[len(found) or 1 :]:
        ax.set_visible(False)
    fig.suptitle("targets that conflict: every candidate's two measures; shaded, what each "
                 "target accepts")  # fmt: skip
    return _save(fig, Path(path))


def _accepted(ax, ds, t: int, axis: str) -> None:
    """Shade what target ``t`` accepts along ``axis``."""
    value, tol = float(ds["target_value"][t]), float(ds["tolerance"][t])
    kind = str(ds["kind"].values[t])
    lo, hi = {"within": (value - tol, value + tol), "at_least": (value, math.inf),
              "at_most": (-math.inf, value)}[kind]  # fmt: skip
    span = ax.axvspan if axis == "x" else ax.axhspan
    limits = ax.get_xlim() if axis == "x" else ax.get_ylim()
    span(max(lo, min(limits[0], value - tol)), min(hi, max(limits[1], value + tol)),
         color="C2", alpha=0.12, zorder=0)  # fmt: skip
    (ax.axvline if axis == "x" else ax.axhline)(value, color="C2", linewidth=1)
