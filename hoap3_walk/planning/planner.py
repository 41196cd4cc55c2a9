"""Paths with guaranteed clearance r (§V): A* over free triangles with a disc test, then the circle funnel.

`plan_path(obstacles, start, goal, r, bounds)` is the pure entry point; `NavMesh(obstacles, bounds)` +
`plan(mesh, start, goal, r)` split the one-off triangulation from the per-query search (the benchmark and the
node do that).

The search runs over *crossings* (a triangle entered through one of its edges), so a triangle can be part of
several candidate channels. Its cost is the length of a path through one point per portal (the portal point on
the line towards the goal, kept r from the portal ends); each expansion accepts only traversals whose corner
width is at least 2 r (plus the arc approximation). A* does not stop at the first channel to reach the goal
triangle: it keeps going while an open crossing could still beat the best funnel length found, and the best
*funnel* length (the true cost of a channel) wins. Every returned path is then checked against every obstacle
edge near it (exact segment distances); a channel whose path would come closer than r is dropped.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from hoap3_walk.planning.funnel import FunnelBlockedError, funnel, polyline, tighten
from hoap3_walk.planning.geometry import segment_segment_distance
from hoap3_walk.planning.navmesh import NavMesh, WorldError, as_bounds, check_polygons

#: Largest angle (rad) of one arc piece: the arc points sit r / cos(ARC_STEP / 2) from the corner (+0.5 %).
ARC_STEP = math.pi / 16
#: Internal safety margin (m) added to r so that rounding never brings a returned path under r.
MARGIN = 1e-6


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
    the search expanded, in order), `mesh` (the NavMesh), `candidates` (channels whose funnel was evaluated).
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
        values = [float(v) for v in p]  # type: ignore[union-attr]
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
    if isinstance(s, str) or isinstance(g, str):
        return _fail(Failure.INVALID_POINT, s if isinstance(s, str) else g)  # type: ignore[arg-type]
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


def plan(mesh: NavMesh, start: object, goal: object, r: float, max_candidates: int = 16,
         max_expansions: int = 200_000, arrivals: int = 3, slack: float = 0.2) -> PlanResult:
    """Plan on a prebuilt mesh; see `plan_path`.

    `max_candidates` bounds how many channels get a funnel; `arrivals` is how many different channels may pass
    one crossing (1 is plain A* over crossings); the search stops once no open crossing's estimate is within
    `slack` (fraction) of the best funnel length found.
    """
    if not isinstance(r, (int, float)) or not math.isfinite(r) or r <= 0:
        return _fail(Failure.INVALID_CLEARANCE, f"clearance r must be a finite number > 0 m, got {r!r}", mesh)
    sp, gp = _point(start, "start"), _point(goal, "goal")
    if isinstance(sp, str) or isinstance(gp, str):
        return _fail(Failure.INVALID_POINT, sp if isinstance(sp, str) else gp, mesh)  # type: ignore[arg-type]
    s, g = sp, gp
    if math.dist(s, g) <= 1e-9:
        return _fail(Failure.START_EQUALS_GOAL, f"start and goal are the same point {s}", mesh)
    ends = []
    for name, p, (outside, inside, close) in (
            ("start", s, (Failure.START_OUTSIDE, Failure.START_IN_OBSTACLE, Failure.START_TOO_CLOSE)),
            ("goal", g, (Failure.GOAL_OUTSIDE, Failure.GOAL_IN_OBSTACLE, Failure.GOAL_TOO_CLOSE))):
        t = mesh.locate(*p)
        if t < 0 or (mesh.bounds is not None and not mesh.bounds.contains(*p)):
            return _fail(outside, f"{name} ({p[0]:.3f}, {p[1]:.3f}) is outside the world", mesh)
        if not mesh._free[t]:
            return _fail(inside, f"{name} ({p[0]:.3f}, {p[1]:.3f}) is inside an obstacle", mesh)
        d = mesh.clearance_at(*p)
        if d < r + MARGIN:
            return _fail(close, f"{name} ({p[0]:.3f}, {p[1]:.3f}) is {d:.3f} m from an obstacle, closer than the "
                                f"clearance r = {r:.3f} m", mesh)
        ends.append(t)
    return _search(mesh, s, g, ends[0], ends[1], r, max_candidates, max_expansions, arrivals, slack)


def _portal_point(px: float, py: float, ax: float, ay: float, bx: float, by: float, m: float, gx: float,
                  gy: float) -> tuple[float, float]:
    """Point of portal ab (shrunk by m at both ends) where the line from p towards the goal crosses it."""
    ex, ey = bx - ax, by - ay
    length = math.hypot(ex, ey)
    if length <= 2.0 * m:
        return 0.5 * (ax + bx), 0.5 * (ay + by)
    ux, uy = ex / length, ey / length
    ax2, ay2 = ax + m * ux, ay + m * uy
    ex2, ey2 = ex - 2 * m * ux, ey - 2 * m * uy
    dx, dy = gx - px, gy - py
    den = ex2 * dy - ey2 * dx
    if abs(den) > 1e-12:
        t = ((px - ax2) * dy - (py - ay2) * dx) / den
    else:
        den2 = ex2 * ex2 + ey2 * ey2
        t = ((px - ax2) * ex2 + (py - ay2) * ey2) / den2
    t = 0.0 if t < 0.0 else 1.0 if t > 1.0 else t
    return ax2 + t * ex2, ay2 + t * ey2


def _search(mesh: NavMesh, s: tuple[float, float], g: tuple[float, float], ts: int, tg: int, r: float,
            max_candidates: int, max_expansions: int, arrivals: int, slack: float) -> PlanResult:
    re = r + MARGIN
    # A corner must leave room for the circle around it and for the arc points just outside that circle.
    need = re * (1.0 + 1.0 / math.cos(0.5 * ARC_STEP))
    portal_need = 2.0 * re
    xs, ys, tris, nbrs, twin, free, widths = (mesh._xs, mesh._ys, mesh._tris, mesh._nbrs, mesh._twin, mesh._free,
                                              mesh._widths)
    gx, gy = g
    # Crossing records: (triangle, entry edge index in it, parent record, g, portal point x, y).
    rec_t: list[int] = []
    rec_e: list[int] = []
    rec_parent: list[int] = []
    rec_g: list[float] = []
    rec_px: list[float] = []
    rec_py: list[float] = []
    closed: dict[int, int] = {}  # crossing key -> times expanded
    heap: list[tuple[float, int, int]] = []  # (f, kind 0 = crossing / 1 = goal candidate, record)
    expanded: list[int] = [ts]
    best: PlanResult | None = None
    tried = 0
    rejected = ""

    def push(t: int, e: int, parent: int, gval: float, px: float, py: float) -> None:
        key = 3 * t + e
        if closed.get(key, 0) >= arrivals:
            return
        rec_t.append(t)
        rec_e.append(e)
        rec_parent.append(parent)
        rec_g.append(gval)
        rec_px.append(px)
        rec_py.append(py)
        idx = len(rec_t) - 1
        heapq.heappush(heap, (gval + math.hypot(gx - px, gy - py), 0, idx))
        if t == tg:
            heapq.heappush(heap, (gval + math.hypot(gx - px, gy - py), 1, idx))

    if ts == tg:
        heapq.heappush(heap, (math.dist(s, g), 1, -1))
    tv, tn = tris[ts], nbrs[ts]
    for k in range(3):
        n = tn[k]
        if n == -1 or n >= len(tris) or not free[n]:
            continue
        a, b = tv[k], tv[(k + 1) % 3]
        if math.hypot(xs[b] - xs[a], ys[b] - ys[a]) < portal_need:
            continue
        px, py = _portal_point(s[0], s[1], xs[a], ys[a], xs[b], ys[b], re, gx, gy)
        push(n, twin[ts][k], -1, math.hypot(px - s[0], py - s[1]), px, py)

    expansions = 0
    while heap:
        f, kind, idx = heapq.heappop(heap)
        if best is not None and f >= best.length * (1.0 + slack):
            break
        if kind == 1:
            result = _evaluate(mesh, s, g, r, idx, rec_t, rec_e, rec_parent, ts)
            tried += 1
            if isinstance(result, str):
                rejected = result
            elif best is None or result.length < best.length:
                best = result
            if tried >= max_candidates:
                break
            continue
        t, e = rec_t[idx], rec_e[idx]
        key = 3 * t + e
        if closed.get(key, 0) >= arrivals:
            continue
        closed[key] = closed.get(key, 0) + 1
        expansions += 1
        expanded.append(t)
        if t == tg or expansions > max_expansions:
            continue
        tv, tn, wt = tris[t], nbrs[t], widths[t]
        gval, px, py = rec_g[idx], rec_px[idx], rec_py[idx]
        for k in ((e + 1) % 3, (e + 2) % 3):
            n = tn[k]
            if n == -1 or n >= len(tris) or not free[n]:
                continue
            # The corner shared by entry edge e and exit edge k: v_k when k = e + 1, else v_e.
            corner = k if k == (e + 1) % 3 else e
            if wt[corner] < need:
                continue
            a, b = tv[k], tv[(k + 1) % 3]
            qx, qy = _portal_point(px, py, xs[a], ys[a], xs[b], ys[b], re, gx, gy)
            push(n, twin[t][k], idx, gval + math.hypot(qx - px, qy - py), qx, qy)

    if best is None:
        detail = f" (the last candidate channel was rejected: {rejected})" if rejected else ""
        return PlanResult(False, Failure.NO_PASSAGE, f"no passage at least {2 * r:.3f} m wide joins start and goal"
                          f"{detail}", expanded=expanded, candidates=tried, mesh=mesh)
    best.expanded = expanded
    best.candidates = tried
    return best


def _evaluate(mesh: NavMesh, s: tuple[float, float], g: tuple[float, float], r: float, idx: int,
              rec_t: list[int], rec_e: list[int], rec_parent: list[int], ts: int) -> PlanResult | str:
    """Funnel and clearance check of the channel ending at crossing record `idx` (-1: start triangle only)."""
    channel, entries = [], []
    while idx >= 0:
        channel.append(rec_t[idx])
        entries.append(rec_e[idx])
        idx = rec_parent[idx]
    channel.append(ts)
    channel.reverse()
    entries.reverse()
    if len(set(channel)) != len(channel):
        return "the channel runs through a triangle twice"
    xs, ys, tris = mesh._xs, mesh._ys, mesh._tris
    lefts, rights = [], []
    for t, e in zip(channel[1:], entries, strict=True):
        # Entering t through its edge (v_e, v_e+1): seen from the travel direction v_e is on the left.
        a, b = tris[t][e], tris[t][(e + 1) % 3]
        lefts.append((xs[a], ys[a]))
        rights.append((xs[b], ys[b]))
    re = r + MARGIN
    try:
        nodes = tighten(funnel(s, g, lefts, rights, re))
        pts = np.array(polyline(nodes, ARC_STEP), dtype=float)
    except FunnelBlockedError as error:
        return str(error)
    clearance = path_clearance(mesh, pts, r)
    if clearance < r:
        # The start and end special cases: a corner circle next to the start or goal can reach past the portal
        # the funnel compares it with, so the funnel may wrap a corner it does not need to. Try going straight
        # from the start to a later corner, or from an earlier corner to the goal, and keep the first that is
        # clear (checked exactly like any path).
        fixed = _shortcut(mesh, nodes, r)
        if fixed is None:
            return f"its funnel path comes {clearance:.4f} m from an obstacle"
        pts, clearance = fixed
    length = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
    return PlanResult(True, Failure.NONE, "ok", path=pts, length=length, clearance=clearance, channel=channel,
                      mesh=mesh)


def _shortcut(mesh: NavMesh, nodes: list, r: float, depth: int = 4) -> tuple[np.ndarray, float] | None:
    n = len(nodes)
    options = []
    for drop_head in range(depth + 1):
        for drop_tail in range(depth + 1):
            if (drop_head or drop_tail) and drop_head + drop_tail <= n - 2:
                options.append((drop_head, drop_tail))
    best = None
    for head, tail in sorted(options, key=lambda o: o[0] + o[1]):
        cand = [nodes[0], *nodes[1 + head:n - 1 - tail], nodes[-1]]
        try:
            pts = np.array(polyline(cand, ARC_STEP), dtype=float)
        except FunnelBlockedError:
            continue
        c = path_clearance(mesh, pts, r)
        if c >= r:
            length = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
            if best is None or length < best[0]:
                best = (length, pts, c)
    return None if best is None else (best[1], best[2])


def path_clearance(mesh: NavMesh, pts: np.ndarray, r: float) -> float:
    """Distance (m) from polyline `pts` to the free-space boundary, exact within 2 r (else a value >= 2 r)."""
    if len(mesh.boundary) == 0:
        return math.inf
    seg, edge = mesh.candidate_pairs(pts, 2.0 * r)
    if len(seg) == 0:
        return 2.0 * r
    bd = mesh.boundary[edge]
    d = segment_segment_distance(pts[seg], pts[seg + 1], bd[:, :2], bd[:, 2:])
    return float(min(d.min(), 2.0 * r))
