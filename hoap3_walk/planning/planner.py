"""Paths with clearance r (§V): on the triangulation, the globally shortest path the disc fits along.

`plan_path(obstacles, start, goal, r, bounds)` is the pure entry point; `NavMesh(obstacles, bounds)` +
`plan(mesh, start, goal, r)` split the one-off triangulation from the per-query search (the benchmark and the
node do that).

The search (`search.py`) is A* over the free triangles with the paper's disc test at every traversal, whose
nodes are Polyanya's (Cui et al., IJCAI 2017) with corner circles for corner points: a root (the start or a
corner circle the path wraps, at its exact path length g) and the fan of tangent rays from it that crossed a
portal. So each node's cost is the exact length of the funnel-with-circles path through its channel, the
heuristic is admissible, and the first goal candidate off the heap is the shortest path of the model; the
corner circles it wraps go to `funnel.polyline`, which draws the arcs as circumscribed polygons. Channels
into the tree-shaped parts of the free space that the goal is not in are never opened (`deadends`): a channel
cannot come back out of a tree, so that changes no path, and in a maze it leaves only the way to the goal.

Every candidate is then checked against every obstacle edge near it (exact segment distances). One that comes
closer than r (an obstacle beyond the channel's edges can reach into it) is not the answer: the search goes on
past it to the next best candidate, so a solvable query is never given up on for its first channel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from hoap3_walk.planning import deadends, search
from hoap3_walk.planning.funnel import FunnelBlockedError, tighten
from hoap3_walk.planning.funnel import tangent as funnel_tangent
from hoap3_walk.planning.navmesh import NavMesh, WorldError, as_bounds, check_polygons, float_list

#: Largest angle (rad) of one arc piece: the arc points sit r / cos(ARC_STEP / 2) from the corner (+0.5 %).
ARC_STEP = math.pi / 16
#: Internal safety margin (m) added to r so that rounding never brings a returned path under r.
MARGIN = 1e-6
#: Rejected candidates of one query that get a repair (each costs up to `_repair`'s rounds of exact checks).
MAX_REPAIRS = 4


class Failure(StrEnum):
    """Why no path was returned (`NONE` on success)."""

    NONE = "NONE"
    INVALID_CLEARANCE = "INVALID_CLEARANCE"
    INVALID_POINT = "INVALID_POINT"
    INVALID_BOUNDS = "INVALID_BOUNDS"
    INVALID_POLYGON = "INVALID_POLYGON"
    TOO_FEW_VERTICES = "TOO_FEW_VERTICES"
    NOT_FINITE = "NOT_FINITE"
    NOT_SIMPLE = "NOT_SIMPLE"
    EMPTY_WORLD = "EMPTY_WORLD"
    START_EQUALS_GOAL = "START_EQUALS_GOAL"
    START_OUTSIDE = "START_OUTSIDE"
    GOAL_OUTSIDE = "GOAL_OUTSIDE"
    START_IN_OBSTACLE = "START_IN_OBSTACLE"
    GOAL_IN_OBSTACLE = "GOAL_IN_OBSTACLE"
    START_TOO_CLOSE = "START_TOO_CLOSE"
    GOAL_TOO_CLOSE = "GOAL_TOO_CLOSE"
    NO_PASSAGE = "NO_PASSAGE"


@dataclass
class PlanResult:
    """A planned path (`ok`) or the reason there is none.

    `path` is K x 2 (m) from start to goal, `length` its length (m), `clearance` its measured distance to the
    nearest obstacle (m). For drawing: `channel` (triangle ids of the chosen channel), `expanded` (triangle ids
    the search expanded, in order), `mesh` (the NavMesh), `candidates` (goal candidates checked exactly:
    1 unless the best one came too close to an obstacle off its channel).
    """

    ok: bool
    reason: Failure
    message: str
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    length: float = math.nan
    clearance: float = math.nan
    channel: list[int] = field(default_factory=list)
    expanded: list[int] = field(default_factory=list)
    candidates: int = 0
    mesh: NavMesh | None = None


def _fail(reason: Failure, message: str, mesh: NavMesh | None = None) -> PlanResult:
    return PlanResult(False, reason, message, mesh=mesh)


def _point(p: object, name: str) -> tuple[float, float] | str:
    try:
        values = float_list(p)
    except (TypeError, ValueError):
        return f"{name} must be a pair of numbers x y (m), got {p!r}"
    if len(values) < 2:
        return f"{name} must be a pair of numbers x y (m), got {len(values)} values"
    if not (math.isfinite(values[0]) and math.isfinite(values[1])):
        return f"{name} {values[:2]} contains NaN or infinity"
    return values[0], values[1]


def plan_path(obstacles: object, start: object, goal: object, r: float, bounds: object = None) -> PlanResult:
    """Shortest path found from start to goal (m) keeping distance >= r (m) from every obstacle polygon.

    `obstacles` is a list of N x 2 polygons (m, either winding, may overlap); `bounds` an optional room rectangle
    (xmin, ymin, xmax, ymax) whose walls are obstacles too. Without bounds the world is the obstacles' bounding
    box grown by 2 r plus 10 % (a path never needs to go further out). No obstacles and no bounds is the
    EMPTY_WORLD failure; a room without obstacles is planned normally. Never raises on bad input: every problem
    comes back as a failed PlanResult with its reason and a message.
    """
    if not isinstance(r, (int, float)) or not math.isfinite(r) or r <= 0:
        return _fail(Failure.INVALID_CLEARANCE, f"clearance r must be a finite number > 0 m, got {r!r}")
    s, g = _point(start, "start"), _point(goal, "goal")
    if isinstance(s, str):
        return _fail(Failure.INVALID_POINT, s)
    if isinstance(g, str):
        return _fail(Failure.INVALID_POINT, g)
    try:
        polygons = check_polygons(obstacles)
        box = as_bounds(bounds)
        if box is None and polygons:
            pts = np.vstack([*polygons, [s, g]])
            lo, hi = pts.min(axis=0), pts.max(axis=0)
            grow = 2.0 * r + 0.1 * float(max(hi - lo)) + 1e-3
            box = as_bounds((lo[0] - grow, lo[1] - grow, hi[0] + grow, hi[1] + grow))
        mesh = NavMesh(polygons, box)
    except WorldError as error:
        return _fail(Failure(error.reason), str(error))
    return plan(mesh, s, g, r)


def plan(
    mesh: NavMesh,
    start: object,
    goal: object,
    r: float,
    max_candidates: int = 16,
    max_expansions: int = 2_000_000,
    prune_dead_ends: bool = True,
) -> PlanResult:
    """Plan on a prebuilt mesh; see `plan_path`.

    `max_candidates` bounds how many goal candidates are checked exactly (the search goes on past one that
    fails), `max_expansions` the search nodes expanded; both only stop pathological queries. With
    `prune_dead_ends` the search skips the tree-shaped parts of the free space the goal is not in
    (`deadends`); without, it opens them as well and finds the same path, slower.
    """
    if not isinstance(r, (int, float)) or not math.isfinite(r) or r <= 0:
        return _fail(Failure.INVALID_CLEARANCE, f"clearance r must be a finite number > 0 m, got {r!r}", mesh)
    s, g = _point(start, "start"), _point(goal, "goal")
    if isinstance(s, str):
        return _fail(Failure.INVALID_POINT, s, mesh)
    if isinstance(g, str):
        return _fail(Failure.INVALID_POINT, g, mesh)
    if math.dist(s, g) <= 1e-9:
        return _fail(Failure.START_EQUALS_GOAL, f"start and goal are the same point {s}", mesh)
    ends = []
    for name, p, (outside, inside, close) in (
        ("start", s, (Failure.START_OUTSIDE, Failure.START_IN_OBSTACLE, Failure.START_TOO_CLOSE)),
        ("goal", g, (Failure.GOAL_OUTSIDE, Failure.GOAL_IN_OBSTACLE, Failure.GOAL_TOO_CLOSE)),
    ):
        t = mesh.locate(*p)
        if t < 0 or (mesh.bounds is not None and not mesh.bounds.contains(*p)):
            return _fail(outside, f"{name} ({p[0]:.3f}, {p[1]:.3f}) is outside the world", mesh)
        if not mesh._free[t]:
            return _fail(inside, f"{name} ({p[0]:.3f}, {p[1]:.3f}) is inside an obstacle", mesh)
        d = _clearance(mesh, np.array([p, p], dtype=float), r + MARGIN)[0]
        if d < r + MARGIN:
            return _fail(
                close,
                f"{name} ({p[0]:.3f}, {p[1]:.3f}) is {d:.3f} m from an obstacle, closer than the "
                f"clearance r = {r:.3f} m",
                mesh,
            )
        ends.append(t)
    result = _search(mesh, s, g, ends[0], ends[1], float(r), max_candidates, max_expansions, prune_dead_ends)
    if result.ok or "different parts" in result.message:
        return result
    # The search's pruning keeps one arrival per corner circle and direction; in rare long mazes that has lost
    # the way from one end. Search again from the other end before saying there is no passage.
    back = _search(mesh, g, s, ends[1], ends[0], float(r), max_candidates, max_expansions, prune_dead_ends)
    if not back.ok:
        return result
    back.path = back.path[::-1].copy()
    back.channel = back.channel[::-1]
    back.expanded = result.expanded + back.expanded
    back.candidates += result.candidates
    return back


def _search(
    mesh: NavMesh,
    s: tuple[float, float],
    g: tuple[float, float],
    ts: int,
    tg: int,
    r: float,
    max_candidates: int,
    max_expansions: int,
    prune_dead_ends: bool,
) -> PlanResult:
    re = r + MARGIN
    # A corner must leave room for the circle around it and for the arc points just outside that circle.
    need = re * (1.0 + 1.0 / math.cos(0.5 * ARC_STEP))
    portal_need = 2.0 * re
    xs, ys, tri, nbr, twin, free, wid, corner, pinch = mesh.search_arrays
    if ts != tg and not _may_connect(mesh, ts, tg, re, need, portal_need):
        return PlanResult(
            False,
            Failure.NO_PASSAGE,
            f"no passage at least {2 * r:.3f} m wide joins start and goal "
            "(they are in different parts of the free space for this disc)",
            expanded=[ts],
            mesh=mesh,
        )
    if prune_dead_ends:
        dead = deadends.dead_entries(_forest(mesh, portal_need), tg)
    else:
        dead = np.zeros(3 * len(tri), np.bool_)
    ws = search.empty_workspace()
    heap = search.heap_of(ws)
    head = np.full(2 * len(xs), -1, dtype=np.int64)
    search.start(
        xs,
        ys,
        tri,
        nbr,
        twin,
        free,
        corner,
        wid,
        pinch,
        s[0],
        s[1],
        g[0],
        g[1],
        ts,
        tg,
        re,
        need,
        portal_need,
        ws["NI"],
        ws["NF"],
        ws["RI"],
        ws["RF"],
        ws["CI"],
        ws["CF"],
        ws["CNT"],
        heap,
        head,
    )
    tried, failed, rejected = 0, 0, ""
    repaired: list[PlanResult] = []  # candidates made clear by wrapping the corners they came too close to
    while True:
        status = search.run(
            xs,
            ys,
            tri,
            nbr,
            twin,
            free,
            wid,
            corner,
            dead,
            s[0],
            s[1],
            g[0],
            g[1],
            tg,
            re,
            need,
            portal_need,
            max_expansions,
            ws["NI"],
            ws["NF"],
            ws["RI"],
            ws["RF"],
            ws["CI"],
            ws["CF"],
            ws["EXP"],
            ws["CNT"],
            heap,
            head,
        )
        if status == search.GROW:
            search.grow(ws)
            heap = search.heap_of(ws)
            continue
        if status != search.CANDIDATE:
            break
        cand = int(ws["CNT"][search.C_READY])
        # A repaired path no longer than this candidate's lower bound beats everything still open.
        if repaired and repaired[0].length <= ws["CF"][cand]:
            break
        tried += 1
        result = _candidate(mesh, s, g, r, ws, cand, ts)
        if isinstance(result, str):
            rejected = result
            failed += 1
            fixed = _repair(mesh, s, g, r, ws, cand, ts) if failed <= MAX_REPAIRS else None
            if fixed is not None:
                repaired.append(fixed)
                repaired.sort(key=lambda p: p.length)
        elif not repaired or result.length <= repaired[0].length:
            repaired.insert(0, result)
            break
        else:
            repaired.append(result)
            repaired.sort(key=lambda p: p.length)
        if tried >= max_candidates:
            break
    expanded = [ts, *ws["EXP"][: ws["CNT"][search.C_EXPANDED]].tolist()]
    if repaired:
        best = repaired[0]
        best.expanded = expanded
        best.candidates = tried
        return best
    detail = f" (the last candidate path was rejected: {rejected})" if rejected else ""
    if status == search.CAPPED:
        detail += f" (search stopped after {max_expansions} expansions)"
    return PlanResult(
        False,
        Failure.NO_PASSAGE,
        f"no passage at least {2 * r:.3f} m wide joins start and goal{detail}",
        expanded=expanded,
        candidates=tried,
        mesh=mesh,
    )


def _forest(mesh: NavMesh, portal_need: float) -> deadends.Forest:
    """The mesh's dead ends for portals at least `portal_need` (m) long, computed once and kept on the mesh."""
    cache = mesh.__dict__.setdefault("_forests", {})
    trees = cache.get(portal_need)
    if trees is None:
        trees = deadends.forest(mesh.search_arrays, portal_need)
        if len(cache) > 8:
            cache.clear()
        cache[portal_need] = trees
    return trees


def _may_connect(mesh: NavMesh, ts: int, tg: int, re: float, need: float, portal_need: float) -> bool:
    """Whether a portal of the start triangle and one of the goal triangle share a component.

    The components of the portals under the disc test are computed once per clearance and kept on the mesh.
    """
    cache = mesh.__dict__.setdefault("_components", {})
    label = cache.get(re)
    if label is None:
        xs, ys, tri, nbr, twin, free, wid = mesh.search_arrays[:7]
        label = search.portal_components(tri, nbr, twin, free, wid, xs, ys, need, portal_need)
        if len(cache) > 8:
            cache.clear()
        cache[re] = label
    out = {int(label[3 * ts + k]) for k in range(3)}
    into = {int(label[3 * tg + k]) for k in range(3)}
    out.discard(-1)
    into.discard(-1)
    return bool(out & into)


def _candidate_nodes(
    mesh: NavMesh, s: tuple[float, float], g: tuple[float, float], ws: dict, cand: int, ts: int
) -> tuple[list[tuple[float, float, float]], list[int]]:
    """The circle nodes (start, wrapped corners, goal) and the channel (triangle ids) of goal candidate `cand`."""
    nodes, channel = search.candidate_nodes(
        cand,
        ws["CI"],
        ws["RI"],
        ws["RF"],
        ws["NI"],
        mesh.search_arrays[0],
        mesh.search_arrays[1],
        s[0],
        s[1],
        g[0],
        g[1],
    )
    tris = [ts, *channel[::-1].tolist()]
    tg = mesh.locate(*g)
    if tris[-1] != tg:  # the goal was tested from a triangle before its own: the last tangent's way there
        tris += _triangles_to_goal(mesh, nodes[-2], g, ws["NI"][ws["CI"][cand, 1]], tg)
    return [tuple(row) for row in nodes.tolist()], tris


def _triangles_to_goal(mesh: NavMesh, last: np.ndarray, g: tuple[float, float], node: np.ndarray, tg: int) -> list[int]:
    """The triangles the last tangent (from circle node `last` to the goal) crosses after the node's triangle."""
    xs, ys, tri, nbr, twin, free = mesh.search_arrays[:6]
    dx, dy = funnel_tangent(tuple(last), (g[0], g[1], 0.0))
    px, py = last[0] + last[2] * dy, last[1] - last[2] * dx
    out = np.empty(256, np.int64)
    k = search.walk_to_goal(
        xs, ys, tri, nbr, twin, free, int(node[search.N_T]), int(node[search.N_E]), px, py, g[0], g[1], tg, 0.0, -1, out
    )
    return out[:k].tolist() if k > 0 else [tg]


def _finish(mesh: NavMesh, nodes: list, channel: list[int], r: float) -> PlanResult | tuple[str, int]:
    """The path through `nodes` if it keeps r from every obstacle, else why not and the closest boundary edge."""
    ok, pts = search.polyline(np.array(nodes, dtype=float), ARC_STEP)
    if not ok:
        return "two circles on opposite sides of its path are closer than 2 r", -1
    clearance, _, edge = _clearance(mesh, pts, r)
    if clearance < r:
        return f"its path comes {clearance:.4f} m from an obstacle", edge
    length = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
    return PlanResult(
        True, Failure.NONE, "ok", path=pts, length=length, clearance=clearance, channel=channel, mesh=mesh
    )


def _candidate(
    mesh: NavMesh, s: tuple[float, float], g: tuple[float, float], r: float, ws: dict, cand: int, ts: int
) -> PlanResult | str:
    """The path of goal candidate `cand` with its exact clearance check; a string says why it is rejected."""
    nodes, channel = _candidate_nodes(mesh, s, g, ws, cand, ts)
    result = _finish(mesh, nodes, channel, r)
    return result if isinstance(result, PlanResult) else result[0]


def _repair(
    mesh: NavMesh,
    s: tuple[float, float],
    g: tuple[float, float],
    r: float,
    ws: dict,
    cand: int,
    ts: int,
    rounds: int = 4,
) -> PlanResult | None:
    """Make a rejected candidate clear: wrap the corner of the obstacle edge it came too close to, and again.

    An obstacle just beyond the channel's edges is not one of the channel's corners, so the search did not know
    of it. The corner nearest to the offending edge is put between the two path nodes whose tangent passes it,
    on the side it lies, and the nodes the path then turns away from are dropped (`tighten`). Returns the clear
    path, whose exact length is then compared with the search's remaining lower bounds, or None.
    """
    nodes, channel = _candidate_nodes(mesh, s, g, ws, cand, ts)
    re = r + MARGIN
    for _ in range(rounds):
        result = _finish(mesh, nodes, channel, r)
        if isinstance(result, PlanResult):
            return result
        edge = result[1]
        if edge < 0:
            return None
        x1, y1, x2, y2 = mesh.boundary[edge]
        best = None
        for cx, cy in ((x1, y1), (x2, y2)):
            for k in range(len(nodes) - 1):
                try:
                    d = funnel_tangent(nodes[k], nodes[k + 1])
                except FunnelBlockedError:
                    continue
                ax, ay = nodes[k][0] + nodes[k][2] * d[1], nodes[k][1] - nodes[k][2] * d[0]
                bx, by = nodes[k + 1][0] + nodes[k + 1][2] * d[1], nodes[k + 1][1] - nodes[k + 1][2] * d[0]
                ex, ey = bx - ax, by - ay
                den = ex * ex + ey * ey
                f = 0.0 if den == 0.0 else max(0.0, min(1.0, ((cx - ax) * ex + (cy - ay) * ey) / den))
                dist = math.hypot(cx - ax - f * ex, cy - ay - f * ey)
                side = re if (d[0] * (cy - ay) - d[1] * (cx - ax)) > 0 else -re
                if (cx, cy, side) in nodes:
                    continue
                if best is None or dist < best[0]:
                    best = (dist, k, (float(cx), float(cy), side))
        if best is None:
            return None
        nodes = tighten([*nodes[: best[1] + 1], best[2], *nodes[best[1] + 1 :]])
    return None


def warm_up() -> None:
    """Plan once in a small room so numba compiles the search and writes its on-disk cache (`make install`).

    Without it the first query of every fresh install pays the compilation (tens of seconds on a busy machine).
    """
    square = np.array([[1.0, 1.0], [2.0, 1.0], [2.0, 2.0], [1.0, 2.0]])
    for start, goal in (((0.5, 1.5), (2.5, 1.5)), ((0.5, 0.5), (0.9, 0.6))):
        plan_path([square], start, goal, 0.1, (0.0, 0.0, 3.0, 3.0))
    plan_path(
        [np.array([[1.4, -0.5], [1.6, -0.5], [1.6, 3.5], [1.4, 3.5]])],
        (0.5, 1.5),
        (2.5, 1.5),
        0.1,
        (0.0, 0.0, 3.0, 3.0),
    )


def path_clearance(mesh: NavMesh, pts: np.ndarray, r: float) -> float:
    """Distance (m) from polyline `pts` to the free-space boundary, exact within 2 r (else a value >= 2 r)."""
    if len(mesh.boundary) == 0:
        return math.inf
    return _clearance(mesh, pts, r)[0]


def _clearance(mesh: NavMesh, pts: np.ndarray, r: float) -> tuple[float, int, int]:
    """`path_clearance`, with the polyline segment and boundary edge where it is least (-1, -1: none near)."""
    if len(mesh.boundary) == 0:
        return math.inf, -1, -1
    seen = np.full(len(mesh.boundary), -1, dtype=np.int64)
    d, seg, edge = search.polyline_clearance(
        np.ascontiguousarray(pts, dtype=float),
        mesh.boundary,
        mesh.bd_ptr,
        mesh.bd_items,
        float(mesh.lo[0]),
        float(mesh.lo[1]),
        float(mesh.cell),
        int(mesh.nx),
        int(mesh.ny),
        2.0 * r,
        seen,
    )
    return float(d), int(seg), int(edge)
