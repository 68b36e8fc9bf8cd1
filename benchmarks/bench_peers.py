"""Side-by-side benchmarks of neurorat against its peers, each figure measured in one run.

Install the peers with ``pip install -e '.[peers]'`` (Nengo, RatInABox), then::

    python benchmarks/bench_peers.py            # full sizes
    python benchmarks/bench_peers.py --quick    # reduced sizes (batches, steps, repeats)
    python benchmarks/bench_peers.py --brax     # also one plus-maze rat on Brax physics

(a) The 6-channel basal ganglia selection experiment (5 s at dt = 1 ms): neurorat, one circuit
    and a vmapped batch (one dopamine level each), against the same equations in a plain NumPy
    loop, and against Nengo's ``nengo.networks.BasalGanglia`` on the reference simulator with
    rate (``LIFRate``) and spiking (``LIF``) neurons. Nengo's network is a *different model of
    the same circuit* (the GPR 2001 architecture built from populations of neurons, default
    100 neurons per ensemble, with synaptic filters), so its numbers compare cost, not output.
(b) A place-cell agent for 10,250 steps of 50 ms: neurorat's kinematic rat (the whole closed
    loop: maze, sensors, brain with its 128-slot place-cell layer, task logic) against
    RatInABox's ``Agent`` + ``PlaceCells(n=100)`` random walk. neurorat does much more per
    step; RatInABox is the lighter model.
(c) The full plus-maze replication (10,250 control steps): one rat and a batch of rats on the
    kinematic backend (and one rat on Brax with ``--brax``).
(d) Start-up: ``neurorat run plus-maze --physics kinematic`` (outputs and figures included) as a
    fresh process, once with an empty compilation cache and once with the cache that run
    filled, twice (a temporary folder via ``NEURORAT_JAX_CACHE``), and the import of the experiment
    alone, against the RatInABox run of (b) (issue 13, target 2: cold below 1x its time, warm
    below 0.5x).

Times are wall-clock best-of-N after a warm-up (compile) call, reported separately.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
import time
from pathlib import Path

import jax
import numpy as np

from neurorat.runtime.recording import Recording

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_basal_ganglia import best_of, neurorat_runner, numpy_run  # noqa: E402

from neurorat.experiments.selection.experiment import standard_schedule  # noqa: E402
from neurorat.models.gpr import basal_ganglia  # noqa: E402

DT = 0.001
N_CHANNELS = 6
STEPS = 10_250  # control steps of the plus-maze protocol
CONTROL_DT = 0.05

ROWS: list[tuple[str, str, float, str]] = []


def record(section: str, what: str, seconds: float, note: str = "") -> None:
    """Keep a result row and print it."""
    ROWS.append((section, what, seconds, note))
    print(f"  {what:<52} {seconds:10.3f} s  {note}", flush=True)


def timed(fn):
    """(seconds, result) of one call."""
    start = time.perf_counter()
    out = fn()
    return time.perf_counter() - start, out


# ----------------------------------------------------------------------------- (a)
def nengo_bg_runner(neuron_type, salience: np.ndarray, dt: float = DT):
    """Build Nengo's BasalGanglia with ``neuron_type`` fed the schedule; returns (build s,
    run callable, simulator)."""
    import nengo

    n_steps = salience.shape[0]
    with nengo.Network(seed=0) as model:
        model.config[nengo.Ensemble].neuron_type = neuron_type
        bg = nengo.networks.BasalGanglia(dimensions=salience.shape[1])
        stim = nengo.Node(lambda t: salience[min(int(round(t / dt)) - 1, n_steps - 1)])
        nengo.Connection(stim, bg.input, synapse=None)
        probe = nengo.Probe(bg.output, synapse=0.01)
    build, sim = timed(lambda: nengo.Simulator(model, dt=dt, progress_bar=False))

    def run():
        sim.reset()
        sim.run_steps(n_steps)
        return sim.data[probe]

    return build, run, sim


def bench_selection(args) -> None:
    """(a) the selection experiment."""
    print("\n(a) basal ganglia selection experiment: 5 s at dt = 1 ms, 6 channels")
    salience, _ = standard_schedule(N_CHANNELS, DT)
    circuit = basal_ganglia(N_CHANNELS)
    import jax.numpy as jnp

    fn, fargs = neurorat_runner(jax, jnp, circuit, salience, ("gpi",), 1)
    compile_s, _ = timed(lambda: jax.block_until_ready(fn(*fargs)))
    t_single = best_of(lambda: jax.block_until_ready(fn(*fargs)), args.repeats)
    record("a", "neurorat single (simulate's runner)", t_single, f"compile {compile_s:.2f} s")
    b = args.batch
    fn_b, fargs_b = neurorat_runner(jax, jnp, circuit, salience, ("gpi",), b)
    compile_b, _ = timed(lambda: jax.block_until_ready(fn_b(*fargs_b)))
    t_batch = best_of(lambda: jax.block_until_ready(fn_b(*fargs_b)), args.repeats)
    record("a", f"neurorat batch of {b} (vmap)", t_batch, f"compile {compile_b:.2f} s")
    t_np = best_of(lambda: numpy_run(salience, np.array([0.2])), args.repeats)
    record("a", "NumPy loop, single", t_np)
    t_np_b = best_of(lambda: numpy_run(salience, np.linspace(0, 1, b)), 1)
    record("a", f"NumPy loop, batch of {b} (vectorised over the batch)", t_np_b)
    try:
        import nengo
    except ImportError:
        print("  nengo not installed: pip install -e '.[peers]'")
        return
    for label, neuron in (("rate, LIFRate", nengo.LIFRate()), ("spiking, LIF", nengo.LIF())):
        build, run, _ = nengo_bg_runner(neuron, salience)
        t = best_of(run, max(1, args.repeats - 1))
        record("a", f"Nengo BasalGanglia ({label}), single", t, f"build {build:.2f} s")


# ----------------------------------------------------------------------------- (b)
def bench_place_cells(args) -> None:
    """(b) a place-cell agent, 10,250 steps."""
    from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment, PlusMazeProtocol

    steps = args.steps
    print(f"\n(b) place-cell agent: {steps} steps of {CONTROL_DT * 1e3:g} ms")
    third = steps // 3
    protocol = PlusMazeProtocol(third, third, steps - 2 * third)
    experiment = PlusMazeExperiment("kinematic", protocol=protocol)
    first, _ = timed(lambda: experiment.run(0, recording=Recording(variables="metrics")))
    t = best_of(lambda: experiment.run(1, recording=Recording(variables="metrics")), args.repeats)
    record(
        "b", "neurorat kinematic rat, whole brain (128 place slots)", t, f"first call {first:.1f} s"
    )
    try:
        from ratinabox.Agent import Agent
        from ratinabox.Environment import Environment
        from ratinabox.Neurons import PlaceCells
    except ImportError:
        print("  ratinabox not installed: pip install -e '.[peers]'")
        return

    def ratinabox_run():
        np.random.seed(0)  # noqa: NPY002 - RatInABox draws from the global generator
        env = Environment()
        agent = Agent(env)
        cells = PlaceCells(agent, params={"n": 100})
        for _ in range(steps):
            agent.update(dt=CONTROL_DT)
            cells.update()
        return cells

    t_rib = best_of(ratinabox_run, max(1, args.repeats - 1))
    cpu = time.process_time()
    ratinabox_run()
    cpu = time.process_time() - cpu
    record("b", "RatInABox Agent + PlaceCells(n=100)", t_rib, f"cpu {cpu:.1f} s, {_load()}")


# ----------------------------------------------------------------------------- (c)
def bench_plus_maze(args) -> None:
    """(c) the full replication protocol."""
    from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment

    print(f"\n(c) plus-maze replication: {STEPS} control steps per rat")
    experiment = PlusMazeExperiment("kinematic")
    first, _ = timed(lambda: experiment.run(0, recording=Recording(variables="metrics")))
    t = best_of(lambda: experiment.run(1, recording=Recording(variables="metrics")), args.repeats)
    record("c", "kinematic, one rat", t, f"first call {first:.1f} s")
    n = args.rats
    first_b, _ = timed(lambda: experiment.run_batch(range(n), ["sham"]))
    t_b = best_of(lambda: experiment.run_batch(range(n, 2 * n), ["sham"]), 1)
    record("c", f"kinematic, batch of {n} rats", t_b, f"first call {first_b:.1f} s")
    if args.brax:
        brax = PlusMazeExperiment("brax")
        t_brax, _ = timed(lambda: brax.run(0, recording=Recording(variables="metrics")))
        record("c", "brax, one rat (includes compile)", t_brax)


# ----------------------------------------------------------------------------- (d)
def cli_seconds(args: list[str], env: dict) -> tuple[float, str]:
    """Wall-clock seconds of one fresh ``python`` process running ``args``, and a note of its
    CPU time (user + system, steadier than wall time on a shared machine) and the load."""
    import resource
    import subprocess

    def children():
        usage = resource.getrusage(resource.RUSAGE_CHILDREN)
        return usage.ru_utime + usage.ru_stime

    cpu, start = children(), time.perf_counter()
    subprocess.run([sys.executable, *args], env=env, check=True, capture_output=True)
    wall = time.perf_counter() - start
    return wall, f"cpu {children() - cpu:.1f} s, {_load()}"


def _load() -> str:
    return "load " + " ".join(f"{x:.1f}" for x in os.getloadavg())


def bench_start_up(args) -> None:
    """(d) one CLI run from an empty and from a filled compilation cache."""
    import tempfile

    print("\n(d) start-up: neurorat run plus-maze --physics kinematic, a fresh process")
    root = str(Path(__file__).resolve().parents[1])
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NEURORAT_JAX_CACHE=str(Path(tmp) / "cache"))
        env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
        imports, note = cli_seconds(["-c", "import neurorat.experiments.plus_maze.experiment"], env)
        record("d", "import neurorat.experiments.plus_maze.experiment", imports, note)
        for label in ("empty cache", "filled cache", "filled cache, again"):
            out = Path(tmp) / label.replace(" ", "_").replace(",", "")
            command = ["-c", "from neurorat.cli import main; main()", "run", "plus-maze"]
            command += ["--physics", "kinematic"]
            seconds, note = cli_seconds([*command, "--out", str(out)], env)
            record("d", f"CLI run, {label}", seconds, note)


def versions() -> str:
    """Machine and package versions, one line each."""
    from importlib.metadata import PackageNotFoundError, version

    names = ("neurorat", "jax", "numpy", "nengo", "ratinabox", "brax")
    found = []
    for name in names:
        try:
            found.append(f"{name} {version(name)}")
        except PackageNotFoundError:
            found.append(f"{name} (not installed)")
    return (
        f"date: {datetime.date.today()}\n"
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPU cores, "
        f"Python {platform.python_version()}, jax on {jax.devices()[0].platform}\n"
        "versions: " + ", ".join(found)
    )


def ratios() -> list[str]:
    """The comparisons as ratios (> 1: neurorat is faster)."""
    t = {what: s for _, what, s, _ in ROWS}

    def find(prefix):
        return next((v for k, v in t.items() if k.startswith(prefix)), None)

    lines = []
    single, batch = find("neurorat single"), find("neurorat batch")
    pairs = [
        ("NumPy single / neurorat single", find("NumPy loop, single"), single),
        ("NumPy batch / neurorat batch", find("NumPy loop, batch"), batch),
        ("Nengo rate / neurorat single", find("Nengo BasalGanglia (rate"), single),
        ("Nengo spiking / neurorat single", find("Nengo BasalGanglia (spiking"), single),
        ("RatInABox / neurorat rat", find("RatInABox"), find("neurorat kinematic rat")),
        ("RatInABox / CLI, empty cache", find("RatInABox"), find("CLI run, empty")),
        ("RatInABox / CLI, filled cache", find("RatInABox"), find("CLI run, filled cache")),
        ("RatInABox / CLI, filled, again", find("RatInABox"), find("CLI run, filled cache, a")),
    ]
    for label, peer, ours in pairs:
        if peer is not None and ours is not None:
            word = "neurorat faster" if peer > ours else "PEER FASTER"
            lines.append(f"  {label:<36} {peer / ours:10.2f} x   ({word})")
    one, many = find("kinematic, one rat"), find("kinematic, batch")
    if one and many:
        n = int([k for k in t if k.startswith("kinematic, batch")][0].split()[-2])
        lines.append(f"  {'batch throughput vs one rat':<36} {one * n / many:10.2f} x   (rats/s)")
    if single and batch:
        n = int([k for k in t if k.startswith("neurorat batch")][0].split()[3])
        lines.append(f"  {'BG batch throughput vs single':<36} {single * n / batch:10.2f} x")
    return lines


def main(argv=None) -> None:
    """Run the three benchmarks and print the table and the ratios."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="reduced sizes")
    parser.add_argument("--brax", action="store_true", help="also one rat on Brax (~100 s)")
    parser.add_argument("--only", choices=("a", "b", "c", "d"), action="append")
    parser.add_argument("--device", default="cpu", help="JAX platform: cpu, gpu, ...")
    args = parser.parse_args(argv)
    jax.config.update("jax_platform_name", args.device)
    args.repeats = 2 if args.quick else 3
    args.batch = 128 if args.quick else 1024
    args.rats = 8 if args.quick else 64
    args.steps = STEPS
    print(versions())
    sections = args.only or ["a", "b", "c", "d"]
    if "a" in sections:
        bench_selection(args)
    if "b" in sections:
        bench_place_cells(args)
    if "c" in sections:
        bench_plus_maze(args)
    if "d" in sections:
        bench_start_up(args)
    print("\nratios (peer time / neurorat time; > 1 means neurorat is faster):")
    print("\n".join(ratios()))


if __name__ == "__main__":
    main()
