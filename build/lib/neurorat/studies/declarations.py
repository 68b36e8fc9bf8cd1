"""Every protocol's declarations in one place, and the tables of ``docs/recordings.md``.

The plus maze's recording and metrics are declared in
:mod:`neurorat.experiments.plus_maze_records`, the selection experiment's recording in
:data:`neurorat.experiments.selection.RECORDING` and its study metrics in
:data:`neurorat.studies.protocols.SELECTION_METRICS`; circuits declare their populations.
:func:`recording_tables` renders them as the markdown tables that ``docs/recordings.md`` holds
between ``<!-- generated: KEY -->`` and ``<!-- end generated -->`` markers, and

    python -m neurorat.studies.declarations docs/recordings.md

rewrites those blocks (``--check`` only reports whether they are up to date; a test does the
same).
"""

from __future__ import annotations

import sys
from pathlib import Path

from neurorat.records import attrs_table, dims_table, sync_markdown, variables_table


def recording_tables() -> dict[str, str]:
    """``KEY -> markdown table`` of every declared recording part (``plus_maze.dims``,
    ``plus_maze.variables``, ``selection.attrs``, ``plus_maze.metrics`` ...), for the default
    configuration of each protocol (builds the circuits, compiles nothing)."""
    from neurorat.circuits.basal_ganglia import basal_ganglia
    from neurorat.experiments import plus_maze_records as pm
    from neurorat.experiments.selection import selection_schema, standard_schedule
    from neurorat.studies.protocols import SELECTION_METRICS

    plus = pm.default_plus_maze_schema()
    own = set(pm.RECORDING.names())
    steps = standard_schedule()[0].shape[0]
    selection = selection_schema(basal_ganglia(), steps)
    return {
        "plus_maze.dims": dims_table(plus),
        "plus_maze.coords": variables_table(plus, coords=True),
        "plus_maze.variables": variables_table(plus, lambda v: "time" in v.dims and v.name in own),
        "plus_maze.populations": variables_table(plus, lambda v: v.name not in own),
        "plus_maze.final": variables_table(plus, lambda v: "time" not in v.dims),
        "plus_maze.attrs": attrs_table(plus),
        "plus_maze.metrics": variables_table(pm.METRICS),
        "plus_maze.run_arrays": variables_table(pm.RUN_ARRAYS),
        "selection.dims": dims_table(selection),
        "selection.coords": variables_table(selection, coords=True),
        "selection.variables": variables_table(selection),
        "selection.attrs": attrs_table(selection),
        "selection.metrics": variables_table(SELECTION_METRICS),
    }


def sync_recordings_doc(path, write: bool = True) -> bool:
    """Bring the generated tables of the markdown file ``path`` up to date (only check with
    ``write=False``); True if they already were."""
    path = Path(path)
    text = path.read_text()
    synced = sync_markdown(text, recording_tables())
    if write and synced != text:
        path.write_text(synced)
    return synced == text


def main(argv=None) -> int:
    """``python -m neurorat.studies.declarations [--check] PATH``; exit status 1 if ``--check``
    finds the tables out of date."""
    args = list(sys.argv[1:] if argv is None else argv)
    check = "--check" in args
    paths = [a for a in args if a != "--check"] or ["docs/recordings.md"]
    stale = [p for p in paths if not sync_recordings_doc(p, write=not check)]
    for p in stale:
        print(f"{p}: generated tables {'out of date' if check else 'rewritten'}")
    return 1 if check and stale else 0


if __name__ == "__main__":
    raise SystemExit(main())
