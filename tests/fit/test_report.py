"""What a fit reports: the front of two targets (against a brute-force dominance check), the
pairs that conflict, and the parameters that bind, on a synthetic fit whose answer is known."""

from __future__ import annotations

import numpy as np
import xarray as xr

from neurorat.fit import report


def brute_front(a, b):
    keep = []
    for i in range(len(a)):
        dominated = any(
            (a[j] <= a[i] and b[j] <= b[i]) and (a[j] < a[i] or b[j] < b[i]) for j in range(len(a))
        )
        if not dominated:
            keep.append(i)
    return keep


def test_front_is_the_non_dominated_points():
    rng = np.random.default_rng(3)
    for _ in range(20):
        a, b = rng.integers(0, 6, 30).astype(float), rng.integers(0, 6, 30).astype(float)
        got = report.front(a, b)
        # duplicates of a front point: one of them is kept
        assert {(a[i], b[i]) for i in got} == {(a[i], b[i]) for i in brute_front(a, b)}
        assert list(a[got]) == sorted(a[got])


def synthetic_fit():
    """Two parameters x, y in the unit cube; target A wants x high, target B wants x low (they
    conflict through x); target C wants y high, and y's range binds (the best sits at y = 1)."""
    rng = np.random.default_rng(0)
    g, c = 4, 12
    unit = rng.uniform(0, 1, (g, c, 2))
    unit[-1, 0] = [0.5, 1.0]  # the best candidate
    x, y = unit[..., 0], unit[..., 1]
    excess = np.stack([np.maximum(0, 0.6 - x) * 5, np.maximum(0, x - 0.4) * 5, (1 - y) * 3], -1)
    loss = (excess**2).sum(-1)
    return xr.Dataset(
        {
            "unit": (("generation", "candidate", "parameter"), unit),
            "value": (("generation", "candidate", "parameter"), unit),
            "excess": (("generation", "candidate", "target"), excess),
            "measure": (("generation", "candidate", "measure_name"), np.stack([x, -x, y], -1)),
            "loss": (("generation", "candidate"), loss),
            "weight": (("target",), np.ones(3)),
            "target_value": (("target",), np.array([0.6, -0.4, 1.0])),
            "tolerance": (("target",), np.full(3, 0.2)),
            "low": (("parameter",), np.zeros(2)),
            "high": (("parameter",), np.ones(2)),
            "default": (("parameter",), np.full(2, 0.5)),
            "best_loss": (("generation",), np.minimum.accumulate(loss.min(1))),
            "sigma": (("generation",), np.full(g, 0.2)),
        },
        coords={
            "parameter": ["x", "y"],
            "target": ["A", "B", "C"],
            "target_measure": ("target", ["a", "b", "c"]),
            "kind": ("target", ["at_least", "at_most", "at_least"]),
            "measure_name": ["a", "b", "c"],
            "units": ("measure_name", ["ratio"] * 3),
            "generation": np.arange(g),
            "candidate": np.arange(c),
        },
    )


def test_conflicts_and_binding_on_a_known_fit(tmp_path):
    ds = synthetic_fit()
    found = report.conflicts(ds)
    pairs = {(f.first, f.second) for f in found}
    assert ("A", "B") in pairs  # x cannot be both >= 0.6 and <= 0.4
    ab = next(f for f in found if (f.first, f.second) == ("A", "B"))
    excess = ds["excess"].values.reshape(-1, 3)
    assert ab.gap == np.min(np.maximum(excess[:, 0], excess[:, 1])) > 0
    binds = report.binding(ds)
    # A, B are missed by the best candidate (x = 0.5): x moves them, and its range does not bind
    by = {(b.target, b.parameter): b for b in binds}
    assert by[("A", "x")].rho < 0 and not by[("A", "x")].at_edge
    assert by[("B", "x")].rho > 0 and not by[("B", "x")].at_edge
    assert ("C", "y") not in by  # C is met by the best candidate (y = 1)
    assert report.at_edges(ds) == [("y", "high")]
    text = report.report_text(ds)
    assert "| A / B |" in text and "`y` (high)" in text
    for plot in (report.plot_convergence, report.plot_tradeoffs):
        path = plot(ds, tmp_path / f"{plot.__name__}.png")
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
