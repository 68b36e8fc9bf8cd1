"""Benchmark: the standard 5 s selection experiment (dt = 1 ms, 6 channels) of the GPR (2001)
basal ganglia, neurorat against a plain-NumPy loop of the same equations.

    python benchmarks/bench_basal_ganglia.py [--batch 1,1024] [--record gpi,all] [--repeats 5]
                                             [--device cpu]

For each recording case (``gpi``: GPi's output at every step; ``all``: every nucleus) and each
batch size it times, in the same process:

- **neurorat**: the compiled chunk runner :func:`neurorat.simulate` uses
  (``compile_circuit(...).runner``), one circuit or a vmapped batch of circuits (one dopamine
  level each, as ``simulate(conditions=...)`` runs them);
- **NumPy** (the baseline): the same equations with the exact update in a loop over time,
  vectorised over the batch, recording the same populations;
- **lesioned** and **timed** (one circuit): the runner with a lesion without a time window
  (``stn=0.5``: its gains computed once per chunk) and with one (``stn=0.5@1:2``: every step),
  against the intact NumPy loop (the same equations);
- **bare scan** (a reference, not a target): the equations written out by hand in one
  ``lax.scan`` of a stacked ``(5, batch, channel)`` state.

It prints compile time, the best run time (the jitted runs: the best of 5 interleaved rounds of
``--repeats`` calls each, so that a burst of load on a shared machine meets every run alike;
NumPy: the best of ``--repeats`` calls), steps/s and the speed-up over NumPy, the target
(issue 13: 300x for one circuit, 10x for a batch of 1024) and ``simulate()`` end to end. The
machine load (``os.getloadavg``) is printed before and after: the machine may be shared, so
read the ratios, which are measured back to back.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import time

import numpy as np

DT = 0.001
N_CHANNELS = 6
NUCLEI = ("striatum_d1", "striatum_d2", "stn", "gpe", "gpi")
EPS = np.array([0.2, 0.2, -0.25, -0.2, -0.2])  # d1, d2, stn, gpe, gpi (Gurney et al. 2001)
TARGETS = {1: 300.0, 1024: 10.0}  # issue 13, target 4: speed-up over NumPy


def numpy_run(salience, dopamine, record=("gpi",), dt=DT, tau=0.04):
    """Plain-NumPy GPR (2001) with the exact update; ``dopamine`` of shape (batch,), salience
    (time, channel). Returns the outputs of the ``record``-ed nuclei, each (time, batch,
    channel)."""
    batch, n = dopamine.shape[0], salience.shape[1]
    a = np.zeros((5, batch, n), np.float32)
    lam = dopamine[:, None].astype(np.float32)
    decay = np.float32(np.exp(-dt / tau))
    eps = EPS.astype(np.float32)[:, None, None]
    rows = [NUCLEI.index(name) for name in record]
    out = np.empty((len(rows), salience.shape[0], batch, n), np.float32)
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
        for j, row in enumerate(rows):
            out[j, t] = np.clip(a[row] - eps[row], 0.0, 1.0)
    return dict(zip(record, out, strict=True))


def bare_scan(jax, jnp, salience, record):
    """The same equations by hand in one jitted ``lax.scan`` (stacked state), vmapped over a
    batch of dopamine levels: the reference for what a scan of them costs."""
    decay = np.float32(np.exp(-DT / 0.04))
    eps = jnp.asarray(EPS, jnp.float32)[:, None, None]
    rows = slice(NUCLEI.index(record[0]), NUCLEI.index(record[-1]) + 1)  # contiguous
    xs = jnp.asarray(salience)

    def run(lam):
        lam = lam[:, None]

        def body(a, c):
            y = jnp.clip(a - eps, 0, 1)
            s = y[2].sum(-1, keepdims=True)
            u = jnp.stack(
                [
                    c * (1 + lam),
                    c * (1 - lam),
                    c - y[3],
                    0.9 * s - y[1],
                    0.9 * s - 0.3 * y[3] - y[0],
                ]
            )
            a = (a - u) * decay + u
            return a, jnp.clip(a[rows] - eps[rows], 0, 1)

        return jax.lax.scan(body, jnp.zeros((5, lam.shape[0], N_CHANNELS), jnp.float32), xs)[1]

    return jax.jit(run)


LESIONS = {"stn=0.5": "lesioned", "stn=0.5@1:2": "timed"}
"""Lesions timed on one circuit besides the intact run: one without a time window (its gains
computed once per chunk) and one with (its gains computed every step)."""


def neurorat_runner(jax, jnp, circuit, salience, record, batch, lesion=None):
    """The chunk runner ``simulate`` uses and its arguments: one circuit (``batch == 1``) or a
    batch of conditions, one dopamine level each; ``lesion`` for one circuit."""
    from neurorat.circuits import compile_circuit

    compiled = compile_circuit(circuit, DT)
    xs = {"salience": jnp.asarray(salience)}
    base, state = compiled.params(lesion), compiled.initial_state()
    if batch == 1:
        return compiled.runner(tuple(record), False, False, False), (base, state, xs)
    stack = lambda tree: jax.tree.map(lambda a: jnp.repeat(jnp.asarray(a)[None], batch, 0), tree)  # noqa: E731
    params = dataclasses.replace(
        stack(base), parameters={"dopamine": jnp.linspace(0.0, 1.0, batch, dtype=jnp.float32)}
    )
    return compiled.runner(tuple(record), False, False, True), (params, stack(state), xs)


def best_of(fn, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def best_of_each(jax, runs, repeats, rounds=5):
    """The best time of each jitted run (name -> function), measured in ``rounds`` interleaved
    rounds of ``repeats`` calls each, so that a burst of load on a shared machine meets every
    run alike."""
    for run in runs.values():
        jax.block_until_ready(run())  # compiled outside the timing
    times = {name: [] for name in runs}
    for _ in range(rounds):
        for name, run in runs.items():
            times[name].append(best_of(lambda run=run: jax.block_until_ready(run()), repeats))
    return {name: min(t) for name, t in times.items()}


def levels(batch):
    return np.array([0.2]) if batch == 1 else np.linspace(0.0, 1.0, batch, dtype=np.float32)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--batch", default="1,1024", help="comma-separated batch sizes")
    parser.add_argument("--record", default="gpi,all", help="gpi, all, or both (gpi,all)")
    parser.add_argument("--repeats", type=int, default=5, help="calls per timing round")
    parser.add_argument("--device", default="cpu", help="JAX platform: cpu, gpu, ...")
    parser.add_argument("--no-numpy", action="store_true", help="skip the NumPy baseline")
    args = parser.parse_args()
    import jax

    jax.config.update("jax_platform_name", args.device)
    import jax.numpy as jnp

    from neurorat.experiments.selection.experiment import standard_experiment, standard_schedule
    from neurorat.models.gpr import basal_ganglia

    salience, _ = standard_schedule(N_CHANNELS, DT)
    n_steps = salience.shape[0]
    circuit = basal_ganglia(N_CHANNELS)
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPU cores, "
        f"jax {jax.__version__} on {jax.devices()[0].device_kind}; load {os.getloadavg()}"
    )
    print(f"standard experiment: {n_steps} steps of {DT * 1e3:g} ms, {N_CHANNELS} channels\n")
    t_sim = best_of(lambda: standard_experiment(circuit=circuit), args.repeats)
    print(f"simulate() end to end, one circuit, every nucleus: {t_sim * 1e3:.1f} ms\n")

    header = f"{'record':6} {'batch':>6} {'run':12} {'compile s':>9} {'time ms':>9} "
    print(header + f"{'circuit-steps/s':>15} {'vs NumPy':>9} {'target':>7}")
    for case in args.record.split(","):
        record = ("gpi",) if case == "gpi" else NUCLEI
        for batch in [int(b) for b in args.batch.split(",")]:
            lam = levels(batch)
            fn, fargs = neurorat_runner(jax, jnp, circuit, salience, record, batch)
            start = time.perf_counter()
            jax.block_until_ready(fn(*fargs))
            compile_s = time.perf_counter() - start
            bare = bare_scan(jax, jnp, salience, record)
            jlam = jnp.asarray(lam, jnp.float32)
            runs = {"neurorat": lambda: fn(*fargs), "bare scan": lambda: bare(jlam)}  # noqa: B023
            for lesion, label in LESIONS.items() if batch == 1 else ():
                lfn, largs = neurorat_runner(jax, jnp, circuit, salience, record, 1, lesion)
                runs[f"  {label}"] = lambda lfn=lfn, largs=largs: lfn(*largs)
            times = best_of_each(jax, runs, args.repeats)
            rows = [("neurorat", compile_s, times.pop("neurorat"))]
            rows += [(name, float("nan"), t) for name, t in times.items() if name != "bare scan"]
            rows.append(("bare scan", float("nan"), times["bare scan"]))
            t_np = None
            if not args.no_numpy:
                repeats = args.repeats if batch == 1 else max(1, args.repeats // 2)
                t_np = best_of(lambda: numpy_run(salience, lam, record), repeats)  # noqa: B023
                reference = numpy_run(salience, lam, record)
                out = fn(*fargs)[1]
                error = max(  # the runner's records are (time, [batch,] channel)
                    float(np.max(np.abs(np.asarray(out[k]).reshape(n_steps, -1, N_CHANNELS) - v)))
                    for k, v in reference.items()
                )
                rows.append(("numpy", float("nan"), t_np))
            for name, c, t in rows:
                ratio = "" if t_np is None else f"{t_np / t:8.1f}x"
                target = (
                    f"{TARGETS[batch]:6.0f}x" if name == "neurorat" and batch in TARGETS else ""
                )
                print(
                    f"{case:6} {batch:>6} {name:12} {c:9.2f} {t * 1e3:9.2f} "
                    f"{n_steps * batch / t:15.3g} {ratio:>9} {target:>7}"
                )
            if t_np is not None:
                print(f"{'':6} {'':>6} max |neurorat - numpy| = {error:.1e}")
    print(f"\nload after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
