"""`neurorat.fit` end to end on very short stages: the outputs, the loss recomputed from the
measures, the candidates' parameters reaching the simulation, resume after a kill equal to an
uninterrupted fit, and a folder holding another fit refused."""

from __future__ import annotations

import numpy as np
import pytest

from neurorat.environments.constants import STAGES
from neurorat.errors import FitError
from neurorat.fit import load_fit, plan_fit, read_parameters, run_fit
from neurorat.fit import search as search_module
from neurorat.fit.loss import load_targets, penalty
from neurorat.recordings.netcdf import load

STEPS = 40
TINY = dict(
    population=4,
    generations=2,
    seeds="0-1",
    batch_size=16,
    sigma=0.2,
    protocol_options=dict.fromkeys(STAGES, STEPS),
)


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    """One tiny fit, uninterrupted: the reference the other tests compare against."""
    out = tmp_path_factory.mktemp("fit") / "fit"
    return run_fit(plan_fit(None, out, **TINY))


def test_a_fit_writes_its_outputs(fitted):
    out = fitted.out
    for name in ("fit.nc", "best.toml", "convergence.png", "tradeoff.png", "report.md",
                 "fit.json", "state.pkl"):  # fmt: skip
        assert (out / name).stat().st_size > 0, name
    ds = load(out / "fit.nc")
    targets = load_targets()
    assert ds.sizes["generation"] == 2 and ds.sizes["candidate"] == 4
    assert list(ds["parameter"].values) == plan_fit(None, out, **TINY).space.paths
    assert list(ds["target"].values) == targets.names
    # every value inside its search range, and the value the unit point maps to
    low, high = ds["low"].values, ds["high"].values
    assert np.all((ds["value"].values >= low) & (ds["value"].values <= high))
    np.testing.assert_allclose(
        ds["value"].values, low + np.clip(ds["unit"].values, 0, 1) * (high - low), rtol=1e-5
    )
    # the loss is the weighted penalty of the targets' excesses, and each excess is the target's
    # own of the recorded measure
    names = list(ds["measure_name"].values)
    for g in range(2):
        for c in range(4):
            excess = [t.excess(float(ds["measure"].values[g, c, names.index(t.measure)]))
                      for t in targets.targets]  # fmt: skip
            np.testing.assert_allclose(ds["excess"].values[g, c], excess)
            weights = np.array([t.weight for t in targets.targets])
            assert ds["loss"].values[g, c] == pytest.approx(
                float((weights * penalty(np.array(excess))).sum())
            )
    assert ds["best_loss"].values[-1] == pytest.approx(ds["loss"].values.min())
    # best.toml is a parameter file holding the best candidate
    assert read_parameters(out / "best.toml") == pytest.approx(fitted.best_parameters)
    g, c = fitted.best
    assert fitted.best_loss == ds["loss"].values.min() == ds["loss"].values[g, c]
    report = (out / "report.md").read_text()
    assert "| clean_selection_recall | within | 98.3% |" in report


def test_the_candidates_parameters_reach_the_simulation(fitted):
    """Different candidates give different rats: the per-run metrics of a generation's study
    differ between candidates (on the same seeds), and the lesioned group differs from sham."""
    study = load(fitted.out / "generations" / "gen-0000" / "study.nc")
    assert list(study.condition.values) == [
        f"c{i:02d}{group}" for i in range(4) for group in ("", "-amygdala")
    ]

    def differing(a, b):
        return [v for v in study.data_vars if study[v].dtype.kind in "fi"
                and not np.array_equal(study[v].sel(condition=a).values,
                                       study[v].sel(condition=b).values)]  # fmt: skip

    for other in ("c01", "c02", "c03"):
        assert differing("c00", other), other  # another candidate, another rat
    assert differing("c00", "c00-amygdala")  # the group's lesion acts


def test_resume_after_a_kill_equals_the_uninterrupted_fit(fitted, tmp_path, monkeypatch):
    out = tmp_path / "fit"
    real = search_module._evaluate
    calls = []

    def killed_in_second_generation(plan, generation, candidates, meter):
        calls.append(generation)
        if generation == 1:
            raise KeyboardInterrupt  # as a SIGTERM at a chunk boundary
        return real(plan, generation, candidates, meter)

    monkeypatch.setattr(search_module, "_evaluate", killed_in_second_generation)
    with pytest.raises(KeyboardInterrupt):
        run_fit(plan_fit(None, out, **TINY))
    assert calls == [0, 1]
    assert load_fit(out).generations == 1  # the first generation is kept
    monkeypatch.setattr(search_module, "_evaluate", real)
    plan = plan_fit(None, out, **TINY)
    assert plan.done == 1 and "resuming" in plan.describe()
    resumed = run_fit(plan)
    for name in ("unit", "loss", "measure", "excess"):
        np.testing.assert_array_equal(resumed.history[name].values, fitted.history[name].values)


def test_a_finished_fit_continues_with_more_generations(fitted, tmp_path):
    out = tmp_path / "fit"
    run_fit(plan_fit(None, out, **{**TINY, "generations": 1}))
    plan = plan_fit(None, out, **TINY)  # generations 2: one more
    assert plan.done == 1
    longer = run_fit(plan)
    np.testing.assert_array_equal(longer.history["unit"].values, fitted.history["unit"].values)


@pytest.mark.parametrize(
    ("change", "word"),
    [({"population": 5}, "population"), ({"seeds": "0-2"}, "seeds"), ({"sigma": 0.3}, "sigma"),
     ({"free": ["motor.disinhibition=0.5:0.9"]}, "space")],
)  # fmt: skip
def test_a_folder_holding_another_fit_is_refused(fitted, change, word):
    with pytest.raises(FitError, match=f"holds another fit \\({word} differs"):
        plan_fit(None, fitted.out, **{**TINY, **change})


@pytest.mark.parametrize(
    ("options", "words"),
    [
        ({"seeds": "95-104"}, ["seed 100 is outside the development range 0-99"]),
        ({"population": 3}, ["population must be at least 4"]),
        ({"generations": 0}, ["generations must be at least 1"]),
        ({"sigma": 0}, ["sigma"]),
        ({"seeds": "0,0"}, ["seed 0 is given twice"]),
        ({"seeds": [3, 3]}, ["distinct"]),
        ({"physics": "brx"}, ["brx"]),
        ({"free": ["motor.disinhibiton=0.3:0.9"]}, ["did you mean 'motor.disinhibition'"]),
    ],
)
def test_bad_options_are_refused_before_any_work(tmp_path, monkeypatch, options, words):
    def boom(*args, **kwargs):
        raise AssertionError("a generation ran despite bad input")

    monkeypatch.setattr(search_module, "_evaluate", boom)
    with pytest.raises(FitError) as error:
        plan_fit(None, tmp_path / "fit", **{**TINY, **options})
    for word in words:
        assert word in str(error.value)
    assert not (tmp_path / "fit").exists()


def test_a_folder_with_other_files_is_refused(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(FitError, match="not empty and holds no fit"):
        plan_fit(None, tmp_path, **TINY)
