"""What keeping the selection read-outs' inputs costs a study's batch in memory.

A study's batch (the metrics recording) keeps, per lane and control step, the variables every run
records (``recorded="always"``): since the paper's selection read-outs are computed apart from
the motor module, that includes the GPi output and the salience input of both loops
(:data:`neurorat.experiments.plus_maze.records.SELECTION_INPUTS`). This script runs one batch of
``--lanes`` kinematic rats over the paper's protocol twice in one process, once keeping those
populations and once without them (the same runner, its kept names narrowed), each warm (its
program compiled by a first call), and reports

* the bytes per lane and step of the arrays the batch returns (counted from their ``nbytes``),
* the resident memory the batch adds at its peak (sampled every 5 ms while it runs),

with and without, and their ratio. ``python benchmarks/read_out_memory.py [--lanes 16]``.
"""

from __future__ import annotations

import argparse
import ctypes
import threading
import time

import psutil


def release_freed_memory() -> None:
    """Hand the memory freed so far back to the system (glibc's ``malloc_trim``), so that a
    batch's peak is not hidden by reusing what the previous one freed; a no-op elsewhere."""
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        pass


def peak_rss_during(fn):
    """``fn()``'s result and the process's peak resident memory above its start, in bytes."""
    release_freed_memory()
    process = psutil.Process()
    start = process.memory_info().rss
    peak = [start]
    done = threading.Event()

    def sample():
        while not done.is_set():
            peak[0] = max(peak[0], process.memory_info().rss)
            time.sleep(0.005)

    thread = threading.Thread(target=sample)
    thread.start()
    try:
        result = fn()
    finally:
        done.set()
        thread.join()
    return result, peak[0] - start


def measure(exp, pairs, steps: int) -> dict:
    """Bytes per lane and step of the batch's kept arrays, and its peak added memory (warm)."""
    exp.run_pairs(pairs)  # compiles (or loads) the program
    records, added = peak_rss_during(lambda: exp.run_pairs(pairs))
    kept = sum(v.nbytes for v in records.values() if v.ndim >= 2 and v.shape[1] == steps)
    return {"kept": kept / len(pairs) / steps, "added": added, "names": len(records)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lanes", type=int, default=16)
    args = parser.parse_args(argv)
    from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment
    from neurorat.experiments.plus_maze.records import SELECTION_INPUTS

    with_inputs = PlusMazeExperiment("kinematic")
    without = PlusMazeExperiment("kinematic")
    names = without._step_names["always"]
    without._step_names["always"] = tuple(n for n in names if n not in SELECTION_INPUTS)
    steps = with_inputs.protocol.total
    pairs = [("sham", seed) for seed in range(args.lanes)]
    base = measure(without, pairs, steps)
    kept = measure(with_inputs, pairs, steps)
    mb = 1e6
    print(f"{args.lanes} lanes x {steps} steps, kinematic, warm")
    print(f"without the read-out inputs: {base['kept']:.0f} B per lane-step kept, "
          f"batch adds {base['added'] / mb:.0f} MB at its peak")  # fmt: skip
    print(f"with them:                   {kept['kept']:.0f} B per lane-step kept, "
          f"batch adds {kept['added'] / mb:.0f} MB at its peak")  # fmt: skip
    extra = kept["kept"] - base["kept"]
    print(f"the read-out inputs: +{extra:.0f} B per lane-step "
          f"({extra * steps * args.lanes / mb:.0f} MB for the batch), "
          f"peak ratio {kept['added'] / max(base['added'], 1):.2f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
