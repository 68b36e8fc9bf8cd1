"""The printed summary in docs/getting-started.md, from a real run: runs the command named in
the page's ``<!-- run-output: COMMAND -->`` marker (``neurorat run plus-maze ...``, kinematic
physics: seconds, not minutes) and writes what it prints between the markers.

    python docs/scripts/getting_started_output.py           # regenerate the block
    python docs/scripts/getting_started_output.py --check   # exit 1 when the page has drifted

``tests/docs/test_getting_started.py`` runs the same command and fails when the printed numbers
differ from the page. The seed is outside the tuning range (0-99); why this seed is
representative is said next to the block.
"""

from __future__ import annotations

import argparse
import re
import shlex
import sys
import tempfile
from pathlib import Path

PAGE = Path(__file__).resolve().parents[1] / "getting-started.md"
BLOCK = re.compile(r"<!-- run-output: (?P<command>.+?) -->\n```text\n(?P<text>.*?)```\n", re.S)


def command_and_block(page: Path = PAGE) -> tuple[list[str], str]:
    """The command of the page's run-output marker (without ``neurorat``) and the block's text."""
    match = BLOCK.search(page.read_text())
    if match is None:
        raise SystemExit(f"{page} has no '<!-- run-output: COMMAND -->' block")
    words = shlex.split(match["command"])
    if words[:1] != ["neurorat"]:
        raise SystemExit(f"the run-output command must start with 'neurorat': {match['command']}")
    return words[1:], match["text"]


def printed_summary(args: list[str]) -> str:
    """What ``neurorat ARGS --out TMP`` prints between its first line and its 'wrote' line."""
    from click.testing import CliRunner

    from neurorat.cli import main

    with tempfile.TemporaryDirectory() as tmp:
        result = CliRunner().invoke(main, [*args, "--out", str(Path(tmp) / "run")])
    if result.exit_code != 0:
        raise SystemExit(f"neurorat {' '.join(args)} failed:\n{result.output}")
    lines = result.stdout.splitlines()  # the summary, not the progress bar (stderr)
    start = next(i for i, line in enumerate(lines) if line.startswith("plus maze:")) + 1
    end = next(i for i, line in enumerate(lines) if line.startswith("wrote "))
    return "\n".join(lines[start:end]) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare only; exit 1 on drift")
    args = parser.parse_args()
    from neurorat.runtime.cache import enable_compilation_cache

    enable_compilation_cache()
    command, block = command_and_block()
    text = printed_summary(command)
    if args.check:
        if text != block:
            print("docs/getting-started.md has drifted from the run:\n" + text, file=sys.stderr)
            return 1
        print("docs/getting-started.md matches the run")
        return 0
    page = PAGE.read_text()
    match = BLOCK.search(page)
    page = page[: match.start("text")] + text + page[match.end("text") :]
    PAGE.write_text(page)
    print(f"wrote the output of neurorat {' '.join(command)} into {PAGE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
