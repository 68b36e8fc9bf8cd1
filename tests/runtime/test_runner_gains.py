"""simulate's program computes the lesion gains where they change (compiler.gains_at): per step for a
table with time windows, once per chunk without, not at all for an intact circuit. Every way
gives the results of the compiled step's own per-step gains bit for bit."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neurorat import simulate
from neurorat.circuits import compile_circuit
from neurorat.circuits.compiler import gains_at
from neurorat.experiments.selection.experiment import standard_schedule
from neurorat.models.gpr import basal_ganglia
from neurorat.runtime.loop import run
from neurorat.runtime.recording import Recording
from neurorat.runtime.simulation import circuit_program

DT = 0.001
NUCLEI = ("striatum_d1", "striatum_d2", "stn", "gpe", "gpi")


def per_step(compiled, params, state, xs, record):
    """A plain jitted scan of the step with its per-step gains (the default runtime)."""

    def body(s, x):
        s, out = compiled.step(params, s, x)
        return s, {k: out[k] for k in record}

    return jax.jit(lambda s, x: jax.lax.scan(body, s, x))(state, xs)


@pytest.mark.parametrize(
    ("lesion", "where"),
    [
        (None, "intact"),
        ("dopamine=0.4", "intact"),  # a parameter term leaves every gain at 1
        ("stn", "chunk"),
        ("stn=0.5 + gpe->stn=0.3 + dopamine=0.1", "chunk"),
        ("stn=0.5@1.2:2.5 + gpe->stn@2.0:2.2", "step"),
    ],
)
def test_the_runner_equals_the_steps_own_gains_bit_for_bit(lesion, where):
    compiled = compile_circuit(basal_ganglia(6), DT)
    salience, _ = standard_schedule(6, DT)
    xs = {"salience": jnp.asarray(salience)}
    params = compiled.params(lesion)
    assert gains_at(params.lesion_table) == where
    record = (*NUCLEI, "salience")
    state = compiled.initial_state()
    program = circuit_program(compiled, record, False, False, False, where)
    final, got = run(program, params, state, salience.shape[0], inputs=xs)
    final_ref, expected = per_step(compiled, params, state, xs, record)
    for name in record:
        assert np.array_equal(np.asarray(got[name]), np.asarray(expected[name])), name
    for a, b in zip(jax.tree.leaves(final), jax.tree.leaves(final_ref), strict=True):
        assert np.array_equal(np.asarray(a), np.asarray(b))
    assert np.asarray(got["gpi"]).min() < np.asarray(got["gpi"]).max()  # the run did something


def test_simulate_in_chunks_and_batches_equals_one_run_per_condition():
    # a batch of conditions mixing a timed lesion with untimed ones, in chunks: each condition
    # as the step's own per-step gains give it alone
    c = basal_ganglia(6)
    salience, _ = standard_schedule(6, DT)
    conditions = ["sham", "gpe", "stn@1:2"]
    ds = simulate(
        c, {"salience": salience}, DT, conditions=conditions, recording=Recording(chunk_steps=1300)
    )
    compiled = compile_circuit(c, DT)
    xs = {"salience": jnp.asarray(salience)}
    for lesion in conditions:
        _, expected = per_step(compiled, compiled.params(lesion), compiled.initial_state(), xs,
                               NUCLEI)  # fmt: skip
        for name in NUCLEI:
            got = ds[name].sel(condition=lesion).values
            assert np.array_equal(got, np.asarray(expected[name])), (lesion, name)


def test_gains_at_reads_the_table():
    table = np.tile(np.array([1.0, -np.inf, np.inf], np.float32), (4, 2, 1))
    assert gains_at(table) == "intact"
    table[1, 0, 0] = 0.5
    assert gains_at(table) == "chunk"
    table[2, 1] = (0.0, 1.0, 2.0)
    assert gains_at(table) == "step"
    assert gains_at(np.stack([table, table])) == "step"  # a batch of conditions: any timed
    assert jax.jit(lambda t: jnp.float32(gains_at(t) == "step"))(table) == 1.0  # traced: step


def test_carry_bytes_counts_every_array_from_its_shape_and_dtype():
    from neurorat.runtime.kernels import carry_bytes

    tree = {"a": jnp.ones((2, 3), jnp.float32), "b": (np.zeros(5, np.int8), 3), "c": None}
    assert carry_bytes(tree) == 2 * 3 * 4 + 5  # the Python int and None count nothing
    assert carry_bytes(compile_circuit(basal_ganglia(6), DT).initial_state()) == 5 * 6 * 4 + 4 + 8
