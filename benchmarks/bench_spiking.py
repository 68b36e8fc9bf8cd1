"""Benchmark: the spiking basal ganglia's selection experiment against the rate model's, in the
same process.

Run with ``python benchmarks/bench_spiking.py [--quick] [--neurons 100] [--batch 16]
[--repeats 3]``. The standard 5 s experiment (6 channels, ``gpr2001``): the rate model at
dt = 1 ms (5000 steps) and the spiking model (``basal_ganglia(neurons="lif")``) at dt = 0.1 ms
(50,000 steps), each as a jitted ``lax.scan`` of the compiled step recording GPi, one circuit and
a vmapped batch (one dopamine level per circuit), then ``simulate()``-level experiments
(:func:`~neurorat.experiments.selection.spiking.spiking_experiment`, the 11 x 11 sweep with 1 s
holds), and the rat: a plus-maze batch (``--rat-seeds`` seeds, ``--rat-steps`` control steps
per stage, kinematic physics) with the rate brain and with the spiking one
(``brain.neurons=lif``, ``--rat-neurons`` per channel, the circuit at 0.1 ms: 500 circuit steps
per 50 ms control step against the rate brain's 5). Prints compile and best run times, steps/s,
neuron-steps/s and the ratio spiking / rate (how many times longer the spiking run takes).
``--quick``: 1 repeat, a batch of 4, a 3 x 3 sweep, 20 control steps per stage.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import time

import jax
import jax.numpy as jnp

from neurorat.circuits import compile_circuit
from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment, PlusMazeProtocol
from neurorat.experiments.selection.experiment import (
    efficiency_sweep,
    standard_experiment,
    standard_schedule,
)
from neurorat.experiments.selection.spiking import spiking_experiment, spiking_sweep
from neurorat.models.gpr import basal_ganglia
from neurorat.models.spiking_basal_ganglia import SPIKING_DT

RATE_DT = 0.001
N_CHANNELS = 6
N_NUCLEI = 5


def best_of(fn, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def runner(circuit, dt, batch=None):
    """A jitted scan of the compiled step recording GPi (vmapped over ``batch`` dopamine
    levels when given); returns ``(compiled function, its argument)``."""
    compiled = compile_circuit(circuit, dt)
    salience, _ = standard_schedule(N_CHANNELS, dt)
    xs = {"salience": jnp.asarray(salience)}

    def run(params):
        def body(state, x):
            state, out = compiled.step(params, state, x)
            return state, out["gpi"]

        return jax.lax.scan(body, compiled.initial_state(), xs)[1]

    base = compiled.params()
    if batch is None:
        fn, arg = jax.jit(run), base
    else:
        levels = jnp.linspace(0.0, 1.0, batch)
        fn = jax.jit(
            jax.vmap(lambda lam: run(dataclasses.replace(base, parameters={"dopamine": lam})))
        )
        arg = levels
    start = time.perf_counter()
    fn = fn.lower(arg).compile()
    return fn, arg, time.perf_counter() - start, salience.shape[0]


def rat_times(neurons: int, steps: int, seeds: int, repeats: int):
    """Best run time (s) of a plus-maze batch with the rate brain and with the spiking brain,
    each compiled first (the first call), and the spiking brain's neuron count."""
    protocol = PlusMazeProtocol(steps, steps, steps)
    spiking = {"brain.neurons": "lif", "brain.neurons_per_channel": neurons}
    out = {}
    for kind, parameters in (("rate", None), ("spiking", spiking)):
        experiment = PlusMazeExperiment("kinematic", protocol, parameters=parameters)
        start = time.perf_counter()
        experiment.run_batch(list(range(seeds)), [None])
        first = time.perf_counter() - start
        run = best_of(lambda e=experiment: e.run_batch(list(range(seeds)), [None]), repeats)
        out[kind] = (first, run)
    pools = (4 + 9) * N_NUCLEI * neurons  # dorsal 4 and ventral 9 channels, 5 nuclei each
    return out, protocol.total, pools


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1 repeat, batch 4, 3 x 3 sweep")
    parser.add_argument("--neurons", type=int, default=100, help="neurons per channel")
    parser.add_argument("--batch", type=int, default=16, help="circuits in the vmapped batch")
    parser.add_argument("--repeats", type=int, default=3, help="best of this many runs")
    parser.add_argument("--rat-neurons", type=int, default=20,
                        help="neurons per channel of the spiking rat")  # fmt: skip
    parser.add_argument("--rat-steps", type=int, default=100,
                        help="control steps per stage of the rat's protocol")  # fmt: skip
    parser.add_argument("--rat-seeds", type=int, default=4, help="rats in the batch")
    args = parser.parse_args(argv)
    if args.quick:
        args.repeats, args.batch, args.rat_steps = 1, 4, 20
    sweep_step = 0.5 if args.quick else 0.1

    rate = basal_ganglia(N_CHANNELS)
    spiking = basal_ganglia(N_CHANNELS, neurons="lif", neurons_per_channel=args.neurons)
    neurons = N_NUCLEI * N_CHANNELS * args.neurons
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPU cores, "
        f"jax {jax.__version__} on {jax.devices()[0].platform}"
    )
    print(f"spiking: {args.neurons} LIF neurons per channel ({neurons} neurons), dt "
          f"{SPIKING_DT * 1e3:g} ms; rate: dt {RATE_DT * 1e3:g} ms\n")  # fmt: skip

    rows = []
    for label, batch in (("1 circuit", None), (f"{args.batch} circuits (vmap)", args.batch)):
        times = {}
        for kind, circuit, dt in (("rate", rate, RATE_DT), ("spiking", spiking, SPIKING_DT)):
            fn, arg, compile_time, steps = runner(circuit, dt, batch)
            run = best_of(lambda fn=fn, arg=arg: fn(arg).block_until_ready(), args.repeats)
            times[kind] = run
            lanes = batch or 1
            extra = (
                f"  {steps * lanes * neurons / run:9.3g} neuron-steps/s"
                if kind == "spiking"
                else ""
            )
            print(f"{label:<22} {kind:<8} compile {compile_time:6.2f} s  run {run * 1e3:9.1f} ms  "
                  f"{steps * lanes / run:9.3g} steps/s{extra}")  # fmt: skip
        rows.append((label, times["spiking"] / times["rate"]))

    experiments = (
        ("standard experiment", lambda: standard_experiment(circuit=rate),
         lambda: spiking_experiment(circuit=spiking)),
        (f"sweep, step {sweep_step:g}, 1 s holds",
         lambda: efficiency_sweep(step=sweep_step, duration=1.0, circuit=rate),
         lambda: spiking_sweep(step=sweep_step, duration=1.0, circuit=spiking)),
    )  # fmt: skip
    for label, run_rate, run_spiking in experiments:
        run_rate(), run_spiking()  # compile once
        t_rate = best_of(run_rate, args.repeats)
        t_spiking = best_of(run_spiking, args.repeats)
        print(f"{label:<34} rate {t_rate:7.3f} s  spiking {t_spiking:7.3f} s (second call)")
        rows.append((label, t_spiking / t_rate))
    rat, steps, pools = rat_times(args.rat_neurons, args.rat_steps, args.rat_seeds, args.repeats)
    label = f"rat, {args.rat_seeds} seeds x {steps} control steps"
    (c_rate, t_rate), (c_spiking, t_spiking) = rat["rate"], rat["spiking"]
    print(f"{label:<34} rate {t_rate:7.3f} s (first call {c_rate:.1f} s)  spiking "
          f"{t_spiking:7.3f} s (first call {c_spiking:.1f} s; {pools} LIF neurons, "
          f"{steps * args.rat_seeds / t_spiking:.3g} control steps/s)")  # fmt: skip
    rows.append((label, t_spiking / t_rate))
    print("\nspiking / rate (times longer):")
    for label, ratio in rows:
        print(f"  {label:<34} {ratio:8.1f} x")


if __name__ == "__main__":
    main()
