"""Benchmark: one generation of ``neurorat fit`` (16 candidates x 32 rats, kinematic) against a
single plus-maze study of the same lanes, in the same process.

Run with ``python benchmarks/bench_fit.py [--steps-per-stage N] [--candidates 16] [--rats 32]
[--batch-size 64] [--koene]``. The full protocol is 10,250 control steps per run;
``--steps-per-stage N`` uses N steps in each stage for a quicker measurement.

By default the fit's targets need the intact rats only (one target, ``clean_selection_recall``),
so a generation is exactly candidates x rats runs; ``--koene`` uses the paper's target file,
whose amygdala targets add an amygdala-lesioned copy of every rat (twice the lanes, both ways).

First one batch of the study warms the compiled program up (the program is the same for every
candidate: their parameters are traced values). Then, timed: the study alone (``plan_study`` +
``run_study`` of the generation's conditions), and one generation of the fit (asking CMA-ES,
the same study, the measures, the loss and every output written). Prints both wall times, the
fit's time per generation and the ratio fit / study: what the fit's own work costs on top of
the runs.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

SHAM_TARGET = """
[[targets]]
measure = "clean_selection_recall"
target = 0.983
tolerance = 0.05
source = "while after training this was increased to 98.3% of the test phase duration"
"""


def main() -> None:
    """Parse the options, time the study and the generation, print the comparison."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps-per-stage", type=int, default=None,
                        help="control steps per stage (default: the paper's 3000/3500/3750)")  # fmt: skip
    parser.add_argument("--candidates", type=int, default=16)
    parser.add_argument("--rats", type=int, default=32)
    parser.add_argument("--batch-size", type=int, default=64)
    parser.add_argument("--koene", action="store_true", help="the paper's targets (2 groups)")
    args = parser.parse_args()

    import numpy as np

    from neurorat.environments.constants import STAGES
    from neurorat.experiments.plus_maze.experiment import PlusMazeProtocol
    from neurorat.fit.search import _conditions, plan_fit, run_fit
    from neurorat.runtime.cache import enable_compilation_cache
    from neurorat.studies import plan_study, run_study

    enable_compilation_cache()
    options = dict.fromkeys(STAGES, args.steps_per_stage) if args.steps_per_stage else {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        targets = None
        if not args.koene:
            targets = tmp / "sham.toml"
            targets.write_text(SHAM_TARGET)
        plan = plan_fit(targets, tmp / "fit", population=args.candidates, generations=1,
                        seeds=range(args.rats), batch_size=args.batch_size,
                        protocol_options=options)  # fmt: skip
        steps = PlusMazeProtocol(**options).total
        print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, load "
              f"{os.getloadavg()[0]:.2f}; one generation: {args.candidates} candidates x "
              f"{len(plan.groups)} groups ({', '.join(plan.groups)}) x {args.rats} rats = "
              f"{plan.runs_per_generation} runs of {steps} control steps (kinematic), batches "
              f"of {args.batch_size}")  # fmt: skip

        # distinct candidates (a study runs each distinct condition once), as CMA-ES asks them
        points = np.random.default_rng(0).uniform(0.2, 0.8, (args.candidates, plan.space.dimension))
        conditions = _conditions(plan.space, points, plan.groups)
        t0 = time.perf_counter()
        warm = plan_study("plus_maze", conditions, list(range(args.rats)), "kinematic",
                          batch_size=args.batch_size, protocol_options=options)  # fmt: skip
        first = {"warm": "sham"}  # one batch: the same program (parameters are traced values)
        run_study(plan_study("plus_maze", first, list(range(args.batch_size)), "kinematic",
                             batch_size=args.batch_size, protocol_options=options))  # fmt: skip
        print(f"warm-up (compile + one batch):      {time.perf_counter() - t0:8.1f} s")

        t0 = time.perf_counter()
        run_study(warm)
        t_study = time.perf_counter() - t0
        t0 = time.perf_counter()
        run_fit(plan)
        t_fit = time.perf_counter() - t0
    runs = plan.runs_per_generation
    print(f"single study of the same lanes:     {t_study:8.1f} s  "
          f"{runs * steps / t_study:10.0f} rat-steps/s")  # fmt: skip
    print(f"one fit generation:                 {t_fit:8.1f} s  "
          f"{runs * steps / t_fit:10.0f} rat-steps/s")  # fmt: skip
    print(f"fit generation / study: {t_fit / t_study:.2f}x")


if __name__ == "__main__":
    main()
