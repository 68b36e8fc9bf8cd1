"""A plus-maze lesion study: intact rats against rats without an amygdala or without the
hippocampal place cells, on the kinematic backend, every run in vmapped batches.

Uses :func:`neurorat.studies.study`, which writes ``study.nc`` (dims ``condition`` x ``seed``,
one variable per metric; see ``docs/recordings.md`` and ``docs/lesions.md``) and can resume.

    python examples/plus_maze_lesion_study.py --out out/plus_maze_study        # 3 x 8 rats
    python examples/plus_maze_lesion_study.py --small --out /tmp/pm_study      # tests: tiny
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

CONDITIONS = {"sham": "sham", "no-amygdala": "amygdala", "no-place-cells": "place_cells"}


def main(argv=None):
    """Run the study and plot clean selection in recall per group; returns the Dataset."""
    from neurorat.runtime import TqdmProgressMeter
    from neurorat.studies import study

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--small", action="store_true", default=bool(os.environ.get("SMALL")))
    parser.add_argument("--out", type=Path, default=Path("out/plus_maze_study"))
    args = parser.parse_args(argv)
    from neurorat import enable_compilation_cache

    enable_compilation_cache()  # a second run skips most compiling ($NEURORAT_JAX_CACHE)
    seeds = 2 if args.small else 8
    options = {"pretraining": 60, "training": 60, "recall": 60} if args.small else None

    ds = study(
        "plus_maze",
        CONDITIONS,
        seeds,
        physics="kinematic",
        out=args.out,
        batch_size=8,
        meter=None if args.small else TqdmProgressMeter(),
        protocol_options=options,
    )
    metrics = [v for v in ds.data_vars if set(ds[v].dims) == {"condition", "seed"}]
    print(f"study: {ds.sizes['condition']} groups x {ds.sizes['seed']} rats; metrics: {metrics}")
    metric = "clean_selection_recall" if "clean_selection_recall" in ds else metrics[0]
    summary = ds[metric].mean("seed")
    for condition, value in summary.to_series().items():
        print(f"{condition:<16} mean {metric} = {value:.3f}")

    fig, ax = plt.subplots(figsize=(5, 3), layout="constrained")
    for i, condition in enumerate(ds.condition.values):
        values = ds[metric].sel(condition=condition).values
        ax.plot([i] * len(values), values, "o", alpha=0.6)
    ax.set_xticks(range(ds.sizes["condition"]), [str(c) for c in ds.condition.values])
    ax.set_ylabel(ds[metric].attrs.get("long_name", metric))
    fig.savefig(args.out / "study.png", dpi=120)
    plt.close(fig)
    print(f"wrote {args.out / 'study.nc'} and {args.out / 'study.png'}")
    return ds


if __name__ == "__main__":
    main()
