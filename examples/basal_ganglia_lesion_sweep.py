"""Sweep STN gain and dopamine level in the GPR basal ganglia as one vmapped run each, and plot
the selection efficiency of the two competing channels.

The standard five-phase experiment (Gurney, Prescott & Redgrave 2001 part II) is run under
every condition at once; efficiency ``e = 1 - y_gpi / y_rest`` (Prescott et al. 2006) of
channels 1 and 2 is read in phase 3 (c1 = 0.4, c2 = 0.6), where channel 2 should win.

    python examples/basal_ganglia_lesion_sweep.py --out out/bg_sweep
    python examples/basal_ganglia_lesion_sweep.py --small --out /tmp/bg_sweep   # tests
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import neurorat as nr  # noqa: E402
from neurorat.analysis.selection import efficiency, resting_level  # noqa: E402
from neurorat.experiments.selection.experiment import standard_schedule  # noqa: E402
from neurorat.models.gpr import basal_ganglia  # noqa: E402


def sweep(levels, kind: str, phase_duration: float, dt: float = 0.001):
    """Efficiency of channels 1, 2 in phase 3 for each level of ``kind`` (``"stn"`` gain or
    ``"dopamine"``), all levels in one vmapped simulation."""
    bg = basal_ganglia(6)
    salience, phase = standard_schedule(6, dt=dt, phase_duration=phase_duration)
    conditions = {f"{kind}={v:g}": f"{kind}={v:g}" for v in levels}
    ds = nr.simulate(bg, {"salience": salience}, dt=dt, conditions=conditions, recording=["gpi"])
    ds = ds.assign_coords(phase=("time", phase))
    rest = resting_level(ds.gpi)
    end_of_phase3 = ds.gpi.isel(time=np.nonzero(phase == 3)[0][-1])
    return efficiency(end_of_phase3, rest).sel(channel=[1, 2])


def main(argv=None) -> dict:
    """Run both sweeps, write ``efficiency.png``; returns the efficiencies per condition."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--small", action="store_true", default=bool(os.environ.get("SMALL")))
    parser.add_argument("--out", type=Path, default=Path("out/bg_sweep"))
    args = parser.parse_args(argv)
    from neurorat import enable_compilation_cache

    enable_compilation_cache()  # a second run skips most compiling ($NEURORAT_JAX_CACHE)
    n, phase_duration = (4, 0.3) if args.small else (11, 1.0)
    args.out.mkdir(parents=True, exist_ok=True)

    results = {}
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2), layout="constrained", sharey=True)
    for ax, kind, levels in zip(
        axes,
        ("stn", "dopamine"),
        (np.linspace(0.0, 1.0, n), np.linspace(0.0, 1.0, n)),
        strict=True,
    ):
        eff = sweep(levels, kind, phase_duration)
        for channel, label in ((1, "channel 1 (c = 0.4)"), (2, "channel 2 (c = 0.6)")):
            ax.plot(levels, eff.sel(channel=channel).values, "o-", label=label)
        ax.set_xlabel("STN gain kept" if kind == "stn" else "dopamine level lambda")
        ax.set_title(f"{kind} sweep: phase 3")
        results[kind] = {str(c): eff.sel(condition=c).values.tolist() for c in eff.condition.values}
    axes[0].set_ylabel("selection efficiency")
    axes[0].legend(fontsize=8)
    fig.savefig(args.out / "efficiency.png", dpi=120)
    plt.close(fig)
    for table in results.values():
        for condition, (e1, e2) in table.items():
            print(f"{condition:<16} efficiency c1 {e1:.2f}  c2 {e2:.2f}")
    print(f"wrote {args.out / 'efficiency.png'}")
    return results


if __name__ == "__main__":
    main()
