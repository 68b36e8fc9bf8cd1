"""`neurorat maze` command and `plot_maze`."""

import numpy as np
from click.testing import CliRunner

from neurorat.cli.maze import maze
from neurorat.environments import Maze, plot_maze


def test_plot_maze_returns_fig_and_ax_with_trajectory():
    traj = np.stack([np.linspace(0, 0.9, 10), np.zeros(10), np.zeros(10)], -1)
    fig, ax = plot_maze(Maze(), trajectory=traj)
    assert ax.figure is fig
    lines = [line for line in ax.get_lines() if line.get_label() == "trajectory"]
    np.testing.assert_allclose(lines[0].get_xdata(), traj[:, 0])
    fig2, ax2 = plot_maze(Maze(), ax=ax)  # draws into given axes
    assert ax2 is ax and fig2 is fig


def test_maze_command_writes_png(tmp_path):
    result = CliRunner().invoke(
        maze, ["--out", str(tmp_path / "out"), "--physics", "kinematic", "--steps", "60"]
    )
    assert result.exit_code == 0, result.output
    path = tmp_path / "out" / "maze.png"
    assert path.exists() and path.stat().st_size > 10_000
    assert str(path) in result.output
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert '"command": "maze"' in (tmp_path / "out" / "neurorat.json").read_text()


def test_maze_command_checks_its_folder_before_drawing(tmp_path, monkeypatch):
    import neurorat.environments

    def boom(*args, **kwargs):
        raise AssertionError("drew despite a bad --out")

    monkeypatch.setattr(neurorat.environments, "PlusMaze", boom)
    (tmp_path / "file").write_text("x")
    result = CliRunner().invoke(maze, ["--out", str(tmp_path / "file" / "sub")])
    assert result.exit_code == 2 and "is a file, not a folder" in result.output
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "recording.nc").write_bytes(b"a plus-maze run")
    result = CliRunner().invoke(maze, ["--out", str(tmp_path / "run")])
    assert result.exit_code == 2 and "holds the results of 'neurorat run'" in result.output


def test_maze_command_rejects_unknown_physics(tmp_path):
    result = CliRunner().invoke(maze, ["--out", str(tmp_path), "--physics", "webots"])
    assert result.exit_code != 0 and "webots" in result.output
