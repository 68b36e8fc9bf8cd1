"""Where the time of one closed-loop control step goes (issue 13, target 6).

    python benchmarks/profile_brain_step.py [--steps 2000] [--lanes 2] [--device cpu]
    python benchmarks/profile_brain_step.py --neurons lif [--neurons-per-channel 50]
        [--batches 1,4,16] [--steps 30]

Each piece of the kinematic plus-maze loop is jitted alone, run in a ``lax.scan`` of
``--steps`` steps over ``--lanes`` vmapped rats (2: a run is padded to two lanes) with its
inputs held, and timed (best of 3); XLA's cost analysis of one compiled step gives its
floating-point operations and bytes accessed (XLA counts a loop's body once: the brain's inner
scan over ``substeps - 1`` circuit steps counts as one). The pieces:

- ``loop``: the whole control step (brain, physics, task and protocol, records);
- ``brain``: ``RatBrain.step`` (sensory processing, hippocampus, amygdala, the circuit);
- ``circuit``: one step of the brain's compiled circuit (both basal ganglia, place cells,
  motor populations), which a control step runs ``substeps + 1`` times;
- ``environment``: the kinematic physics, sensors and task of one control step.

The physical limit: a lane's flops and bytes per step against this machine's throughput,
given by a large jitted matrix product (flop/s) and an in-cache array sweep (bytes/s: the bytes a
step accesses, by XLA's count, are a working set of ~100 kB that stays in cache) measured here.

``--neurons lif``: the spiking rat (``brain.neurons=lif``, both basal ganglia as pools of
``--neurons-per-channel`` LIF neurons, 500 circuit steps of 0.1 ms per control step) against
the same limit. XLA's cost analysis of one compiled control step of one lane counts the inner
scan over the control step's first ``substeps - 1`` circuit steps once, so its flops and bytes
are corrected by ``substeps - 2`` times those of that scan's body (one circuit step and the
spike and rate sums, compiled alone). The throughput is the study's own path:
``PlusMazeExperiment.run_pairs`` (the metrics recording: one-kernel lane groups on the CPU) of a batch
of ``--batches`` rats over ``--steps`` control steps (a third per stage), the second call timed
(best of 2); a batch of one runs padded to two lanes.
"""

from __future__ import annotations

import argparse
import os
import time


def best_of(fn, repeats=3):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def machine_throughput():
    """This machine's flop/s (a 2048 x 2048 matrix product) and bytes/s (a 128 kB array read
    and written 2000 times: in cache), best of 3."""
    import jax
    import jax.numpy as jnp

    a = jnp.ones((2048, 2048), jnp.float32)
    matmul = jax.jit(lambda x: x @ x)
    jax.block_until_ready(matmul(a))
    flops_per_s = 2 * 2048**3 / best_of(lambda: jax.block_until_ready(matmul(a)))
    small = jnp.ones((32 * 1024,), jnp.float32)  # 128 kB: a step's working set, in cache
    sweep = jax.jit(lambda x: jax.lax.fori_loop(0, 2000, lambda i, y: y * 1.0001, x))
    jax.block_until_ready(sweep(small))
    bytes_per_s = 2 * small.nbytes * 2000 / best_of(lambda: jax.block_until_ready(sweep(small)))
    return flops_per_s, bytes_per_s


def cost(fn, *args):
    """XLA's flops and bytes accessed of ``fn(*args)``, compiled."""
    import jax

    analysis = jax.jit(fn).lower(*args).compile().cost_analysis()
    analysis = analysis[0] if isinstance(analysis, list) else analysis
    return analysis.get("flops", float("nan")), analysis.get("bytes accessed", float("nan"))


def spiking_profile(args):
    """The batched spiking rat against the machine's limit (``--neurons lif``)."""
    import dataclasses

    import jax
    import jax.numpy as jnp

    from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment, PlusMazeProtocol
    from neurorat.models.rat import BrainConfig
    from neurorat.runtime.recording import Recording

    third = max(1, args.steps // 3)
    config = BrainConfig(neurons="lif", neurons_per_channel=args.neurons_per_channel)
    exp = PlusMazeExperiment("kinematic", PlusMazeProtocol(third, third, third), config)
    brain = exp.brain
    n = brain.substeps
    pools = [k[: -len("_spikes")] for k in brain._spikes]
    neurons = sum(brain.circuit.populations[p].n * brain.circuit.populations[p].population.neurons
                  for p in pools)  # fmt: skip
    print(
        f"{os.cpu_count()} CPU cores, jax {jax.__version__} on {jax.devices()[0].device_kind}; "
        f"spiking rat, {args.neurons_per_channel} neurons per channel ({neurons} LIF neurons), "
        f"{n} circuit steps per control step; load {os.getloadavg()}"
    )
    params, (env_state, brain_state) = brain.params(None), exp.initial(0)
    carry = (env_state, brain_state)
    names = exp.recorded(Recording(variables="metrics"))
    loop = cost(lambda p, c: exp._loop_step(p, c, jnp.int32(0), names)[0], params, carry)
    circuit = brain.compiled
    inputs = {s.name: jnp.full((s.size,), 0.1, jnp.float32)
              for s in circuit.description.input_specs}  # fmt: skip
    sums = {k: jnp.zeros_like(brain_state.circuit.populations[k[: -len("_spikes")]].spikes)
            for k in brain._spikes}  # fmt: skip
    sums |= {k: jnp.zeros((brain.circuit.populations[k].n,), jnp.float32) for k in pools}

    def body(p, state, sums):  # the inner scan's body, as RatBrain._spiking_substeps has it
        new, out = circuit.step(p, state, inputs)
        new = dataclasses.replace(new, weights=state.weights)
        return new, {**{k: sums[k] + (out[k] > 0) for k in brain._spikes},
                     **{k: sums[k] + out[k] for k in pools}}  # fmt: skip

    step = cost(body, params.circuit, brain_state.circuit, sums)
    flops, nbytes = (loop[i] + (n - 2) * step[i] for i in range(2))
    flops_per_s, bytes_per_s = machine_throughput()
    limit = max(flops / flops_per_s, nbytes / bytes_per_s)
    print(f"one circuit substep: {step[0] / 1e3:.1f} kflop, {step[1] / 1e3:.1f} kB; "
          f"control step as counted: {loop[0] / 1e6:.3f} Mflop, {loop[1] / 1e6:.3f} MB; "
          f"corrected (+{n - 2} substeps): {flops / 1e6:.1f} Mflop, {nbytes / 1e6:.1f} MB")  # fmt: skip
    print(f"machine: {flops_per_s / 1e9:.1f} Gflop/s (matmul), {bytes_per_s / 1e9:.1f} GB/s "
          f"(in-cache read + write) -> limit {limit * 1e3:.3f} ms per rat-step "
          f"({1 / limit:,.0f} rat-steps/s; "
          f"{'flops' if flops / flops_per_s > nbytes / bytes_per_s else 'bytes'} bound)")  # fmt: skip
    print(f"\n{'rats':>5} {'lanes':>6} {'s per call':>11} {'rat-steps/s':>12} "
          f"{'neuron-steps/s':>15} {'x the limit':>12}")  # fmt: skip
    for batch in args.batches:
        pairs = [(None, seed) for seed in range(batch)]
        exp.run_pairs(pairs)  # compile
        t = best_of(lambda pairs=pairs: exp.run_pairs(pairs), repeats=2)
        rate = batch * exp.protocol.total / t
        print(f"{batch:5d} {max(2, batch):6d} {t:11.2f} {rate:12.1f} "
              f"{rate * n * neurons:15.3g} {(1 / rate) / limit:12.0f}")  # fmt: skip
    print(f"load after: {os.getloadavg()}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=None,
                        help="steps per timing (default 2000; 30 control steps with lif)")  # fmt: skip
    parser.add_argument("--lanes", type=int, default=2)
    parser.add_argument("--device", default="cpu", help="JAX platform: cpu, gpu, ...")
    parser.add_argument("--neurons", choices=("rate", "lif"), default="rate",
                        help="lif: the spiking rat against the limit")  # fmt: skip
    parser.add_argument("--neurons-per-channel", type=int, default=50)
    parser.add_argument("--batches", default="1,4,16",
                        help="lif: rats per batch, comma-separated")  # fmt: skip
    args = parser.parse_args()
    args.batches = [int(b) for b in str(args.batches).split(",")]
    import jax

    jax.config.update("jax_platform_name", args.device)
    if args.neurons == "lif":
        args.steps = 30 if args.steps is None else args.steps
        return spiking_profile(args)
    args.steps = 2000 if args.steps is None else args.steps
    import jax.numpy as jnp

    from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment

    exp = PlusMazeExperiment("kinematic")
    brain, env = exp.brain, exp.env
    stack = lambda trees: jax.tree.map(lambda *xs: jnp.stack(xs), *trees)  # noqa: E731
    params = stack([brain.params(None)] * args.lanes)
    carry = stack([exp.initial(seed) for seed in range(args.lanes)])
    env_state, brain_state = carry
    obs = env_state.obs
    wheels = jnp.ones((args.lanes, 2), jnp.float32)
    circuit = brain.compiled
    cparams, cstate = params.circuit, brain_state.circuit
    inputs = {
        spec.name: jnp.full((args.lanes, spec.size), 0.1, jnp.float32)
        for spec in circuit.description.input_specs
    }

    print(
        f"{os.cpu_count()} CPU cores, jax {jax.__version__} on {jax.devices()[0].device_kind}; "
        f"{args.lanes} lanes x {args.steps} steps; load {os.getloadavg()}"
    )
    print(f"{'piece':12} {'us/step':>9} {'us/lane-step':>13} {'Mflop/step':>11} {'kB/step':>9}")
    results = {}
    for name in ("loop", "brain", "circuit", "environment"):

        def scanned(*held_and_state, name=name):
            def per_lane(*lane_args):
                *held, state = lane_args
                if name == "environment":
                    return jax.lax.scan(
                        lambda s, _: (env.step(s, held[0]), None), state, None, length=args.steps
                    )[0]
                if name == "loop":
                    p = held[0]
                    return jax.lax.scan(
                        lambda c, k: (exp._loop_step(p, c, k, False)[0], None),
                        state,
                        jnp.arange(args.steps, dtype=jnp.int32),
                    )[0]
                if name == "brain":
                    p, o = held
                    return jax.lax.scan(
                        lambda s, _: (brain.step(p, s, o)[0], None), state, None, length=args.steps
                    )[0]
                p, x = held
                return jax.lax.scan(
                    lambda s, _: (circuit.step(p, s, x)[0], None), state, None, length=args.steps
                )[0]

            return jax.vmap(per_lane)(*held_and_state)

        held = {
            "loop": (params, carry),
            "brain": (params, obs, brain_state),
            "circuit": (cparams, inputs, cstate),
            "environment": (wheels, env_state),
        }[name]
        run = jax.jit(scanned)
        jax.block_until_ready(run(*held))
        t = best_of(lambda run=run, held=held: jax.block_until_ready(run(*held)))
        single = {
            "loop": lambda p, c: exp._loop_step(p, c, jnp.int32(0), False)[0],
            "brain": lambda p, o, s: brain.step(p, s, o)[0],
            "circuit": lambda p, x, s: circuit.step(p, s, x)[0],
            "environment": lambda w, s: env.step(s, w),
        }[name]
        one = jax.tree.map(lambda a: a[0], held)
        cost = jax.jit(single).lower(*one).compile().cost_analysis()
        cost = cost[0] if isinstance(cost, list) else cost
        flops, nbytes = cost.get("flops", float("nan")), cost.get("bytes accessed", float("nan"))
        per = t / args.steps
        results[name] = (per / args.lanes, flops, nbytes)
        print(
            f"{name:12} {per * 1e6:9.1f} {per / args.lanes * 1e6:13.1f} "
            f"{flops / 1e6:11.3f} {nbytes / 1e3:9.1f}"
        )

    # the machine: a big matrix product (flop/s) and an in-cache sweep (bytes/s)
    flops_per_s, bytes_per_s = machine_throughput()
    print(
        f"\nmachine: {flops_per_s / 1e9:.1f} Gflop/s (matmul), {bytes_per_s / 1e9:.1f} GB/s "
        "(in-cache read + write)"
    )
    per_lane, flops, nbytes = results["loop"]
    limit = max(flops / flops_per_s, nbytes / bytes_per_s)
    print(
        f"loop: {flops:.3g} flop and {nbytes:.3g} bytes per rat-step -> limit "
        f"{limit * 1e6:.2f} us ({1 / limit:,.0f} rat-steps/s); measured {per_lane * 1e6:.1f} us "
        f"({1 / per_lane:,.0f} rat-steps/s), {per_lane / limit:.0f}x the limit"
    )
    print(f"load after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
