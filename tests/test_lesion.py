"""Lesions: parsing, validation and their effect on the compiled circuit."""

import jax
import numpy as np
import pytest

import neurorat as nr
from neurorat import Lesion, LesionError
from neurorat.circuits import Circuit, compile_circuit, resolve_lesion
from neurorat.populations import LeakyIntegrator, Ramp


def chain():
    """drive -> a -> b -> c, plus drive -> c directly (so c has two inputs)."""
    c = Circuit("chain")
    c.add_input("drive", 2)
    for name in ("a", "b", "c"):
        c.add_population(name, LeakyIntegrator(2, tau=0.01, output=Ramp(0, 1)), area="area1")
    c.add_parameter("gain_mod", 0.0, low=-1, high=1, doc="test modulator")
    c.connect("drive", "a", 1.0)
    c.connect("a", "b", 0.8, modulation={"gain_mod": 1.0})
    c.connect("b", "c", 0.5)
    c.connect("drive", "c", 0.25)
    return c


DRIVE = {"drive": [0.6, 0.4]}


def run(circuit, lesion=None, **kw):
    return nr.simulate(circuit, DRIVE, dt=0.001, duration=0.3, lesion=lesion, **kw)


def run_conditions(circuit, conditions, **kw):
    return nr.simulate(circuit, DRIVE, dt=0.001, duration=0.3, conditions=conditions, **kw)


@pytest.fixture(scope="module")
def circuit():
    return chain()


@pytest.fixture(scope="module")
def intact(circuit):
    return run(circuit)


def test_silencing_a_population_zeroes_it_and_changes_downstream(circuit, intact):
    ds = run(circuit, "b")
    assert np.all(ds.b.values == 0.0)
    assert np.abs(intact.b.values).max() > 0.1
    # c loses b's contribution but keeps the direct drive.
    assert np.all(ds.c.values[-1] < intact.c.values[-1] - 0.05)
    assert np.all(ds.c.values[-1] > 0)
    np.testing.assert_array_equal(ds.a.values, intact.a.values)  # upstream untouched


def test_partial_lesion_scales_output(circuit, intact):
    ds = run(circuit, "a=0.5")
    np.testing.assert_allclose(ds.a.values, 0.5 * intact.a.values, rtol=1e-6)


def test_time_window_acts_only_inside(circuit, intact):
    ds = run(circuit, "a@0.1:0.2")
    t = ds.time.values
    inside = (t >= 0.1) & (t < 0.2)
    assert np.all(ds.a.values[inside] == 0)
    np.testing.assert_array_equal(ds.a.values[t < 0.1], intact.a.values[t < 0.1])
    np.testing.assert_array_equal(ds.b.values[t < 0.1], intact.b.values[t < 0.1])
    # a's own state was never touched: its output is intact again after the window.
    np.testing.assert_allclose(ds.a.values[t >= 0.2], intact.a.values[t >= 0.2], atol=1e-7)
    assert not np.allclose(ds.b.values[inside], intact.b.values[inside])


def test_projection_lesion_changes_only_its_target(circuit, intact):
    ds = run(circuit, "b->c")
    np.testing.assert_array_equal(ds.a.values, intact.a.values)
    np.testing.assert_array_equal(ds.b.values, intact.b.values)
    # c now receives only the direct drive: a = 0.25 u at steady state.
    np.testing.assert_allclose(ds.c.values[-1], 0.25 * np.array([0.6, 0.4]), atol=1e-4)


def test_area_lesion_silences_all_its_populations(circuit):
    ds = run(circuit, "area1")
    for name in "abc":
        assert np.all(ds[name].values == 0)


def test_parameter_lesion_modulates_weight(circuit, intact):
    ds = run(circuit, "gain_mod=-0.5")  # a->b weight x (1 - 0.5)
    np.testing.assert_allclose(ds.b.values[-1], 0.5 * intact.b.values[-1], rtol=1e-3)


def test_lesion_stack_vmaps_like_single_runs(circuit):
    lesions = ["sham", "b", "a=0.5+b->c", "a@0.1:0.2", "gain_mod=0.5"]
    stacked = run_conditions(circuit, lesions)
    assert stacked.sizes["condition"] == len(lesions)
    for i, lesion in enumerate(lesions):
        alone = run(circuit, lesion)
        for name in "abc":
            np.testing.assert_allclose(stacked[name].values[i], alone[name].values, atol=1e-6)


def test_one_compile_for_many_lesions(circuit):
    """Changing the lesion changes data, not the program: the jitted step is reused."""
    compiled = compile_circuit(circuit, 0.001)
    step = jax.jit(compiled.step)
    state = compiled.initial_state()
    drive = {"drive": np.array([0.6, 0.4], np.float32)}
    for lesion in ("sham", "a", "b=0.3", "a->b@0:1"):
        step(compiled.params(lesion), state, drive)
    assert step._cache_size() == 1


def test_the_compiled_step_reads_the_gain():
    """Guard against the 'zeroed weight the compiled step no longer reads' pitfall: params built
    after compiling, with a lesion, change the result of the already compiled function."""
    compiled = compile_circuit(chain(), 0.001)
    step = jax.jit(compiled.step)
    state = compiled.initial_state()
    drive = {"drive": np.array([0.6, 0.4], np.float32)}
    for _ in range(50):
        state, _ = step(compiled.params(), state, drive)
    _, intact = step(compiled.params(), state, drive)
    _, lesioned = step(compiled.params("a->b"), state, drive)
    assert not np.allclose(intact["b"], lesioned["b"])


class TestParsing:
    @pytest.mark.parametrize(
        "spec, canonical",
        [
            ("stn", "stn"),
            ("stn=0.5", "stn=0.5"),
            ("gpe -> stn", "gpe->stn"),
            ("stn@1.0:2.0", "stn@1:2"),
            ("amygdala@5000:6500steps", "amygdala@5000:6500steps"),
            ("dopamine=0.05", "dopamine=0.05"),
            ("stn=0.5 + gpe->gpi", "stn=0.5+gpe->gpi"),
            ("sham", "sham"),
            ("intact", "sham"),
            ("gpe+stn", "gpe+stn"),
            ("vision->ventral_salience+dorsal.stn=0.5", "vision->ventral_salience+dorsal.stn=0.5"),
            ("stn=1e-1+gpe", "stn=0.1+gpe"),
        ],
    )
    def test_round_trip(self, spec, canonical):
        assert str(Lesion.parse(spec)) == canonical
        assert Lesion.parse(str(Lesion.parse(spec))) == Lesion.parse(spec)

    def test_exponent_sign_is_not_a_separator(self):
        (term,) = Lesion.parse("stn=1e+0").terms
        assert term.value == 1.0

    def test_combine(self):
        assert Lesion.parse("a") + "b=0.5" == Lesion.parse("a+b=0.5")
        assert Lesion.silence("a", "b", gain=0.5) == Lesion.parse("a=0.5+b=0.5")

    @pytest.mark.parametrize(
        "spec, message",
        [
            ("stn=abc", "not a number"),
            ("stn@2:1", "start < stop"),
            ("stn@abc", "malformed time window"),
            ("stn@1", "malformed time window"),
            ("stn+", "empty term"),
            ("st n", "bad lesion target"),
        ],
    )
    def test_malformed(self, spec, message):
        with pytest.raises(LesionError, match=message):
            Lesion.parse(spec)


class TestValidation:
    def test_missing_population_suggests_nearest(self, circuit):
        with pytest.raises(LesionError, match="did you mean 'a'"):
            run(circuit, "aa")

    def test_missing_projection_suggests_nearest(self, circuit):
        with pytest.raises(LesionError, match="did you mean 'b->c'"):
            resolve_lesion("b->cc", circuit)

    def test_gain_out_of_range(self, circuit):
        with pytest.raises(LesionError, match=r"outside \[0, 1\]"):
            resolve_lesion("a=1.5", circuit)

    def test_parameter_needs_level_and_range(self, circuit):
        with pytest.raises(LesionError, match="needs a level"):
            resolve_lesion("gain_mod", circuit)
        with pytest.raises(LesionError, match="outside the allowed range"):
            resolve_lesion("gain_mod=3", circuit)

    def test_window_in_steps(self, circuit, intact):
        ds = run(circuit, "a@100:200steps")
        t = ds.time.values
        assert np.all(ds.a.values[(t >= 0.1 - 1e-9) & (t < 0.2 - 1e-9)] == 0)
        assert np.any(ds.a.values[t > 0.2 + 1e-9] > 0)


def test_a_projection_with_its_own_name_can_be_lesioned():
    c = chain()
    c.connect("a", "c", 0.5, name="shortcut")
    intact = nr.simulate(c, DRIVE, dt=0.001, duration=0.2)
    cut = nr.simulate(c, DRIVE, dt=0.001, duration=0.2, lesion="shortcut")
    assert np.all(cut.c.values[-1] < intact.c.values[-1])
    np.testing.assert_array_equal(cut.a.values, intact.a.values)


class TestLearningGrammar:
    @pytest.mark.parametrize(
        "spec, canonical",
        [
            ("learning(a->b)", "learning(a->b)"),
            ("learning( a -> b )=0.5@0:300", "learning(a->b)=0.5@0:300"),
            (
                "learning(place_cells->amygdala)@0:300steps+stn",
                "learning(place_cells->amygdala)@0:300steps+stn",
            ),
            ("learning(shortcut)", "learning(shortcut)"),
        ],
    )
    def test_round_trip(self, spec, canonical):
        lesion = Lesion.parse(spec)
        assert str(lesion) == canonical
        assert Lesion.parse(str(lesion)) == lesion
        assert lesion.terms[0].learning

    def test_a_projection_and_its_learning_are_different_targets(self):
        (cut, learning) = Lesion.parse("a->b+learning(a->b)").terms
        assert not cut.learning and learning.learning and cut.target == learning.target
        with pytest.raises(LesionError, match="names 'learning\\(a->b\\)' twice"):
            Lesion.parse("learning(a->b)+learning(a->b)=0.5")

    def test_a_malformed_learning_target_is_refused(self):
        with pytest.raises(LesionError, match="bad lesion target"):
            Lesion.parse("learning(a->b")
        with pytest.raises(LesionError, match="bad lesion target"):
            Lesion.parse("learning(a b)")

    def test_a_learning_lesion_on_a_circuit_without_plasticity_is_refused(self, circuit):
        with pytest.raises(LesionError, match="'a->b' is not plastic.*plastic projections: none"):
            resolve_lesion("learning(a->b)", circuit)
