"""``plan_study``: a study validated and sized, with the work left, before anything runs.

A :class:`StudyPlan` holds the protocol, the conditions and seeds, and what an output folder
already holds; it estimates the memory, disk and time of the work left and refuses a study that
does not fit (:meth:`StudyPlan.check_resources`). Planning is lazy: no per-run object is made.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from neurorat.environments.constants import DEFAULT_PHYSICS
from neurorat.errors import StudyError
from neurorat.lesion import Lesion, LesionError
from neurorat.runtime.lanes import MIN_LANES
from neurorat.studies import store
from neurorat.studies.conditions import (
    DEFAULT_SEEDS,
    normalise_conditions,
    normalise_seeds,
    shared_settings,
    with_shared_settings,
)
from neurorat.studies.protocols import StudyProtocol, make_protocol
from neurorat.studies.resources import available_memory, duration_text, free_disk, size_text


@dataclasses.dataclass
class StudyPlan:
    """A validated study and the work left to do (see :func:`plan_study`).

    The runs are the distinct ``lesions`` x ``seeds``; nothing is built per run until its batch
    comes (:meth:`batches`), so planning a huge study costs nothing and can be refused by
    :meth:`check_resources` before any work.
    """

    protocol: StudyProtocol
    conditions: dict[str, Lesion]
    seeds: Sequence[int]
    batch_size: int
    record: bool
    out: Path | None
    lesions: list[Lesion]
    done: frozenset
    n_done: int
    control: str
    control_is_sham: bool
    manifest: dict

    @property
    def n_runs(self) -> int:
        """Distinct (lesion, seed) runs the study needs (done or not)."""
        return len(self.lesions) * len(self.seeds)

    @property
    def n_cells(self) -> int:
        """Condition x seed cells of the assembled study (conditions may share runs)."""
        return len(self.conditions) * len(self.seeds)

    @property
    def n_todo(self) -> int:
        """Runs left to simulate."""
        return self.n_runs - self.n_done

    def pairs(self):
        """The ``(lesion, seed)`` runs left to do, in order, generated one by one."""
        for lesion in self.lesions:
            key = store.lesion_key(lesion)
            for seed in self.seeds:
                if (key, seed) not in self.done:
                    yield lesion, seed

    def batches(self):
        """The runs left, as lists of at most ``batch_size`` pairs, generated batch by batch."""
        pairs = self.pairs()
        while batch := list(itertools.islice(pairs, self.batch_size)):
            yield batch

    @property
    def lanes(self) -> int:
        """Runs per vmapped batch (padded with copies up to at least two)."""
        return max(MIN_LANES, min(self.batch_size, max(1, self.n_todo)))

    @property
    def n_batches(self) -> int:
        """Batches left to run."""
        return math.ceil(self.n_todo / self.batch_size)

    @property
    def steps_left(self) -> int:
        """Rat-steps (runs x steps per run) left to simulate, padding included."""
        return self.n_batches * self.lanes * self.protocol.steps_per_run

    def estimate_seconds(self) -> float:
        """Rough wall time of the work left, from the protocol's measured rate
        (:meth:`~neurorat.studies.protocols.StudyProtocol.estimate_seconds`)."""
        if not self.n_todo:
            return 0.0
        return self.protocol.estimate_seconds(self.steps_left)

    @property
    def run_bytes(self) -> int:
        """Bytes one run takes in a batch file, in study.nc and in memory (its recording too)."""
        p = self.protocol
        return p.run_bytes + (p.steps_per_run * p.recording_bytes_per_step if self.record else 0)

    def estimate_disk(self) -> int:
        """Bytes the study will add to ``out``: the batches left and the assembled study.nc."""
        if self.out is None:
            return 0
        return (self.n_todo + self.n_cells) * self.run_bytes

    def estimate_memory(self) -> int:
        """Bytes held at once at the peak: one batch in flight, then, while assembling, every
        finished run (read back from the batches) and the assembled study."""
        batch = self.lanes * self.protocol.lane_bytes(self.record)
        return batch + (self.n_runs + self.n_cells) * self.run_bytes

    def resource_problems(self, extra_memory: int = 0, extra_what: str = "") -> list[str]:
        """What the study needs beyond the available memory or the free disk, one phrase each
        (none: it fits). ``extra_memory``: bytes the caller holds on top, for ``extra_what``."""
        problems = []
        memory, available = self.estimate_memory() + extra_memory, available_memory()
        if available is not None and memory > available:
            part = f", {size_text(extra_memory)} of it for {extra_what}" if extra_what else ""
            problems.append(
                f"about {size_text(memory)} of memory{part} (available: {size_text(available)})"
            )
        disk = self.estimate_disk()
        free = free_disk(self.out) if self.out is not None else None
        if free is not None and disk > free:
            problems.append(
                f"about {size_text(disk)} of disk in {self.out} (free: {size_text(free)})"
            )
        return problems

    def refusal(self, problems) -> str:
        """The one-line message refusing this study for ``problems``."""
        return (
            f"refusing the study: {len(self.conditions)} conditions x {len(self.seeds):,} seeds "
            f"({self.n_todo:,} runs to do) need " + "; and ".join(problems) + ". Use fewer seeds "
            "or conditions" + (", or do not record the runs" if self.record else "")
        )

    def check_resources(self, extra_memory: int = 0, extra_what: str = "") -> None:
        """Raise :class:`StudyError` when the study would not fit in memory or on disk."""
        problems = self.resource_problems(extra_memory, extra_what)
        if problems:
            raise StudyError(self.refusal(problems))

    def describe(self) -> str:
        """A few lines of what will run, for printing before the study starts."""
        p = self.protocol
        lines = [
            f"{p.name} study on {p.physics} physics: {len(self.conditions)} conditions x "
            f"{len(self.seeds):,} seeds = {self.n_cells:,} runs of "
            f"{p.steps_per_run} steps ({p.duration:g} s simulated each)"
            + (f", {self.n_runs:,} distinct" if self.n_runs < self.n_cells else ""),
            "conditions: " + ", ".join(
                f"{name} = {lesion}" if name != str(lesion) else name
                for name, lesion in self.conditions.items()
            ),
            f"seeds: {_seed_text(self.seeds)}",
        ]  # fmt: skip
        if self.n_done:
            lines.append(f"resuming {self.out}: {self.n_done:,} runs already done")
        if self.n_todo:
            lines.append(
                f"to run: {self.n_todo:,} runs in {self.n_batches:,} batches of {self.lanes} "
                f"(vmapped), {self.steps_left:,} rat-steps, about "
                f"{duration_text(self.estimate_seconds())} on a 2-core CPU"
            )
        else:
            lines.append("nothing to run: every run is done; assembling the result")
        needs = f"needs about {size_text(self.estimate_memory())} of memory"
        if self.out is not None:
            needs += f" and {size_text(self.estimate_disk())} of disk"
        if self.record:
            needs += f" (recording every run: about {size_text(self.run_bytes)} each)"
        lines.append(needs)
        if not self.control_is_sham:
            lines.append(
                f"no sham condition: the first condition, {self.control!r}, is the control"
            )
        return "\n".join(lines)


def _seed_text(seeds) -> str:
    if isinstance(seeds, range) and seeds.step == 1:
        return f"{seeds.start}..{seeds.stop - 1}"
    shown = [str(s) for s in itertools.islice(seeds, 8)]
    return ", ".join(shown) + (f", ... ({len(seeds):,} in all)" if len(seeds) > 8 else "")


def plan_study(
    protocol: str,
    conditions,
    seeds=None,
    physics: str = DEFAULT_PHYSICS,
    *,
    out=None,
    batch_size: int = 16,
    record: bool = False,
    protocol_options=None,
    parameters=None,
) -> StudyPlan:
    """Validate a study and find the work left; nothing is simulated and nothing is written.

    Every check :func:`study` makes happens here: the protocol and physics names, the protocol
    options, each condition's lesion against the protocol's circuit (the nearest valid name is
    suggested) and against its duration (a window after the end would never act), the seeds,
    the batch size, and -- when ``out`` holds a study -- that it is the same study. ``seeds``
    None: the seeds of the study in ``out`` when it holds one, else :data:`DEFAULT_SEEDS`.
    Planning is lazy (no per-run object is made), so even a huge study is planned at once; see
    :meth:`StudyPlan.check_resources`. ``parameters``: settings added to every condition (as
    :func:`study`'s).

    Raises
    ------
    neurorat.LesionError
        A condition's lesion is malformed or names nothing in the circuit.
    neurorat.studies.StudyError
        Anything else is wrong (both are ``ValueError``).
    """
    if isinstance(batch_size, bool) or not isinstance(batch_size, int | np.integer):
        raise StudyError(f"batch_size must be a positive integer, got {batch_size!r}")
    if batch_size < 1:
        raise StudyError(f"batch_size must be at least 1, got {batch_size}")
    groups = normalise_conditions(conditions)
    # the control is a condition that changes nothing but what every condition sets
    sham = [name for name, lesion in groups.items() if lesion.is_sham]
    groups = with_shared_settings(groups, shared_settings(parameters))
    existing = None
    if out is not None:
        out = Path(out)
        if out.exists() and not out.is_dir():
            raise StudyError(f"--out {out} is a file, not a folder")
        store.check_outputs(out)
        existing = store.read_manifest(out) if out.is_dir() else None
    if seeds is None and existing is not None:
        seed_list = store.decode_seeds(existing.get("seeds"), out / store.MANIFEST)
    else:
        seed_list = normalise_seeds(DEFAULT_SEEDS if seeds is None else seeds)
    proto = make_protocol(protocol, physics, protocol_options)
    for name, lesion in groups.items():
        try:
            proto.validate_lesion(lesion)
        except LesionError as error:
            raise LesionError(f"condition {name!r}: {error}") from None
    control = sham[0] if sham else next(iter(groups))
    manifest = {
        "format": store.FORMAT,
        "protocol": proto.name,
        "physics": proto.physics,
        "parameters": proto.parameters(),
        "record": bool(record),
        "conditions": {
            name: {
                "lesion": str(lesion),
                "key": store.lesion_key(lesion),
                "parameters": proto.settings(lesion),
            }
            for name, lesion in groups.items()
        },  # fmt: skip
        "seeds": store.encode_seeds(seed_list),
    }
    done = frozenset()
    if out is not None:
        manifest = store.merge_manifest(existing, manifest, out)
        if existing is not None:
            done = frozenset(store.done_keys(out))
    lesions = list({store.lesion_key(lesion): lesion for lesion in groups.values()}.values())
    keys = {store.lesion_key(lesion) for lesion in lesions}
    member = seed_list if isinstance(seed_list, range | store.SeedChain) else set(seed_list)
    n_done = sum(1 for key, seed in done if key in keys and seed in member)
    return StudyPlan(
        protocol=proto,
        conditions=groups,
        seeds=seed_list,
        batch_size=int(batch_size),
        record=bool(record),
        out=out,
        lesions=lesions,
        done=done,
        n_done=n_done,
        control=control,
        control_is_sham=bool(sham),
        manifest=manifest,
    )
