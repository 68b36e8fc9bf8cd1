"""The place-cell spike maps of docs/spiking.md: one spiking rat (seed 5001, outside every range
used in development), a shortened protocol, and the spike rate maps (spikes/s) of its most
active place cells, with the peaks of the rate maps of the same cells for comparison.

    python docs/scripts/place_cell_spike_maps.py [--seed 5001] [--steps-per-stage 1000]
        [--neurons 50] [--cells 8] [--recording rat.nc] [--out docs/images/spiking_place_maps.png]

Prints, per drawn cell, its spike count, the peak of its spike map and where it lies, and the
peak of its rate map (times ``hippocampus.peak_rate``) and where that lies.
"""

from __future__ import annotations

import argparse
import os
import time

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402

from neurorat.analysis import rate_map  # noqa: E402
from neurorat.environments.maze import wall_segments  # noqa: E402
from neurorat.environments.protocol import maze_for_brain  # noqa: E402
from neurorat.experiments.plus_maze.experiment import (  # noqa: E402
    PlusMazeExperiment,
    PlusMazeProtocol,
)
from neurorat.plots import rate_maps  # noqa: E402

BIN, SIGMA = 0.05, 1.0  # the maps of `neurorat plot --kind rate-maps`


def main(seed, steps, neurons, cells, recording, out) -> None:
    protocol = PlusMazeProtocol(steps, steps, steps)
    parameters = {"brain.neurons": "lif", "brain.neurons_per_channel": neurons}
    exp = PlusMazeExperiment("kinematic", protocol, parameters=parameters)
    t0 = time.perf_counter()
    ds = exp.run(seed)
    print(f"seed {seed}: {protocol.total} control steps in {time.perf_counter() - t0:.0f} s "
          f"(load {os.getloadavg()[0]:.1f})")  # fmt: skip
    if recording:
        from neurorat.recordings.netcdf import save

        save(ds, recording)
    recruited = np.flatnonzero(ds.place_recruited_at.values >= 0)
    counts = ds.place_cells_spikes.isel(cell=recruited).sum("time").values
    top = recruited[np.argsort(-counts, kind="stable")[:cells]]
    spikes = ds.place_cells_spikes.isel(cell=top).assign_coords(cell=top)
    rates = ds.place_cells.isel(cell=top).assign_coords(cell=top)
    spike_maps = rate_map(spikes, ds.x, ds.y, bin_size=BIN, sigma=SIGMA, spikes=True)
    rate_maps_ = rate_map(rates, ds.x, ds.y, bin_size=BIN, sigma=SIGMA)
    peak_rate = float(exp.brain.params().hippocampus.peak_rate)
    print(f"{recruited.size} place cells recruited, {int(counts.sum())} spikes; peak_rate "
          f"{peak_rate:g} spikes/s")  # fmt: skip
    print("cell | spikes | spike map peak (spikes/s) at (x, y) | rate map peak x peak_rate at")
    for cell in top:
        s, r = spike_maps.sel(cell=cell), rate_maps_.sel(cell=cell)
        ps, pr = s.argmax(...), r.argmax(...)
        print(f"{cell} | {int(spikes.sel(cell=cell).sum())} | {float(s.max()):.1f} at "
              f"({float(s.x[ps['x']]):+.3f}, {float(s.y[ps['y']]):+.3f}) | "
              f"{peak_rate * float(r.max()):.1f} at ({float(r.x[pr['x']]):+.3f}, "
              f"{float(r.y[pr['y']]):+.3f})")  # fmt: skip
    walls = [np.array([a, b], float)[:, :2] for a, b in wall_segments(maze_for_brain())]
    fig, _ = rate_maps(spike_maps, maze=walls, ncols=4)
    fig.suptitle(
        f"place-cell spikes of a spiking rat (seed {seed}, {neurons} neurons per channel, "
        f"{protocol.total} control steps): spike rate maps of the {len(top)} most active cells"
    )
    fig.savefig(out, dpi=90)
    print(f"wrote {out}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=5001)
    parser.add_argument("--steps-per-stage", type=int, default=1000)
    parser.add_argument("--neurons", type=int, default=50, help="neurons per channel")
    parser.add_argument("--cells", type=int, default=8, help="cells to draw")
    parser.add_argument("--recording", default=None, help="also save the recording here")
    parser.add_argument("--out", default="docs/images/spiking_place_maps.png")
    a = parser.parse_args()
    main(a.seed, a.steps_per_stage, a.neurons, a.cells, a.recording, a.out)
