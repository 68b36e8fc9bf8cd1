"""Figures of docs/spiking.md: the spiking basal ganglia against the rate model.

``python benchmarks/spiking_convergence.py [--quick] [--out docs/images]`` runs the standard
five-phase experiment with the rate model (dt = 1 ms) and with the spiking model (dt = 0.1 ms)
for pool sizes 10 ... 1000 neurons per channel and several tuning seeds, and writes

- ``spiking_convergence.png``: the largest difference of the GPi phase means (last 200 ms of
  each phase, every channel) from the rate model against the pool size, per seed and their
  mean, with the first-order bound ``K eps(n)`` the tests use
  (:func:`neurorat.models.spiking_basal_ganglia.error_bound`);
- ``spiking_selection.png``: GPi of channels 1 and 2 over time, rate model and a 100-neuron
  spiking model, and a raster of the ten most active GPi neurons of channels 1 and 2.

It prints the numbers it plots. ``--quick`` uses fewer sizes and seeds (a smoke test).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from neurorat.experiments.selection.experiment import standard_experiment  # noqa: E402
from neurorat.experiments.selection.spiking import phase_means, spiking_experiment  # noqa: E402
from neurorat.models.gpr import basal_ganglia  # noqa: E402
from neurorat.models.spiking_basal_ganglia import SPIKING_DT, error_bound  # noqa: E402
from neurorat.runtime.simulation import simulate  # noqa: E402

SIZES = (10, 30, 100, 300, 1000)
SEEDS = (0, 1, 2)


def convergence(sizes, seeds):
    """``errors[size][seed]`` (largest |spiking - rate| of the GPi phase means) and
    ``bounds[size][seed]`` (``K eps(n)``)."""
    rate = phase_means(standard_experiment()).gpi
    errors, bounds = {}, {}
    for n in sizes:
        errors[n], bounds[n] = [], []
        for seed in seeds:
            circuit = basal_ganglia(neurons="lif", neurons_per_channel=n, seed=seed)
            ds = spiking_experiment(circuit=circuit, seed=seed)
            errors[n].append(float(np.abs(phase_means(ds).gpi - rate).max()))
            bounds[n].append(error_bound(circuit))
        print(f"n={n:5d}  max error {np.round(errors[n], 4)}  bound {np.round(bounds[n], 4)}")
    return errors, bounds


def plot_convergence(errors, bounds, path):
    sizes = np.array(sorted(errors))
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for i in range(len(next(iter(errors.values())))):
        ax.plot(sizes, [errors[n][i] for n in sizes], "o", color="0.6", ms=4,
                label="one tuning seed" if i == 0 else None)  # fmt: skip
    ax.plot(sizes, [np.mean(errors[n]) for n in sizes], "-o", color="C0", label="mean")
    ax.plot(sizes, [np.mean(bounds[n]) for n in sizes], "--", color="C3",
            label=r"bound $K\,\varepsilon(n)$")  # fmt: skip
    ax.set(xscale="log", yscale="log", xlabel="neurons per channel",
           ylabel="largest |GPi spiking - rate|\n(phase means, last 200 ms)",
           title="Spiking GPi converges to the rate model")  # fmt: skip
    ax.legend(frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_selection(path, n=100, seed=0):
    rate = standard_experiment()
    circuit = basal_ganglia(neurons="lif", neurons_per_channel=n, seed=seed)
    spiking = spiking_experiment(circuit=circuit, seed=seed)
    salience, _ = _schedule()
    spikes = simulate(circuit, {"salience": salience}, SPIKING_DT, recording=["gpi_spikes"])
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 5), sharex=True,
                                      gridspec_kw={"height_ratios": [2, 1]})  # fmt: skip
    for channel, color in ((1, "C0"), (2, "C1")):
        top.plot(rate.time, rate.gpi.sel(channel=channel), color=color, lw=2, alpha=0.5,
                 label=f"rate, channel {channel}")  # fmt: skip
        top.plot(spiking.time, spiking.gpi.sel(channel=channel), color=color, lw=0.6,
                 label=f"spiking ({n}/channel), channel {channel}")  # fmt: skip
    top.set(ylabel="GPi output", title="Standard selection experiment")
    top.legend(frameon=False, fontsize=7, ncol=2)
    row = 0
    for channel in (1, 2):  # the ten neurons of each channel that fire most
        trains = spikes.gpi_spikes.sel(channel=channel).values
        for neuron in np.argsort(-trains.sum(axis=0))[:10]:
            times = spikes.time.values[trains[:, neuron] > 0]
            bottom.vlines(times, row + 0.1, row + 0.9, color=f"C{channel - 1}", lw=0.3)
            row += 1
    bottom.set(xlabel="time (s)", ylabel="GPi neurons\n(ch. 1, ch. 2)", yticks=[])
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _schedule():
    from neurorat.experiments.selection.experiment import standard_schedule

    return standard_schedule(6, SPIKING_DT)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="sizes 10, 100 and one seed")
    parser.add_argument("--out", type=Path, default=Path("docs/images"), help="figure folder")
    args = parser.parse_args(argv)
    sizes, seeds = ((10, 100), (0,)) if args.quick else (SIZES, SEEDS)
    args.out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    errors, bounds = convergence(sizes, seeds)
    plot_convergence(errors, bounds, args.out / "spiking_convergence.png")
    plot_selection(args.out / "spiking_selection.png")
    print(f"wrote {args.out}/spiking_convergence.png and spiking_selection.png "
          f"in {time.perf_counter() - start:.0f} s")  # fmt: skip


if __name__ == "__main__":
    main()
