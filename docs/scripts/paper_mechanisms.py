"""The paper's forms of three mechanisms against today's, on development seeds: the tables of
docs/replication.md (mechanisms as the paper states them).

For each variant of the brain -- today's forms (the defaults), the paper's place code
(``brain.place_code=objects``), the paper's light value held in the amygdala
(``amygdala.preconditioned_light=1``), the paper's override (``brain.override_copy=max``) and all
three together -- it runs the plus-maze study of sham and amygdala-lesioned rats on ``--seeds``
(kinematic physics; each variant a resumable study in ``OUT/<variant>``) and prints, with 95%
intervals: first recall trial complete, in descending order, stalled, and the paper-defined
clean selection, closely fought decisions and indecision per stage.

    python docs/scripts/paper_mechanisms.py [--seeds 0-39] [--out out/mechanisms]

Development seeds only (0-99): the mechanisms' defaults are chosen from these figures.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from neurorat._core.seeds import parse_seeds
from neurorat.studies import study
from neurorat.studies.replication import replication_table

PAPER_LIGHT = "amygdala.preconditioned_light=1"
VARIANTS = {
    # name: (protocol options: static brain choices, settings of every condition)
    "today": ({}, ""),
    "place code: objects": ({"place_code": "objects"}, ""),
    "light value in the amygdala": ({}, PAPER_LIGHT),
    "override: max": ({"override_copy": "max"}, ""),
    "all three": ({"place_code": "objects", "override_copy": "max"}, PAPER_LIGHT),
}
BEHAVIOUR = ("recall_first_trial_complete", "recall_first_trial_descending", "stalled")
SELECTION = ("clean_selection", "closely_fought", "indecision")
STAGES = ("pretraining", "training", "recall")


def run_variant(name: str, seeds, out: Path, resamples: int):
    """The replication table of sham and amygdala rats of one variant."""
    options, settings = VARIANTS[name]
    extra = f"+{settings}" if settings else ""
    conditions = {"sham": settings or "sham", "amygdala": f"amygdala{extra}"}
    folder = out / name.replace(" ", "_").replace(":", "")
    ds = study("plus_maze", conditions, seeds, "kinematic", out=folder,
               protocol_options=options)  # fmt: skip
    return replication_table(ds, n_resamples=resamples)


def cell(table, condition: str, measure: str) -> str:
    r = table.sel(condition=condition, measure=measure)
    value, low, high = (100 * float(r[k]) for k in ("value", "ci_low", "ci_high"))
    return f"{value:.1f} [{low:.1f}, {high:.1f}]"


def main(argv=None) -> str:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0-39")
    parser.add_argument("--out", type=Path, default=Path("out/mechanisms"))
    parser.add_argument("--resamples", type=int, default=9999)
    parser.add_argument("--variants", nargs="*", default=list(VARIANTS), choices=list(VARIANTS))
    args = parser.parse_args(argv)
    seeds = parse_seeds(args.seeds)
    if max(seeds) > 99:
        parser.error("the mechanisms are measured on development seeds (0-99) only")
    tables = {v: run_variant(v, seeds, args.out, args.resamples) for v in args.variants}
    n = len(seeds)
    lines = [
        f"kinematic physics, development seeds {args.seeds} (n = {n} rats per group); % of "
        "rats or of control steps [95% CI]; selection by the paper's definitions",
        "",
        "| variant | group | " + " | ".join(BEHAVIOUR) + " |",
        "|---|---|" + "---|" * len(BEHAVIOUR),
    ]
    for v, t in tables.items():
        for c in ("sham", "amygdala"):
            lines.append(f"| {v} | {c} | " + " | ".join(cell(t, c, m) for m in BEHAVIOUR) + " |")
    for group in SELECTION:
        lines += ["", f"{group} (% of control steps)", "",
                  "| variant | group | " + " | ".join(STAGES) + " |",
                  "|---|---|" + "---|" * len(STAGES)]  # fmt: skip
        for v, t in tables.items():
            for c in ("sham", "amygdala"):
                cells = [cell(t, c, f"{group}_{s}") for s in STAGES]
                lines.append(f"| {v} | {c} | " + " | ".join(cells) + " |")
    text = "\n".join(lines)
    print(text)
    return text


if __name__ == "__main__":
    main()
