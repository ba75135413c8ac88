from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from omplgrasp.fields import border_cells, border_field, focus_field


def reference_bfs(passable, seeds, connectivity=4):
    """Plain queue BFS, the definition of a wavefront field."""
    h, w = passable.shape
    dist = np.full((h, w), -1, np.int32)
    steps = [(-1, 0), (1, 0), (0, -1), (0, 1)]
    if connectivity == 8:
        steps += [(-1, -1), (-1, 1), (1, -1), (1, 1)]
    queue = deque()
    for r, c in zip(*np.nonzero(seeds)):
        dist[r, c] = 0
        queue.append((r, c))
    while queue:
        r, c = queue.popleft()
        for dr, dc in steps:
            rr, cc = r + dr, c + dc
            if 0 <= rr < h and 0 <= cc < w and passable[rr, cc] and dist[rr, cc] < 0:
                dist[rr, cc] = dist[r, c] + 1
                queue.append((rr, cc))
    return dist


def grid(rows):
    return np.array([[ch == "#" for ch in row] for row in rows])


def test_border_field_exact_small_grid():
    target = grid([".....", ".##..", ".##..", "....."])
    obstacles = grid(["....#", "....#", "...#.", "....."])
    expected = np.array(
        [
            [2, 1, 1, 2, -1],
            [1, 0, 0, 1, -1],
            [1, 0, 0, -1, 4],
            [2, 1, 1, 2, 3],
        ],
        np.int32,
    )
    out = border_field(target, obstacles)
    assert out.dtype == np.int32
    np.testing.assert_array_equal(out, expected)


def test_border_field_interior_target_cells_unreached():
    target = np.zeros((5, 5), bool)
    target[1:4, 1:4] = True
    out = border_field(target, np.zeros_like(target))
    expected = np.array(
        [
            [2, 1, 1, 1, 2],
            [1, 0, 0, 0, 1],
            [1, 0, -1, 0, 1],  # the interior cell is neither border nor free
            [1, 0, 0, 0, 1],
            [2, 1, 1, 1, 2],
        ]
    )
    np.testing.assert_array_equal(out, expected)


def test_border_field_excluded_cells_are_not_seeds():
    target = grid(["......", ".####.", "......"])
    excluded = grid(["......", ".##...", "......"])
    out = border_field(target, np.zeros_like(target), excluded=excluded)
    np.testing.assert_array_equal(out[1], [5, -1, -1, 0, 0, 1])
    np.testing.assert_array_equal(out[0], [4, 3, 2, 1, 1, 2])


def test_border_field_8_connectivity():
    target = np.zeros((5, 5), bool)
    target[2, 2] = True
    out = border_field(target, np.zeros_like(target), connectivity=8)
    np.testing.assert_array_equal(out[0], [2, 2, 2, 2, 2])
    np.testing.assert_array_equal(out[1], [2, 1, 1, 1, 2])


def test_focus_field_crosses_target_not_obstacles():
    target = grid(["#####", "#####", "....."])
    obstacles = grid([".....", ".....", "###.."])
    out = focus_field(target, obstacles, focus_points=[(0, 0)])
    np.testing.assert_array_equal(out, [[0, 1, 2, 3, 4], [1, 2, 3, 4, 5], [-1, -1, -1, 5, 6]])


def test_focus_field_unreachable_region_is_minus_one():
    target = grid(["#....", ".....", "....."])
    obstacles = grid(["..#..", "..#..", "..#.."])
    out = focus_field(target, obstacles, [(0, 0)])
    assert (out[:, 3:] == -1).all() and (out[:, 2] == -1).all()


def test_several_focus_points():
    target = np.ones((1, 7), bool)
    out = focus_field(target, np.zeros_like(target), [(0, 0), (6, 0)])
    np.testing.assert_array_equal(out[0], [0, 1, 2, 3, 2, 1, 0])


def test_bad_shapes_and_connectivity():
    with pytest.raises(ValueError, match="one shape"):
        border_field(np.zeros((3, 3), bool), np.zeros((3, 4), bool))
    with pytest.raises(ValueError, match="connectivity"):
        border_field(np.ones((3, 3), bool), np.zeros((3, 3), bool), connectivity=6)
    with pytest.raises(ValueError, match="outside"):
        focus_field(np.ones((3, 3), bool), np.zeros((3, 3), bool), [(5, 1)])


grids = arrays(np.uint8, st.tuples(st.integers(1, 14), st.integers(1, 14)), elements=st.integers(0, 2))


@settings(max_examples=150, deadline=None, derandomize=True)
@given(grids, st.sampled_from([4, 8]))
def test_border_field_matches_reference_bfs(labels, connectivity):
    target, obstacles = labels == 1, labels == 2
    expected = reference_bfs(~target & ~obstacles, border_cells(target), connectivity)
    np.testing.assert_array_equal(border_field(target, obstacles, connectivity=connectivity), expected)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(grids, st.sampled_from([4, 8]), st.data())
def test_focus_field_matches_reference_bfs(labels, connectivity, data):
    target, obstacles = labels == 1, labels == 2
    h, w = labels.shape
    x = data.draw(st.integers(0, w - 1))
    y = data.draw(st.integers(0, h - 1))
    obstacles[y, x] = False
    seeds = np.zeros_like(target)
    seeds[y, x] = True
    expected = reference_bfs(~obstacles, seeds, connectivity)
    np.testing.assert_array_equal(focus_field(target, obstacles, [(x, y)], connectivity), expected)


def test_border_cells_definition():
    target = grid(["###", "###", "###"])
    np.testing.assert_array_equal(border_cells(target), np.zeros((3, 3), bool))  # no non-target neighbour
    target = grid(["....", ".##.", ".##.", "...."])
    np.testing.assert_array_equal(border_cells(target), target)


def test_long_distances_beyond_uint16_are_exact():
    # A serpentine corridor on a 401x401 grid: the far end is ~80000 steps away,
    # past the compact uint16 representation, so the int32 fallback must run.
    n = 401
    obstacles = np.zeros((n, n), bool)
    for r in range(1, n, 2):
        obstacles[r, :] = True
        gap = n - 1 if (r // 2) % 2 == 0 else 0
        obstacles[r, gap] = False
    target = np.zeros_like(obstacles)
    target[0, 0] = True
    out = focus_field(target, obstacles, [(0, 0)])
    expected = reference_bfs(~obstacles, target)
    assert expected.max() > 70000
    np.testing.assert_array_equal(out, expected)
