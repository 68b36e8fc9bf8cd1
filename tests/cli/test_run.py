"""`neurorat run plus-maze` end to end on a short protocol."""

import json

from click.testing import CliRunner

from neurorat.cli import main


def test_run_plus_maze_writes_recording_metrics_and_figures(tmp_path):
    out = tmp_path / "pm"
    result = CliRunner().invoke(
        main,
        [
            "run",
            "plus-maze",
            "--physics",
            "kinematic",
            "--steps-per-stage",
            "400",
            "--seed",
            "2",
            "--out",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    metrics = json.loads((out / "metrics.json").read_text())
    for key in (
        "clean_selection",
        "closely_fought",
        "landmark_occluded_steps",
        "pretraining_order",
        "recall_order",
        "place_cells",
    ):
        assert key in metrics
    assert set(metrics["clean_selection"]) == {"pretraining", "training", "recall", "overall"}
    assert metrics["place_cells"] > 0
    for name in (
        "recording.nc",
        "place_map.png",
        "trajectory_pretraining.png",
        "trajectory_training.png",
        "trajectory_recall.png",
        "selection.png",
    ):
        assert (out / name).stat().st_size > 0
    assert "recall order" in result.output
    manifest = json.loads((out / "neurorat.json").read_text())
    assert manifest["command"] == "run" and manifest["options"]["seed"] == 2


def test_run_rejects_a_bad_lesion_before_running(tmp_path):
    result = CliRunner().invoke(
        main,
        [
            "run",
            "plus-maze",
            "--physics",
            "kinematic",
            "--lesion",
            "amygdla",
            "--out",
            str(tmp_path / "x"),
        ],
    )
    assert result.exit_code == 2
    assert "did you mean 'amygdala'" in result.output
    assert not (tmp_path / "x").exists()
