"""The search skips the tree-shaped parts of the free space that cannot lead to the goal, and loses no path.

The oracle is a plain breadth-first search over the portal graph written here (triangles joined by edges at
least 2 r long between free triangles), not the peeling of `deadends`.
"""

import math
from collections import deque

import numpy as np
import shapely
from shapely.geometry import Polygon, box

from hoap3_walk.bench import planner as bench
from hoap3_walk.planning import deadends
from hoap3_walk.planning.navmesh import NavMesh
from hoap3_walk.planning.planner import MARGIN, plan

ROOM = (0.0, 0.0, 4.0, 3.0)
R = 0.1
# A U open to the left, standing alone in the room: a pocket (a tree hanging from the ring round the U).
U_SHAPE = [
    np.array([[2.0, 2.0], [3.0, 2.0], [3.0, 2.1], [2.0, 2.1]]),
    np.array([[2.0, 1.0], [3.0, 1.0], [3.0, 1.1], [2.0, 1.1]]),
    np.array([[2.9, 1.1], [3.0, 1.1], [3.0, 2.0], [2.9, 2.0]]),
]


def portal_graph(mesh: NavMesh, r: float) -> dict[int, list[int]]:
    """Neighbours of each free triangle across the edges a disc of radius r fits through (length >= 2 r)."""
    xs, ys, tri, nbr, _twin, free = mesh.search_arrays[:6]
    need = 2.0 * (r + MARGIN)
    graph: dict[int, list[int]] = {t: [] for t in range(len(tri)) if free[t]}
    for t in graph:
        for k in range(3):
            n = int(nbr[t, k])
            a, b = tri[t, k], tri[t, (k + 1) % 3]
            if n >= 0 and free[n] and math.hypot(xs[b] - xs[a], ys[b] - ys[a]) >= need:
                graph[t].append(n)
    return graph


def way(graph: dict[int, list[int]], a: int, b: int) -> list[int]:
    """The triangles of the breadth-first path from a to b (the only path, where the graph is a tree)."""
    before = {a: -1}
    todo = deque([a])
    while todo:
        t = todo.popleft()
        for n in graph[t]:
            if n not in before:
                before[n] = t
                todo.append(n)
    assert b in before, "the goal is not reachable in the portal graph"
    out = [b]
    while out[-1] != a:
        out.append(before[out[-1]])
    return out[::-1]


def queries(polys, bounds, count: int, rng: np.random.Generator):
    """Start and goal pairs at least r (and a hair) from every obstacle and wall."""
    free = box(*bounds).difference(shapely.union_all([Polygon(p) for p in polys])).buffer(-R - 1e-3)
    shapely.prepare(free)
    out = []
    while len(out) < count:
        p = rng.uniform(bounds[:2], bounds[2:], size=(2, 2))
        if shapely.contains_xy(free, p[:, 0], p[:, 1]).all():
            out.append((tuple(p[0]), tuple(p[1])))
    return out


def inside_pocket(mesh: NavMesh, t: int) -> bool:
    """Whether triangle t's centroid is inside the U's pocket."""
    xs, ys, tri = mesh.search_arrays[:3]
    cx, cy = float(np.mean(xs[tri[t]])), float(np.mean(ys[tri[t]]))
    return 2.0 < cx < 2.9 and 1.1 < cy < 2.0


def test_in_a_perfect_maze_only_the_way_to_the_goal_is_opened():
    rng = np.random.default_rng(4)
    polys, bounds = bench.maze(300, rng)
    mesh = NavMesh(polys, bounds)
    graph = portal_graph(mesh, R)
    trees = deadends.forest(mesh.search_arrays, 2.0 * (R + MARGIN))
    # The maze's free space is one tree: every free triangle is peeled, in trees that hang from nothing.
    assert all(trees.tin[t] >= 0 and trees.whole[t] for t in graph)
    fewer = 0
    for s, g in queries(polys, bounds, 40, rng):
        res = plan(mesh, s, g, R)
        full = plan(mesh, s, g, R, prune_dead_ends=False)
        assert res.ok and full.ok, (s, g, res.message, full.message)
        assert res.length == full.length
        on_the_way = set(way(graph, mesh.locate(*s), mesh.locate(*g)))
        assert set(res.expanded) <= on_the_way, (s, g, sorted(set(res.expanded) - on_the_way))
        fewer += len(res.expanded) < len(full.expanded)
    assert fewer >= 30  # without the pruning the A* opens branches off the way for most queries


def test_pruning_changes_no_path_on_random_fields_and_mazes():
    rng = np.random.default_rng(7)
    for make, n_vertices in ((bench.random_field, 1000), (bench.maze, 1000), (bench.random_field, 300)):
        polys, bounds = make(n_vertices, rng)
        mesh = NavMesh(polys, bounds)
        for s, g in queries(polys, bounds, 60, rng):
            res = plan(mesh, s, g, R)
            full = plan(mesh, s, g, R, prune_dead_ends=False)
            assert res.ok == full.ok, (make.__name__, s, g, res.message, full.message)
            if res.ok:
                assert res.length == full.length, (make.__name__, s, g, res.length, full.length)
                assert len(res.expanded) <= len(full.expanded)


def test_a_pocket_hangs_from_the_ring_round_its_obstacle():
    mesh = NavMesh(U_SHAPE, ROOM)
    trees = deadends.forest(mesh.search_arrays, 2.0 * (R + MARGIN))
    graph = portal_graph(mesh, R)
    pocket = [t for t in graph if inside_pocket(mesh, t)]
    assert pocket
    assert all(trees.tin[t] >= 0 and not trees.whole[t] for t in pocket)  # peeled, hanging from a cycle
    ring = [t for t in graph if trees.tin[t] < 0]
    assert ring  # the triangles round the U form a cycle: not a tree, never skipped
    # Entering the pocket is dead unless the goal is in it.
    mouth = next(t for t in pocket if trees.down[t] >= 0 and trees.tin[t] == min(trees.tin[p] for p in pocket))
    outside_goal = mesh.locate(3.5, 0.5)
    pocket_goal = mesh.locate(2.6, 1.55)
    assert deadends.dead_entries(trees, outside_goal)[trees.down[mouth]]
    assert not deadends.dead_entries(trees, pocket_goal)[trees.down[mouth]]
    # Leaving it is never dead: the ring could lead back round to the mouth.
    assert not deadends.dead_entries(trees, pocket_goal)[trees.up[mouth]]


def test_the_pocket_is_not_opened_unless_the_goal_or_the_start_is_in_it():
    mesh = NavMesh(U_SHAPE, ROOM)
    # The straight line to the goal runs through the pocket, so the plain A* looks in there first.
    res = plan(mesh, (0.5, 1.55), (3.5, 1.55), R)
    full = plan(mesh, (0.5, 1.55), (3.5, 1.55), R, prune_dead_ends=False)
    assert res.ok and full.ok and res.length == full.length
    assert any(inside_pocket(mesh, t) for t in full.expanded)
    assert not any(inside_pocket(mesh, t) for t in res.expanded)
    for s, g in (((0.5, 1.55), (2.6, 1.55)), ((2.6, 1.55), (3.5, 0.5)), ((2.5, 1.3), (2.6, 1.8))):
        res = plan(mesh, s, g, R)
        full = plan(mesh, s, g, R, prune_dead_ends=False)
        assert res.ok and full.ok, (s, g, res.message)
        assert res.length == full.length, (s, g)


def test_no_free_space_at_all_gives_an_empty_forest():
    mesh = NavMesh([np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0]])], ROOM)
    trees = deadends.forest(mesh.search_arrays, 2.0 * (R + MARGIN))
    free = mesh.search_arrays[5]
    assert not free.any() and (trees.tin == -1).all() and (trees.down == -1).all()
    assert not deadends.dead_entries(trees, 0).any()
