"""Property-based tests of issue 23: a study run's identity over generated conditions; parameter
values across every declared range (accepted, and short runs that end finite); damaged files
for every reader (the same data, or refused); hand-edited manifests (planned, or refused with a
one-line error). A wrong result, a traceback or a hang is a failure."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap

import click
import numpy as np
import pytest
import xarray as xr
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from neurorat.lesion import Lesion, LesionError, LesionTerm
from neurorat.models.rat.brain import brain_parameters
from neurorat.parameters import ParameterError
from neurorat.recordings.netcdf import save
from neurorat.studies import StudyError, plan_study, store, study

FUZZ = settings(
    max_examples=200,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
FEW = settings(FUZZ, max_examples=4)


# ------------------------------------------------------------------------ 1. study identity
TARGETS = ["amygdala", "stn", "place_cells->amygdala", "hippocampus.place_width", "dopamine"]
VALUES = st.one_of(
    st.none(),
    st.sampled_from([0.0, -0.0, 0.25, 0.5, 1.0, 0.1234567, 0.1234568]),
    st.floats(0.0, 1.0, allow_nan=False),
)
WINDOWS = st.one_of(
    st.none(),
    st.tuples(
        st.one_of(st.none(), st.integers(0, 4).map(float)),
        st.one_of(st.none(), st.integers(5, 9).map(float)),
        st.sampled_from(["s", "ms", "steps"]),
    ),
)


@st.composite
def terms(draw):
    target = draw(st.sampled_from(TARGETS))
    learning = target == "place_cells->amygdala" and draw(st.booleans())
    window = draw(WINDOWS)
    start, stop, unit = (None, None, "s") if window is None else window
    if start is None and stop is None:
        unit = "s"
    return LesionTerm(target, draw(VALUES), start, stop, unit, learning)


@st.composite
def lesions(draw):
    try:
        return Lesion(tuple(draw(st.lists(terms(), max_size=4))))
    except LesionError:  # a target twice at overlapping times: not a condition
        assume(False)


def canonical(lesion: Lesion):
    """The oracle: what makes two conditions the same (as documented), independently coded."""
    out = []
    for t in lesion.terms:
        value = 0.0 if t.value is None else float(t.value) + 0.0
        out.append((t.target, value, t.start, t.stop, t.unit, t.learning))
    return sorted(out, key=repr)


@FUZZ
@given(a=lesions(), b=lesions(), order=st.randoms())
def test_study_keys_are_equal_exactly_for_equal_conditions(a, b, order):
    key = store.lesion_key
    assert (key(a) == key(b)) == (canonical(a) == canonical(b)), (str(a), str(b))
    shuffled = list(a.terms)
    order.shuffle(shuffled)
    assert key(Lesion(tuple(shuffled))) == key(a)
    assert key(Lesion.parse(str(a))) == key(a), str(a)  # the label is exact


@settings(FUZZ, max_examples=40)
@given(a=lesions(), b=lesions())
def test_a_plan_runs_distinct_conditions_apart_and_merges_equal_ones(a, b):
    try:
        plan = plan_study("plus_maze", {"a": a, "b": b}, 2,
                          protocol_options={"pretraining": 100, "training": 100, "recall": 100})  # fmt: skip
    except (LesionError, StudyError):  # a window that never acts, a parameter out of range
        assume(False)
    distinct = 1 if canonical(a) == canonical(b) else 2
    assert plan.n_cells == 4 and plan.n_runs == 2 * distinct, (str(a), str(b))


# ------------------------------------------------------- 3. parameter values, every range
SPACE = brain_parameters()
NUMERIC = {p: s for p, s in SPACE.items() if s.kind in ("float", "int")}


def in_range(spec):
    low = spec.low if not spec.positive else math.nextafter(0.0, 1.0)
    if spec.kind == "int":
        return st.integers(int(math.ceil(low)), int(spec.high))
    return st.one_of(st.sampled_from([low, spec.high]),
                     st.floats(low, spec.high, allow_nan=False))  # fmt: skip


@FUZZ
@given(data=st.data())
def test_every_value_of_a_declared_range_is_accepted_and_outside_refused(data):
    path = data.draw(st.sampled_from(sorted(NUMERIC)))
    spec = NUMERIC[path]
    value = data.draw(in_range(spec))
    text = f"{path}={value!r}"
    assert SPACE.parse(text)  # accepted as typed on the command line
    above = data.draw(st.booleans())
    if spec.positive:
        beyond = spec.high * 2 + 1 if above else 0.0
    else:
        beyond = spec.high * 2 + 1 if above else spec.low - abs(spec.low) - 1
    if spec.kind == "int":
        beyond = int(beyond)
    with pytest.raises(ParameterError, match="outside the allowed range"):
        SPACE.parse(f"{path}={beyond!r}")


PER_RUN = {p: s for p, s in NUMERIC.items() if not s.static and s.kind == "float"}
LANES = 8


@pytest.fixture(scope="module")
def short_experiment():
    from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment, PlusMazeProtocol

    return PlusMazeExperiment("kinematic", protocol=PlusMazeProtocol(80, 80, 80))


@pytest.mark.slow
@settings(FEW, max_examples=3)
@given(data=st.data())
def test_short_runs_with_every_per_run_parameter_drawn_across_its_range_end_finite(
    short_experiment, data
):
    """Each lane sets *every* per-run parameter at once, drawn across its range (bounds
    included): the values interact as they will in a study; every lane must end finite."""
    conditions = []
    for _ in range(LANES):
        settings_ = {p: data.draw(in_range(s), label=p) for p, s in sorted(PER_RUN.items())}
        conditions.append("+".join(f"{p}={v!r}" for p, v in settings_.items()))
    failures = []
    pairs = [(c, seed) for seed, c in enumerate(conditions)]
    records = short_experiment.run_pairs(pairs, failures=failures)
    assert failures == [None] * LANES, [f and f.reason for f in failures]
    for name, values in records.items():
        if np.asarray(values).dtype.kind == "f":
            assert np.isfinite(values).all(), name


STATIC = ["brain.control_dt", "brain.substeps", "brain.capacity", "brain.override_gain",
          "brain.override_threshold", "brain.override_inhibition"]  # fmt: skip


@pytest.mark.slow
@settings(FEW, max_examples=3)
@given(data=st.data())
def test_short_runs_with_static_parameters_drawn_across_their_ranges_end_finite_or_are_refused(
    tmp_path_factory, data
):
    from click.testing import CliRunner

    from neurorat.cli import main

    sets = []
    for path in STATIC:
        value = data.draw(in_range(NUMERIC[path]), label=path)
        sets += ["--set", f"{path}={value!r}"]
    if data.draw(st.booleans(), label="spiking"):
        sets += ["--set", "brain.neurons=lif", "--set", "brain.neurons_per_channel=2"]
    out = tmp_path_factory.mktemp("static") / "run"
    result = CliRunner().invoke(main, ["run", "plus-maze", "--steps-per-stage", "20", *sets,
                                       "--out", str(out)])  # fmt: skip
    assert "Traceback" not in result.output, result.output
    assert result.exit_code in (0, 2), result.output  # finite, or refused before any work
    if result.exit_code == 2:
        assert "whole number of spiking steps" in result.output and not out.exists()
    else:
        metrics = json.loads((out / "metrics.json").read_text())
        assert metrics["place_cells"] >= 0


# --------------------------------------------------------- 4. damaged files, every reader
CHECK = textwrap.dedent(
    """
    import json, os, sys
    import numpy as np
    from neurorat.recordings import integrity as _integrity
    from neurorat.recordings.netcdf import load
    from neurorat.studies import store
    from neurorat.studies.protocols import StudyError

    kind, original, work, damages = sys.argv[1], sys.argv[2], sys.argv[3], json.loads(sys.argv[4])
    data = open(original, "rb").read()
    reference = load(original) if kind == "recording" else None
    if kind == "batch":
        keys = store.done_keys(os.path.dirname(os.path.dirname(original)))
    results = []
    for i, (where, length, byte) in enumerate(damages):
        damaged = bytearray(data)
        start = int(where * len(data))
        damaged[start:start + length] = bytes([byte]) * len(damaged[start:start + length])
        if kind == "recording":
            path = os.path.join(work, f"d{i}.nc")
        else:  # a study folder holding the damaged batch
            folder = os.path.join(work, f"s{i}")
            os.makedirs(os.path.join(folder, "batches"))
            path = os.path.join(folder, "batches", "batch-00000.nc")
        open(path, "wb").write(bytes(damaged))
        read, write = os.pipe()
        child = os.fork()
        if child == 0:
            os.close(read)
            _integrity.give_up_opening_after(10)  # as the command line does
            try:
                if kind == "recording":
                    got = load(path)
                    outcome = "equal" if got.identical(reference) else "WRONG data"
                else:
                    got = store.done_keys(folder)
                    outcome = "equal" if got == keys else "WRONG keys"
            except (ValueError, StudyError):
                outcome = "refused"
            except BaseException as error:
                outcome = f"OTHER {type(error).__name__}: {error}"
            os.write(write, outcome.encode())
            os._exit(0)
        os.close(write)
        _, status = os.waitpid(child, 0)
        outcome = os.read(read, 4096).decode()
        os.close(read)
        if not outcome:  # the open gave up (exit 2: refused, as the command line does)
            outcome = "refused (gave up opening)" if os.WEXITSTATUS(status) == 2 else (
                f"OTHER died with {status}")
        results.append(outcome)
    print(json.dumps(results))
    """
)

DAMAGES = st.lists(
    st.tuples(
        st.floats(0.0, 0.999),
        st.sampled_from([1, 2, 4, 16, 256, 2000]),
        st.sampled_from([0, 255, 0x7F, 0xAA]),
    ),  # fmt: skip
    min_size=25,
    max_size=25,
)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("files")
    rng = np.random.default_rng(0)
    cells = rng.random((300, 16)).astype(np.float32)
    cells[:, 8:] = 0.0
    ds = xr.Dataset(
        {
            "place_cells": (("time", "cell"), cells),
            "reward": (("time",), rng.integers(0, 3, 300)),
            "stage": (("time",), np.array(["training"] * 300)),
            "total": ((), 2.5),
        },
        coords={"time": np.arange(1, 301) * 0.05},
        attrs={"dt": 0.05},
    )
    recording = save(ds, folder / "recording.nc")
    out = folder / "study"
    study("selection", ["sham", "stn"], 2, out=out,
          protocol_options={"phase_duration": 0.05})  # fmt: skip
    return {"recording": recording, "batch": store.batch_files(out)[0], "study": out}


@pytest.mark.parametrize("kind", ["recording", "batch"])
@settings(FUZZ, max_examples=3)
@given(damages=DAMAGES)
def test_a_damaged_netcdf_file_is_read_the_same_or_refused(files, tmp_path_factory, kind,
                                                           damages):  # fmt: skip
    work = tmp_path_factory.mktemp("damaged")
    result = subprocess.run(
        [sys.executable, "-c", CHECK, kind, str(files[kind]), str(work), json.dumps(damages)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    outcomes = json.loads(result.stdout.strip().splitlines()[-1])
    bad = [(d, o) for d, o in zip(damages, outcomes, strict=True)
           if not (o == "equal" or o.startswith("refused"))]  # fmt: skip
    assert not bad, bad


@FUZZ
@given(where=st.floats(0.0, 0.999), length=st.integers(1, 40), byte=st.integers(0, 255))
def test_a_damaged_manifest_or_folder_record_is_read_the_same_or_refused(files, tmp_path_factory,
                                                                         where, length, byte):  # fmt: skip
    from neurorat.cli._output import _owner

    folder = tmp_path_factory.mktemp("json")
    for name in ("manifest.json", "neurorat.json"):
        source = files["study"] / name
        data = bytearray(source.read_bytes()) if source.exists() else bytearray(
            json.dumps({"format": "neurorat-output/1", "command": "lesion"}).encode())  # fmt: skip
        start = int(where * len(data))
        data[start : start + length] = bytes([byte]) * len(data[start : start + length])
        (folder / name).write_bytes(bytes(data))
    try:
        manifest = store.read_manifest(folder)
        original = store.read_manifest(files["study"])
        assert manifest == original  # damage that left the JSON the same
    except StudyError:
        pass
    try:
        owner = _owner(folder)
        assert owner is None or isinstance(owner, str)
    except click.BadParameter as error:
        assert "\n" not in str(error)


# ----------------------------------------------------------------- 11. manifest edits
JSON_VALUES = st.recursive(
    st.one_of(
        st.none(),
        st.booleans(),
        st.integers(-5, 5),
        st.floats(allow_nan=False),
        st.text(max_size=8),
    ),  # fmt: skip
    lambda inner: st.one_of(
        st.lists(inner, max_size=3), st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),  # fmt: skip
    max_leaves=6,
)


def _paths(value, prefix=()):
    yield prefix
    if isinstance(value, dict):
        for key, item in value.items():
            yield from _paths(item, (*prefix, key))
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from _paths(item, (*prefix, i))


@FUZZ
@given(data=st.data())
def test_a_hand_edited_manifest_is_planned_or_refused_in_one_line(files, tmp_path_factory, data):
    original = json.loads((files["study"] / "manifest.json").read_text())
    edited = json.loads(json.dumps(original))
    for _ in range(data.draw(st.integers(1, 3), label="edits")):
        paths = list(_paths(edited))
        path = data.draw(st.sampled_from(paths), label="path")
        if not path:
            edited = data.draw(JSON_VALUES, label="whole")
            continue
        parent = edited
        for key in path[:-1]:
            parent = parent[key]
        if isinstance(parent, dict) and data.draw(st.booleans(), label="delete"):
            del parent[path[-1]]
        else:
            parent[path[-1]] = data.draw(JSON_VALUES, label="value")
    folder = tmp_path_factory.mktemp("edited")
    (folder / "manifest.json").write_text(json.dumps(edited))
    try:
        plan = plan_study("selection", ["sham", "stn"], None, out=folder,
                          protocol_options={"phase_duration": 0.05})  # fmt: skip
    except (StudyError, LesionError) as error:
        message = str(error)
        assert message and "\n" not in message and "Traceback" not in message
        return
    assert plan.n_runs >= 2 and len(plan.seeds) >= 1  # a manifest still valid as edited
