"""The planner's paths are the shortest with clearance r, measured against an independent exact optimum.

The reference is the benchmark's: a visibility graph over the obstacles grown by r with shapely (buffers whose
chords keep r), shortest paths by scipy's Dijkstra. It shares no code with the planner.
"""

import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Polygon, box

from hoap3_walk.bench import planner as bench
from hoap3_walk.planning import search
from hoap3_walk.planning.funnel import polyline as python_polyline
from hoap3_walk.planning.navmesh import NavMesh
from hoap3_walk.planning.planner import ARC_STEP, Failure, plan, plan_path

ROOM = (0.0, 0.0, 4.0, 3.0)


def clearance_of(path, polygons, bounds):
    """Distance (m) of the path to the obstacles and the room walls, 0 if it crosses one (shapely only)."""
    line = LineString(path)
    d = line.distance(box(*bounds).exterior)
    for p in polygons:
        d = min(d, Polygon(p).distance(line))
    return d


@st.composite
def worlds(draw):
    """Up to 7 random star-shaped polygons (may overlap) in the 4 x 3 m room, a clearance and two points."""
    polys = []
    for _ in range(draw(st.integers(1, 7))):
        cx, cy = draw(st.floats(0.4, 3.6)), draw(st.floats(0.4, 2.6))
        k = draw(st.integers(3, 9))
        radius = draw(st.floats(0.1, 0.6))
        angles = np.sort(np.array(draw(st.lists(st.floats(0, 2 * math.pi), min_size=k, max_size=k, unique=True))))
        scale = np.array(draw(st.lists(st.floats(0.35, 1.0), min_size=k, max_size=k)))
        p = np.c_[cx + radius * scale * np.cos(angles), cy + radius * scale * np.sin(angles)]
        gaps = np.diff(np.r_[angles, angles[0] + 2 * math.pi])
        if Polygon(p).is_valid and Polygon(p).area > 1e-3 and gaps.min() > 0.05:
            polys.append(p)
    r = draw(st.floats(0.03, 0.25))
    pts = draw(st.lists(st.tuples(st.floats(0.05, 3.95), st.floats(0.05, 2.95)), min_size=2, max_size=2))
    return polys, pts[0], pts[1], r


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(worlds())
def test_paths_are_shortest_keep_clearance_and_never_miss(world):
    polys, s, g, r = world
    assume(polys)
    ref = bench.Reference(polys, ROOM, r, 8)
    # Both ends strictly inside the reference's free space (the obstacles grown by a hair more than r).
    inside = ref.free.buffer(-1e-4)
    assume(shapely.contains_xy(inside, *s) and shapely.contains_xy(inside, *g) and math.dist(s, g) > 1e-3)
    best = ref.shortest(s, g)
    res = plan_path(polys, s, g, r, ROOM)
    if not res.ok:
        assert res.reason is Failure.NO_PASSAGE, res.message
        assert math.isinf(best), f"planner found no passage, the optimum is {best:.4f} m: {res.message}"
        return
    assert np.allclose(res.path[0], s) and np.allclose(res.path[-1], g)
    assert clearance_of(res.path, polys, ROOM) >= r
    if math.isfinite(best):  # the reference's free space is a hair smaller: it may miss a just-wide-enough gap
        assert res.length <= 1.005 * best, f"{res.length:.4f} m against the optimum {best:.4f} m"


def test_many_queries_on_one_random_field_are_all_within_half_a_percent():
    rng = np.random.default_rng(11)
    polys, bounds = bench.random_field(300, rng)
    mesh = NavMesh(polys, bounds)
    ref = bench.Reference(polys, bounds, bench.R, 8)
    found = 0
    for s, g in bench._queries(ref, bounds, 60, rng):
        best = ref.shortest(s, g)
        res = plan(mesh, s, g, bench.R)
        assert res.ok == math.isfinite(best), (s, g, best, res.message)
        if res.ok:
            found += 1
            assert res.length <= 1.005 * best, (s, g, res.length, best)
            assert clearance_of(res.path, polys, bounds) >= bench.R
    assert found >= 50


def test_a_maze_path_takes_the_doors_the_optimum_takes():
    rng = np.random.default_rng(4)
    polys, bounds = bench.maze(300, rng)
    mesh = NavMesh(polys, bounds)
    ref = bench.Reference(polys, bounds, bench.R, 8)
    for s, g in bench._queries(ref, bounds, 30, rng):
        best = ref.shortest(s, g)
        res = plan(mesh, s, g, bench.R)
        assert res.ok == math.isfinite(best), (s, g, best, res.message)
        if res.ok:
            assert res.length <= 1.005 * best, (s, g, res.length, best)


def test_the_shorter_of_two_ways_round_wins_even_when_it_looks_worse_at_first():
    # A long wall with a gap at its far right end, and a short detour to the left that is closed by a block:
    # best-first on the straight-line estimate looks left first; the only way is through the right gap.
    wall = np.array([[0.3, 1.4], [3.2, 1.4], [3.2, 1.6], [0.3, 1.6]])
    block = np.array([[0.0, 1.4], [0.3, 1.4], [0.3, 1.6], [0.0, 1.6]])  # seals the left end against the wall
    res = plan_path([wall, block], (1.0, 0.8), (1.0, 2.2), 0.15, ROOM)
    assert res.ok, res.message
    ref = bench.Reference([wall, block], ROOM, 0.15, 8)
    assert res.length <= 1.005 * ref.shortest((1.0, 0.8), (1.0, 2.2))
    assert res.path[:, 0].max() > 3.2  # went round the right end


def test_a_wall_across_the_room_is_no_passage_without_searching():
    wall = np.array([[1.9, -0.5], [2.1, -0.5], [2.1, 3.5], [1.9, 3.5]])
    mesh = NavMesh([wall], ROOM)
    res = plan(mesh, (0.5, 1.5), (3.5, 1.5), 0.2)
    assert not res.ok and res.reason is Failure.NO_PASSAGE
    assert "different parts" in res.message
    assert len(res.expanded) == 1  # only the start triangle: the components answered


def test_a_door_narrower_than_the_disc_is_no_passage_and_a_wider_one_is_taken():
    walls = [
        np.array([[1.9, 0.0], [2.1, 0.0], [2.1, 1.3], [1.9, 1.3]]),
        np.array([[1.9, 1.7], [2.1, 1.7], [2.1, 3.0], [1.9, 3.0]]),
    ]
    mesh = NavMesh(walls, ROOM)
    assert not plan(mesh, (0.5, 1.5), (3.5, 1.5), 0.205).ok
    res = plan(mesh, (0.5, 1.5), (3.5, 1.5), 0.19)
    assert res.ok and clearance_of(res.path, walls, ROOM) >= 0.19
    assert res.length == pytest.approx(3.0, abs=1e-6)  # straight through the door's middle


def test_channel_runs_from_the_start_triangle_to_the_goal_triangle():
    obs = [np.array([[1.5, 1.0], [2.5, 1.0], [2.5, 2.0], [1.5, 2.0]])]
    mesh = NavMesh(obs, ROOM)
    res = plan(mesh, (0.5, 1.5), (3.5, 1.5), 0.2)
    assert res.ok and res.candidates >= 1
    assert res.channel[0] == mesh.locate(0.5, 1.5) and res.channel[-1] == mesh.locate(3.5, 1.5)
    tris = set(res.channel)
    assert all(mesh.free[t] for t in tris)


def test_compiled_polyline_matches_the_python_funnel_polyline():
    nodes = [(0.0, 0.0, 0.0), (1.0, 0.5, 0.2), (2.0, -0.5, -0.2), (3.5, 0.3, 0.2), (4.0, 2.0, 0.0)]
    ok, pts = search.polyline(np.array(nodes), ARC_STEP)
    assert ok
    assert np.allclose(pts, np.array(python_polyline(nodes, ARC_STEP)), atol=1e-12)
    # Opposite circles 0.3 m apart cannot be passed between with radius 0.2: no tangent.
    ok, pts = search.polyline(np.array([(0.0, 0.0, 0.0), (1.0, 0.0, 0.2), (1.0, 0.3, -0.2), (2.0, 0.0, 0.0)]), ARC_STEP)
    assert not ok and pts.shape == (0, 2)


def test_two_triangles_between_the_corners_are_passed_on_the_shortest_path():
    """Found by the property test above (clean-clone run 39): the straight line clears the nearer triangle by
    5 mm over r, and comes within r of the room's corner (0, 0) only beyond the goal; the fans cut that whole
    ray at the corner's circle two triangles before the goal's, so the planner went round (2.9322 m)."""
    polys = [
        np.array([[0.53125, 0.40625], [0.46109891, 0.4362141], [0.47378779, 0.51143387]]),
        np.array([[1.0, 1.0], [0.93879128, 1.23971277], [0.77015115, 1.42073549]]),
    ]
    s, g, r = (2.5, 1.625), (0.0625, 0.0625), 0.03125
    best = bench.Reference(polys, ROOM, r, 8).shortest(s, g)
    res = plan_path(polys, s, g, r, ROOM)
    assert res.ok and clearance_of(res.path, polys, ROOM) >= r
    assert res.length <= 1.005 * best, f"{res.length:.4f} m against the optimum {best:.4f} m"
    # The channel drawn goes on through the triangles the last tangent crosses to the goal's.
    assert all(b in res.mesh.neighbors[a] for a, b in zip(res.channel, res.channel[1:], strict=False))
    assert res.channel[-1] == res.mesh.locate(*g)
