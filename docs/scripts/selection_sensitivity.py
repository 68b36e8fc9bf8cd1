"""The read-out sensitivity table of docs/replication.md: clean selection and closely fought per
stage as the definitions of the paper's read-outs vary (``read_out.selected``,
``read_out.closely_fought``), recomputed from what every run keeps (the GPi and salience of both
loops), so one batch of sham rats serves every row: no run is repeated.

    python docs/scripts/selection_sensitivity.py [--seeds 0-19]

Development seeds (0-99) only.
"""

from __future__ import annotations

import argparse

from neurorat._core.seeds import parse_seeds
from neurorat.environments.constants import STAGES
from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment
from neurorat.experiments.plus_maze.selection import read_out_sensitivity


def main(seeds) -> str:
    exp = PlusMazeExperiment("kinematic")
    ds = exp.run_batch(list(seeds), ["sham"]).isel(condition=0)
    table = read_out_sensitivity(ds, exp.brain.resting_gpi)
    head = f"kinematic, sham, development seeds {seeds[0]}-{seeds[-1]} (n = {len(seeds)})"
    lines = [
        f"{head}; clean selection, % of control steps (all rats' steps pooled)",
        "",
        "| selected: GPi at most (x rest) | " + " | ".join(STAGES) + " |",
        "|---|" + "---|" * len(STAGES),
    ]
    first = table.closely_fought_below.values[0]  # clean selection does not depend on it
    for d in table.selected.values:
        t = table.sel(selected=d, closely_fought_below=first)
        cells = [f"{100 * float(t.clean_selection.sel(stage=s)):.1f}" for s in STAGES]
        lines.append(f"| {d:g} | " + " | ".join(cells) + " |")
    lines += [
        "",
        f"{head}; closely fought decisions, % of control steps (all rats' steps pooled)",
        "",
        "| closely fought: runner-up below (x rest) | " + " | ".join(STAGES) + " |",
        "|---|" + "---|" * len(STAGES),
    ]
    for f in table.closely_fought_below.values:  # it does not depend on 'selected'
        t = table.sel(selected=table.selected.values[0], closely_fought_below=f)
        cells = [f"{100 * float(t.closely_fought.sel(stage=s)):.1f}" for s in STAGES]
        lines.append(f"| {f:g} | " + " | ".join(cells) + " |")
    text = "\n".join(lines)
    print(text)
    return text


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0-19")
    seeds = parse_seeds(parser.parse_args().seeds)
    if max(seeds) > 99:
        parser.error("the read-out sensitivity is measured on development seeds (0-99) only")
    main(seeds)
