"""Benchmark of the plus-maze environment: control steps per second, both backends.

For each backend (kinematic, brax) and batch size (1 rat, a vmapped batch of 64), one jitted
`lax.scan` of `--steps` control steps (default 10,250, the paper's whole experiment) of random
piecewise-constant wheel commands. Compile time is measured separately (``lower().compile()``);
the run is timed on the compiled function. Throughput is reported in env-steps/s (rats x steps
per second) and as a ratio to the kinematic single-rat run in the same process.

    .venv/bin/python benchmarks/bench_environment.py [--steps 10250] [--batch 64,1024]
                                                     [--physics kinematic,brax] [--device cpu]
"""

from __future__ import annotations

import argparse
import platform
import time

import jax
import jax.numpy as jnp

from neurorat.environments import PlusMaze, rollout
from neurorat.runtime.cache import enable_compilation_cache


def make_program(env, batch: int | None):
    """Jitted function (rng) -> final poses running the random-command scan."""

    def one_rat(rng, steps):
        reset_key, command_key = jax.random.split(rng)
        state = env.reset(reset_key)
        commands = jax.random.uniform(command_key, (steps // 10 + 1, 2), minval=-20, maxval=20)
        actions = jnp.repeat(commands, 10, axis=0)[:steps]
        final, trace = rollout(env, state, actions)
        return final.info["pose"], trace["reward"].sum()

    if batch is None:
        return jax.jit(one_rat, static_argnums=1)
    return jax.jit(
        lambda rngs, steps: jax.vmap(lambda r: one_rat(r, steps))(rngs), static_argnums=1
    )


def measure(physics: str, batch: int | None, steps: int) -> dict:
    """Compile and run one configuration; returns timings."""
    env = PlusMaze(physics)
    program = make_program(env, batch)
    rng = jax.random.PRNGKey(0)
    arg = rng if batch is None else jax.random.split(rng, batch)
    start = time.perf_counter()
    compiled = program.lower(arg, steps).compile()
    compile_s = time.perf_counter() - start
    start = time.perf_counter()
    jax.block_until_ready(compiled(arg))
    run_s = time.perf_counter() - start
    rats = 1 if batch is None else batch
    return {
        "physics": physics,
        "rats": rats,
        "compile_s": compile_s,
        "run_s": run_s,
        "env_steps_per_s": rats * steps / run_s,
    }


def main() -> None:
    """Run the benchmark and print a table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10_250, help="control steps per rat")
    parser.add_argument("--batch", default="64", help="rats per vmapped batch (comma-separated)")
    parser.add_argument("--physics", default="kinematic,brax", help="backends (comma-separated)")
    parser.add_argument("--device", default="cpu", help="JAX platform: cpu, gpu, ...")
    parser.add_argument("--no-cache", action="store_true", help="skip the persistent JAX cache")
    args = parser.parse_args()
    jax.config.update("jax_platform_name", args.device)
    if not args.no_cache:
        enable_compilation_cache()
    print(
        f"# plus-maze environment, {args.steps} control steps of 50 ms; "
        f"{platform.processor() or platform.machine()}, jax {jax.__version__}, "
        f"devices {jax.devices()}"
    )
    results = [
        measure(physics, batch, args.steps)
        for physics in args.physics.split(",")
        for batch in (None, *(int(b) for b in args.batch.split(",")))
    ]
    base = results[0]["env_steps_per_s"]
    print(
        f"{'physics':<10} {'rats':>5} {'compile s':>10} {'run s':>9} {'env-steps/s':>12} "
        f"{'ratio':>8}"
    )
    for r in results:
        print(
            f"{r['physics']:<10} {r['rats']:>5} {r['compile_s']:>10.2f} {r['run_s']:>9.2f} "
            f"{r['env_steps_per_s']:>12.0f} {r['env_steps_per_s'] / base:>8.3f}"
        )
    print("ratio: env-steps/s relative to the kinematic single-rat run (= 1.0)")


if __name__ == "__main__":
    main()
