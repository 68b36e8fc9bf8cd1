"""Build a custom circuit, simulate it, lesion it and draw it.

A three-channel "mini basal ganglia": salience drives a striatum with lateral inhibition and a
subthalamic nucleus; the striatum inhibits the GPi focally, the STN excites it diffusely. The
most salient channel is selected by dis-inhibition of its GPi unit. Four lesion conditions run
as one vmapped program (``conditions=``); the circuit's description is written as JSON.

    python examples/custom_circuit.py --out out/custom_circuit          # 2 s runs
    python examples/custom_circuit.py --small --out /tmp/custom         # 0.2 s (tests)
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import neurorat as nr  # noqa: E402
from neurorat.populations import LeakyIntegrator, Ramp  # noqa: E402


def build() -> nr.Circuit:
    """The three-channel circuit of the tutorial (a builder; ``build().to_json()`` is its exact
    text form)."""
    c = nr.Circuit("mini basal ganglia")
    c.add_input("salience", 3, dim="channel", coords=["left", "ahead", "right"])
    for name, threshold, area in [
        ("striatum", 0.2, "striatum"),
        ("stn", -0.25, "subthalamus"),
        ("gpi", -0.2, "output"),
    ]:
        c.add_population(
            name, LeakyIntegrator(3, tau=0.02, output=Ramp(threshold)), area=area, dim="channel"
        )
    c.connect("salience", "striatum", 1.0)
    c.connect("salience", "stn", 1.0)
    c.connect("striatum", "striatum", -0.5, "all_but_self")
    c.connect("striatum", "gpi", -1.0)
    c.connect("stn", "gpi", 0.3, "all_to_all")
    return c


def main(argv=None) -> dict:
    """Run the example; returns the final GPi output of the selected channel per condition."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--small", action="store_true", default=bool(os.environ.get("SMALL")))
    parser.add_argument("--out", type=Path, default=Path("out/custom_circuit"))
    args = parser.parse_args(argv)
    from neurorat import enable_compilation_cache

    enable_compilation_cache()  # a second run skips most compiling ($NEURORAT_JAX_CACHE)
    duration = 0.2 if args.small else 2.0
    args.out.mkdir(parents=True, exist_ok=True)

    c = build()
    c.describe()
    lesions = ["sham", "stn", "striatum=0.5", "striatum->striatum"]
    ds = nr.simulate(
        c, {"salience": [0.3, 0.6, 0.2]}, dt=0.001, duration=duration, conditions=lesions
    )
    nr.save(ds, args.out / "custom_circuit.nc")

    fig, ax = plt.subplots(figsize=(6, 3), layout="constrained")
    ds.gpi.sel(channel="ahead").plot.line(x="time", hue="condition", ax=ax)
    ax.set_title("GPi output of the most salient channel")
    fig.savefig(args.out / "gpi.png", dpi=120)
    from neurorat.circuits import plot_circuit

    fig, _ = plot_circuit(c, lesion="stn")
    fig.savefig(args.out / "circuit.png", dpi=120)
    (args.out / "circuit.json").write_text(c.build().to_json(indent=1))  # exact, re-loadable
    plt.close("all")

    final = {
        str(k): float(v) for k, v in ds.gpi.sel(channel="ahead").isel(time=-1).to_series().items()
    }
    for condition, value in final.items():
        print(f"{condition:<20} GPi(ahead) = {value:.3f}")
    print(f"wrote custom_circuit.nc, gpi.png, circuit.png and circuit.json in {args.out}")
    return final


if __name__ == "__main__":
    main()
