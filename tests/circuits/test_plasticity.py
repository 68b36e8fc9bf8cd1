"""Plastic projections: each learning rule against its closed form, weights recorded, lesioned
and switched off in a window, and the recruitment rule against the hippocampus's own map."""

import jax.numpy as jnp
import numpy as np
import pytest
import scipy.integrate
import xarray as xr

import neurorat as nr
from neurorat.circuits import (
    Circuit,
    CircuitError,
    Hebbian,
    Imprint,
    Recruitment,
    ThreeFactor,
    compile_circuit,
    resolve_lesion,
)
from neurorat.lesion import LesionError
from neurorat.populations import LeakyIntegrator, Linear

DT = 0.001
PRE = np.array([0.5, 1.0], np.float32)
TEACHER = np.array([1.0, 0.2, 0.0], np.float32)
P = np.outer(TEACHER, PRE)  # post pre^T under constant activity


def taught(rule, *, initial=0.0, modulator=None):
    """``pre`` (2 units) projects plastically onto ``post`` (3 units), whose output follows the
    ``teacher`` input within one step (tau << dt, linear output): post = teacher exactly."""
    c = Circuit("taught")
    c.add_input("pre", 2, dim="pre_unit")
    c.add_input("teacher", 3, dim="post_unit")
    if modulator is not None:
        c.add_input("reward", 1, dim="reward_unit")
    c.add_population("post", LeakyIntegrator(3, tau=1e-6, output=Linear()), dim="post_unit")
    c.connect("teacher", "post", 1.0)
    c.connect("pre", "post", initial, "all_to_all", rule=rule, modulator=modulator)
    return c.build()


def run(circuit, inputs, duration, lesion=None, **kw):
    return nr.simulate(
        circuit, inputs, DT, duration=duration, lesion=lesion,
        recording=["post", "weights:pre->post"], **kw,
    )  # fmt: skip


def weights(ds):
    return ds["weights:pre->post"].values


# ------------------------------------------------------------------ Hebbian with decay
def test_hebbian_with_decay_relaxes_to_eta_post_pre_over_decay_exponentially():
    eta, decay = 2.0, 5.0
    # the projection itself is cut ("pre->post"): its weights still learn, and post stays
    # exactly the teacher's
    ds = run(taught(Hebbian(eta, decay)), {"pre": PRE, "teacher": TEACHER}, 2.0, "pre->post")
    np.testing.assert_array_equal(ds.post.values, np.broadcast_to(TEACHER, (2000, 3)))
    t = ds.time.values[:, None, None]
    closed = eta * P / decay * (1.0 - np.exp(-decay * t))
    np.testing.assert_allclose(weights(ds), closed, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(weights(ds)[-1], eta * P / decay, rtol=1e-4)  # 10 time constants


def test_hebbian_matches_solve_ivp_from_nonzero_weights():
    eta, decay, w0 = 1.5, 2.0, 0.3
    ds = run(taught(Hebbian(eta, decay), initial=w0), {"pre": PRE, "teacher": TEACHER}, 1.0,
             "pre->post")  # fmt: skip
    sol = scipy.integrate.solve_ivp(
        lambda t, w: eta * P.ravel() - decay * w,
        (0.0, 1.0),
        np.full(6, w0),
        t_eval=ds.time.values,
        rtol=1e-10,
        atol=1e-12,
    )
    np.testing.assert_allclose(weights(ds).reshape(-1, 6), sol.y.T, rtol=1e-5, atol=1e-6)


def test_hebbian_without_decay_grows_linearly():
    ds = run(taught(Hebbian(eta=0.5)), {"pre": PRE, "teacher": TEACHER}, 0.4, "pre->post")
    t = ds.time.values[:, None, None]
    np.testing.assert_allclose(weights(ds), 0.5 * P * t, rtol=1e-5, atol=1e-7)


# ------------------------------------------------------------------ three-factor
def test_three_factor_trace_and_weights_follow_their_closed_forms():
    eta, tau, m = 0.8, 0.2, 0.5
    circuit = taught(ThreeFactor(eta, tau), modulator="reward")
    inputs = {"pre": PRE, "teacher": TEACHER, "reward": [m]}
    ds = run(circuit, inputs, 1.0, "pre->post")
    t = ds.time.values[:, None, None]
    closed = eta * m * tau * P * (t - tau * (1.0 - np.exp(-t / tau)))
    np.testing.assert_allclose(weights(ds), closed, rtol=1e-4, atol=1e-7)
    # the eligibility trace itself, from the compiled step's state
    compiled = compile_circuit(circuit, DT)
    params, state = compiled.params("pre->post"), compiled.initial_state()
    x = {k: jnp.asarray(v, jnp.float32) for k, v in inputs.items()}
    for _ in range(300):
        state, _ = compiled.step(params, state, x)
    trace = np.asarray(state.traces["pre->post"])
    np.testing.assert_allclose(trace, tau * P * (1 - np.exp(-0.3 / tau)), rtol=1e-5)


def test_a_later_reward_turns_the_decaying_trace_into_weight():
    """Activity for 0.1 s, reward m from 0.3 s to 0.35 s: the weight change is
    eta m * integral of the decaying trace e(t) = e(0.1) exp(-(t - 0.1) / tau) over the reward."""
    eta, tau, m = 1.0, 0.2, 2.0
    n = 400
    pre, teacher, reward = np.zeros((n, 2)), np.zeros((n, 3)), np.zeros((n, 1))
    pre[:100], teacher[:100] = PRE, TEACHER
    reward[300:350] = m
    ds = run(taught(ThreeFactor(eta, tau), modulator="reward"),
             {"pre": pre, "teacher": teacher, "reward": reward}, 0.4, "pre->post")  # fmt: skip
    w = weights(ds)
    np.testing.assert_array_equal(w[299], np.zeros((3, 2)))  # no reward, no change
    e_end = tau * P * (1 - np.exp(-0.1 / tau))
    integral = e_end * tau * (np.exp(-0.2 / tau) - np.exp(-0.25 / tau))
    np.testing.assert_allclose(w[-1], eta * m * integral, rtol=1e-4, atol=1e-8)
    np.testing.assert_array_equal(w[-1], w[349])  # reward over: the weights stay


def test_a_modulator_per_target_unit_scales_each_row():
    c = Circuit("rows")
    c.add_input("pre", 2)
    c.add_input("teacher", 3, dim="post_unit")
    c.add_input("dopamine_signal", 3, dim="post_unit")
    c.add_population("post", LeakyIntegrator(3, tau=1e-6, output=Linear()), dim="post_unit")
    c.connect("teacher", "post", 1.0)
    c.connect("pre", "post", 0.0, "all_to_all", rule=ThreeFactor(1.0, 0.1),
              modulator="dopamine_signal")  # fmt: skip
    ds = run(c, {"pre": PRE, "teacher": [1.0, 1.0, 1.0], "dopamine_signal": [0.0, 1.0, 2.0]},
             0.2, "pre->post")  # fmt: skip
    w = weights(ds)[-1]
    np.testing.assert_array_equal(w[0], 0.0)
    np.testing.assert_allclose(w[2], 2 * w[1], rtol=1e-6)


# ------------------------------------------------------------------ recruitment
def recruiting(capacity=3, width=0.15, threshold=0.45):
    c = Circuit("recruiting")
    c.add_input("pattern", 4, dim="feature")
    c.add_population("cells", LeakyIntegrator(capacity, tau=1e-6, output=Linear()), dim="cell")
    c.connect("pattern", "cells", pattern=np.zeros((capacity, 4)), transfer="gaussian_match",
              width=width, rule=Recruitment(threshold, width))  # fmt: skip
    return c.build()


SEQUENCE = np.array(
    [
        [1.0, 0.0, 0.5, 0.5],  # novel: row 0
        [1.0, 0.0, 0.5, 0.5],  # stored
        [0.0, 0.0, 0.0, 0.0],  # no pattern: nothing stored
        [0.0, 1.0, 0.2, 0.9],  # novel: row 1
        [1.02, 0.0, 0.5, 0.52],  # close to row 0 (match 0.98): not novel
        [0.5, 0.5, 0.5, 0.5],  # novel: row 2
        [-1.0, 0.0, 0.0, 0.0],  # novel, but every row is taken
    ],
    np.float32,
)


def test_recruitment_fills_rows_in_order_only_when_novel():
    ds = nr.simulate(recruiting(), {"pattern": SEQUENCE}, DT,
                     recording=["cells", "weights:pattern->cells"])  # fmt: skip
    w = ds["weights:pattern->cells"].values
    assert ds["weights:pattern->cells"].dims == ("time", "cell", "feature")
    expected_rows = [
        [SEQUENCE[0], 0, 0],
        [SEQUENCE[0], 0, 0],
        [SEQUENCE[0], 0, 0],
        [SEQUENCE[0], SEQUENCE[3], 0],
        [SEQUENCE[0], SEQUENCE[3], 0],
        [SEQUENCE[0], SEQUENCE[3], SEQUENCE[5]],
        [SEQUENCE[0], SEQUENCE[3], SEQUENCE[5]],
    ]
    for k, rows in enumerate(expected_rows):
        np.testing.assert_array_equal(w[k], np.array([np.broadcast_to(r, 4) for r in rows]))
    # the cells read the rows stored before the step: the Gaussian match, 0 for empty rows
    d2 = np.sum((SEQUENCE[4] - SEQUENCE[0]) ** 2)
    np.testing.assert_allclose(ds.cells.values[4, 0], np.exp(-d2 / (2 * 0.15**2)), rtol=1e-5)
    assert ds.cells.values[4, 2] == 0.0
    assert np.all(ds.cells.values[0] == 0.0)  # nothing was stored when the first one came


@pytest.mark.parametrize("capacity", [16, 64])
def test_recruitment_stores_what_the_hippocampal_map_stores(capacity):
    """The rule recruits as the hippocampal map of Koene et al. does (a new cell in the first
    free slot when the best Gaussian match is below the threshold; an all-zero pattern standing
    for an invalid place code), checked against a plain reference loop."""
    from neurorat.models.rat import hippocampus as hip

    rng = np.random.default_rng(3)
    codes = rng.uniform(-1, 1, (60, 4)).astype(np.float32) * 0.6
    codes[10:14] = codes[9] + 0.01  # revisits: no recruitment
    codes[20] = 0.0  # landmarks hidden: no place code
    params = hip.HippocampalParams(capacity=capacity)
    stored, n = np.zeros((capacity, 4), np.float32), 0
    for code in codes:
        match = np.exp(-np.sum((stored[:n] - code) ** 2, axis=-1) / (2 * params.place_width**2))
        best = match.max() if n else 0.0
        if np.any(code != 0) and best < params.recruit_threshold and n < capacity:
            stored[n], n = code, n + 1
    ds = nr.simulate(recruiting(capacity, params.place_width, params.recruit_threshold),
                     {"pattern": codes}, DT, recording=["weights:pattern->cells"])  # fmt: skip
    np.testing.assert_array_equal(ds["weights:pattern->cells"].values[-1], stored)
    recruited = n
    assert recruited == capacity if capacity < 55 else 3 < recruited < 55  # full / revisits


# ------------------------------------------------------------------ recording, lesions, windows
def test_recorded_weights_round_trip_through_netcdf(tmp_path):
    ds = run(taught(Hebbian(1.0, 1.0)), {"pre": PRE, "teacher": TEACHER}, 0.05, "pre->post")
    assert ds["weights:pre->post"].dims == ("time", "post_unit", "pre_unit")
    back = nr.load(nr.save(ds, tmp_path / "weights.nc"))
    xr.testing.assert_identical(back, ds)


def test_a_projection_lesion_on_a_plastic_projection_changes_the_output():
    circuit = taught(Hebbian(1.0, 0.5), initial=0.4)
    inputs = {"pre": PRE, "teacher": TEACHER}
    intact, cut, half = (run(circuit, inputs, 0.2, x) for x in (None, "pre->post", "pre->post=0.5"))
    assert np.all(intact.post.values[-1] > cut.post.values[-1] + 0.1)
    np.testing.assert_array_equal(cut.post.values[-1], TEACHER)
    assert np.all(cut.post.values[-1] < half.post.values[-1])
    assert np.all(half.post.values[-1] < intact.post.values[-1])


def test_a_learning_off_window_stops_learning_only_inside_it():
    circuit = taught(Hebbian(eta=1.0, decay=2.0))
    inputs = {"pre": PRE, "teacher": TEACHER}
    sham = run(circuit, inputs, 0.4, "pre->post")
    ds = run(circuit, inputs, 0.4, "pre->post+learning(pre->post)@0.1:0.2")
    w, t = weights(ds), ds.time.values
    before, inside, after = t < 0.1 - 1e-9, (t > 0.1 - 1e-9) & (t < 0.2 - 1e-9), t > 0.2 - 1e-9
    np.testing.assert_array_equal(w[before], weights(sham)[before])
    assert np.all(w[inside] == w[np.flatnonzero(before)[-1]])  # held constant in the window
    changes = np.abs(np.diff(w[after], axis=0)).max(axis=(1, 2))
    assert np.all(changes > 0)  # and learning again after it
    assert np.all(np.abs(np.diff(w[before], axis=0)).max(axis=(1, 2)) > 0)


def test_a_learning_gain_scales_the_weight_change():
    circuit = taught(Hebbian(eta=1.0))
    inputs = {"pre": PRE, "teacher": TEACHER}
    full = run(circuit, inputs, 0.1, "pre->post")
    half = run(circuit, inputs, 0.1, "pre->post+learning(pre->post)=0.5")
    np.testing.assert_allclose(weights(half), 0.5 * weights(full), rtol=1e-5)


def test_learning_conditions_vmap_like_single_runs():
    circuit = taught(Hebbian(1.0, 1.0), initial=0.2)
    inputs = {"pre": PRE, "teacher": TEACHER}
    lesions = ["sham", "learning(pre->post)@0.02:0.04", "pre->post=0.5"]
    batch = nr.simulate(circuit, inputs, DT, duration=0.06, conditions=lesions,
                        recording=["post", "weights:pre->post"])  # fmt: skip
    for i, lesion in enumerate(lesions):
        alone = run(circuit, inputs, 0.06, lesion)
        np.testing.assert_allclose(batch["weights:pre->post"].values[i], weights(alone), atol=1e-7)


# ------------------------------------------------------------------ refused
def test_a_learning_lesion_names_a_plastic_projection():
    circuit = taught(Hebbian())
    with pytest.raises(LesionError, match="'teacher->post' is not plastic.*'pre->post'"):
        resolve_lesion("learning(teacher->post)", circuit)
    with pytest.raises(LesionError, match="did you mean 'pre->post'"):
        resolve_lesion("learning(pre->pots)", circuit)
    with pytest.raises(LesionError, match=r"outside \[0, 1\]"):
        resolve_lesion("learning(pre->post)=2", circuit)
    resolved = resolve_lesion("learning(pre->post)@0:1+pre->post", circuit)
    assert resolved.mapping == {
        "learning(pre->post)@0:1": ("learning(pre->post)",),
        "pre->post": ("pre->post",),
    }


def test_bad_plastic_projections_are_refused_when_connected():
    c = Circuit()
    c.add_input("pre", 2)
    c.add_input("wide", 2)
    c.add_population("post", LeakyIntegrator(3))
    with pytest.raises(CircuitError, match="needs a modulator="):
        c.connect("pre", "post", 0.0, "all_to_all", rule=ThreeFactor())
    with pytest.raises(CircuitError, match="modulator 'wide' .* has 2 units; it needs 1 or"):
        c.connect("pre", "post", 0.0, "all_to_all", rule=ThreeFactor(), modulator="wide")
    with pytest.raises(CircuitError, match="did you mean 'pre'"):
        c.connect("pre", "post", 0.0, "all_to_all", rule=ThreeFactor(), modulator="pr")
    with pytest.raises(CircuitError, match="reads no modulator"):
        c.connect("pre", "post", 0.0, "all_to_all", rule=Hebbian(), modulator="pre")
    with pytest.raises(CircuitError, match="transfer='gaussian_match' and width=0.15"):
        c.connect("pre", "post", 0.0, "all_to_all", rule=Recruitment())
    with pytest.raises(CircuitError, match="must be a learning rule"):
        c.connect("pre", "post", 0.0, "all_to_all", rule="hebbian")
    with pytest.raises(CircuitError, match="positive width"):
        c.connect("pre", "post", pattern=np.zeros((3, 2)), transfer="gaussian_match")
    with pytest.raises(CircuitError, match="did you mean 'gaussian_match'"):
        c.connect("pre", "post", pattern=np.zeros((3, 2)), transfer="gausian_match", width=1.0)
    with pytest.raises(ValueError, match="Hebbian decay must be finite and non-negative"):
        Hebbian(decay=-1.0)
    with pytest.raises(ValueError, match="ThreeFactor tau_e must be finite and positive"):
        ThreeFactor(tau_e=0.0)


def test_recording_unknown_weights_names_the_plastic_projections():
    with pytest.raises(CircuitError, match="did you mean 'weights:pre->post'"):
        nr.simulate(taught(Hebbian()), {"pre": PRE}, DT, duration=0.01,
                    recording=["weights:pre->psot"])  # fmt: skip


# ------------------------------------------------------------------ gated imprint, stored memory
def imprinting(stored=True):
    """``code`` (2 values) is imprinted on the most active of 3 ``cells`` (driven by ``drive``
    within one step); with ``stored`` the projection is a memory that drives nothing."""
    c = Circuit("imprinting")
    c.add_input("code", 2, dim="feature", area="cortex")
    c.add_input("drive", 3, dim="cell")
    c.add_population("cells", LeakyIntegrator(3, tau=1e-6, output=Linear()), dim="cell")
    c.connect("drive", "cells", 1.0)
    if stored:
        c.connect("code", "cells", pattern=np.zeros((3, 2)), rule=Imprint(0.4),
                  modulator="cells", transfer="stored")  # fmt: skip
    return c.build()


IMPRINT_CODE = np.array([[0, 0], [0.5, -1], [0.5, -1], [0.2, 0.3], [0.7, 0.1]], np.float32)
IMPRINT_DRIVE = np.array(
    [[0, 0.9, 0], [0.1, 0.9, 0.3], [0.1, 0.2, 0.3], [0.8, 0.1, 0], [0.1, 0.95, 0]], np.float32
)


def test_imprint_writes_the_pattern_into_the_row_of_the_most_active_gate_unit():
    """Hand computation: the gate is the cells' output read this step (the previous step's
    drive); a write needs a pattern and a gate above 0.4, and overwrites the row."""
    ds = nr.simulate(imprinting(), {"code": IMPRINT_CODE, "drive": IMPRINT_DRIVE}, DT,
                     recording=["cells", "weights:code->cells"])  # fmt: skip
    w = ds["weights:code->cells"].values
    expected = np.zeros((5, 3, 2), np.float32)
    # step 0: no pattern; step 1: gate (0, 0.9, 0) -> row 1; step 2: gate (0.1, 0.9, 0.3) -> row 1
    # again; step 3: gate (0.1, 0.2, 0.3) below 0.4 -> nothing; step 4: gate (0.8, .1, 0) -> row 0
    expected[1:, 1] = IMPRINT_CODE[1]
    expected[4:, 0] = IMPRINT_CODE[4]
    np.testing.assert_allclose(w, expected)
    np.testing.assert_allclose(ds.cells.values, IMPRINT_DRIVE, rtol=1e-6)


def test_a_stored_projection_drives_nothing_but_its_lesion_and_window_act_on_it():
    inputs = {"code": IMPRINT_CODE, "drive": IMPRINT_DRIVE}
    with_memory = nr.simulate(imprinting(), inputs, DT, recording=["cells"])
    without = nr.simulate(imprinting(stored=False), inputs, DT, recording=["cells"])
    np.testing.assert_array_equal(with_memory.cells.values, without.cells.values)
    ds = nr.simulate(imprinting(), inputs, DT, recording=["weights:code->cells"],
                     conditions=["sham", "learning(code->cells)@0:0.0025", "cortex"])  # fmt: skip
    w = ds["weights:code->cells"].values
    assert w[0, -1].any()
    # learning off for steps 0-1: the write of step 2 (row 1) and of step 4 (row 0) remain
    np.testing.assert_allclose(w[1, 1], 0.0)
    np.testing.assert_allclose(w[1, -1, 1], IMPRINT_CODE[2])
    assert not w[2].any()  # the area 'cortex' holds the input: silenced, no pattern arrives


def test_a_stored_projection_needs_a_rule_and_no_width():
    c = Circuit("bad")
    c.add_input("code", 2)
    c.add_population("cells", LeakyIntegrator(3))
    with pytest.raises(CircuitError, match="needs a learning rule"):
        c.connect("code", "cells", pattern=np.zeros((3, 2)), transfer="stored")
    with pytest.raises(CircuitError, match="width= of"):
        c.connect("code", "cells", pattern=np.zeros((3, 2)), transfer="stored", width=0.2,
                  rule=Imprint(), modulator="cells")  # fmt: skip
    with pytest.raises(CircuitError, match="area of 'cue' must be a non-empty string"):
        c.add_input("cue", 2, area="")


def test_inputs_with_an_area_belong_to_it_and_round_trip():
    d = imprinting()
    assert d.areas == {"cortex": ["code"]}
    assert d.inputs["code"].area == "cortex" and d.inputs["drive"].area is None
    back = nr.circuits.CircuitDescription.from_json(d.to_json())
    assert back.inputs["code"].area == "cortex"
    assert isinstance(back.projections["code->cells"].rule, Imprint)
    assert "[cortex]" in d.describe(file=None)
