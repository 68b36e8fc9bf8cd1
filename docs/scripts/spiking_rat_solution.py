"""The spiking rat's task solution rate next to the rate-coded rat's (docs/spiking.md): the
paper's whole protocol, kinematic physics, sham, on seeds not used in development; a rat
solves the task when its first recall trial is complete and in descending order of reward.

    python docs/scripts/spiking_rat_solution.py [--neurons 20] [--first 3000] [--seeds 10]
        [--batch 5] [--out solution.json]

Prints each rat's first recall order and the solution rates with 95% Wilson intervals
(``scipy.stats.binomtest(...).proportion_ci(method="wilson")``); ``--out`` keeps them as JSON.
The spiking rats run in batches of ``--batch`` (each batch writes the JSON, so a long run can be
read while it goes on).
"""

from __future__ import annotations

import argparse
import json
import time

from scipy.stats import binomtest

from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment
from neurorat.experiments.plus_maze.metrics import is_descending, plus_maze_metrics


def first_recall(ds, seeds) -> dict:
    """Seed -> first recall order and whether it solves the task."""
    out = {}
    for s in seeds:
        order = plus_maze_metrics(ds.sel(condition=ds.condition.values[0], seed=s))["recall_order"]
        out[str(s)] = {"recall_order": order, "solved": bool(is_descending(order))}
    return out


def rate_with_ci(runs: dict) -> str:
    k, n = sum(r["solved"] for r in runs.values()), len(runs)
    ci = binomtest(k, n).proportion_ci(method="wilson")
    return f"{k}/{n} = {k / n:.2f} (95% CI {ci.low:.2f}-{ci.high:.2f})"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--neurons", type=int, default=20, help="LIF neurons per channel")
    parser.add_argument("--first", type=int, default=3000, help="first seed")
    parser.add_argument("--seeds", type=int, default=10, help="how many seeds")
    parser.add_argument("--batch", type=int, default=5, help="spiking rats per batch")
    parser.add_argument("--out", default=None, help="JSON file for the results")
    args = parser.parse_args(argv)
    seeds = list(range(args.first, args.first + args.seeds))
    results = {"neurons_per_channel": args.neurons, "seeds": seeds, "seconds": {}}

    def keep():
        if args.out:
            with open(args.out, "w") as f:
                json.dump(results, f, indent=1)

    start = time.perf_counter()
    results["rate"] = first_recall(PlusMazeExperiment("kinematic").run_batch(seeds, [None]), seeds)
    results["seconds"]["rate"] = time.perf_counter() - start
    keep()
    spiking = PlusMazeExperiment(
        "kinematic",
        parameters={"brain.neurons": "lif", "brain.neurons_per_channel": args.neurons},
    )
    results["lif"] = {}
    for i in range(0, len(seeds), args.batch):
        batch, start = seeds[i : i + args.batch], time.perf_counter()
        results["lif"] |= first_recall(spiking.run_batch(batch, [None]), batch)
        results["seconds"][f"lif {batch[0]}-{batch[-1]}"] = time.perf_counter() - start
        keep()
    for kind in ("rate", "lif"):
        orders = {s: r["recall_order"] for s, r in results[kind].items()}
        print(f"{kind}: {rate_with_ci(results[kind])}; first recall orders {orders}")


if __name__ == "__main__":
    main()
