"""Check that every kind of run gives bit-identical results to a saved reference.

``python benchmarks/check_identity.py save REF.json`` runs each case below and saves, for every
array it produced, the SHA-256 of its bytes (with its dtype and shape); ``... check REF.json``
runs them again and compares (exit status 1 on any difference, naming the case and the
variable). ``--brax`` adds a short Brax closed loop (a minute or two of compile); ``--only
NAME`` runs the cases whose name contains NAME. Used before and after a change meant to keep
results as they are (a restructuring, a speed-up).

The cases cover each way a run happens: ``simulate`` (one run, conditions with windows and
partial gains, seeds, batched inputs, a plastic circuit), the five-phase selection experiment
and the two-channel sweep (rate and spiking), the brain's resting levels, the plus-maze closed
loop (a study batch over conditions that lesion each target the brain reads outside its
circuit, at partial gains and in windows; a recorded run; a spiking rat) and both study
protocols.
"""

from __future__ import annotations

import hashlib
import json
import sys
import time

import numpy as np

from neurorat.runtime.recording import Recording

CONDITIONS = [
    "sham",
    "amygdala",
    "place_cells=0.3",
    "stimulus_ahead->place_cells=0.3",
    "place_cells->amygdala=0.3",
    "amygdala=0.3@100:2000steps",
    "hippocampus@50:900steps",
    "learning(place_cells->amygdala)@0:300steps",
    "ventral.stn=0.5+motor.fap_duration=0.5",
    "dopamine=0.1",
]
"""Closed-loop conditions: every target the brain reads outside its circuit (place cells, the
place-stimulus and place-value projections, the amygdala), partial gains, windows, learning
switched off, a parameter setting and the dopamine level."""

SHORT = {"pretraining": 300, "training": 400, "recall": 300}
"""A short protocol for the slower cases."""


def digest(values) -> dict:
    """``name -> "dtype shape sha256"`` of every array in a mapping or Dataset."""
    out = {}
    items = values.data_vars.items() if hasattr(values, "data_vars") else values.items()
    for name, value in items:
        array = np.ascontiguousarray(np.asarray(value))
        out[str(name)] = (
            f"{array.dtype.str} {array.shape} " + hashlib.sha256(array.tobytes()).hexdigest()
        )
    return out


def case_simulate() -> dict:
    import neurorat as nr
    from neurorat.circuits import Circuit
    from neurorat.circuits.plasticity import Hebbian
    from neurorat.populations import LeakyIntegrator, Ramp

    bg = nr.models.basal_ganglia(6)
    rng = np.random.default_rng(0)
    salience = rng.uniform(0, 1, (3, 400, 6)).astype(np.float32)
    out = {}
    one = nr.simulate(bg, {"salience": salience[0]}, 0.001)
    out |= {f"one.{k}": v for k, v in digest(one).items()}
    conds = nr.simulate(
        bg, {"salience": salience[0]}, 0.001,
        conditions=["sham", "stn=0.5", "gpe->stn@0.1:0.3", "dopamine=0.05", "striatum_d1=0.3"],
    )  # fmt: skip
    out |= {f"conditions.{k}": v for k, v in digest(conds).items()}
    batch = nr.simulate(bg, {"salience": salience}, 0.001, batch_dim="trial", seed=[0, 1])
    out |= {f"batch.{k}": v for k, v in digest(batch).items()}
    chunked = nr.simulate(bg, {"salience": salience[1]}, 0.001,
                          recording=nr.runtime.Recording(chunk_steps=150))  # fmt: skip
    out |= {f"chunked.{k}": v for k, v in digest(chunked).items()}
    c = Circuit("hebbian")
    c.add_input("x", 3)
    c.add_population("y", LeakyIntegrator(3, tau=0.02, output=Ramp(0.0, 1.0), noise=0.05))
    c.connect("x", "y", pattern=np.full((3, 3), 0.2), rule=Hebbian(eta=0.5, decay=0.1))
    plastic = nr.simulate(
        c, {"x": salience[2, :, :3]}, 0.001, seed=[3, 4], recording=["y", "weights:x->y"],
        conditions=["sham", "learning(x->y)@0.1:0.2"],
    )  # fmt: skip
    out |= {f"plastic.{k}": v for k, v in digest(plastic).items()}
    return out


def case_selection() -> dict:
    from neurorat.experiments.selection.experiment import efficiency_sweep, standard_experiment

    out = {}
    ds = standard_experiment(conditions=["sham", "stn", "gpe=0.5@1:3", "dopamine=0.05"])
    out |= {f"standard.{k}": v for k, v in digest(ds).items()}
    for variant in ("gpr2001", "prescott2006"):
        sweep = efficiency_sweep(step=0.25, duration=0.5, variant=variant)
        out |= {f"sweep.{variant}.{k}": v for k, v in digest(sweep).items()}
    return out


def case_spiking_selection() -> dict:
    from neurorat.experiments.selection.spiking import spiking_experiment, spiking_sweep

    out = {}
    ds = spiking_experiment(neurons_per_channel=20, conditions=["sham", "stn"],
                            spikes=("gpi",))  # fmt: skip
    out |= {f"experiment.{k}": v for k, v in digest(ds).items()}
    sweep = spiking_sweep(step=0.5, duration=0.4, rest_duration=0.2, window=0.1,
                          neurons_per_channel=10)  # fmt: skip
    out |= {f"sweep.{k}": v for k, v in digest(sweep).items()}
    return out


def case_resting_levels() -> dict:
    from neurorat.experiments.calibration import calibrated
    from neurorat.models.rat import RatBrain
    from neurorat.models.rat.brain import BrainConfig

    out = {}
    for label, config in {
        "rate": BrainConfig(),
        "rate-fine": BrainConfig(substeps=10, dopamine=0.3),
        "lif": BrainConfig(neurons="lif", neurons_per_channel=10),
    }.items():
        params = calibrated(RatBrain(config)).params()
        out[f"{label}.dorsal"] = params.rest_dorsal
        out[f"{label}.ventral"] = params.rest_ventral
    return digest(out)


def case_plus_maze_batch() -> dict:
    from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment

    exp = PlusMazeExperiment("kinematic")
    ds = exp.run_batch([0, 1, 2, 3], CONDITIONS)
    return digest(ds)


def case_plus_maze_recorded() -> dict:
    from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment

    exp = PlusMazeExperiment("kinematic")
    return digest(exp.run(5, "hippocampus=0.5@200:3000steps"))


def case_spiking_rat() -> dict:
    from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment, PlusMazeProtocol
    from neurorat.models.rat.brain import BrainConfig

    exp = PlusMazeExperiment(
        "kinematic", protocol=PlusMazeProtocol(pretraining=40, training=40, recall=40),
        config=BrainConfig(neurons="lif", neurons_per_channel=5),
    )  # fmt: skip
    ds = exp.run_batch([0, 1], ["sham", "dorsal.gpe=0.5"], recording=Recording())
    return digest(ds)


def case_studies() -> dict:
    import neurorat as nr

    out = {}
    pm = nr.study("plus_maze", ["sham", "amygdala", "w:hippocampus.place_width=0.3"], seeds=3,
                  protocol_options=SHORT)  # fmt: skip
    out |= {f"plus_maze.{k}": v for k, v in digest(pm).items()}
    sel = nr.study("selection", ["sham", "stn", "gpe=0.5"], seeds=2)
    out |= {f"selection.{k}": v for k, v in digest(sel).items()}
    return out


def case_brax() -> dict:
    from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment, PlusMazeProtocol

    exp = PlusMazeExperiment(
        "brax", protocol=PlusMazeProtocol(pretraining=30, training=30, recall=30)
    )
    return digest(exp.run_batch([0, 1], ["sham", "amygdala"], recording=Recording()))


CASES = {
    "simulate": case_simulate,
    "selection": case_selection,
    "spiking_selection": case_spiking_selection,
    "resting_levels": case_resting_levels,
    "plus_maze_batch": case_plus_maze_batch,
    "plus_maze_recorded": case_plus_maze_recorded,
    "spiking_rat": case_spiking_rat,
    "studies": case_studies,
}


def run(names) -> dict:
    """Each case's digests, by case."""
    out = {}
    for name in names:
        t0 = time.perf_counter()
        out[name] = (CASES | {"brax": case_brax})[name]()
        print(f"{name}: {len(out[name])} arrays, {time.perf_counter() - t0:.1f} s", flush=True)
    return out


def main(argv) -> int:
    """Save or check, as the first argument says."""
    what, path, *options = argv
    names = list(CASES) + (["brax"] if "--brax" in options else [])
    if "--only" in options:
        part = options[options.index("--only") + 1]
        names = [n for n in names if part in n]
    values = run(names)
    if what == "save":
        with open(path, "w") as handle:
            json.dump(values, handle, indent=1, sort_keys=True)
        return 0
    with open(path) as handle:
        ref = json.load(handle)
    bad = 0
    for name, arrays in values.items():
        expected = ref.get(name)
        if expected is None:
            print(f"{name}: no reference")
            bad += 1
            continue
        for key in sorted(set(expected) | set(arrays)):
            if expected.get(key) != arrays.get(key):
                print(f"{name}: {key} differs ({expected.get(key)} -> {arrays.get(key)})")
                bad += 1
    print("bit-identical" if not bad else f"DIFFERENT: {bad} arrays")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
