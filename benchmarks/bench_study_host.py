"""Benchmark: a plus-maze study's host work per batch (kinematic physics), against its simulation.

Run with ``python benchmarks/bench_study_host.py [--steps-per-stage 1000] [--seeds 48]
[--batch-size 64[,128,...]] [--baseline]``. A warm-up study (16 seeds of the 4 conditions, which compiles
the batch) comes first; then a study of ``--seeds`` seeds (from 100) of the same 4 conditions in
batches of ``--batch-size`` is timed, in memory (a comma-separated list sweeps the sizes). ``PlusMazeExperiment.run_pairs`` (the
simulation) and each batch's run (``neurorat.studies.batch._run_batch``) are timed by wrapping
them, so the study's wall time splits into the simulation, the host work of each batch (each
lane's metrics, its recording) and the rest (the batches' assembly into the study). Printed: the
study's steady-state rat-steps/s (one rat advanced by one control step), each part in seconds
per batch, and the load (``os.getloadavg()``).

``--baseline`` also times the same study the way a study's batch worked before 2026-12-14, in
the same process and alternating with the current way (``--repeats`` each): each lane's
Dataset built (``PlusMazeExperiment.to_dataset``) and its metrics read from it; and prints the
ratio of the two. ``--device gpu`` runs on a GPU.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import platform
import time

CONDITIONS = {"sham": "sham", "amygdala": "amygdala", "hippocampus": "hippocampus",
              "stn=0.5": "stn=0.5"}  # fmt: skip


def dataset_run_batch(self, pairs, *, record: bool, meter=None) -> list[dict]:
    """``PlusMazeStudy.run_batch`` as before 2026-12-14: each lane's metrics from its own
    Dataset (the same numbers, ``tests/experiments/plus_maze/test_metric_arrays.py``)."""
    from neurorat.experiments.plus_maze.experiment import METRICS
    from neurorat.experiments.plus_maze.metrics import plus_maze_metrics
    from neurorat.lesion import Lesion
    from neurorat.runtime.recording import Recording
    from neurorat.studies.firing_rates import mean_firing_rates
    from neurorat.studies.protocols import _strip, flatten_plus_maze_metrics

    exp = self.experiment
    recording = Recording() if record else Recording(variables=METRICS)
    pairs = [(self.condition(Lesion.parse(lesion)), seed) for lesion, seed in pairs]
    records = exp.run_pairs(pairs, recording=recording, meter=meter, entries=self._entries)
    results = []
    for i, (lesion, seed) in enumerate(pairs):
        one = {k: v[i] for k, v in records.items()}
        ds = exp.to_dataset(one, seeds=[seed], lesions=[lesion], batched=False)
        metrics, extra = flatten_plus_maze_metrics(plus_maze_metrics(ds))
        if self.pools:
            metrics |= mean_firing_rates(ds, self.pools)
        recording = _strip(ds) if record else None
        results.append({"metrics": metrics, "extra": extra, "recording": recording})
    return results


@contextlib.contextmanager
def timed(owner, name: str, totals: dict):
    """Wrap ``owner.name`` so that each call's wall time adds to ``totals[name]``."""
    real = getattr(owner, name)

    def wrapper(*args, **kwargs):
        start = time.perf_counter()
        try:
            return real(*args, **kwargs)
        finally:
            totals[name] = totals.get(name, 0.0) + time.perf_counter() - start

    setattr(owner, name, wrapper)
    try:
        yield
    finally:
        setattr(owner, name, real)


def measure(seeds, options, batch_size, way) -> dict:
    """One timed study (``way``: ``"arrays"``, the current batch, or ``"dataset"``)."""
    from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment
    from neurorat.studies import batch, study
    from neurorat.studies.protocols import PlusMazeStudy

    totals: dict = {}
    real_run_batch = PlusMazeStudy.run_batch
    if way == "dataset":
        PlusMazeStudy.run_batch = dataset_run_batch
    try:
        with timed(PlusMazeExperiment, "run_pairs", totals), timed(batch, "_run_batch", totals):
            start = time.perf_counter()
            study("plus_maze", CONDITIONS, seeds, protocol_options=options,
                  batch_size=batch_size)  # fmt: skip
            wall = time.perf_counter() - start
    finally:
        PlusMazeStudy.run_batch = real_run_batch
    return {"wall": wall, **totals, "load": os.getloadavg()[0]}


def main() -> None:
    """Parse the options, warm up, time the study (and the baseline), print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps-per-stage", type=int, default=1000)
    parser.add_argument("--seeds", type=int, default=48)
    parser.add_argument("--batch-size", default="64", help="comma-separated sizes to sweep")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--baseline", action="store_true",
                        help="also each lane's Dataset, as before 2026-12-14")  # fmt: skip
    parser.add_argument("--device", default="cpu", help="JAX platform: cpu, gpu, ...")
    args = parser.parse_args()

    import jax

    jax.config.update("jax_platform_name", args.device)
    options = dict.fromkeys(("pretraining", "training", "recall"), args.steps_per_stage)
    for batch_size in [int(b) for b in args.batch_size.split(",")]:
        sweep_one(args, options, batch_size)


def sweep_one(args, options: dict, batch_size: int) -> None:
    """Warm up and time the study at one batch size (and the baseline), and print it."""
    import jax

    from neurorat.studies import study

    steps = 3 * args.steps_per_stage
    seeds = range(100, 100 + args.seeds)
    n_runs = len(CONDITIONS) * args.seeds
    batches = -(-n_runs // batch_size)
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"{jax.default_backend()}; {n_runs} runs of {steps} steps in {batches} batches of "
          f"{batch_size}")  # fmt: skip
    start = time.perf_counter()
    study("plus_maze", CONDITIONS, 16, protocol_options=options,
          batch_size=batch_size)  # fmt: skip
    print(f"warm-up study (compile included): {time.perf_counter() - start:.1f} s")
    ways = ["arrays", "dataset"] if args.baseline else ["arrays"]
    results = {way: [] for way in ways}
    for _ in range(args.repeats):
        for way in ways:
            r = measure(seeds, options, batch_size, way)
            results[way].append(r)
            host = r["_run_batch"] - r["run_pairs"]
            rest = r["wall"] - r["_run_batch"]
            print(f"{way:8s} {n_runs * steps / r['wall']:9,.0f} rat-steps/s; per batch: "
                  f"simulation {r['run_pairs'] / batches:.3f} s, host work "
                  f"{host / batches:.3f} s, assembly {rest / batches:.3f} s "
                  f"(load {r['load']:.2f})")  # fmt: skip
    if args.baseline:
        best = {w: min(r["wall"] for r in results[w]) for w in ways}
        print(f"study speed-up over each lane's Dataset (best of {args.repeats}): "
              f"{best['dataset'] / best['arrays']:.2f}x")  # fmt: skip


if __name__ == "__main__":
    main()
