"""Benchmark: the standard 5 s selection experiment (dt = 1 ms, 6 channels) of the GPR (2001)
basal ganglia, neurorat (jitted ``lax.scan``) against a plain-NumPy loop of the same equations.

Run with ``python benchmarks/bench_basal_ganglia.py [--batch 1024] [--repeats 3]``. Prints, for
one circuit and for a vmapped batch of circuits (one dopamine level each), the compile time, the
best run time, steps/s (and channel-steps/s for the batch) and the speed-up over NumPy.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import time

import jax
import jax.numpy as jnp
import numpy as np

from neurorat.circuits import basal_ganglia, compile_circuit
from neurorat.experiments.selection import standard_experiment, standard_schedule

DT = 0.001
N_CHANNELS = 6
EPS = np.array([0.2, 0.2, -0.25, -0.2, -0.2])  # d1, d2, stn, gpe, gpi (Gurney et al. 2001)


def numpy_run(salience: np.ndarray, dopamine: np.ndarray, dt=DT, tau=0.04) -> np.ndarray:
    """Plain-NumPy GPR (2001) with the exact update; ``dopamine`` of shape (batch,), salience
    (time, channel). Returns GPi output (time, batch, channel)."""
    batch, n = dopamine.shape[0], salience.shape[1]
    a = np.zeros((5, batch, n), np.float32)
    lam = dopamine[:, None].astype(np.float32)
    decay = np.float32(np.exp(-dt / tau))
    eps = EPS.astype(np.float32)[:, None, None]
    out = np.empty((salience.shape[0], batch, n), np.float32)
    u = np.empty_like(a)
    for t, c in enumerate(salience):
        y = np.clip(a - eps, 0.0, 1.0)
        stn_sum = y[2].sum(axis=-1, keepdims=True)
        u[0] = c * (1 + lam)
        u[1] = c * (1 - lam)
        u[2] = c - y[3]
        u[3] = 0.9 * stn_sum - y[1]
        u[4] = 0.9 * stn_sum - 0.3 * y[3] - y[0]
        a = (a - u) * decay + u
        out[t] = np.clip(a[4] - eps[4], 0.0, 1.0)
    return out


def best_of(fn, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def neurorat_runner(circuit, salience, batch=None):
    """A jitted scan of the compiled step (vmapped over dopamine levels when ``batch``)."""
    compiled = compile_circuit(circuit, DT)
    step = compiled.step
    xs = {"salience": jnp.asarray(salience)}

    def run(params):
        def body(state, x):
            state, out = step(params, state, x)
            return state, out["gpi"]

        return jax.lax.scan(body, compiled.initial_state(), xs)[1]

    base = compiled.params()
    if batch is None:
        return jax.jit(run), base
    levels = jnp.linspace(0.0, 1.0, batch)

    def with_levels(levels):
        return jax.vmap(lambda lam: run(dataclasses.replace(base, parameters={"dopamine": lam})))(
            levels
        )

    return jax.jit(with_levels), levels


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--batch", type=int, default=1024)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()

    salience, _ = standard_schedule(N_CHANNELS, DT)
    n_steps = salience.shape[0]
    circuit = basal_ganglia(N_CHANNELS)
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPU cores, "
        f"jax {jax.__version__} on {jax.devices()[0].platform}"
    )
    print(f"standard experiment: {n_steps} steps of {DT * 1e3:g} ms, {N_CHANNELS} channels\n")

    # --- one circuit
    fn, params = neurorat_runner(circuit, salience)
    start = time.perf_counter()
    compiled = fn.lower(params).compile()
    compile_single = time.perf_counter() - start
    t_jax = best_of(lambda: compiled(params).block_until_ready(), args.repeats)
    t_np = best_of(lambda: numpy_run(salience, np.array([0.2])), args.repeats)
    t_sim = best_of(lambda: standard_experiment(circuit=circuit), args.repeats)
    reference = numpy_run(salience, np.array([0.2]))[:, 0]
    error = float(np.max(np.abs(np.asarray(compiled(params)) - reference)))
    print("single circuit")
    print(f"  neurorat compile       {compile_single:8.3f} s")
    print(f"  neurorat jitted scan   {t_jax * 1e3:8.2f} ms  {n_steps / t_jax:12.0f} steps/s")
    print(f"  simulate() end to end  {t_sim * 1e3:8.2f} ms  (retrace + compile + xarray)")
    print(f"  numpy loop             {t_np * 1e3:8.2f} ms  {n_steps / t_np:12.0f} steps/s")
    print(f"  speed-up vs numpy      {t_np / t_jax:8.1f} x   (max |diff| {error:.1e})\n")

    # --- a batch of circuits, one dopamine level each
    b = args.batch
    fn, levels = neurorat_runner(circuit, salience, batch=b)
    start = time.perf_counter()
    compiled = fn.lower(levels).compile()
    compile_batch = time.perf_counter() - start
    t_jax = best_of(lambda: compiled(levels).block_until_ready(), args.repeats)
    levels_np = np.asarray(levels)
    t_np = best_of(lambda: numpy_run(salience, levels_np), max(1, args.repeats - 1))
    reference = numpy_run(salience, levels_np)
    error = float(np.max(np.abs(np.moveaxis(np.asarray(compiled(levels)), 0, 1) - reference)))
    cs = n_steps * b * N_CHANNELS
    print(f"batch of {b} circuits (vmapped over dopamine)")
    print(f"  neurorat compile       {compile_batch:8.3f} s")
    print(
        f"  neurorat vmapped scan  {t_jax * 1e3:8.1f} ms  {n_steps * b / t_jax:12.3g} "
        f"circuit-steps/s  {cs / t_jax:10.3g} channel-steps/s"
    )
    print(
        f"  numpy loop (batched)   {t_np * 1e3:8.1f} ms  {n_steps * b / t_np:12.3g} "
        f"circuit-steps/s  {cs / t_np:10.3g} channel-steps/s"
    )
    print(f"  speed-up vs numpy      {t_np / t_jax:8.1f} x   (max |diff| {error:.1e})")


if __name__ == "__main__":
    main()
