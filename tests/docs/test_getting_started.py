"""docs/getting-started.md shows what its command really prints: the block is rerun and
compared line by line (docs/scripts/getting_started_output.py regenerates it)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "docs" / "scripts" / "getting_started_output.py"


def load_script():
    spec = importlib.util.spec_from_file_location("getting_started_output", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_block_names_a_seed_outside_the_tuning_range():
    command, block = load_script().command_and_block()
    seed = int(command[command.index("--seed") + 1])
    assert seed not in range(100)
    assert "recall order (rewards):" in block and "clean selection:" in block


@pytest.mark.slow
def test_the_printed_numbers_are_those_of_a_real_run():
    script = load_script()
    command, block = script.command_and_block()
    printed = script.printed_summary(command)
    assert printed.splitlines() == block.splitlines(), (
        "docs/getting-started.md has drifted from its run: python "
        "docs/scripts/getting_started_output.py regenerates it"
    )


def test_make_runs_rat_is_outside_the_tuning_range_and_the_one_the_page_shows():
    import re

    root = SCRIPT.parents[2]
    makefile = (root / "Makefile").read_text()
    run = next(line for line in makefile.splitlines() if "neurorat run plus-maze" in line)
    seed = int(re.search(r"--seed (\d+)", run)[1])
    assert seed not in range(100)
    page = (root / "docs" / "getting-started.md").read_text()
    assert f"neurorat run plus-maze --physics brax --seed {seed} --out out/plus-maze" in page
    command, _ = load_script().command_and_block()
    assert int(command[command.index("--seed") + 1]) == seed
