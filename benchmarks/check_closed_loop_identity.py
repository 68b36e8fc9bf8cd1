"""Check that the closed loop's results are bit-identical to a saved reference.

``python benchmarks/check_closed_loop_identity.py save REF.npz`` runs ``run_batch`` of 4 seeds x
["sham", "amygdala"], kinematic, the metrics recording, over the paper's protocol and saves ``x``,
``y``, ``mode`` and ``place_value``; ``... check REF.npz`` runs it again and compares bit for
bit (exit status 1 on any difference). Used before and after a change meant to speed the loop
up without changing its results.
"""

from __future__ import annotations

import sys
import time

import numpy as np

NAMES = ("x", "y", "mode", "place_value")


def run() -> dict:
    """The four variables of the reference batch, as NumPy arrays."""
    from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment

    exp = PlusMazeExperiment("kinematic")
    t0 = time.perf_counter()
    ds = exp.run_batch([0, 1, 2, 3], ["sham", "amygdala"])
    print(f"run_batch: {time.perf_counter() - t0:.1f} s")
    return {name: np.asarray(ds[name].values) for name in NAMES}


def main() -> int:
    """Save or check, as the first argument says."""
    what, path = sys.argv[1], sys.argv[2]
    values = run()
    if what == "save":
        np.savez(path, **values)
        return 0
    ref = np.load(path)
    bad = [n for n in NAMES if not np.array_equal(ref[n], values[n], equal_nan=True)]
    for n in bad:
        diff = np.argwhere(ref[n] != values[n])
        print(f"{n}: {len(diff)} values differ, first at {diff[0].tolist()}")
    print("bit-identical" if not bad else "DIFFERENT")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
