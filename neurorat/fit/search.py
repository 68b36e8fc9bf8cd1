"""``fit``: CMA-ES over the brain's open parameters, each generation one vmapped study.

The flow is :func:`plan_fit` (check the targets, the search space, the seeds and options, and an
existing output folder; nothing runs) then :func:`run_fit` (the generations); :func:`fit` does
both. A generation's candidates x groups x seeds are ONE plus-maze study
(:func:`neurorat.studies.plan_study` / :func:`~neurorat.studies.run_study`): every candidate's
parameters are a condition's ``path=value`` settings, so all of them run vmapped in one
compiled program, and the study's own folder (``OUT/generations/gen-NNNN``) resumes a
generation that was killed half-way.

The optimiser is CMA-ES (Hansen's covariance matrix adaptation, the ``cmaes`` library, the
implementation optuna's ``CmaEsSampler`` runs) in the unit cube of the search space
(:mod:`neurorat.fit.space`), started at the declared defaults. Its whole state (the
distribution and its random generator) is pickled to ``OUT/state.pkl`` atomically after each
generation is asked and after each is told, so a fit killed anywhere resumes where it was and
asks the same candidates it would have asked.

Outputs (all written atomically after every generation): ``fit.nc`` (generation x candidate x
parameter: the values, the loss, every measure and every target's excess), ``best.toml`` (the
best candidate so far, a parameter file for ``--params``), ``convergence.png``,
``tradeoff.png`` (the fronts of the targets that conflict), ``report.md``; ``fit.json`` is the
manifest a resumed fit must match.
"""

from __future__ import annotations

import dataclasses
import json
import math
import pickle
from pathlib import Path

import numpy as np
import xarray as xr

from neurorat._core.atomic import atomic_path
from neurorat._core.seeds import SeedError, parse_seeds
from neurorat.environments.constants import DEFAULT_PHYSICS
from neurorat.errors import FitError, LesionError, StudyError
from neurorat.fit import measures as _measures
from neurorat.fit.loss import TargetSet, load_targets, penalty
from neurorat.fit.space import SearchSpace, search_space
from neurorat.runtime import interrupt as _interrupt
from neurorat.runtime.progress import NoProgressMeter, check_meter

FORMAT = "neurorat-fit/1"
MANIFEST = "fit.json"
STATE = "state.pkl"
RESULT = "fit.nc"
BEST = "best.toml"
GENERATIONS = "generations"
OUTPUT_MANIFEST = "neurorat.json"
"""The command line's record of the command that owns a folder (``neurorat fit``'s own)."""

DEVELOPMENT_SEEDS = range(100)
"""The seeds a fit may tune on (the development range): every figure reported comes from other
seeds (1000-1099 kinematic, 2000-2019 Brax), never looked at while fitting."""

DEFAULT_SEEDS = "0-15"
DEFAULT_POPULATION = 16
DEFAULT_GENERATIONS = 20
DEFAULT_SIGMA = 0.25
"""The initial step size in the unit cube: a quarter of every search range."""
DEFAULT_BATCH = 64
MIN_POPULATION = 4
"""The smallest CMA-ES population: with fewer than 4 candidates it keeps one parent, and its
rank-mu update has zero weight (cmaes divides by it)."""


def _optimiser_version() -> str:
    from importlib import metadata

    try:
        return f"cmaes {metadata.version('cmaes')}"
    except metadata.PackageNotFoundError:  # pragma: no cover - a base dependency
        return "cmaes"


@dataclasses.dataclass
class FitPlan:
    """A checked fit and where it stands (see :func:`plan_fit`)."""

    targets: TargetSet
    space: SearchSpace
    population: int
    generations: int
    seeds: list[int]
    physics: str
    protocol_options: dict
    out: Path
    sigma: float
    seed: int
    batch_size: int
    measures: list[str]
    groups: list[str]
    manifest: dict
    done: int
    """Generations already told (from ``OUT/state.pkl``)."""

    @property
    def runs_per_generation(self) -> int:
        """Runs of one generation: candidates x groups x seeds."""
        return self.population * len(self.groups) * len(self.seeds)

    def describe(self) -> str:
        """A few lines of what will run, printed before the fit starts."""
        free = ", ".join(f"{p.path} [{p.low:g}, {p.high:g}]" for p in self.space.parameters)
        lines = [
            f"fit of {self.space.dimension} parameters to {len(self.targets.targets)} targets "
            f"({self.targets.label()}) by CMA-ES: population {self.population}, "
            f"{self.generations} generations, step size {self.sigma:g} of each range, seed "
            f"{self.seed}",
            f"free: {free}",
            f"each generation: one study of {self.population} candidates x "
            f"{len(self.groups)} groups ({', '.join(self.groups)}) x {len(self.seeds)} rats "
            f"(development seeds {_seed_text(self.seeds)}) = {self.runs_per_generation} runs on "
            f"{self.physics} physics",
        ]
        if self.done:
            lines.append(f"resuming {self.out}: {self.done} generations already done")
        return "\n".join(lines)


def _seed_text(seeds) -> str:
    seeds = list(seeds)
    if seeds == list(range(seeds[0], seeds[0] + len(seeds))):
        return f"{seeds[0]}-{seeds[-1]}" if len(seeds) > 1 else str(seeds[0])
    return ",".join(map(str, seeds))


def _check_int(value, name: str, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise FitError(f"{name} must be an integer, got {value!r}")
    if value < low:
        raise FitError(f"{name} must be at least {low}, got {value}")
    return int(value)


def _check_seeds(seeds) -> list[int]:
    try:
        if isinstance(seeds, str):
            seeds = parse_seeds(seeds)
        elif isinstance(seeds, int | np.integer) and not isinstance(seeds, bool):
            seeds = range(int(seeds))
        seeds = [int(s) for s in seeds]
    except SeedError as error:
        raise FitError(f"seeds: {error}") from None
    except (TypeError, ValueError):
        raise FitError(f"seeds must be a count, a range 'A-B' or a list, got {seeds!r}") from None
    if not seeds:
        raise FitError("a fit needs at least one seed")
    if len(set(seeds)) != len(seeds):
        raise FitError("seeds must be distinct")
    outside = [s for s in seeds if s not in DEVELOPMENT_SEEDS]
    if outside:
        raise FitError(
            f"seed {outside[0]} is outside the development range 0-99: a fit tunes on "
            "development seeds only, and unseen seeds (1000-1099, 2000-2019) are for the report "
            "(neurorat replicate --params best.toml)"
        )
    return seeds


def _conditions(space: SearchSpace, candidates: np.ndarray, groups) -> dict[str, str]:
    """The study's conditions of a generation: ``cNN`` (sham) and ``cNN-GROUP`` (the group's
    lesion) with each candidate's settings."""
    out = {}
    for i, u in enumerate(candidates):
        settings = "+".join(f"{p}={v!r}" for p, v in space.values(u).items())
        for group in groups:
            name = f"c{i:02d}" if group == _measures.CONTROL else f"c{i:02d}-{group}"
            lesion = _measures.GROUPS[group]
            out[name] = settings if group == _measures.CONTROL else f"{lesion}+{settings}"
    return out


def plan_fit(
    targets=None,
    out=None,
    *,
    free=(),
    default_free: bool = True,
    population: int = DEFAULT_POPULATION,
    generations: int = DEFAULT_GENERATIONS,
    seeds=DEFAULT_SEEDS,
    physics: str = DEFAULT_PHYSICS,
    sigma: float = DEFAULT_SIGMA,
    seed: int = 0,
    batch_size: int = DEFAULT_BATCH,
    protocol_options: dict | None = None,
) -> FitPlan:
    """Check a fit and find where it stands; nothing is simulated and nothing is written.

    Every check happens here, before any work: the target file (:func:`~neurorat.fit.loss.
    load_targets`), the search space (:func:`~neurorat.fit.space.search_space`), the seeds
    (development seeds 0-99 only), the population, generations, step size and batch size, the
    physics and protocol options (a generation's study is planned), and -- when ``out`` holds a
    fit -- that it is the same fit (more generations may be asked for). Raises
    :class:`~neurorat.errors.FitError`."""
    target_set = load_targets(targets)
    space = search_space(free, defaults=default_free)
    population = _check_int(population, "population", MIN_POPULATION)
    generations = _check_int(generations, "generations", 1)
    batch_size = _check_int(batch_size, "batch_size", 1)
    seed = _check_int(seed, "seed", 0)
    if isinstance(sigma, bool) or not isinstance(sigma, int | float) or not (
        math.isfinite(sigma) and 0 < sigma <= 1
    ):  # fmt: skip
        raise FitError(
            f"sigma (the initial step size in the unit cube) must be in (0, 1], got {sigma!r}"
        )
    seed_list = _check_seeds(seeds)
    if out is None:
        raise FitError("a fit needs an output folder (out=...): it resumes from it")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise FitError(f"--out {out} is a file, not a folder")
    groups = target_set.groups()
    names = list(dict.fromkeys([*target_set.measures, *_measures.STANDARD]))
    options = dict(protocol_options or {})
    # the study of a generation, planned once at the start point: protocol, physics, options
    from neurorat.studies import plan_study

    try:
        plan_study("plus_maze", _conditions(space, space.start()[None], groups), seed_list[:1],
                   physics, batch_size=batch_size, protocol_options=options)  # fmt: skip
    except (StudyError, LesionError) as error:
        raise FitError(str(error)) from None
    manifest = {
        "format": FORMAT,
        "optimiser": _optimiser_version(),
        "targets": target_set.to_dict(),
        "space": space.to_dict(),
        "population": population,
        "seeds": seed_list,
        "physics": physics,
        "protocol_options": options,
        "sigma": float(sigma),
        "seed": seed,
        "groups": groups,
    }
    done = 0
    if (out / MANIFEST).exists():
        existing = _read_manifest(out)
        for key, value in manifest.items():
            if key == "optimiser":
                continue
            if json.loads(json.dumps(existing.get(key))) != json.loads(json.dumps(value)):
                raise FitError(
                    f"{out} holds another fit ({key} differs: {json.dumps(existing.get(key))} "
                    f"there, {json.dumps(value)} here); resume it with its own settings or use "
                    "another folder"
                )
        state = _read_state(out)
        done = state["generation"] if state is not None else 0
    elif out.is_dir() and any(p.name != OUTPUT_MANIFEST for p in out.iterdir()):
        raise FitError(
            f"{out} is not empty and holds no fit ({MANIFEST} missing): use another folder"
        )
    return FitPlan(
        targets=target_set, space=space, population=population, generations=generations,
        seeds=seed_list, physics=physics, protocol_options=options, out=out, sigma=float(sigma),
        seed=seed, batch_size=batch_size, measures=names, groups=groups, manifest=manifest,
        done=done,
    )  # fmt: skip


def _read_manifest(out: Path) -> dict:
    try:
        data = json.loads((out / MANIFEST).read_text())
    except (OSError, ValueError) as error:
        raise FitError(f"{out / MANIFEST} cannot be read as a fit manifest: {error}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise FitError(f"{out / MANIFEST} is not a neurorat fit manifest")
    return data


def _read_state(out: Path):
    path = out / STATE
    if not path.exists():
        return None
    try:
        with open(path, "rb") as handle:
            state = pickle.load(handle)
    except Exception as error:  # a foreign or damaged file: say so, do not guess
        raise FitError(f"{path} cannot be read as the fit's optimiser state: {error}") from None
    if not isinstance(state, dict) or "generation" not in state:
        raise FitError(f"{path} is not a fit's optimiser state")
    if state.get("rng") is not None:
        state["optimiser"]._rng.set_state(state["rng"])
    return state


def _write_state(out: Path, state: dict) -> None:
    """Pickle the fit's state atomically. ``cmaes.CMA`` leaves its random generator out of its
    pickle (an unpickled one draws from a fresh, unseeded generator), so the generator's state
    is kept beside it and put back on reading: a resumed fit asks the candidates an
    uninterrupted one would (tests/fit/test_fit.py)."""
    state = {**state, "rng": state["optimiser"]._rng.get_state()}
    with atomic_path(out / STATE) as tmp, open(tmp, "wb") as handle:
        pickle.dump(state, handle, protocol=pickle.HIGHEST_PROTOCOL)


def _new_optimiser(plan: FitPlan):
    from cmaes import CMA

    d = plan.space.dimension
    bounds = np.column_stack([np.zeros(d), np.ones(d)])
    return CMA(mean=plan.space.start(), sigma=plan.sigma, bounds=bounds,
               population_size=plan.population, seed=plan.seed)  # fmt: skip


def _ask(optimiser, population: int) -> np.ndarray:
    return np.array([optimiser.ask() for _ in range(population)])


class _Forward:
    """A progress meter for a generation's study that forwards to the fit's bar."""

    def __init__(self, bar, note):
        self.bar, self.note = bar, note

    def start(self, total, what, unit="step"):
        return self

    def update(self, done, note=""):
        self.bar.update(done, self.note())

    def close(self):
        pass


def _evaluate(plan: FitPlan, generation: int, candidates: np.ndarray, meter) -> xr.Dataset:
    """Run generation ``generation``'s study (resuming its folder) and return it (the seam tests
    patch to simulate a crash)."""
    from neurorat.studies import plan_study, run_study

    folder = plan.out / GENERATIONS / f"gen-{generation:04d}"
    study = plan_study(
        "plus_maze", _conditions(plan.space, candidates, plan.groups), plan.seeds, plan.physics,
        out=folder, batch_size=plan.batch_size, protocol_options=plan.protocol_options,
    )  # fmt: skip
    return run_study(study, meter=meter)


def candidate_measures(ds: xr.Dataset, plan: FitPlan, population: int) -> np.ndarray:
    """Every measure of every candidate of a generation's study: (candidate, measure)."""
    metrics = _measures.metrics_of(plan.measures)
    out = np.full((population, len(plan.measures)), np.nan)
    for i in range(population):
        samples = {}
        for group in plan.groups:
            name = f"c{i:02d}" if group == _measures.CONTROL else f"c{i:02d}-{group}"
            row = ds.sel(condition=name)
            samples[group] = {m: np.asarray(row[m].values, float) for m in metrics}
        for j, name in enumerate(plan.measures):
            out[i, j] = _measures.compute(name, samples)
    return out


def run_fit(plan: FitPlan, *, meter=None) -> FitResult:
    """Run the generations of ``plan`` not done yet, writing every output after each (see the
    module docstring), and return the fit. Inside :func:`neurorat.runtime.interrupt.handling`
    a SIGINT or SIGTERM stops it at the next chunk of a batch; rerunning resumes."""
    meter = check_meter(meter)
    out = plan.out
    out.mkdir(parents=True, exist_ok=True)
    from neurorat.recordings.netcdf import write_json

    write_json(plan.manifest, out / MANIFEST)
    state = _read_state(out)
    if state is None:
        optimiser = _new_optimiser(plan)
        state = {"generation": 0, "optimiser": optimiser, "pending": None}
    history = _read_history(plan, state["generation"])
    left = max(0, plan.generations - state["generation"])
    bar = meter.start(left * plan.runs_per_generation, "fit", unit="run")

    def note():
        best = _best(history)
        text = f"generation {state['generation'] + 1}/{plan.generations}"
        return text + (f", best loss {best[2]:.4g}" if best else "")

    try:
        while state["generation"] < plan.generations:
            _interrupt.check()
            g = state["generation"]
            if state["pending"] is None:
                sigma = float(state["optimiser"]._sigma)
                state["pending"] = _ask(state["optimiser"], plan.population)
                state["sigma"] = sigma
                _write_state(out, state)
            candidates = state["pending"]
            inner = _Forward(bar, note) if not isinstance(meter, NoProgressMeter) else None
            ds = _evaluate(plan, g, candidates, inner)
            values = candidate_measures(ds, plan, plan.population)
            excess = np.array([[t.excess(v[plan.measures.index(t.measure)])
                                for t in plan.targets.targets] for v in values])  # fmt: skip
            weights = np.array([t.weight for t in plan.targets.targets])
            loss = (weights * penalty(excess)).sum(axis=1)
            history.append({"generation": g, "unit": candidates, "measures": values,
                            "excess": excess, "loss": loss,
                            "sigma": state.get("sigma", plan.sigma)})  # fmt: skip
            _write_outputs(plan, history)
            state["optimiser"].tell(list(zip(candidates, loss.tolist(), strict=True)))
            state["generation"], state["pending"] = g + 1, None
            _write_state(out, state)
    finally:
        bar.close()
    return load_fit(out)


def fit(targets=None, out=None, *, meter=None, **options) -> FitResult:
    """Fit the brain's open parameters to ``targets`` (a target file, default the paper's
    ``neurorat/fit/targets/koene.toml``), writing and resuming ``out``.

    Options (all checked before any work, :func:`plan_fit`): ``free`` (``"path=lo:hi"`` texts
    that add or narrow a search range), ``default_free`` (start from the paper's open gains,
    :data:`~neurorat.fit.space.DEFAULT_FREE`; default true), ``population`` (candidates per
    generation, 16), ``generations`` (20), ``seeds`` (development seeds, default ``"0-15"``),
    ``physics`` (``"kinematic"``), ``sigma`` (initial step size, a fraction of each range,
    0.25), ``seed`` (the optimiser's), ``batch_size`` (lanes per vmapped batch, 64),
    ``protocol_options`` (the plus-maze study's: stage lengths, ``place_code`` ...).
    ``meter``: a progress meter over the fit's runs, its note the generation and the best loss.

    Returns a :class:`FitResult`. Rerunning with the same ``out`` resumes (a larger
    ``generations`` continues a finished fit); different settings are refused."""
    plan = plan_fit(targets, out, **options)
    return run_fit(plan, meter=meter)


# --------------------------------------------------------------------------- the history
def _read_history(plan: FitPlan, generations: int) -> list[dict]:
    """The told generations ``< generations`` from ``fit.nc`` (a generation evaluated but not
    told is evaluated again: its study resumes from its own folder)."""
    path = plan.out / RESULT
    if not generations or not path.exists():
        return []
    from neurorat.recordings.netcdf import load

    ds = load(path)
    history = []
    for g in range(min(generations, ds.sizes["generation"])):
        row = ds.isel(generation=g)
        history.append({
            "generation": g, "unit": row["unit"].values, "measures": row["measure"].values,
            "excess": row["excess"].values, "loss": row["loss"].values,
            "sigma": float(row["sigma"].values),
        })  # fmt: skip
    return history


def _best(history):
    """``(generation, candidate, loss)`` of the lowest loss so far (None before any)."""
    best = None
    for h in history:
        i = int(np.argmin(h["loss"]))
        if best is None or h["loss"][i] < best[2]:
            best = (h["generation"], i, float(h["loss"][i]))
    return best


def history_dataset(plan: FitPlan, history: list[dict]) -> xr.Dataset:
    """The fit so far as the Dataset ``fit.nc`` holds."""
    space, targets = plan.space, plan.targets
    unit = np.stack([h["unit"] for h in history])
    lows = np.array([p.low for p in space.parameters])
    highs = np.array([p.high for p in space.parameters])
    values = np.vectorize(lambda x: float(f"{x:.6g}"))(lows + np.clip(unit, 0, 1) * (highs - lows))
    loss = np.stack([h["loss"] for h in history])
    best_so_far = np.minimum.accumulate(loss.min(axis=1))
    meaning = [_measures.meaning(m) for m in plan.measures]
    ds = xr.Dataset(
        {
            "value": (("generation", "candidate", "parameter"), values),
            "unit": (("generation", "candidate", "parameter"), unit),
            "loss": (("generation", "candidate"), loss),
            "measure": (
                ("generation", "candidate", "measure_name"),
                np.stack([h["measures"] for h in history]),
            ),
            "excess": (
                ("generation", "candidate", "target"),
                np.stack([h["excess"] for h in history]),
            ),
            "best_loss": (("generation",), best_so_far),
            "sigma": (("generation",), np.array([h["sigma"] for h in history])),
            "low": (("parameter",), lows),
            "high": (("parameter",), highs),
            "default": (("parameter",), np.array([p.default for p in space.parameters])),
            "target_value": (("target",), np.array([t.target for t in targets.targets])),
            "tolerance": (("target",), np.array([t.tolerance for t in targets.targets])),
            "weight": (("target",), np.array([t.weight for t in targets.targets])),
        },  # fmt: skip
        coords={
            "generation": np.arange(len(history)),
            "candidate": np.arange(plan.population),
            "parameter": space.paths,
            "measure_name": plan.measures,
            "target": targets.names,
            "target_measure": ("target", [t.measure for t in targets.targets]),
            "kind": ("target", [t.kind for t in targets.targets]),
            "source": ("target", [t.source for t in targets.targets]),
            "meaning": ("measure_name", [m[0] for m in meaning]),
            "units": ("measure_name", [m[1] for m in meaning]),
        },
    )
    ds["value"].attrs["long_name"] = "each candidate's parameter values"
    ds["unit"].attrs["long_name"] = "the candidate in the unit cube the optimiser searches"
    ds["loss"].attrs["long_name"] = "sum over targets of weight x penalty(excess) (loss.py)"
    ds["excess"].attrs["long_name"] = "how far each measure lies outside its target, in tolerances"
    ds["best_loss"].attrs["long_name"] = "the lowest loss up to each generation"
    ds["sigma"].attrs["long_name"] = "CMA-ES step size (unit cube) when the generation was asked"
    from neurorat.recordings.netcdf import json_attr, provenance

    ds.attrs = {
        "title": "neurorat fit",
        "manifest": json_attr(plan.manifest),
        "seeds": _seed_text(plan.seeds),
        "physics": plan.physics,
        "optimiser": plan.manifest["optimiser"],
        **provenance(),
    }
    return ds


def _write_outputs(plan: FitPlan, history: list[dict]) -> None:
    from neurorat.fit import report
    from neurorat.recordings.netcdf import save

    ds = history_dataset(plan, history)
    save(ds, plan.out / RESULT)
    result = FitResult(ds, plan.out)
    report.write_best(result, plan)
    report.write_report(result, plan)
    report.plot_convergence(ds, plan.out / "convergence.png")
    report.plot_tradeoffs(ds, plan.out / "tradeoff.png")


@dataclasses.dataclass
class FitResult:
    """A fit's history (the Dataset of ``fit.nc``) and where it lives."""

    history: xr.Dataset
    out: Path | None = None

    @property
    def best(self) -> tuple[int, int]:
        """``(generation, candidate)`` of the lowest loss (the first, on ties)."""
        loss = self.history["loss"].values
        g, c = np.unravel_index(int(np.nanargmin(loss)), loss.shape)
        return int(g), int(c)

    @property
    def best_loss(self) -> float:
        """The lowest loss of the fit."""
        g, c = self.best
        return float(self.history["loss"].values[g, c])

    @property
    def best_parameters(self) -> dict[str, float]:
        """The best candidate's parameter values (path -> value)."""
        g, c = self.best
        values = self.history["value"].values[g, c]
        return {str(p): float(v) for p, v in zip(self.history["parameter"].values, values,
                                                  strict=True)}  # fmt: skip

    @property
    def best_measures(self) -> dict[str, float]:
        """The best candidate's measures (name -> value)."""
        g, c = self.best
        values = self.history["measure"].values[g, c]
        return {str(m): float(v) for m, v in zip(self.history["measure_name"].values, values,
                                                  strict=True)}  # fmt: skip

    @property
    def generations(self) -> int:
        """Generations done."""
        return int(self.history.sizes["generation"])


def load_fit(out) -> FitResult:
    """The fit in ``out`` (its ``fit.nc``)."""
    from neurorat.recordings.netcdf import load

    out = Path(out)
    path = out / RESULT if out.is_dir() else out
    if not path.exists():
        raise FitError(f"{path} does not exist: no generation of this fit has finished")
    return FitResult(load(path), path.parent)
