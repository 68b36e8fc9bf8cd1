"""Vision: egocentric directions, the blind area, occlusion by walls, apparent size."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

from neurorat.environments import Maze
from neurorat.environments.maze import panel_segments, wall_segments
from neurorat.environments.vision import HALF_FIELD, look, seen_samples, segment_samples

MAZE = Maze()
ALL_LIT = jnp.ones(4, bool)
TOWER = np.asarray(MAZE.landmarks[0].position)
# Float32 trigonometry on coordinates of order 1 m: angles agree to ~1e-6 rad; 1e-5 leaves room
# for the circular mean over 7 samples without hiding a real bias (a sample spacing is ~0.01 rad).
ANGLE_TOL = 1e-5


def aim(position, target):
    """Yaw from `position` to `target`."""
    d = np.asarray(target) - np.asarray(position)
    return math.atan2(d[1], d[0])


def pose(x, y, yaw):
    return jnp.asarray([x, y, yaw], jnp.float32)


def test_object_straight_ahead_has_direction_zero():
    p = (0.5, 0.0)
    v = look(MAZE, pose(*p, aim(p, TOWER)), ALL_LIT)
    assert bool(v.landmark_visible[0])
    assert abs(float(v.landmark_direction[0])) < ANGLE_TOL


@pytest.mark.parametrize("offset", [0.3, 1.0, 2.5])
def test_object_on_the_left_has_positive_direction(offset):
    p = (0.5, 0.0)
    # turning the rat clockwise by `offset` puts the landmark `offset` to its left
    v = look(MAZE, pose(*p, aim(p, TOWER) - offset), ALL_LIT)
    assert bool(v.landmark_visible[0])
    assert float(v.landmark_direction[0]) == pytest.approx(offset, abs=ANGLE_TOL)


def test_panel_on_the_right_has_negative_direction():
    # at the east arm's end facing north: the east panel is 90 degrees to the right
    # (and the west panel, straight down the corridor, 90 degrees to the left)
    v = look(MAZE, pose(0.9, 0.0, math.pi / 2), ALL_LIT)
    assert int(v.panel_visible.sum()) == 2
    assert float(v.panel_direction[0]) == pytest.approx(-math.pi / 2, abs=ANGLE_TOL)
    assert float(v.panel_direction[1]) == pytest.approx(math.pi / 2, abs=ANGLE_TOL)


def test_object_in_the_blind_area_is_not_seen():
    p = (0.5, 0.0)
    toward = aim(p, TOWER)
    # 170 and 180 degrees off-axis are inside the 40-degree blind area behind
    for behind in (math.pi, math.radians(170), -math.radians(170)):
        v = look(MAZE, pose(*p, toward + behind), ALL_LIT)
        assert not bool(v.landmark_visible[0])
        assert float(v.landmark_size[0]) == 0.0
    # 150 degrees off-axis is inside the 320-degree field: the 7 samples span the disc's
    # ~0.16 rad width, all within 160 degrees
    v = look(MAZE, pose(*p, toward + math.radians(150)), ALL_LIT)
    assert bool(v.landmark_visible[0])
    assert HALF_FIELD == pytest.approx(math.radians(160))


def test_panel_hidden_behind_a_wall_is_not_seen():
    # at the east arm's end facing north, the north panel is 42 degrees to the left (inside the
    # field of view) but behind the east arm's side wall
    p = pose(0.9, 0.0, math.pi / 2)
    v = look(MAZE, p, ALL_LIT)
    # seen: the east panel (right) and the west panel (left, down the corridor), not the north
    # one, which would appear at +42 degrees
    seen = np.asarray(v.panel_direction)[np.asarray(v.panel_visible)]
    np.testing.assert_allclose(seen, [-math.pi / 2, math.pi / 2], atol=ANGLE_TOL)
    # without walls the north panel would be seen: it is the wall that hides it
    points, _ = segment_samples(p[:2], jnp.asarray(panel_segments(MAZE)))
    no_walls = jnp.zeros((0, 2, 2))
    tops = jnp.full(4, 0.14)
    _, seen_open = seen_samples(p, points, tops, no_walls, 0.09, MAZE.wall_height)
    walls = jnp.asarray(wall_segments(MAZE))
    _, seen_walled = seen_samples(p, points, tops, walls, 0.09, MAZE.wall_height)
    assert bool(seen_open[1].all()) and not bool(seen_walled[1].any())


def test_landmark_hidden_when_close_to_the_wall_between():
    # Against the east arm's north wall the sight line to the tower stays below the wall top
    # (t = 0.06 / 1.21 of the way: 0.09 + 0.05 * 1.11 = 0.145 m < 0.15 m); from the arm's
    # far side it clears the wall (t = 0.2 / 1.35: 0.25 m > 0.15 m).
    near = (0.5, 0.09)
    far = (0.5, -0.05)
    v_near = look(MAZE, pose(*near, aim(near, TOWER)), ALL_LIT)
    v_far = look(MAZE, pose(*far, aim(far, TOWER)), ALL_LIT)
    assert not bool(v_near.landmark_visible[0])
    assert bool(v_far.landmark_visible[0])


def test_apparent_size_grows_on_approach():
    sizes = []
    for x in (0.0, 0.3, 0.6, 0.85):
        v = look(MAZE, pose(x, 0.0, 0.0), ALL_LIT)
        ahead = int(jnp.argmin(jnp.where(v.panel_visible, jnp.abs(v.panel_direction), 9.0)))
        sizes.append(float(v.panel_size[ahead]))
        # a fully seen flat panel of half-width w at distance d subtends 2 atan(w / d)
        expected = 2 * math.atan(MAZE.panel_width / 2 / (MAZE.arm_length - x))
        assert sizes[-1] == pytest.approx(expected, rel=1e-5)  # float32 rounding only
    assert np.all(np.diff(sizes) > 0)


def test_panels_are_unlabeled_sorted_by_direction_with_lit_flags():
    # from the centre facing east: east ahead, north left, south right; west is behind (blind)
    lit = jnp.asarray([True, False, True, True])
    v = look(MAZE, pose(0.0, 0.0, 0.0), lit)
    np.testing.assert_array_equal(np.asarray(v.panel_visible), [True, True, True, False])
    np.testing.assert_allclose(
        np.asarray(v.panel_direction[:3]), [-math.pi / 2, 0.0, math.pi / 2], atol=ANGLE_TOL
    )
    # sorted right (south, lit), ahead (east, lit), left (north, off); the unseen west last
    np.testing.assert_array_equal(np.asarray(v.panel_lit), [True, True, False, False])
    # rotating the rat by a quarter turn shows the same unlabeled picture with other arms
    v2 = look(MAZE, pose(0.0, 0.0, math.pi / 2), jnp.ones(4, bool))
    np.testing.assert_allclose(
        np.asarray(v2.panel_direction), np.asarray(v.panel_direction), atol=1e-5
    )
    np.testing.assert_allclose(np.asarray(v2.panel_size), np.asarray(v.panel_size), rtol=1e-5)
