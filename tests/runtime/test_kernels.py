"""Small loops compiled as one CPU kernel (neurorat.runtime.kernels): the same results bit for bit as
the default runtime, the tag present where it should be, and the dispatch on the carry's size;
the compiled step's noise key (split only where a population draws noise)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neurorat.circuits import Circuit, Hebbian, compile_circuit
from neurorat.experiments.selection.experiment import standard_schedule
from neurorat.models.gpr import basal_ganglia
from neurorat.populations import LIF, LeakyIntegrator, Linear, Ramp
from neurorat.runtime import kernels as _kernels
from neurorat.runtime.loop import compiled as compiled_program
from neurorat.runtime.loop import run
from neurorat.runtime.recording import Recording
from neurorat.runtime.simulation import circuit_program

DT = 0.001


def scan_of(compiled, record):
    """(params, state, xs) -> (state, recorded outputs): a plain scan of the compiled step."""

    def run(params, state, xs):
        def body(s, x):
            s, out = compiled.step(params, s, x)
            return s, {k: out[k] for k in record}

        return jax.lax.scan(body, state, xs)

    return run


def mixed_circuit(rule=None):
    """A noisy rate population, a spiking LIF population, a matrix projection, a Gaussian match
    and a diffuse projection (plastic with ``rule``): the operations a step emits."""
    c = Circuit("mixed" if rule is None else "mixed_plastic")
    c.add_input("drive", 3, dim="unit")
    c.add_population("rate", LeakyIntegrator(3, output=Ramp(0.1), noise=0.05), dim="unit")
    c.add_population("spiking", LIF(3, noise=0.2), dim="unit")
    c.add_population("post", LeakyIntegrator(2, output=Linear()), dim="post_unit")
    c.add_population("match", LeakyIntegrator(2, output=Linear()), dim="post_unit")
    c.connect("drive", "rate", 1.0)
    c.connect("rate", "spiking", pattern=40.0 * np.eye(3, dtype=np.float32))
    c.connect("spiking", "post", 0.01, "all_to_all", rule=rule)
    stored = np.array([[0.5, 0.0, 0.5], [0.0, 0.0, 0.0]], np.float32)
    c.connect("rate", "match", pattern=stored, transfer="gaussian_match", width=0.3)
    return c.build()


@pytest.mark.parametrize("which", ["gpr", "mixed"])
def test_one_kernel_is_bit_identical(which):
    if which == "gpr":
        compiled = compile_circuit(basal_ganglia(6), DT)
        salience, _ = standard_schedule(6, DT)
        xs = {"salience": jnp.asarray(salience)}
        record = ("striatum_d1", "stn", "gpe", "gpi")
    else:
        compiled = compile_circuit(mixed_circuit(), DT)
        t = np.arange(800)[:, None]
        xs = {"drive": jnp.asarray(0.8 * (np.sin(t / 50.0 + np.arange(3)) > 0), jnp.float32)}
        record = ("rate", "spiking", "spiking_spikes", "post", "match")
    run = scan_of(compiled, record)
    args = (compiled.params(), compiled.initial_state(jax.random.PRNGKey(4)), xs)
    expected = jax.jit(run)(*args)
    got = _kernels.one_kernel(run)(*args)
    for a, b in zip(jax.tree.leaves(expected), jax.tree.leaves(got), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert np.asarray(expected[1][record[0]]).any()  # the run did something


def _runner(circuit, record):
    """A circuit's simulate program (intact gains) and its compiled chunk function."""
    program = circuit_program(circuit, record, False, False, False, "intact")
    return program, compiled_program(program)


def test_circuits_with_learning_keep_the_default_runtime():
    # a rule's update (Hebbian's) is compiled differently in the last bit by the one-kernel path:
    # a plastic circuit's program never takes it, so its results do not change
    plastic = compile_circuit(mixed_circuit(Hebbian(eta=0.5, decay=1.0)), DT)
    program, runner = _runner(plastic, ("post",))
    xs = {"drive": jnp.ones((20, 3), jnp.float32)}
    run(program, plastic.params(), plastic.initial_state(), 20, inputs=xs)
    assert runner.default._cache_size() == 1 and runner.small._cache_size() == 0
    quiet = compile_circuit(mixed_circuit(), DT)
    program, runner = _runner(quiet, ("post",))
    run(program, quiet.params(), quiet.initial_state(), 20, inputs=xs)
    assert runner.small._cache_size() == 1 and runner.default._cache_size() == 0


def test_one_kernel_tags_the_call_on_cpu():
    fn = _kernels.one_kernel(lambda x: jax.lax.fori_loop(0, 10, lambda i, a: a * 1.5, x))
    text = fn.lower(jnp.ones(3)).as_text()
    assert ("xla_cpu_small_call" in text) == (jax.default_backend() == "cpu")
    np.testing.assert_allclose(fn(jnp.ones(3)), 1.5**10 * np.ones(3), rtol=1e-6)


def test_loop_runner_dispatches_on_the_carry_size():
    calls = []

    def body(scale, carry):
        calls.append(carry.shape)
        return carry * scale

    run = _kernels.KernelRunner(body, carry_argument=1)
    small = jnp.ones(4, jnp.float32)
    large = jnp.ones(_kernels.SMALL_LOOP_BYTES // 4, jnp.float32)
    assert _kernels.carry_bytes({"a": small, "b": (small, 3)}) == 32
    np.testing.assert_array_equal(run(2.0, small), 2.0 * np.ones(4))
    np.testing.assert_array_equal(run(2.0, large), 2.0 * np.ones(large.shape))
    assert run.small._cache_size() == 1 and run.default._cache_size() == 1
    assert run.cache_size() == 2  # both programs, as a jitted function counts its own


def test_a_program_the_one_kernel_emitter_cannot_compile_runs_as_usual():
    def scatter_loop(x, carry):  # an update at several traced indices stays a scatter
        body = lambda i, c: c.at[jnp.stack([i % 3, (i + 1) % 3])].add(x)  # noqa: E731
        return jax.lax.fori_loop(0, 7, body, carry)

    # with the pinned jaxlib the emitter cannot compile a scatter: the runner must not try
    with pytest.raises(jax.errors.JaxRuntimeError):
        _kernels.one_kernel(scatter_loop)(2.0, jnp.zeros(3))

    run = _kernels.KernelRunner(scatter_loop, carry_argument=1)
    assert not run.kernel_allowed(2.0, jnp.zeros(3))  # decided from the lowered program
    expected = jax.jit(scatter_loop)(2.0, jnp.zeros(3))
    np.testing.assert_array_equal(run(2.0, jnp.zeros(3)), expected)
    np.testing.assert_array_equal(run(2.0, jnp.zeros(3)), expected)
    assert run.default._cache_size() == 1 and run.small._cache_size() == 0


def test_the_programs_of_the_library_can_run_as_one_kernel():
    # what the one-kernel emitter lacks is absent from a circuit's step (the closed loop's is
    # checked by the slow test below, which runs it)
    text = (
        jax.jit(scan_of(compile_circuit(mixed_circuit(), DT), ("post", "match")))
        .lower(
            compile_circuit(mixed_circuit(), DT).params(),
            compile_circuit(mixed_circuit(), DT).initial_state(),
            {"drive": jnp.ones((5, 3), jnp.float32)},
        )
        .as_text()
    )
    assert _kernels.one_kernel_supports(text)
    assert not _kernels.one_kernel_supports('%0 = "stablehlo.scatter"(%a, %b, %c)')


@pytest.mark.parametrize("seeds", [None, [1, 2, 3]])
def test_the_runner_equals_a_scan_of_the_step(seeds):
    # simulate's runner (one kernel, records time first) gives the compiled step's own results
    # bit for bit, with a lesion whose windows switch during the run
    compiled = compile_circuit(basal_ganglia(6), DT)
    salience, _ = standard_schedule(6, DT)
    lesion = "stn=0.5@1.2:2.5 + gpe->stn@2.0:2.2 + gpe->stn=0.5@3.1:4.0 + dopamine=0.4"
    params = compiled.params(lesion, entries=3)
    record = ("stn", "gpe", "gpi")
    xs = {"salience": jnp.asarray(salience)}
    keys = [jax.random.PRNGKey(s) for s in (seeds or [0])]
    init = jax.vmap(compiled.initial_state)(jnp.stack(keys))
    one = jax.tree.map(lambda a: a[0], init)
    program = circuit_program(compiled, record, False, seeds is not None, False, "step")
    runner = compiled_program(program)
    steps = salience.shape[0]
    got = run(program, params, one if seeds is None else init, steps, inputs=xs)[1]
    plain = jax.jit(scan_of(compiled, record))(params, one, xs)[1]
    for name in record:
        lane = np.asarray(got[name])[:, 0] if seeds else np.asarray(got[name])
        np.testing.assert_array_equal(lane, np.asarray(plain[name]))
    assert runner.small._cache_size() == 1  # the one-kernel path ran


def test_the_noise_key_is_split_only_where_noise_is_drawn():
    quiet = compile_circuit(basal_ganglia(3), DT)
    state = quiet.initial_state(jax.random.PRNGKey(7))
    after, _ = quiet.step(quiet.params(), state, {"salience": jnp.ones(3)})
    np.testing.assert_array_equal(after.key, state.key)  # nothing drawn, nothing split

    noisy = compile_circuit(mixed_circuit(), DT)
    state = noisy.initial_state(jax.random.PRNGKey(7))
    after, out = noisy.step(noisy.params(), state, {})
    key, k_rate, *_ = jax.random.split(state.key, 5)  # one key per population, in order
    np.testing.assert_array_equal(after.key, key)
    drive = 0.05 * jax.random.normal(k_rate, (3,))  # no input: the rate drive is the noise
    a = drive * (1.0 - np.exp(-DT / 0.04))
    np.testing.assert_allclose(out["rate"], np.clip(a - 0.1, 0.0, 1.0), atol=1e-7)


@pytest.mark.slow
def test_the_closed_loop_as_one_kernel_equals_the_default_runtime(monkeypatch):
    # a study's batch runs the plus-maze loop as one CPU kernel: the same results bit for bit
    # as XLA's default runtime (no scatter or sort left in the step: it compiles), in one group
    # of lanes or in several
    from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment, PlusMazeProtocol
    from neurorat.runtime import lanes

    exp = PlusMazeExperiment("kinematic", protocol=PlusMazeProtocol(60, 60, 60))
    runner = compiled_program(exp.program(exp.recorded(Recording(variables="metrics"))))
    one = exp.run_batch(
        [0, 1], ["sham", "amygdala"], recording=Recording(variables="metrics", chunk_steps=90)
    )
    assert runner.small._cache_size() >= 1 and runner.default._cache_size() == 0
    monkeypatch.setattr(lanes, "ONE_KERNEL_LANES", 2)  # two groups of two lanes
    grouped = exp.run_batch(
        [0, 1], ["sham", "amygdala"], recording=Recording(variables="metrics", chunk_steps=90)
    )
    monkeypatch.setattr(runner, "allowed", False)  # XLA's default runtime
    default = exp.run_batch(
        [0, 1], ["sham", "amygdala"], recording=Recording(variables="metrics", chunk_steps=90)
    )
    for name in one.data_vars:
        np.testing.assert_array_equal(one[name].values, default[name].values, err_msg=name)
        np.testing.assert_array_equal(grouped[name].values, default[name].values, err_msg=name)
