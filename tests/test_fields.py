import concurrent.futures
from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from omplgrasp import fields
from omplgrasp.fields import border_and_focus_fields, border_cells, border_field, focus_field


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


def sparse_bfs(passable, seeds, connectivity=4):
    """:func:`reference_bfs` as a shortest-path search of SciPy's (compiled) on the
    graph of the grid's steps, for grids the plain queue takes seconds on: a
    step leads from a seed or a passable cell into a passable one."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    h, w = passable.shape
    index = np.arange(h * w).reshape(h, w)
    steps = [(-1, 0), (1, 0), (0, -1), (0, 1)]
    if connectivity == 8:
        steps += [(-1, -1), (-1, 1), (1, -1), (1, 1)]
    source = passable | seeds
    rows, cols = [], []
    for dr, dc in steps:
        a = (slice(max(0, -dr), h - max(0, dr)), slice(max(0, -dc), w - max(0, dc)))
        b = (slice(max(0, dr), h - max(0, -dr)), slice(max(0, dc), w - max(0, -dc)))
        ok = source[a] & passable[b]
        rows.append(index[a][ok])
        cols.append(index[b][ok])
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    graph = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(h * w, h * w)).tocsr()
    dist = dijkstra(graph, unweighted=True, indices=np.flatnonzero(seeds), min_only=True)
    return np.where(np.isfinite(dist), dist, -1).astype(np.int32).reshape(h, w)


def test_the_sparse_reference_is_the_plain_one():
    rng = np.random.default_rng(7)
    for connectivity in (4, 8):
        for _ in range(20):
            h, w = rng.integers(1, 30, 2)
            passable = rng.random((h, w)) > 0.3
            seeds = rng.random((h, w)) < 0.05
            seeds.flat[rng.integers(0, h * w)] = True
            expected = reference_bfs(passable, seeds, connectivity)
            np.testing.assert_array_equal(sparse_bfs(passable, seeds, connectivity), expected)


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
    expected = sparse_bfs(~obstacles, target)
    assert expected.max() > 70000
    np.testing.assert_array_equal(out, expected)


# --- property tests against the reference BFS ---------------------------------


@st.composite
def random_scenes(draw, max_side=40):
    """Target, obstacles and excluded masks of a random grid, and focus points."""
    h, w = draw(st.integers(1, max_side)), draw(st.integers(1, max_side))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    p_target, p_obstacle = draw(st.sampled_from([(0.1, 0.0), (0.3, 0.1), (0.2, 0.3), (0.05, 0.5)]))
    labels = rng.choice(3, size=(h, w), p=[1 - p_target - p_obstacle, p_target, p_obstacle])
    target, obstacles = labels == 1, labels == 2
    if draw(st.booleans()):  # a solid block of target too: border and interior cells
        r0, c0 = rng.integers(0, h), rng.integers(0, w)
        target[r0 : r0 + rng.integers(1, 12), c0 : c0 + rng.integers(1, 12)] = True
        obstacles &= ~target
    excluded = target & (rng.random((h, w)) < draw(st.sampled_from([0.0, 0.3, 1.0])))
    n_focus = draw(st.integers(1, 4))
    # focus points anywhere, on obstacles and off-centre too (rounded to a cell)
    focus = [
        (float(rng.uniform(-0.49, w - 0.51)), float(rng.uniform(-0.49, h - 0.51))) for _ in range(n_focus)
    ]
    return target, obstacles, excluded, focus


def maze(rows: int, cols: int, rng: np.random.Generator, braid: float) -> np.ndarray:
    """Walls (True) of a perfect maze of rows x cols rooms, some walls removed."""
    walls = np.ones((2 * rows + 1, 2 * cols + 1), bool)
    seen = np.zeros((rows, cols), bool)
    stack = [(0, 0)]
    seen[0, 0] = True
    walls[1, 1] = False
    while stack:
        r, c = stack[-1]
        nexts = [
            (r + dr, c + dc)
            for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1))
            if 0 <= r + dr < rows and 0 <= c + dc < cols and not seen[r + dr, c + dc]
        ]
        if not nexts:
            stack.pop()
            continue
        rr, cc = nexts[rng.integers(len(nexts))]
        seen[rr, cc] = True
        walls[2 * rr + 1, 2 * cc + 1] = False
        walls[r + rr + 1, c + cc + 1] = False
        stack.append((rr, cc))
    inner = walls[1:-1, 1:-1]
    inner &= ~(rng.random(inner.shape) < braid)  # loops: several shortest paths
    return walls


def focus_seeds(shape, obstacles, focus):
    seeds = np.zeros(shape, bool)
    for x, y in focus:
        r, c = int(round(y)), int(round(x))
        seeds[r, c] = not obstacles[r, c]
    return seeds


def check_against_reference(target, obstacles, excluded, focus, connectivity):
    expected_border = reference_bfs(~target & ~obstacles, border_cells(target) & ~excluded, connectivity)
    expected_focus = reference_bfs(~obstacles, focus_seeds(target.shape, obstacles, focus), connectivity)
    border = border_field(target, obstacles, excluded, connectivity)
    focus_f = focus_field(target, obstacles, focus, connectivity)
    assert border.dtype == focus_f.dtype == np.int32
    np.testing.assert_array_equal(border, expected_border)
    np.testing.assert_array_equal(focus_f, expected_focus)
    both = border_and_focus_fields(target, obstacles, focus, excluded, connectivity)
    np.testing.assert_array_equal(both[0], expected_border)
    np.testing.assert_array_equal(both[1], expected_focus)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(random_scenes(), st.sampled_from([4, 8]))
def test_fields_match_reference_bfs_on_random_scenes(scene, connectivity):
    check_against_reference(*scene, connectivity)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    st.integers(1, 20),
    st.integers(1, 20),
    st.integers(0, 2**32 - 1),
    st.sampled_from([0.0, 0.05, 0.3]),
    st.integers(1, 3),
    st.sampled_from([4, 8]),
)
def test_fields_match_reference_bfs_in_mazes(rows, cols, seed, braid, n_focus, connectivity):
    rng = np.random.default_rng(seed)
    obstacles = maze(rows, cols, rng, braid)
    h, w = obstacles.shape
    target = np.zeros_like(obstacles)
    for _ in range(rng.integers(1, 4)):  # target cells in the corridors
        free = np.argwhere(~obstacles & ~target)
        if len(free) > 1:
            r, c = free[rng.integers(len(free))]
            target[r, c] = True
    obstacles &= ~target
    focus = [(float(rng.integers(0, w)), float(rng.integers(0, h))) for _ in range(n_focus)]
    check_against_reference(target, obstacles, np.zeros_like(target), focus, connectivity)


def serpentine(n: int, rng: np.random.Generator) -> np.ndarray:
    """An n x n corridor folded row by row: distances along it reach ~n^2/2."""
    obstacles = np.zeros((n, n), bool)
    for r in range(1, n, 2):
        obstacles[r, :] = True
        width = int(rng.integers(1, 4))  # the gaps: 1 to 3 cells wide
        gap = n - width if (r // 2) % 2 == 0 else 0
        obstacles[r, gap : gap + width] = False
    return obstacles


@settings(max_examples=4, deadline=None, derandomize=True)
@given(st.integers(371, 401), st.integers(0, 2**32 - 1), st.sampled_from([4, 8]))
def test_fields_beyond_uint16_match_reference_bfs(n, seed, connectivity):
    # past 65533 steps the compact uint16 grid cannot hold the distances: the
    # int32 one must take over and give the same exact values
    rng = np.random.default_rng(seed)
    obstacles = serpentine(n, rng)
    target = np.zeros_like(obstacles)
    target[0, : rng.integers(1, 5)] = True  # a target at the corridor's start
    focus = [(float(rng.integers(0, 10)), 0.0), (float(rng.integers(0, n)), float(2 * rng.integers(0, 3)))]
    expected_border = sparse_bfs(~target & ~obstacles, border_cells(target), connectivity)
    assert expected_border.max() > 65535
    expected_focus = sparse_bfs(~obstacles, focus_seeds(target.shape, obstacles, focus), connectivity)
    np.testing.assert_array_equal(border_field(target, obstacles, connectivity=connectivity), expected_border)
    np.testing.assert_array_equal(focus_field(target, obstacles, focus, connectivity), expected_focus)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(random_scenes(), st.sampled_from([4, 8]))
def test_fields_exact_while_the_queue_grows(scene, connectivity):
    # a queue of 16 entries at first: the front outgrows it, and it doubles
    # in the middle of the wave, the waiting cells kept in order
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(fields, "QUEUE_SIZE", 16)
        check_against_reference(*scene, connectivity)


# --- both fields at once --------------------------------------------------------


class _Idle(concurrent.futures.Executor):
    """A worker that never gets to run its jobs (a busy machine)."""

    def submit(self, fn, /, *args, **kwargs):
        return concurrent.futures.Future()


class _Eager(concurrent.futures.Executor):
    """A worker that runs a job at once, before the caller goes on."""

    def submit(self, fn, /, *args, **kwargs):
        future = concurrent.futures.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:
            future.set_exception(exc)
        return future


@pytest.mark.parametrize("worker", ["thread", "idle", "eager", "one cpu"])
def test_both_fields_whichever_thread_computes_the_border_field(monkeypatch, worker):
    monkeypatch.setattr(fields, "THREAD_MIN_CELLS", 0)
    if worker == "idle":
        monkeypatch.setattr(fields, "_worker", _Idle)
    elif worker == "eager":
        monkeypatch.setattr(fields, "_worker", _Eager)
    elif worker == "one cpu":
        monkeypatch.setattr(fields, "_cpus", lambda: 1)
    rng = np.random.default_rng(7)
    for _ in range(5):
        labels = rng.choice(3, size=(60, 80), p=[0.6, 0.25, 0.15])
        target, obstacles = labels == 1, labels == 2
        excluded = target & (rng.random(target.shape) < 0.2)
        focus = [(3.0, 4.0), (70.0, 50.0)]
        border, focus_f = border_and_focus_fields(target, obstacles, focus, excluded, 8)
        np.testing.assert_array_equal(border, border_field(target, obstacles, excluded, 8))
        np.testing.assert_array_equal(focus_f, focus_field(target, obstacles, focus, 8))


def test_both_fields_bad_input():
    grid3 = np.zeros((3, 3), bool)
    with pytest.raises(ValueError, match="one shape"):
        border_and_focus_fields(grid3, np.zeros((3, 4), bool), [(1, 1)])
    with pytest.raises(ValueError, match="excluded"):
        border_and_focus_fields(grid3, grid3, [(1, 1)], excluded=np.zeros((2, 3), bool))
    with pytest.raises(ValueError, match="outside"):
        border_and_focus_fields(grid3, grid3, [(3, 1)])
    with pytest.raises(ValueError, match="connectivity"):
        border_and_focus_fields(grid3, grid3, [(1, 1)], connectivity=6)


def test_empty_grids():
    for shape in ((0, 0), (0, 3), (3, 0)):
        empty = np.zeros(shape, bool)
        assert border_field(empty, empty).shape == shape
        assert focus_field(empty, empty, []).shape == shape
