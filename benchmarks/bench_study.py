"""Benchmark: a 4-condition x 16-seed plus-maze lesion study (kinematic physics) as vmapped
batches, against the same 64 runs done one at a time in the same process.

Run with ``python benchmarks/bench_study.py [--steps-per-stage N] [--batch-size 16]``. The full
protocol is 10,250 control steps per run; ``--steps-per-stage N`` uses N steps in each of the
three stages for a quicker measurement. Prints, for both ways, the wall time (compile included),
the steady-state time (first batch / first run, which carries the compile, left out) and
rat-steps/s (one rat advanced by one control step), and the speed-up of the study.

``--sweep 1,64,1024`` measures instead the throughput of one vmapped batch of sham rats
(``PlusMazeExperiment.run_batch``, the recordings a study keeps) at each batch size: the
compile call, then the best of ``--repeats`` calls, in rat-steps/s and as a ratio to the first
size; ``--baseline`` adds, at each size, the same batch with its lane groups run one after
another on one core (``one-core``, as before the groups ran side by side) and on XLA's default
runtime (``default``: the closed loop not as one kernel, as before 2026-12-14), and the ratios. ``--device gpu`` runs
on a GPU (``benchmarks/run_all_gpu.sh``).
"""

from __future__ import annotations

import argparse
import os
import platform
import time

from neurorat.runtime.recording import Recording

CONDITIONS = {"sham": "sham", "amygdala": "amygdala", "hippocampus": "hippocampus",
              "stn=0.5": "stn=0.5"}  # fmt: skip


def main() -> None:
    """Parse the options, run both ways, print the comparison."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps-per-stage", type=int, default=None,
                        help="control steps per stage (default: the paper's 3000/3500/3750)")  # fmt: skip
    parser.add_argument("--seeds", type=int, default=16)
    parser.add_argument("--batch-size", type=int, default=16)
    parser.add_argument("--sweep", default=None, help="comma-separated batch sizes to sweep")
    parser.add_argument("--repeats", type=int, default=2, help="sweep: best of this many")
    parser.add_argument("--baseline", action="store_true",
                        help="sweep: also the default runtime, as a ratio")  # fmt: skip
    parser.add_argument("--device", default="cpu", help="JAX platform: cpu, gpu, ...")
    args = parser.parse_args()

    import jax

    jax.config.update("jax_platform_name", args.device)

    from neurorat.experiments.plus_maze.experiment import PlusMazeProtocol
    from neurorat.studies import batch, study
    from neurorat.studies.protocols import _plus_maze_experiment

    if args.steps_per_stage:
        options = dict.fromkeys(("pretraining", "training", "recall"), args.steps_per_stage)
    else:
        options = {}
    protocol = PlusMazeProtocol(**options)
    steps = protocol.total
    n_runs = len(CONDITIONS) * args.seeds
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs; "
          f"{len(CONDITIONS)} conditions x {args.seeds} seeds = {n_runs} runs of {steps} "
          f"control steps (kinematic)")  # fmt: skip

    if args.sweep:
        sweep(protocol, [int(b) for b in args.sweep.split(",")], args.repeats, args.baseline)
        return

    batch_times = []
    real = batch._run_batch

    def timed(*a, **k):
        t0 = time.perf_counter()
        out = real(*a, **k)
        batch_times.append(time.perf_counter() - t0)
        return out

    batch._run_batch = timed
    t0 = time.perf_counter()
    study("plus_maze", CONDITIONS, args.seeds, batch_size=args.batch_size,
          protocol_options=options)  # fmt: skip
    t_study = time.perf_counter() - t0
    batch._run_batch = real
    lanes = min(args.batch_size, n_runs)
    steady = sum(batch_times[1:])
    steady_runs = (len(batch_times) - 1) * lanes

    exp = _plus_maze_experiment("kinematic", tuple(sorted(
        {**options, **{k: v for k, v in vars(protocol).items() if k not in options}}.items())))  # fmt: skip
    run_times = []
    t0 = time.perf_counter()
    for lesion in CONDITIONS.values():
        for seed in range(args.seeds):
            t1 = time.perf_counter()
            exp.run(seed, lesion, recording=Recording(variables="metrics"))
            run_times.append(time.perf_counter() - t1)
    t_seq = time.perf_counter() - t0
    seq_steady = sum(run_times[1:])

    total = n_runs * steps
    print(f"study ({len(batch_times)} batches of {lanes}):  {t_study:8.1f} s  "
          f"{total / t_study:10.0f} rat-steps/s")  # fmt: skip
    if steady_runs:
        print(f"  steady state (batches 2..):     {steady:8.1f} s  "
              f"{steady_runs * steps / steady:10.0f} rat-steps/s")  # fmt: skip
    print(
        f"{n_runs} sequential single runs:      {t_seq:8.1f} s  {total / t_seq:10.0f} rat-steps/s"
    )
    print(f"  steady state (runs 2..):        {seq_steady:8.1f} s  "
          f"{(n_runs - 1) * steps / seq_steady:10.0f} rat-steps/s")  # fmt: skip
    print(f"speed-up of the study: {t_seq / t_study:.1f}x overall"
          + (f", {(steady_runs * steps / steady) / ((n_runs - 1) * steps / seq_steady):.1f}x "
             "steady state" if steady_runs else ""))  # fmt: skip


def sweep(protocol, sizes: list[int], repeats: int, baseline: bool = False) -> None:
    """Throughput of one vmapped batch of sham rats at each size (see the module docstring)."""
    import jax

    from neurorat.experiments import plus_maze
    from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment

    experiment = PlusMazeExperiment("kinematic", protocol=protocol)
    runtimes = {"study": experiment}
    if baseline:  # the groups on one core, and the loop on XLA's default runtime
        runtimes["one-core"] = experiment
        runtimes["default"] = PlusMazeExperiment("kinematic", protocol=protocol)
        runtimes["default"]._compiled[False] = runtimes["default"]._runner(False).default
    all_cores = plus_maze.cores
    steps = protocol.total
    print(f"device {jax.devices()[0].device_kind}; load {os.getloadavg()}")
    print(f"{'runtime':>8} {'rats':>7} {'compile s':>10} {'best s':>9} {'rat-steps/s':>12} "
          f"{'ratio':>7}")  # fmt: skip
    base = None
    for n in sizes:
        rates = {}
        for name, exp in runtimes.items():
            plus_maze.cores = (lambda: 1) if name == "one-core" else all_cores
            t0 = time.perf_counter()
            exp.run_batch(range(n), ["sham"])
            first = time.perf_counter() - t0
            best = float("inf")
            for r in range(repeats):
                t0 = time.perf_counter()
                exp.run_batch(range((r + 1) * n, (r + 2) * n), ["sham"])
                best = min(best, time.perf_counter() - t0)
            rates[name] = rate = n * steps / best
            base = base or rate
            print(f"{name:>8} {n:>7} {first - best:>10.1f} {best:>9.2f} {rate:>12.0f} "
                  f"{rate / base:>7.2f}", flush=True)  # fmt: skip
        plus_maze.cores = all_cores
        if baseline:
            print(f"  study / one-core at {n} rats: {rates['study'] / rates['one-core']:.2f}x; "
                  f"study / default: {rates['study'] / rates['default']:.2f}x")  # fmt: skip
    print(f"load {os.getloadavg()}")


if __name__ == "__main__":
    main()
