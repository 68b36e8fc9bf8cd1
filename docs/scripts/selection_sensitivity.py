"""The selection sensitivity table of docs/replication.md: clean selection and closely fought per
stage as the read-out thresholds vary, recomputed from full recordings of sham rats.

    python docs/scripts/selection_sensitivity.py [--seeds 1000-1019]
"""

from __future__ import annotations

import argparse

from neurorat._core.seeds import parse_seeds
from neurorat.environments.constants import STAGES
from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment
from neurorat.experiments.plus_maze.metrics import selection_sensitivity
from neurorat.runtime.recording import Recording


def main(seeds) -> str:
    exp = PlusMazeExperiment("kinematic")
    ds = exp.run_batch(list(seeds), ["sham"], recording=Recording()).isel(condition=0)
    rest_dorsal, rest_ventral = (exp.brain.params().rest_dorsal, exp.brain.params().rest_ventral)
    table = selection_sensitivity(ds, rest_dorsal, rest_ventral)
    lines = [
        f"kinematic, sham, seeds {seeds[0]}-{seeds[-1]} (n = {len(seeds)}); clean selection / "
        "closely fought, % of control steps",
        "",
        "| selected below (x rest) | closely fought below (x rest) | " + " | ".join(STAGES) + " |",
        "|---|---|" + "---|" * len(STAGES),
    ]
    for d in table.disinhibition.values:
        for f in table.closely_fought.values:
            t = table.sel(disinhibition=d, closely_fought=f)
            cells = [
                f"{100 * float(t.clean_selection.sel(stage=s)):.1f} / "
                f"{100 * float(t.closely_fought_fraction.sel(stage=s)):.1f}"
                for s in STAGES
            ]
            lines.append(f"| {d:g} | {f:g} | " + " | ".join(cells) + " |")
    text = "\n".join(lines)
    print(text)
    return text


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="1000-1019")
    main(parse_seeds(parser.parse_args().seeds))
