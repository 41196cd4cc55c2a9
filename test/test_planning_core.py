import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Polygon, box

from hoap3_walk.planning import search
from hoap3_walk.planning.funnel import funnel, polyline
from hoap3_walk.planning.navmesh import NavMesh
from hoap3_walk.planning.planner import Failure, plan, plan_path

ROOM = (0.0, 0.0, 4.0, 3.0)


def square(cx, cy, half):
    return np.array([[cx - half, cy - half], [cx + half, cy - half], [cx + half, cy + half], [cx - half, cy + half]])


def independent_clearance(path, polygons, bounds):
    """Distance of the path to obstacles and walls, computed with shapely only."""
    line = LineString(path)
    d = line.distance(box(*bounds).exterior) if bounds else math.inf
    for p in polygons:
        poly = Polygon(p)
        assert not poly.intersects(line) or poly.distance(line) > 0, "path crosses an obstacle"
        d = min(d, poly.distance(line))
    return d


def test_path_around_one_obstacle_keeps_clearance_and_ends_right():
    obs = [square(2.0, 1.5, 0.5)]
    res = plan_path(obs, (0.5, 1.5), (3.5, 1.5), 0.2, ROOM)
    assert res.ok, res.message
    assert res.reason is Failure.NONE
    assert np.allclose(res.path[0], (0.5, 1.5)) and np.allclose(res.path[-1], (3.5, 1.5))
    assert independent_clearance(res.path, obs, ROOM) >= 0.2
    # Must go around the square: longer than the straight line, shorter than a wide detour.
    assert 3.0 < res.length < 3.0 + 2 * 0.7
    assert res.channel and res.expanded


def test_arc_points_lie_outside_the_circle_so_chords_keep_r():
    r = 0.3
    nodes = funnel((0.0, 0.0), (2.0, 0.0), [(1.0, 0.0)], [(1.0, -2.0)], r)
    assert len(nodes) == 3  # start, the corner, goal
    pts = np.array(polyline(nodes, math.pi / 16))
    corner = shapely.Point(1.0, 0.0)
    assert LineString(pts).distance(corner) >= r - 1e-12
    radii = np.hypot(pts[1:-1, 0] - 1.0, pts[1:-1, 1])
    assert np.all(radii > r)


def test_narrow_door_needs_the_clearance_it_offers():
    # Two wall boxes leave a 0.40 m door at y in [1.3, 1.7].
    walls = [
        np.array([[1.9, 0.0], [2.1, 0.0], [2.1, 1.3], [1.9, 1.3]]),
        np.array([[1.9, 1.7], [2.1, 1.7], [2.1, 3.0], [1.9, 3.0]]),
    ]
    ok = plan_path(walls, (0.5, 0.5), (3.5, 2.5), 0.15, ROOM)
    assert ok.ok, ok.message
    assert independent_clearance(ok.path, walls, ROOM) >= 0.15
    too_big = plan_path(walls, (0.5, 0.5), (3.5, 2.5), 0.21, ROOM)
    assert not too_big.ok and too_big.reason is Failure.NO_PASSAGE
    assert "0.420" in too_big.message


def test_overlapping_obstacles_are_one_obstacle():
    obs = [square(2.0, 1.5, 0.4), square(2.3, 1.5, 0.4)]
    res = plan_path(obs, (0.5, 1.5), (3.6, 1.5), 0.15, ROOM)
    assert res.ok, res.message
    assert independent_clearance(res.path, obs, ROOM) >= 0.15


def test_room_without_obstacles_is_a_straight_line():
    res = plan_path([], (0.5, 0.5), (3.5, 2.5), 0.15, ROOM)
    assert res.ok
    assert res.length == pytest.approx(math.dist((0.5, 0.5), (3.5, 2.5)))


@pytest.mark.parametrize(
    ("obstacles", "start", "goal", "r", "bounds", "reason"),
    [
        ([], (0.5, 0.5), (1.0, 1.0), 0.1, None, Failure.EMPTY_WORLD),
        ([square(2, 1.5, 0.3)], (0.5, 0.5), (0.5, 0.5), 0.1, ROOM, Failure.START_EQUALS_GOAL),
        ([square(2, 1.5, 0.3)], (2.0, 1.5), (0.5, 0.5), 0.1, ROOM, Failure.START_IN_OBSTACLE),
        ([square(2, 1.5, 0.3)], (0.5, 0.5), (2.1, 1.4), 0.1, ROOM, Failure.GOAL_IN_OBSTACLE),
        ([square(2, 1.5, 0.3)], (1.65, 1.5), (0.5, 0.5), 0.1, ROOM, Failure.START_TOO_CLOSE),
        ([square(2, 1.5, 0.3)], (0.5, 0.5), (2.0, 1.85), 0.1, ROOM, Failure.GOAL_TOO_CLOSE),
        ([square(2, 1.5, 0.3)], (0.05, 0.5), (3.0, 0.5), 0.1, ROOM, Failure.START_TOO_CLOSE),
        ([square(2, 1.5, 0.3)], (-1.0, 0.5), (3.0, 0.5), 0.1, ROOM, Failure.START_OUTSIDE),
        ([square(2, 1.5, 0.3)], (0.5, 0.5), (9.0, 0.5), 0.1, ROOM, Failure.GOAL_OUTSIDE),
        ([np.array([[0, 0], [1, 0]])], (0.5, 0.5), (3.0, 0.5), 0.1, ROOM, Failure.TOO_FEW_VERTICES),
        ([np.array([[1, 1], [2, 1], [math.nan, 2]])], (0.5, 0.5), (3.0, 0.5), 0.1, ROOM, Failure.NOT_FINITE),
        ([np.array([[1, 1], [2, 2], [2, 1], [1, 2]])], (0.5, 0.5), (3.0, 0.5), 0.1, ROOM, Failure.NOT_SIMPLE),
        ([np.array([[1, 1], [2, 1], [3, 1]])], (0.5, 0.5), (3.0, 0.5), 0.1, ROOM, Failure.NOT_SIMPLE),
        ([square(2, 1.5, 0.3)], (0.5, 0.5), (3.0, 0.5), 0.0, ROOM, Failure.INVALID_CLEARANCE),
        ([square(2, 1.5, 0.3)], (0.5, 0.5), (3.0, 0.5), math.nan, ROOM, Failure.INVALID_CLEARANCE),
        ([square(2, 1.5, 0.3)], (math.nan, 0.5), (3.0, 0.5), 0.1, ROOM, Failure.INVALID_POINT),
        ([square(2, 1.5, 0.3)], (0.5,), (3.0, 0.5), 0.1, ROOM, Failure.INVALID_POINT),
        ([square(2, 1.5, 0.3)], (0.5, 0.5), (3.0, 0.5), 0.1, (0, 0, -1, 3), Failure.INVALID_BOUNDS),
        ([square(2, 1.5, 0.3)], (0.5, 0.5), (3.0, 0.5), 0.1, (0, 0, math.inf, 3), Failure.INVALID_BOUNDS),
        ([square(2, 1.5, 0.3)], (0.5, 0.5), (3.0, 0.5), 0.1, 5, Failure.INVALID_BOUNDS),
        (5, (0.5, 0.5), (3.0, 0.5), 0.1, ROOM, Failure.INVALID_POLYGON),  # not a list of polygons at all
        # A wall across the whole room: no passage at all.
        (
            [np.array([[1.9, -0.5], [2.1, -0.5], [2.1, 3.5], [1.9, 3.5]])],
            (0.5, 0.5),
            (3.5, 0.5),
            0.1,
            ROOM,
            Failure.NO_PASSAGE,
        ),
    ],
)
def test_each_failure_has_its_reason(obstacles, start, goal, r, bounds, reason):
    res = plan_path(obstacles, start, goal, r, bounds)
    assert not res.ok
    assert res.reason is reason, res.message
    assert res.message and res.path.shape == (0, 2)


def test_one_mesh_serves_many_radii_and_queries():
    mesh = NavMesh([square(2.0, 1.5, 0.5)], ROOM)
    lengths = [plan(mesh, (0.5, 1.5), (3.5, 1.5), r).length for r in (0.05, 0.1, 0.2)]
    assert lengths[0] < lengths[1] < lengths[2]


# -- property tests on random worlds --------------------------------------------------------------------------


@st.composite
def worlds(draw):
    n = draw(st.integers(1, 6))
    polys = []
    for _ in range(n):
        cx = draw(st.floats(0.4, 3.6))
        cy = draw(st.floats(0.4, 2.6))
        k = draw(st.integers(3, 8))
        radius = draw(st.floats(0.1, 0.6))
        angles = np.sort(np.array(draw(st.lists(st.floats(0, 2 * math.pi), min_size=k, max_size=k, unique=True))))
        scale = np.array(draw(st.lists(st.floats(0.4, 1.0), min_size=k, max_size=k)))
        p = np.c_[cx + radius * scale * np.cos(angles), cy + radius * scale * np.sin(angles)]
        gaps = np.diff(np.r_[angles, angles[0] + 2 * math.pi])
        if Polygon(p).is_valid and Polygon(p).area > 1e-3 and gaps.min() > 0.05:
            polys.append(p)
    r = draw(st.floats(0.03, 0.25))
    pts = draw(st.lists(st.tuples(st.floats(0.05, 3.95), st.floats(0.05, 2.95)), min_size=2, max_size=2))
    return polys, pts[0], pts[1], r


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds())
def test_random_worlds_keep_clearance_or_say_why(world):
    polys, s, g, r = world
    res = plan_path(polys, s, g, r, ROOM)
    if res.ok:
        assert independent_clearance(res.path, polys, ROOM) >= r
        assert np.allclose(res.path[0], s) and np.allclose(res.path[-1], g)
        assert res.length >= math.dist(s, g) - 1e-9
    else:
        assert isinstance(res.reason, Failure) and res.reason is not Failure.NONE
        assert res.message

        def room_to(p):  # distance from p to obstacles and walls, 0 inside an obstacle (shapely)
            pt = shapely.Point(p)
            return min([box(*ROOM).exterior.distance(pt)] + [Polygon(q).distance(pt) for q in polys])

        # Refusing an end point is right only if it really is within r (+ the planner's 1 µm margin).
        if res.reason in (Failure.START_TOO_CLOSE, Failure.START_IN_OBSTACLE):
            assert room_to(s) < r + 1e-5
        if res.reason in (Failure.GOAL_TOO_CLOSE, Failure.GOAL_IN_OBSTACLE):
            assert room_to(g) < r + 1e-5
        if res.reason in (Failure.START_IN_OBSTACLE,):
            assert any(Polygon(q).buffer(1e-9).contains(shapely.Point(s)) for q in polys)


@given(st.lists(st.tuples(st.sampled_from([0.0, 0.5, 1.0, 2.5]), st.booleans()), min_size=1, max_size=200))
def test_the_search_heap_pops_in_tuple_order_however_pushes_and_pops_interleave(ops):
    """The array heap of the search pops (f, item) as heapq on tuples would: f first, ties by item (ids unique)."""
    import heapq

    workspace = search.empty_workspace(nodes=len(ops), roots=1, cands=1)
    heap, reference = search.heap_of(workspace), []
    for item, (f, pop_after) in enumerate(ops, start=1):
        signed = item if item % 2 else -item  # nodes >= 0, goal candidates < 0
        search.heap_push(heap, f, signed)
        heapq.heappush(reference, (f, signed))
        if pop_after:
            assert search.heap_pop(heap) == heapq.heappop(reference)
    search.grow(workspace)  # as when the search asks for more room
    heap = search.heap_of(workspace)
    while reference:
        assert search.heap_pop(heap) == heapq.heappop(reference)
    assert heap[2][0] == 0
