"""Brax's PPO trained on the plus maze, next to the rat brain's reward rate in the same task.

The policy sees what the rat senses (the flat `Observation`, via `RLWrapper`) in the very
environment of the brain's experiment (`PlusMazeExperiment().env.unwrapped`: its maze, control step and
per-seed reward mapping), with the recall stage's trials (`RelightWrapper`: all lights relit on
return to the centre). Both are scored as reward per minute of simulated time: PPO over its
evaluation episodes, the brain over its recall stage (after pre-training and guided training).

    python examples/ppo_plus_maze.py --out out/ppo_plus_maze.png     # ~1.5 min, 2-core CPU
    python examples/ppo_plus_maze.py --small --out /tmp/ppo          # tests (PNG inside)

After training, the policy (deterministic: the mean action) and a uniformly random policy each
run the same evaluation episodes (:data:`EVAL_EPISODES` from seed :data:`EVAL_SEED`, the
training budget's episode length); the script prints both per-episode means with 95%
intervals, for the reward and for the counts whose sums Brax reports (`RLWrapper`'s metrics:
rewarded visits, touches, arm and centre entries). ``--small`` trains with seed 0 for
:data:`SMALL` ``["timesteps"]`` environment steps.
"""

from __future__ import annotations

import argparse
import functools
import os
from pathlib import Path

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")  # XLA's C++ log (cache-loading noise)

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import click  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

FULL = {"timesteps": 1_000_000, "envs": 64, "episode": 600, "evals": 11, "seeds": 3}
SMALL = {"timesteps": 200_000, "envs": 32, "episode": 200, "evals": 3, "seeds": 2}
EVAL_EPISODES = 64
EVAL_SEED = 12345
COUNTS = ("reward", "rewarded_visits", "touches", "arm_entries", "centre_entries")


def brain_reward_rate(seeds, protocol) -> np.ndarray:
    """Reward per minute of simulated time in the recall stage, per seed, of the intact brain."""
    from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment

    experiment = PlusMazeExperiment("kinematic", protocol)
    reward = experiment.run_pairs([(None, seed) for seed in seeds])["reward"]  # (seed, step)
    recall = protocol.stage_of(np.arange(protocol.total)) == 2
    minutes = recall.sum() * experiment.env.control_dt / 60
    return reward[:, recall].sum(axis=1) / minutes


def train_ppo(size: dict, seed: int = 0):
    """PPO on the brain's environment; returns (env steps, mean reward per eval episode), dt."""
    from brax.training.agents.ppo import networks as ppo_networks
    from brax.training.agents.ppo import train as ppo

    from neurorat.environments import RelightWrapper, RLWrapper
    from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment

    maze_env = PlusMazeExperiment("kinematic").env.unwrapped  # the maze without the protocol
    network = functools.partial(
        ppo_networks.make_ppo_networks,
        policy_hidden_layer_sizes=(64, 64),
        value_hidden_layer_sizes=(64, 64),
    )
    curve = []
    make_policy, params, _ = ppo.train(
        RLWrapper(RelightWrapper(maze_env)),
        num_timesteps=size["timesteps"],
        num_envs=size["envs"],
        episode_length=size["episode"],
        num_evals=size["evals"],
        num_eval_envs=size["envs"],
        unroll_length=20,
        batch_size=size["envs"],
        num_minibatches=4,
        num_updates_per_batch=4,
        discounting=0.99,
        learning_rate=3e-4,
        entropy_cost=1e-3,
        normalize_observations=True,
        network_factory=network,
        seed=seed,
        progress_fn=lambda step, m: curve.append((step, float(m["eval/episode_reward"]))),
    )
    policy = make_policy(params, deterministic=True)
    return np.array(curve), maze_env.control_dt, policy


def evaluate(policy, size: dict, episodes: int = EVAL_EPISODES, seed: int = EVAL_SEED) -> dict:
    """Per-episode sums of :data:`COUNTS` of ``policy`` (``None``: actions uniform in [-1,
    1]) over ``episodes`` episodes of ``size["episode"]`` steps from ``seed``: ``{name:
    (episodes,) array}``. The same seed gives both policies the same starts (headings and
    reward mappings) and so the same episodes."""
    import jax
    import jax.numpy as jnp

    from neurorat.environments import RelightWrapper, RLWrapper
    from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment

    env = RLWrapper(RelightWrapper(PlusMazeExperiment("kinematic").env.unwrapped))

    def episode(key):
        start, act = jax.random.split(key)
        state = env.reset(start)

        def step(carry, k):
            state, sums = carry
            if policy is None:
                action = jax.random.uniform(k, (2,), minval=-1.0, maxval=1.0)
            else:
                action, _ = policy(state.obs, k)
            state = env.step(state, action)
            sums = {n: sums[n] + state.metrics[n] for n in COUNTS}
            return (state, sums), None

        sums = dict.fromkeys(COUNTS, jnp.zeros(()))
        keys = jax.random.split(act, size["episode"])
        (_, sums), _ = jax.lax.scan(step, (state, sums), keys)
        return sums

    keys = jax.random.split(jax.random.PRNGKey(seed), episodes)
    out = jax.jit(jax.vmap(episode))(keys)
    return {n: np.asarray(v) for n, v in out.items()}


def summary(values: np.ndarray) -> str:
    """``mean [95% interval]`` of per-episode values (Student t over the episodes)."""
    from scipy import stats

    mean = float(np.mean(values))
    half = float(
        stats.t.ppf(0.975, len(values) - 1) * np.std(values, ddof=1) / np.sqrt(len(values))
    )
    return f"{mean:.2f} [{mean - half:.2f}, {mean + half:.2f}]"


def output_file(out: Path) -> Path:
    """``out`` itself if it names a .png, .svg or .pdf file, else ``out/ppo_plus_maze.png`` (a
    folder); checked writable before any work (raises click.BadParameter)."""
    from neurorat.cli._output import check_output_file

    path = out if out.suffix else out / "ppo_plus_maze.png"
    return check_output_file(path, (".png", ".svg", ".pdf"))


def main(argv=None):
    """Train, score the brain, plot both; returns (curve, brain rates per seed)."""
    from neurorat.experiments.plus_maze.experiment import PlusMazeProtocol

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--small", action="store_true", default=bool(os.environ.get("SMALL")))
    parser.add_argument("--out", type=Path, default=Path("out/ppo_plus_maze.png"))
    args = parser.parse_args(argv)
    from neurorat import enable_compilation_cache

    enable_compilation_cache()  # a second run skips most compiling ($NEURORAT_JAX_CACHE)
    size = SMALL if args.small else FULL
    try:
        path = output_file(args.out)
    except click.BadParameter as error:
        parser.error(error.format_message())
    protocol = PlusMazeProtocol(60, 60, 60) if args.small else PlusMazeProtocol()

    curve, dt, policy = train_ppo(size)
    trained, uniform = evaluate(policy, size), evaluate(None, size)
    print(f"evaluation, {EVAL_EPISODES} episodes of {size['episode']} steps (seed {EVAL_SEED}):")
    for name in COUNTS:
        print(f"  {name:>15}: PPO {summary(trained[name])}, random {summary(uniform[name])}")
    per_minute = 60 / (size["episode"] * dt)  # episode reward -> reward per minute
    brain = brain_reward_rate(range(size["seeds"]), protocol)
    for step, reward in curve:
        print(
            f"PPO after {int(step):>9,} env steps: {reward:6.2f} per episode, "
            f"{reward * per_minute:6.2f} per minute"
        )
    print(
        f"brain, recall stage ({protocol.recall} steps after {protocol.boundaries[1]}): "
        + ", ".join(f"{r:.2f}" for r in brain)
        + f" per minute (mean {brain.mean():.2f})"
    )

    fig, ax = plt.subplots(figsize=(6, 3.6), layout="constrained")
    ax.plot(curve[:, 0], curve[:, 1] * per_minute, "o-", label="PPO (Brax), evaluation episodes")
    ax.axhline(brain.mean(), color="k", ls="--", label=f"rat brain, recall (mean of {len(brain)})")
    ax.plot([protocol.total] * len(brain), brain, "kx", label="rat brain, each seed")
    ax.set_xlabel("environment steps of experience")
    ax.set_ylabel("reward per minute (simulated)")
    per_episode = ax.secondary_yaxis(
        "right", functions=(lambda r: r / per_minute, lambda e: e * per_minute)
    )
    per_episode.set_ylabel(f"reward per {size['episode']}-step episode")
    ax.set_xscale("symlog", linthresh=max(protocol.total, 1))
    ax.legend(fontsize=8, loc="upper left")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    print(f"wrote {path}")
    return curve, brain, trained, uniform


if __name__ == "__main__":
    main()
