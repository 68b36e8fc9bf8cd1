"""Property-based tests of bad input: every input is either accepted and changes what it claims
to change, or refused with a one-line message naming the bad part (exit status 2 on the command
line). A traceback, a silent no-op or a partial output file is a failure.

These run in the quick loop: small circuits, short runs, and examples bounded in number.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import neurorat as nr
from neurorat._core.seeds import MAX_SEED, SeedError, check_seed, parse_seeds
from neurorat.circuits import resolve_lesion
from neurorat.cli import main
from neurorat.models.gpr import basal_ganglia

CHANNELS = 3
DT = 0.001
STEPS = 40
SALIENCE = np.array([0.6, 0.45, 0.3], np.float32)  # every nucleus active on some channel
FUZZ = settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)


@pytest.fixture(scope="module")
def circuit():
    return basal_ganglia(CHANNELS)


@pytest.fixture(scope="module")
def sham(circuit):
    return _run(circuit, "sham")


def _run(circuit, lesion):
    return nr.simulate(circuit, {"salience": SALIENCE}, DT, duration=STEPS * DT, lesion=lesion)


def _one_line(message: str) -> bool:
    return bool(message.strip()) and "\n" not in message.strip() and "Traceback" not in message


# ------------------------------------------------------------------------------ lesion strings
NAMES = [
    "stn", "gpe", "gpi", "striatum_d1", "striatum_d2", "salience", "basal_ganglia",
    "gpe->stn", "stn->gpi", "salience->stn", "striatum_d1->gpi", "dopamine",
    # near misses and junk
    "STN", "stm", "gpx", "gpe->gpe", "a->b->c", "dopamin", "", "->", "1stn", "st n",
]  # fmt: skip
NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=32).map(lambda x: f"{x:g}"),
    st.sampled_from(["0", "0.5", "1", "-0.5", "2", "1e-3", "nan", "inf", "x", "", "0.5.5"]),
)
WINDOW_NUMBER = st.one_of(
    st.floats(-0.1, 0.1, allow_nan=False).map(lambda x: f"{x:.4g}"),
    st.sampled_from(["", "0", "0.01", "0.02", "0.039", "0.04", "1", "-5", "99999", "nan"]),
)
UNITS = st.sampled_from(["", "", "s", "ms", "steps", "step", "h"])


@st.composite
def lesion_terms(draw):
    text = draw(st.sampled_from(NAMES))
    if draw(st.booleans()):
        text += "=" + draw(NUMBERS)
    if draw(st.booleans()):
        text += f"@{draw(WINDOW_NUMBER)}:{draw(WINDOW_NUMBER)}{draw(UNITS)}"
    return text


LESIONS = st.one_of(
    st.lists(lesion_terms(), min_size=1, max_size=3).map("+".join),
    st.text(max_size=20),
)


def _gains_and_levels(circuit, lesion):
    """What the accepted lesion claims: the gain table's entries and parameter levels."""
    resolved = resolve_lesion(lesion, circuit, DT)
    table, overrides = resolved.table(), resolved.parameters
    claims_gain = bool(np.any(table[..., 0] != 1.0))
    defaults = {k: v.default for k, v in circuit.parameters.items()}
    claims_level = any(not math.isclose(v, defaults[k]) for k, v in overrides.items())
    return claims_gain, claims_level


@FUZZ
@given(spec=LESIONS)
def test_lesion_strings_are_refused_clearly_or_change_the_output(circuit, sham, spec):
    try:
        ds = _run(circuit, spec)
    except ValueError as error:  # LesionError, CircuitError and SeedError are ValueErrors
        message = str(error)
        assert _one_line(message), message
        return
    lesion = nr.Lesion.parse(spec)
    claims_gain, claims_level = _gains_and_levels(circuit, lesion)
    changed = any(
        not np.array_equal(ds[name].values, sham[name].values) for name in circuit.populations
    )
    if claims_gain or claims_level:
        assert changed, f"lesion {spec!r} was accepted but changed nothing (a silent no-op)"
    else:
        assert not changed, f"lesion {spec!r} claims no change but changed the output"


def test_a_window_between_two_steps_is_refused(circuit):
    """A window inside the run that holds no step time is a silent no-op, so it is refused."""
    with pytest.raises(ValueError, match=r"stn"):
        _run(circuit, "stn@0.0101:0.0109")


# ------------------------------------------------------------------------------ input arrays
ARRAYS = st.one_of(
    st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), max_size=5),
    st.lists(st.lists(st.floats(-2, 2, width=32), min_size=1, max_size=4), max_size=6),
    st.floats(allow_nan=True, allow_infinity=True, width=32),
)


@FUZZ
@given(value=ARRAYS, duration=st.one_of(st.none(), st.sampled_from([0.0, -1.0, 0.01, math.nan])))
def test_input_arrays_are_refused_clearly_or_run(circuit, value, duration):
    try:
        ds = nr.simulate(circuit, {"salience": value}, DT, duration=duration, recording=["gpi"])
    except ValueError as error:
        assert _one_line(str(error)), str(error)
        return
    a = np.asarray(value, np.float32)
    assert np.all(np.isfinite(a))
    assert ds.gpi.dims == ("time", "channel")
    assert ds.sizes["channel"] == CHANNELS
    assert np.all(np.isfinite(ds.gpi.values))


# ------------------------------------------------------------------------------ seeds
@FUZZ
@given(
    seed=st.one_of(st.integers(-(2**40), 2**40), st.floats(), st.booleans(), st.text(max_size=4))
)
def test_seeds_are_in_range_or_refused(seed):
    try:
        value = check_seed(seed)
    except SeedError as error:
        assert _one_line(str(error))
        in_range = isinstance(seed, int) and not isinstance(seed, bool) and 0 <= seed <= MAX_SEED
        assert not in_range
        return
    assert value == seed and 0 <= value <= MAX_SEED


@FUZZ
@given(text=st.one_of(
    st.text(alphabet="0123456789-, x", max_size=12),
    st.integers(0, 2**33).map(str),
))  # fmt: skip
def test_seed_text_is_refused_clearly_or_gives_distinct_seeds(text):
    try:
        seeds = parse_seeds(text, max_count=10_000)
    except SeedError as error:
        assert _one_line(str(error))
        return
    assert len(seeds) >= 1
    assert seeds[0] >= 0 and seeds[-1] <= MAX_SEED
    if not isinstance(seeds, range):
        assert len(set(seeds)) == len(seeds)


# ------------------------------------------------------------------------------ CLI options
FLOAT_TEXT = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["nan", "inf", "-inf", "0", "-1", "2", "1e-9", "0.001", "abc", ""]),
)


@pytest.fixture
def no_computation(monkeypatch):
    """Record the arguments of the selection experiment instead of running it."""
    import neurorat.experiments.selection.experiment as selection

    calls = []

    def fake(*args, **kwargs):
        calls.append((args, kwargs))
        raise SystemExit(0)

    monkeypatch.setattr(selection, "standard_experiment", fake)
    monkeypatch.setattr(selection, "efficiency_sweep", fake)
    return calls


@FUZZ
@given(option=st.sampled_from(["--dt", "--dopamine"]), value=FLOAT_TEXT)
def test_selection_numeric_options(tmp_path_factory, no_computation, option, value):
    out = tmp_path_factory.mktemp("sel")
    no_computation.clear()
    result = CliRunner().invoke(main, ["selection", option, value, "--out", str(out)])
    if result.exit_code == 2:
        assert option in result.output, result.output
        assert "Traceback" not in result.output
        assert not no_computation, "refused after the computation started"
        assert not (out / "selection.nc").exists()
        return
    assert result.exit_code == 0, result.output
    number = float(value)
    assert math.isfinite(number)
    assert len(no_computation) == 1
    args, kwargs = no_computation[0]
    passed = list(args) + list(kwargs.values())
    assert any(isinstance(a, float) and a == number for a in passed), (passed, number)


@FUZZ
@given(option=st.sampled_from(["--step", "--duration", "--dt"]), value=FLOAT_TEXT)
def test_sweep_numeric_options(tmp_path_factory, no_computation, option, value):
    out = tmp_path_factory.mktemp("sweep")
    no_computation.clear()
    result = CliRunner().invoke(main, ["selection-sweep", option, value, "--out", str(out)])
    if result.exit_code == 2:
        assert option in result.output, result.output
        assert "Traceback" not in result.output
        assert not no_computation
        return
    assert result.exit_code == 0, result.output
    assert math.isfinite(float(value))
    assert len(no_computation) == 1


@FUZZ
@given(spec=LESIONS)
def test_cli_lesion_option_is_refused_before_work_or_passed_on(
    tmp_path_factory, no_computation, spec
):
    assume(not spec.startswith("-"))
    out = tmp_path_factory.mktemp("lesion")
    no_computation.clear()
    result = CliRunner().invoke(main, ["selection", "--lesion", spec, "--out", str(out)])
    assert "Traceback" not in result.output
    if result.exit_code == 2:
        assert not no_computation
        lines = [line for line in result.output.splitlines() if line.startswith("Error")]
        assert len(lines) == 1, result.output
        assert re.search(r"lesion", result.output, re.IGNORECASE)
        return
    assert result.exit_code == 0, result.output
    assert len(no_computation) == 1
