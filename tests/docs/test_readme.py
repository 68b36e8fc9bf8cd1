"""The README's Python example runs as written (docs cannot drift from the code)."""

import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

README = Path(__file__).resolve().parents[2] / "README.md"


def python_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_readme_example_runs():
    blocks = python_blocks(README.read_text())
    assert blocks, "the README has no python example"
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, str(README), "exec"), namespace)
    ds = namespace["ds"]
    assert ds.gpi.dims == ("condition", "time", "channel")
    # The partial striatum lesion weakens the GPi's inhibition, the window lesion acts late.
    sham = ds.gpi.sel(condition="sham").isel(time=-1)
    half = ds.gpi.sel(condition="striatum=0.5").isel(time=-1)
    assert float(half.sel(channel=0)) > float(sham.sel(channel=0))
