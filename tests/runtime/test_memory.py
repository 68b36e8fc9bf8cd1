"""release_compiled_programs(): the compiled programs' memory mappings go, results stay."""

import numpy as np
import pytest

import neurorat as nr
from neurorat.circuits import Circuit
from neurorat.populations import LeakyIntegrator, Ramp
from neurorat.runtime.memory import memory_maps, memory_maps_limit, release_compiled_programs

pytestmark = pytest.mark.skipif(memory_maps() is None, reason="no /proc/self/maps to count")


def _chain(n):
    """A chain of ``n`` populations: each length is a different program."""
    c = Circuit(f"chain{n}")
    c.add_input("salience", 3, dim="channel")
    previous = "salience"
    for i in range(n):
        c.add_population(f"p{i}", LeakyIntegrator(3, output=Ramp(0.2), noise=0.01), dim="channel")
        c.connect(previous, f"p{i}", 0.9)
        previous = f"p{i}"
    return c


def _run(n):
    return nr.simulate(_chain(n), {"salience": [0.5, 0.2, 0.0]}, dt=0.002, duration=0.1, seed=1)


def test_the_programs_mappings_are_released_and_a_rerun_is_identical():
    _run(1)  # the first compile maps what every later one shares (thread pools, XLA's runtime)
    release_compiled_programs()
    before = memory_maps()
    first = [_run(n) for n in range(2, 14)]
    grown = memory_maps()
    assert grown - before >= 24, (before, grown)  # a dozen new programs, a few mappings each
    release_compiled_programs()
    released = memory_maps()
    assert released - before < (grown - before) / 4, (before, grown, released)
    again = [_run(n) for n in range(2, 14)]  # compiled anew: bit for bit the same
    for a, b in zip(first, again, strict=True):
        for name in a.data_vars:
            np.testing.assert_array_equal(a[name].values, b[name].values)


def test_the_limit_is_read_where_linux_states_it():
    limit = memory_maps_limit()
    assert limit is None or limit > 1000


def test_a_program_no_one_holds_is_collected_with_its_compiled_form():
    import gc
    import weakref

    import jax.numpy as jnp

    from neurorat.runtime import Program, run

    def leak(params, carry, k, inputs, prepared):
        carry = carry * params + 1.0
        return carry, {"x": carry}

    program = Program(leak, name="leak")
    _, records = run(program, jnp.float32(0.5), jnp.float32(0.0), 4)
    np.testing.assert_allclose(records["x"], [1.0, 1.5, 1.75, 1.875])
    gone = weakref.ref(program)
    del program
    gc.collect()
    assert gone() is None  # nothing but the caller kept it (or its compiled chunk function)
