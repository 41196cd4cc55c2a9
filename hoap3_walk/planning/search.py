"""The exact clearance search over the triangulation: Polyanya's nodes with circles for points (numba).

A *root* is where the path last turned: the start (a point) or a corner circle of radius r around an obstacle
vertex, wrapped counter-clockwise (the vertex on the path's left, sign +1) or clockwise (on its right, -1). Its
`g` is the exact length (m) of the path from the start to the point where that path first touches the circle,
and it remembers the direction it arrived in: leaving in another direction costs the arc r * sweep.

A *node* is a fan of tangent rays leaving its root, every one of them clear of the channel's corner circles so
far, that has crossed the portal into triangle `t` (entered through its edge `e`). The fan is bounded on the
left and on the right either by the tangent to a corner circle (kind 1: the corner's vertex is kept), by the
root's arrival direction (kind 2), or not at all on the side where the root's own vertex is the portal's end
(kind 0). This is the funnel with circles, cut into pieces with one apex each, as Polyanya cuts it.

Expanding a node in triangle t (the disc test first: the corner both portals share must be at least
2 r + the arc allowance wide, the exit portal at least 2 r long) gives at most four successors:

- the rays passing left of the opposite vertex w's circle go on through the left exit edge, those passing
  right of it through the right exit edge (observable successors, same root, the fan narrowed by w);
- if w is a corner of the free space (free angle > pi) and its circle cuts the fan, the part behind the circle
  is reached by wrapping it: w becomes a new root (non-observable successors);
- a goal that the tangent from the root reaches before it would meet w's circle (a fan loses such a ray
  whole) is followed along that segment through the triangles to its own (`walk_to_goal`) and tried from here.

f = g(root) + min over the portal of |arrival point - p| + |p - goal| (Polyanya's heuristic from the root's
arrival point), which never exceeds the length of any path through the node, so the first goal candidate
taken off the heap is the shortest path of the model. A root reached again is dropped when an earlier
arrival at the same circle is better even after the arc between the two arrival points (root-level pruning);
a later, better arrival kills the earlier one.

Everything runs in compiled loops: in pure Python one expansion costs ~15 µs, and the p50 targets (1 ms at
1,000 obstacle vertices) leave room for only tens of them. numba (LLVM, a well-kept JIT with an on-disk cache)
runs the same scalar code ~50 times faster.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hoap3_walk.planning.deadends import is_portal

#: Tolerance on cross products of unit directions (rad, ~ sin of the angle).
ANGLE_EPS = 1e-12

# Node columns (int64 array NI and float64 array NF).
N_ROOT, N_T, N_E, N_PARENT, N_LK, N_LV, N_RK, N_RV = range(8)
N_LDX, N_LDY, N_RDX, N_RDY = range(4)
# Root columns (RI int64, RF float64).
R_V, R_PARENT, R_ALIVE, R_NEXT = range(4)
R_SIG, R_G, R_PX, R_PY, R_DX, R_DY = range(6)
# Counters (CNT int64).
C_NODES, C_ROOTS, C_CANDS, C_EXPANDED, C_READY = range(5)

#: Print every expansion (only with NUMBA_DISABLE_JIT=1, for debugging).
DEBUG = False

#: Status codes of `run`.
CANDIDATE, EXHAUSTED, GROW, CAPPED = 0, 1, 2, 3


@njit(cache=True, inline="always")
def _cross(ax: float, ay: float, bx: float, by: float) -> float:
    return ax * by - ay * bx


@njit(cache=True)
def tangent(ax: float, ay: float, asig: float, bx: float, by: float, bsig: float) -> tuple[bool, float, float]:
    """Unit direction of the tangent from circle a to circle b, each kept on its side (signed radius, m).

    Same rule as `funnel.tangent`; returns (False, 0, 0) where no such tangent exists (circles too close).
    """
    dx, dy = bx - ax, by - ay
    dist = math.hypot(dx, dy)
    k = bsig - asig
    if dist == 0.0 or dist <= abs(k) * (1.0 + 1e-12):
        return False, 0.0, 0.0
    s = k / dist
    c = math.sqrt(1.0 - s * s)
    ux, uy = dx / dist, dy / dist
    return True, c * ux + s * uy, -s * ux + c * uy


@njit(cache=True, inline="always")
def _reach(ax: float, ay: float, asig: float, bx: float, by: float, bsig: float) -> float:
    dist2 = (bx - ax) ** 2 + (by - ay) ** 2
    return math.sqrt(max(0.0, dist2 - (bsig - asig) ** 2))


@njit(cache=True, inline="always")
def _sweep(dinx: float, diny: float, doutx: float, douty: float, sig: float) -> float:
    turn = math.atan2(_cross(dinx, diny, doutx, douty), dinx * doutx + diny * douty)
    return turn if sig > 0 else -turn


@njit(cache=True)
def passes(
    ax: float, ay: float, asig: float, bx: float, by: float, bsig: float, cx: float, cy: float, csig: float
) -> bool:
    """Whether the tangent segment a -> b keeps circle c on its side (sign of csig) at distance >= |csig|."""
    ok, dx, dy = tangent(ax, ay, asig, bx, by, bsig)
    if not ok:
        return False
    px, py = ax + asig * dy, ay - asig * dx
    qx, qy = bx + bsig * dy, by - bsig * dx
    ex, ey = qx - px, qy - py
    den = ex * ex + ey * ey
    t = 0.0 if den == 0.0 else max(0.0, min(1.0, ((cx - px) * ex + (cy - py) * ey) / den))
    dist = math.hypot(cx - px - t * ex, cy - py - t * ey)
    side = _cross(dx, dy, cx - px, cy - py)
    return dist >= abs(csig) and (side > 0) == (csig > 0)


@njit(cache=True)
def clears(
    ax: float, ay: float, asig: float, bx: float, by: float, bsig: float, cx: float, cy: float, rad: float
) -> bool:
    """Whether the tangent segment a -> b stays at least `rad` (m) from point c, on either side."""
    ok, dx, dy = tangent(ax, ay, asig, bx, by, bsig)
    if not ok:
        return False
    px, py = ax + asig * dy, ay - asig * dx
    qx, qy = bx + bsig * dy, by - bsig * dx
    ex, ey = qx - px, qy - py
    den = ex * ex + ey * ey
    t = 0.0 if den == 0.0 else max(0.0, min(1.0, ((cx - px) * ex + (cy - py) * ey) / den))
    return math.hypot(cx - px - t * ex, cy - py - t * ey) >= rad


@njit(cache=True)
def _crosses_portal(
    xs, ys, ax: float, ay: float, asig: float, bx: float, by: float, bsig: float, u: int, v: int, root_v: int, re: float
) -> bool:
    """Whether tangent a -> b passes portal end u on its left and v on its right, r away (it crosses the portal).

    When the segment starts at one end (the root is u or v), the other end only has to be r away.
    """
    if root_v in (u, v):
        q = v if root_v == u else u
        return clears(ax, ay, asig, bx, by, bsig, xs[q], ys[q], re)
    return passes(ax, ay, asig, bx, by, bsig, xs[u], ys[u], re) and passes(
        ax, ay, asig, bx, by, bsig, xs[v], ys[v], -re
    )


@njit(cache=True)
def _hmin(px: float, py: float, ax: float, ay: float, bx: float, by: float, gx: float, gy: float) -> float:
    """Least |p q| + |q g| (m) over q on segment ab: Polyanya's heuristic, the goal mirrored if on p's side."""
    ex, ey = bx - ax, by - ay
    sp = _cross(ex, ey, px - ax, py - ay)
    sg = _cross(ex, ey, gx - ax, gy - ay)
    e2 = ex * ex + ey * ey
    if e2 == 0.0:
        return math.hypot(ax - px, ay - py) + math.hypot(gx - ax, gy - ay)
    if sp * sg > 0.0:
        gx, gy = gx + 2.0 * sg / e2 * ey, gy - 2.0 * sg / e2 * ex
        sg = -sg
    den = sp - sg
    if den != 0.0:
        t = sp / den  # where segment p-g meets the line, as a fraction of p->g
        qx, qy = px + t * (gx - px), py + t * (gy - py)
        s = ((qx - ax) * ex + (qy - ay) * ey) / e2
        if 0.0 <= s <= 1.0:
            return math.hypot(gx - px, gy - py)
    da = math.hypot(ax - px, ay - py) + math.hypot(gx - ax, gy - ay)
    db = math.hypot(bx - px, by - py) + math.hypot(gx - bx, gy - by)
    return min(da, db)


@njit(cache=True)
def _portal_h(xs, ys, a: int, b: int, re: float, px: float, py: float, gx: float, gy: float) -> float:
    """_hmin over portal ab shrunk by re at both ends (the disc centre cannot be nearer its ends)."""
    ax, ay, bx, by = xs[a], ys[a], xs[b], ys[b]
    ex, ey = bx - ax, by - ay
    length = math.hypot(ex, ey)
    if length <= 2.0 * re:
        mx, my = 0.5 * (ax + bx), 0.5 * (ay + by)
        return math.hypot(mx - px, my - py) + math.hypot(gx - mx, gy - my)
    ux, uy = ex / length * re, ey / length * re
    return _hmin(px, py, ax + ux, ay + uy, bx - ux, by - uy, gx, gy)


@njit(cache=True)
def _push_node(
    node_i,
    node_f,
    counts,
    heap,
    xs,
    ys,
    tri,
    root: int,
    t: int,
    e: int,
    parent: int,
    lk: int,
    lv: int,
    ldx: float,
    ldy: float,
    rk: int,
    rv: int,
    rdx: float,
    rdy: float,
    g: float,
    px: float,
    py: float,
    gx: float,
    gy: float,
    re: float,
) -> None:
    n = counts[C_NODES]
    counts[C_NODES] = n + 1
    node_i[n, N_ROOT] = root
    node_i[n, N_T] = t
    node_i[n, N_E] = e
    node_i[n, N_PARENT] = parent
    node_i[n, N_LK] = lk
    node_i[n, N_LV] = lv
    node_i[n, N_RK] = rk
    node_i[n, N_RV] = rv
    node_f[n, N_LDX] = ldx
    node_f[n, N_LDY] = ldy
    node_f[n, N_RDX] = rdx
    node_f[n, N_RDY] = rdy
    a, b = tri[t, e], tri[t, (e + 1) % 3]
    # Polyanya's heuristic goes through the portal; a wrapped circle's arrival point may already lie beyond it
    # (inside t, left of a -> b), and then the straight line to the goal is the bound.
    if _cross(xs[b] - xs[a], ys[b] - ys[a], px - xs[a], py - ys[a]) > 0.0:
        f = g + math.hypot(gx - px, gy - py)
    else:
        f = g + _portal_h(xs, ys, a, b, re, px, py, gx, gy)
    if DEBUG:
        print("  push", n, "root", root, "t", t, "f", f)
    heap_push(heap, f, n)


@njit(cache=True)
def _new_root(
    root_i, root_f, counts, head, v: int, sig: float, parent: int, g: float, dx: float, dy: float, xs, ys
) -> int:
    """Record an arrival at circle (v, sig); -1 if an earlier arrival dominates it (root-level pruning)."""
    key = 2 * v + (1 if sig > 0 else 0)
    rad = abs(sig)
    k = head[key]
    while k >= 0:
        if root_i[k, R_ALIVE] == 1:
            sw = _sweep(root_f[k, R_DX], root_f[k, R_DY], dx, dy, sig)
            if sw >= -1e-9 and root_f[k, R_G] + rad * max(0.0, sw) <= g + 1e-9:
                return -1
        k = root_i[k, R_NEXT]
    k = head[key]
    while k >= 0:
        if root_i[k, R_ALIVE] == 1:
            sw = _sweep(dx, dy, root_f[k, R_DX], root_f[k, R_DY], sig)
            if sw >= -1e-9 and g + rad * max(0.0, sw) < root_f[k, R_G] - 1e-9:
                root_i[k, R_ALIVE] = 0
        k = root_i[k, R_NEXT]
    i = counts[C_ROOTS]
    counts[C_ROOTS] = i + 1
    root_i[i, R_V] = v
    root_i[i, R_PARENT] = parent
    root_i[i, R_ALIVE] = 1
    root_i[i, R_NEXT] = head[key]
    head[key] = i
    root_f[i, R_SIG] = sig
    root_f[i, R_G] = g
    root_f[i, R_PX] = xs[v] + sig * dy
    root_f[i, R_PY] = ys[v] - sig * dx
    root_f[i, R_DX] = dx
    root_f[i, R_DY] = dy
    return i


@njit(cache=True)
def _goal_cost(
    root_i,
    root_f,
    xs,
    ys,
    root: int,
    sx: float,
    sy: float,
    gx: float,
    gy: float,
    lk: int,
    lv: int,
    ldx: float,
    ldy: float,
    rk: int,
    rv: int,
    rdx: float,
    rdy: float,
    u: int,
    v: int,
    w: int,
    re: float,
    any_side: bool,
) -> float:
    """Length (m) of the path ending root -> goal, inf unless that last tangent clears the corner circles.

    The circles are the fan's bounds and the triangle's corners u (left), v (right), w (either side);
    `any_side`: u, v may be on either side too (the start triangle).
    """
    rvx = root_i[root, R_V]
    sig = root_f[root, R_SIG]
    cx, cy = (sx, sy) if rvx < 0 else (xs[rvx], ys[rvx])
    ok, dx, dy = tangent(cx, cy, sig, gx, gy, 0.0)
    if not ok:
        return math.inf
    arc = 0.0
    if rvx >= 0:
        sw = _sweep(root_f[root, R_DX], root_f[root, R_DY], dx, dy, sig)
        if sw < -1e-9:
            return math.inf
        arc = abs(sig) * max(0.0, sw)
    # A ray outside the fan may still be a clear segment: it ends at the goal before the bounding circle.
    if (
        lk != 0
        and _cross(ldx, ldy, dx, dy) > ANGLE_EPS
        and (lk == 2 or not passes(cx, cy, sig, gx, gy, 0.0, xs[lv], ys[lv], re))
    ):
        return math.inf
    if (
        rk != 0
        and _cross(rdx, rdy, dx, dy) < -ANGLE_EPS
        and (rk == 2 or not passes(cx, cy, sig, gx, gy, 0.0, xs[rv], ys[rv], -re))
    ):
        return math.inf
    # The triangle's own corners: the entry's ends on their sides (unless the segment starts at one), w on either.
    if u >= 0 and v >= 0 and not any_side and not _crosses_portal(xs, ys, cx, cy, sig, gx, gy, 0.0, u, v, rvx, re):
        return math.inf
    for q in (u, v, w):
        if q != rvx and q >= 0 and not clears(cx, cy, sig, gx, gy, 0.0, xs[q], ys[q], re):
            return math.inf
    return root_f[root, R_G] + arc + _reach(cx, cy, sig, gx, gy, 0.0)


@njit(cache=True)
def walk_to_goal(
    xs,
    ys,
    tri,
    nbr,
    twin,
    free,
    t: int,
    e: int,
    px: float,
    py: float,
    gx: float,
    gy: float,
    tg: int,
    re: float,
    skip_v: int,
    out,
) -> int:
    """Follow segment p -> g from triangle t (entered by its edge e) to the goal's triangle tg.

    Each triangle is left by the edge the segment crosses; every corner met (but `skip_v`, the root's own) must be
    at least `re` (m) from the segment, every triangle free. Writes the triangles after t into `out` and returns
    how many (>= 1), or -1 where the segment leaves the free space, comes too close to a corner, leaves through
    an edge the goal is not beyond, or needs more triangles than `out` holds.
    """
    dx, dy = gx - px, gy - py
    for k in range(out.shape[0]):
        u, v, w = tri[t, e], tri[t, (e + 1) % 3], tri[t, (e + 2) % 3]
        # w on the segment's right: it leaves by the left edge (u, w), else by the right edge (w, v).
        if _cross(dx, dy, xs[w] - px, ys[w] - py) < 0.0:
            kk, a, b = (e + 2) % 3, w, u
        else:
            kk, a, b = (e + 1) % 3, v, w
        # The exit edge (a, b) in the triangle's counter-clockwise order: the goal must lie beyond it.
        if _cross(xs[b] - xs[a], ys[b] - ys[a], gx - xs[a], gy - ys[a]) >= 0.0:
            return -1
        nt = nbr[t, kk]
        if nt < 0 or not free[nt]:
            return -1
        e = twin[t, kk]
        t = nt
        out[k] = t
        if t == tg:
            return k + 1
        q = tri[t, (e + 2) % 3]
        if q != skip_v and _pt_seg(xs[q], ys[q], px, py, gx, gy) < re:
            return -1
    return -1


@njit(cache=True)
def _goal_past_w(
    xs,
    ys,
    tri,
    nbr,
    twin,
    free,
    cand_i,
    cand_f,
    counts,
    heap,
    root_i,
    root_f,
    n: int,
    ri: int,
    t: int,
    e: int,
    sx: float,
    sy: float,
    gx: float,
    gy: float,
    lk: int,
    lv: int,
    ldx: float,
    ldy: float,
    rk: int,
    rv: int,
    rdx: float,
    rdy: float,
    tg: int,
    re: float,
) -> None:
    """Try the goal from node n in t when the last tangent's line, not its segment, meets the circle of t's w.

    The fans are cut by corner circles as whole rays, so a goal that a tangent reaches before the circle it
    would meet farther on is in no successor (run 39: a room's corner 19 mm from the line beyond the goal, 88
    mm from the goal). Then follow the segment through the triangles to the goal's (`walk_to_goal`).
    """
    u, v, w = tri[t, e], tri[t, (e + 1) % 3], tri[t, (e + 2) % 3]
    rvx = root_i[ri, R_V]
    sig = root_f[ri, R_SIG]
    cx, cy = (sx, sy) if rvx < 0 else (xs[rvx], ys[rvx])
    ok, dx, dy = tangent(cx, cy, sig, gx, gy, 0.0)
    if not ok:
        return
    px, py = cx + sig * dy, cy - sig * dx
    wx, wy = xs[w] - px, ys[w] - py
    along = wx * dx + wy * dy
    # Only where the line comes within re of w beyond the goal: elsewhere the fans decide as they should.
    if abs(_cross(dx, dy, wx, wy)) >= re or along <= math.hypot(gx - px, gy - py):
        return
    if math.hypot(xs[w] - gx, ys[w] - gy) < re:
        return
    out = np.empty(256, np.int64)
    if walk_to_goal(xs, ys, tri, nbr, twin, free, t, e, px, py, gx, gy, tg, re, rvx, out) < 0:
        return
    _push_goal(
        cand_i,
        cand_f,
        counts,
        heap,
        ri,
        n,
        _goal_cost(root_i, root_f, xs, ys, ri, sx, sy, gx, gy, lk, lv, ldx, ldy, rk, rv, rdx, rdy, u, v, w, re, False),
    )


@njit(cache=True)
def _push_goal(cand_i, cand_f, counts, heap, root: int, node: int, cost: float) -> None:
    if cost == math.inf:
        return
    c = counts[C_CANDS]
    counts[C_CANDS] = c + 1
    cand_i[c, 0] = root
    cand_i[c, 1] = node
    cand_f[c] = cost
    heap_push(heap, cost, -(c + 1))


def heap_of(ws: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The workspace's heap of (f, item) for `start`/`run` (item >= 0 a node, < 0 a goal candidate).

    (keys f, items, [size]) in arrays: numba's heapq on a typed list of tuples cost about 0.4 us an operation,
    most of a maze query; these take a tenth of that. Each node and candidate is pushed once, so a capacity of
    the workspace's nodes plus candidates never overflows, and `grow` doubles it with them.
    """
    return ws["HK"], ws["HI"], ws["HN"]


@njit(cache=True, inline="always")
def _before(fa: float, ia: int, fb: float, ib: int) -> bool:
    """(fa, ia) < (fb, ib): f first, then the item, as tuples compare (heapq's order)."""
    return fa < fb or (fa == fb and ia < ib)


@njit(cache=True)
def heap_push(heap, f: float, item: int) -> None:
    """Push (f, item)."""
    keys, items, size = heap
    k = size[0]
    size[0] = k + 1
    while k > 0:
        parent = (k - 1) >> 1
        if not _before(f, item, keys[parent], items[parent]):
            break
        keys[k], items[k] = keys[parent], items[parent]
        k = parent
    keys[k], items[k] = f, item


@njit(cache=True)
def heap_pop(heap) -> tuple[float, int]:
    """Pop the least (f, item); the heap must not be empty."""
    keys, items, size = heap
    top_f, top_item = keys[0], items[0]
    n = size[0] - 1
    size[0] = n
    if n > 0:
        f, item = keys[n], items[n]
        k = 0
        while True:
            child = 2 * k + 1
            if child >= n:
                break
            if child + 1 < n and _before(keys[child + 1], items[child + 1], keys[child], items[child]):
                child += 1
            if not _before(keys[child], items[child], f, item):
                break
            keys[k], items[k] = keys[child], items[child]
            k = child
        keys[k], items[k] = f, item
    return top_f, top_item


@njit(cache=True)
def _pinch_separates(xs, ys, tri, wid, pinch, ts: int, need: float, x: int, y: int, sx: float, sy: float) -> bool:
    """Whether corner x of the start triangle is too narrow and its pinch line parts the start from edge x-y."""
    ci = 0 if tri[ts, 0] == x else 1 if tri[ts, 1] == x else 2
    if wid[ts, ci] >= need:
        return False
    px, py = pinch[ts, 2 * ci] - xs[x], pinch[ts, 2 * ci + 1] - ys[x]
    side_s = _cross(px, py, sx - xs[x], sy - ys[x])
    side_y = _cross(px, py, xs[y] - xs[x], ys[y] - ys[x])
    return side_s * side_y <= 0.0


@njit(cache=True)
def _pinch_cut(
    xs,
    ys,
    sx: float,
    sy: float,
    u: int,
    v: int,
    c: int,
    pcx: float,
    pcy: float,
    lk: int,
    lv: int,
    ldx: float,
    ldy: float,
    rk: int,
    rv: int,
    rdx: float,
    rdy: float,
):
    """Narrow the start's fan through edge (u, v) to the side of the third corner c's pinch line the start is on.

    Returns (nonempty, left and right bounds).
    """
    ex, ey = pcx - xs[c], pcy - ys[c]
    ax, ay = xs[u], ys[u]
    bx, by = xs[v] - ax, ys[v] - ay
    den = _cross(bx, by, ex, ey)
    if den == 0.0:
        return True, lk, lv, ldx, ldy, rk, rv, rdx, rdy
    t = _cross(xs[c] - ax, ys[c] - ay, ex, ey) / den  # where the pinch line meets the portal, along u -> v
    if t <= 0.0 or t >= 1.0:
        return True, lk, lv, ldx, ldy, rk, rv, rdx, rdy
    qx, qy = ax + t * bx - sx, ay + t * by - sy
    norm = math.hypot(qx, qy)
    if norm == 0.0:
        return False, lk, lv, ldx, ldy, rk, rv, rdx, rdy
    qx, qy = qx / norm, qy / norm
    u_side = (_cross(ex, ey, sx - xs[c], sy - ys[c]) > 0.0) == (_cross(ex, ey, ax - xs[c], ay - ys[c]) > 0.0)
    if u_side and _cross(rdx, rdy, qx, qy) > 0.0:
        rk, rv, rdx, rdy = 2, -1, qx, qy
    elif not u_side and _cross(ldx, ldy, qx, qy) < 0.0:
        lk, lv, ldx, ldy = 2, -1, qx, qy
    return _cross(rdx, rdy, ldx, ldy) >= -ANGLE_EPS, lk, lv, ldx, ldy, rk, rv, rdx, rdy


@njit(cache=True)
def _start_fan(
    xs, ys, sx: float, sy: float, u: int, ux: float, uy: float, v: int, vx: float, vy: float, c: int, re: float
):
    """The start's fan through its triangle's edge (u, v), also cut by the circle of the third corner c.

    The start is inside the triangle, so c's circle can reach in front of it and block the rays on one end of
    the fan: that end is then bounded by the tangent to c instead. Returns (nonempty, left and right bounds).
    """
    mx, my = ux + vx, uy + vy
    norm = math.hypot(mx, my)
    lk, lv, ldx, ldy, rk, rv, rdx, rdy = 1, u, ux, uy, 1, v, vx, vy
    if norm == 0.0:
        return False, lk, lv, ldx, ldy, rk, rv, rdx, rdy
    mx, my = mx / norm, my / norm
    a_left = math.atan2(_cross(mx, my, ux, uy), mx * ux + my * uy)
    a_right = math.atan2(_cross(mx, my, vx, vy), mx * vx + my * vy)
    cx, cy = xs[c] - sx, ys[c] - sy
    dist = math.hypot(cx, cy)
    if dist <= re:
        return False, lk, lv, ldx, ldy, rk, rv, rdx, rdy
    centre = math.atan2(_cross(mx, my, cx, cy), mx * cx + my * cy)
    delta = math.asin(re / dist)
    for shift in (-2.0 * math.pi, 0.0, 2.0 * math.pi):
        lo, hi = centre - delta + shift, centre + delta + shift
        if hi <= a_right or lo >= a_left:
            continue
        if lo <= a_right and hi >= a_left:
            return False, lk, lv, ldx, ldy, rk, rv, rdx, rdy
        if hi >= a_left:  # the left end is blocked: pass c with c on the left
            ok, ldx, ldy = tangent(sx, sy, 0.0, xs[c], ys[c], re)
            lk, lv, a_left = 1, c, lo
        else:
            ok, rdx, rdy = tangent(sx, sy, 0.0, xs[c], ys[c], -re)
            rk, rv, a_right = 1, c, hi
        if not ok:
            return False, lk, lv, ldx, ldy, rk, rv, rdx, rdy
    return a_left >= a_right, lk, lv, ldx, ldy, rk, rv, rdx, rdy


@njit(cache=True)
def _wrap_once(
    node_i,
    node_f,
    root_i,
    root_f,
    cand_i,
    cand_f,
    counts,
    heap,
    head,
    xs,
    ys,
    tri,
    corner,
    parent: int,
    pnode: int,
    x: int,
    dx: float,
    dy: float,
    gx_: float,
    a: int,
    b: int,
    n: int,
    j: int,
    goal_here: bool,
    q1: int,
    q2: int,
    any_side: bool,
    sx: float,
    sy: float,
    gx: float,
    gy: float,
    re: float,
) -> tuple[int, bool, float, float, float]:
    """Wrap corner x (an end of portal a-b, left end a, right end b) after arriving along direction d.

    x = b is wrapped clockwise (on the path's right), x = a counter-clockwise. The new root's fan through the
    portal (into triangle n, entered through its edge j) starts at the arrival direction and must also pass the
    portal's other end on its side; returns (new root or -1, whether that end bounds it, tangent to it, g at it). With
    `goal_here` the goal, in the triangle where the wrap starts, is tried from the new root (q1, q2: the other
    corners of that triangle, on their sides unless `any_side`).
    """
    if not corner[x]:
        return -1, False, 0.0, 0.0, 0.0
    right = x == b
    sig = -re if right else re
    other = a if right else b
    osig = re if right else -re
    ri = _new_root(root_i, root_f, counts, head, x, sig, parent, gx_, dx, dy, xs, ys)
    if DEBUG:
        print("  new root", x, sig, "->", ri, "into", n, j, "portal", a, b)
    if ri < 0:
        return -1, False, 0.0, 0.0, 0.0
    ok, ox, oy = tangent(xs[x], ys[x], sig, xs[other], ys[other], osig)
    bound = False
    if right:
        lk, lv, ldx, ldy, rk, rv, rdx, rdy = 2, -1, dx, dy, 0, -1, 0.0, 0.0
        if ok and _cross(dx, dy, ox, oy) < 0.0:
            lk, lv, ldx, ldy, bound = 1, other, ox, oy, True
    else:
        lk, lv, ldx, ldy, rk, rv, rdx, rdy = 0, -1, 0.0, 0.0, 2, -1, dx, dy
        if ok and _cross(dx, dy, ox, oy) > 0.0:
            rk, rv, rdx, rdy, bound = 1, other, ox, oy, True
    if n >= 0:
        _push_node(
            node_i,
            node_f,
            counts,
            heap,
            xs,
            ys,
            tri,
            ri,
            n,
            j,
            pnode,
            lk,
            lv,
            ldx,
            ldy,
            rk,
            rv,
            rdx,
            rdy,
            gx_,
            root_f[ri, R_PX],
            root_f[ri, R_PY],
            gx,
            gy,
            re,
        )
    if goal_here:
        _push_goal(
            cand_i,
            cand_f,
            counts,
            heap,
            ri,
            pnode,
            _goal_cost(
                root_i, root_f, xs, ys, ri, sx, sy, gx, gy, lk, lv, ldx, ldy, rk, rv, rdx, rdy, q1, q2, -1, re, any_side
            ),
        )
    g2 = gx_ + _reach(xs[x], ys[x], sig, xs[other], ys[other], osig)
    return ri, bound, ox, oy, g2


@njit(cache=True)
def _shadow(
    node_i,
    node_f,
    root_i,
    root_f,
    cand_i,
    cand_f,
    counts,
    heap,
    head,
    xs,
    ys,
    tri,
    corner,
    parent: int,
    pnode: int,
    x: int,
    dx: float,
    dy: float,
    gx_: float,
    a: int,
    b: int,
    n: int,
    j: int,
    goal_here: bool,
    q1: int,
    q2: int,
    any_side: bool,
    sx: float,
    sy: float,
    gx: float,
    gy: float,
    re: float,
    cascade: bool,
) -> None:
    """`_wrap_once`, and with `cascade` the portal's other end as well when it bounds the new root's fan."""
    ri, bound, ox, oy, g2 = _wrap_once(
        node_i,
        node_f,
        root_i,
        root_f,
        cand_i,
        cand_f,
        counts,
        heap,
        head,
        xs,
        ys,
        tri,
        corner,
        parent,
        pnode,
        x,
        dx,
        dy,
        gx_,
        a,
        b,
        n,
        j,
        goal_here,
        q1,
        q2,
        any_side,
        sx,
        sy,
        gx,
        gy,
        re,
    )
    if cascade and ri >= 0 and bound and n >= 0:
        other = a if x == b else b
        _wrap_once(
            node_i,
            node_f,
            root_i,
            root_f,
            cand_i,
            cand_f,
            counts,
            heap,
            head,
            xs,
            ys,
            tri,
            corner,
            ri,
            pnode,
            other,
            ox,
            oy,
            g2,
            a,
            b,
            n,
            j,
            goal_here,
            q1,
            q2,
            any_side,
            sx,
            sy,
            gx,
            gy,
            re,
        )


@njit(cache=True)
def start(
    xs,
    ys,
    tri,
    nbr,
    twin,
    free,
    corner,
    wid,
    pinch,
    sx: float,
    sy: float,
    gx: float,
    gy: float,
    ts: int,
    tg: int,
    re: float,
    need: float,
    portal_need: float,
    node_i,
    node_f,
    root_i,
    root_f,
    cand_i,
    cand_f,
    counts,
    heap,
    head,
) -> None:
    """Seed the search: the start's root, one node per edge of the start triangle, the shadows of its corners."""
    root_i[0, R_V] = -1
    root_i[0, R_PARENT] = -1
    root_i[0, R_ALIVE] = 1
    root_i[0, R_NEXT] = -1
    root_f[0, R_SIG] = 0.0
    root_f[0, R_G] = 0.0
    root_f[0, R_PX] = sx
    root_f[0, R_PY] = sy
    root_f[0, R_DX] = 0.0
    root_f[0, R_DY] = 0.0
    counts[C_ROOTS] = 1
    a0, a1, a2 = tri[ts, 0], tri[ts, 1], tri[ts, 2]
    here = ts == tg
    if here:
        _push_goal(
            cand_i,
            cand_f,
            counts,
            heap,
            0,
            -1,
            _goal_cost(
                root_i, root_f, xs, ys, 0, sx, sy, gx, gy, 0, -1, 0.0, 0.0, 0, -1, 0.0, 0.0, a0, a1, a2, re, True
            ),
        )
    for k in range(3):
        n = nbr[ts, k]
        if n < 0 or not free[n]:
            continue
        j = twin[ts, k]
        u, v = tri[n, j], tri[n, (j + 1) % 3]  # left and right end seen from the start
        if math.hypot(xs[v] - xs[u], ys[v] - ys[u]) < portal_need:
            continue
        third = a0 + a1 + a2 - u - v
        # The start triangle's own disc test: a corner narrower than the disc needs walls the triangle off from
        # the corner to the obstacle point that sets its width (its pinch); the path may not cross it.
        if _pinch_separates(xs, ys, tri, wid, pinch, ts, need, u, v, sx, sy) or _pinch_separates(
            xs, ys, tri, wid, pinch, ts, need, v, u, sx, sy
        ):
            continue
        ci = 0 if tri[ts, 0] == third else 1 if tri[ts, 1] == third else 2
        cut = wid[ts, ci] < need
        pcx, pcy = pinch[ts, 2 * ci], pinch[ts, 2 * ci + 1]
        oku, ux, uy = tangent(sx, sy, 0.0, xs[u], ys[u], re)
        okv, vx, vy = tangent(sx, sy, 0.0, xs[v], ys[v], -re)
        if oku and cut and _seg_seg(sx, sy, xs[u] + re * uy, ys[u] - re * ux, xs[third], ys[third], pcx, pcy) == 0.0:
            oku = False
        if okv and cut and _seg_seg(sx, sy, xs[v] - re * vy, ys[v] + re * vx, xs[third], ys[third], pcx, pcy) == 0.0:
            okv = False
        if oku and okv and _cross(vx, vy, ux, uy) >= -ANGLE_EPS:
            ok, lk, lv, ldx, ldy, rk, rv, rdx, rdy = _start_fan(xs, ys, sx, sy, u, ux, uy, v, vx, vy, third, re)
            if ok and cut:
                ok, lk, lv, ldx, ldy, rk, rv, rdx, rdy = _pinch_cut(
                    xs, ys, sx, sy, u, v, third, pcx, pcy, lk, lv, ldx, ldy, rk, rv, rdx, rdy
                )
            if ok:
                _push_node(
                    node_i,
                    node_f,
                    counts,
                    heap,
                    xs,
                    ys,
                    tri,
                    0,
                    n,
                    j,
                    -1,
                    lk,
                    lv,
                    ldx,
                    ldy,
                    rk,
                    rv,
                    rdx,
                    rdy,
                    0.0,
                    sx,
                    sy,
                    gx,
                    gy,
                    re,
                )
            # Where the third corner's circle cut the fan, wrapping that circle reaches the rest of the edge.
            for side in (-1.0, 1.0):
                if not (rv == third if side < 0 else lv == third):
                    continue
                dx, dy = (rdx, rdy) if side < 0 else (ldx, ldy)
                csig = side * re
                ri = (
                    _new_root(
                        root_i,
                        root_f,
                        counts,
                        head,
                        third,
                        csig,
                        0,
                        _reach(sx, sy, 0.0, xs[third], ys[third], csig),
                        dx,
                        dy,
                        xs,
                        ys,
                    )
                    if corner[third]
                    else -1
                )
                if ri < 0:
                    continue
                end = v if side < 0 else u
                okb, bx, by = tangent(xs[third], ys[third], csig, xs[end], ys[end], csig)
                if not okb:
                    continue
                if side < 0:
                    _push_node(
                        node_i,
                        node_f,
                        counts,
                        heap,
                        xs,
                        ys,
                        tri,
                        ri,
                        n,
                        j,
                        -1,
                        2,
                        -1,
                        dx,
                        dy,
                        1,
                        v,
                        bx,
                        by,
                        root_f[ri, R_G],
                        root_f[ri, R_PX],
                        root_f[ri, R_PY],
                        gx,
                        gy,
                        re,
                    )
                else:
                    _push_node(
                        node_i,
                        node_f,
                        counts,
                        heap,
                        xs,
                        ys,
                        tri,
                        ri,
                        n,
                        j,
                        -1,
                        1,
                        u,
                        bx,
                        by,
                        2,
                        -1,
                        dx,
                        dy,
                        root_f[ri, R_G],
                        root_f[ri, R_PX],
                        root_f[ri, R_PY],
                        gx,
                        gy,
                        re,
                    )
                if here:
                    _push_goal(
                        cand_i,
                        cand_f,
                        counts,
                        heap,
                        ri,
                        -1,
                        _goal_cost(
                            root_i,
                            root_f,
                            xs,
                            ys,
                            ri,
                            sx,
                            sy,
                            gx,
                            gy,
                            0,
                            -1,
                            0.0,
                            0.0,
                            0,
                            -1,
                            0.0,
                            0.0,
                            u,
                            v,
                            -1,
                            re,
                            True,
                        ),
                    )
                # ... and the edge's end that bounds that fan may be wrapped next, as every bound may.
                ge = root_f[ri, R_G] + _reach(xs[third], ys[third], csig, xs[end], ys[end], csig)
                _shadow(
                    node_i,
                    node_f,
                    root_i,
                    root_f,
                    cand_i,
                    cand_f,
                    counts,
                    heap,
                    head,
                    xs,
                    ys,
                    tri,
                    corner,
                    ri,
                    -1,
                    end,
                    bx,
                    by,
                    ge,
                    u,
                    v,
                    n,
                    j,
                    here,
                    third,
                    u + v - end,
                    True,
                    sx,
                    sy,
                    gx,
                    gy,
                    re,
                    False,
                )
        # The start's tangent to a corner of its own triangle must clear the third corner too.
        cx3, cy3 = xs[third], ys[third]
        if oku and (
            passes(sx, sy, 0.0, xs[u], ys[u], re, cx3, cy3, re) or passes(sx, sy, 0.0, xs[u], ys[u], re, cx3, cy3, -re)
        ):
            _shadow(
                node_i,
                node_f,
                root_i,
                root_f,
                cand_i,
                cand_f,
                counts,
                heap,
                head,
                xs,
                ys,
                tri,
                corner,
                0,
                -1,
                u,
                ux,
                uy,
                _reach(sx, sy, 0.0, xs[u], ys[u], re),
                u,
                v,
                n,
                j,
                here,
                v,
                third,
                True,
                sx,
                sy,
                gx,
                gy,
                re,
                True,
            )
        if okv and (
            passes(sx, sy, 0.0, xs[v], ys[v], -re, cx3, cy3, re)
            or passes(sx, sy, 0.0, xs[v], ys[v], -re, cx3, cy3, -re)
        ):
            _shadow(
                node_i,
                node_f,
                root_i,
                root_f,
                cand_i,
                cand_f,
                counts,
                heap,
                head,
                xs,
                ys,
                tri,
                corner,
                0,
                -1,
                v,
                vx,
                vy,
                _reach(sx, sy, 0.0, xs[v], ys[v], -re),
                u,
                v,
                n,
                j,
                here,
                u,
                third,
                True,
                sx,
                sy,
                gx,
                gy,
                re,
                True,
            )


@njit(cache=True)
def _shadows_at(
    node_i,
    node_f,
    root_i,
    root_f,
    cand_i,
    cand_f,
    counts,
    heap,
    head,
    xs,
    ys,
    tri,
    nbr,
    twin,
    free,
    wid,
    corner,
    t: int,
    e: int,
    n: int,
    ri: int,
    lk: int,
    lv: int,
    ldx: float,
    ldy: float,
    rk: int,
    rv: int,
    rdx: float,
    rdy: float,
    sx: float,
    sy: float,
    gx: float,
    gy: float,
    tg: int,
    re: float,
    need: float,
    portal_need: float,
) -> None:
    """Shadows of the circle of triangle t's far corner w (t entered through edge e) for root ri's fan.

    Wrap w clockwise (on the right) towards the left exit, or counter-clockwise towards the right exit, if the
    tangent that starts the wrap is clear: inside the fan, or, being a segment that ends at w's circle, clear of
    the fan's bounding circles and of t's other corners all the same. `n` is the node (for the channel).
    """
    u, v, w = tri[t, e], tri[t, (e + 1) % 3], tri[t, (e + 2) % 3]
    rvx = root_i[ri, R_V]
    if not corner[w] or w == rvx:
        return
    sig = root_f[ri, R_SIG]
    g = root_f[ri, R_G]
    cx, cy = (sx, sy) if rvx < 0 else (xs[rvx], ys[rvx])
    wx, wy = xs[w], ys[w]
    k1, k2 = (e + 2) % 3, (e + 1) % 3
    n1, n2 = nbr[t, k1], nbr[t, k2]
    pass1 = n1 >= 0 and free[n1] and wid[t, e] >= need and math.hypot(wx - xs[u], wy - ys[u]) >= portal_need
    pass2 = n2 >= 0 and free[n2] and wid[t, k2] >= need and math.hypot(wx - xs[v], wy - ys[v]) >= portal_need
    for side in (-1.0, 1.0):
        wsig = side * re
        ok, dx, dy = tangent(cx, cy, sig, wx, wy, wsig)
        through = pass1 if side < 0 else pass2
        if not ok or not (through or t == tg):
            continue
        if (
            lk != 0
            and _cross(ldx, ldy, dx, dy) > ANGLE_EPS
            and (lk == 2 or not passes(cx, cy, sig, wx, wy, wsig, xs[lv], ys[lv], re))
        ):
            continue
        if (
            rk != 0
            and _cross(rdx, rdy, dx, dy) < -ANGLE_EPS
            and (rk == 2 or not passes(cx, cy, sig, wx, wy, wsig, xs[rv], ys[rv], -re))
        ):
            continue
        if not _crosses_portal(xs, ys, cx, cy, sig, wx, wy, wsig, u, v, rvx, re):
            continue
        arc = 0.0
        if rvx >= 0:
            sw = _sweep(root_f[ri, R_DX], root_f[ri, R_DY], dx, dy, sig)
            if sw < -1e-9:
                continue
            arc = abs(sig) * max(0.0, sw)
        gw = g + arc + _reach(cx, cy, sig, wx, wy, wsig)
        if DEBUG:
            print("  shadow", w, side, "from root", ri, "g", gw)
        if side < 0:
            nn, jj, a, b = (n1, twin[t, k1], u, w) if through else (-1, -1, u, w)
        else:
            nn, jj, a, b = (n2, twin[t, k2], w, v) if through else (-1, -1, w, v)
        _shadow(
            node_i,
            node_f,
            root_i,
            root_f,
            cand_i,
            cand_f,
            counts,
            heap,
            head,
            xs,
            ys,
            tri,
            corner,
            ri,
            n,
            w,
            dx,
            dy,
            gw,
            a,
            b,
            nn,
            jj,
            t == tg,
            u,
            v,
            True,
            sx,
            sy,
            gx,
            gy,
            re,
            True,
        )


@njit(cache=True)
def run(
    xs,
    ys,
    tri,
    nbr,
    twin,
    free,
    wid,
    corner,
    dead,
    sx: float,
    sy: float,
    gx: float,
    gy: float,
    tg: int,
    re: float,
    need: float,
    portal_need: float,
    max_expansions: int,
    node_i,
    node_f,
    root_i,
    root_f,
    cand_i,
    cand_f,
    expanded,
    counts,
    heap,
    head,
) -> int:
    """Expand nodes best first; returns the status that stopped it.

    CANDIDATE: a goal candidate is the best open item (its id in counts[C_READY]); EXHAUSTED: the heap is
    empty; GROW: an array is nearly full (enlarge the workspace and call again); CAPPED: `max_expansions`.
    `dead[3 t + e]`: entering triangle t by its edge e cannot lead to the goal (`deadends.dead_entries`).
    """
    cap_nodes, cap_roots, cap_cands, cap_exp = node_i.shape[0], root_i.shape[0], cand_i.shape[0], expanded.shape[0]
    while heap[2][0] > 0:
        if (
            counts[C_NODES] + 16 > cap_nodes
            or counts[C_ROOTS] + 8 > cap_roots
            or counts[C_CANDS] + 8 > cap_cands
            or counts[C_EXPANDED] + 1 > cap_exp
        ):
            return GROW
        if counts[C_EXPANDED] >= max_expansions:
            return CAPPED
        f, item = heap_pop(heap)
        if item < 0:
            counts[C_READY] = -item - 1
            return CANDIDATE
        n = item
        ri = node_i[n, N_ROOT]
        if root_i[ri, R_ALIVE] == 0:
            if DEBUG:
                print("skip dead", n, "root", ri, "f", f)
            continue
        t, e = node_i[n, N_T], node_i[n, N_E]
        if dead[3 * t + e]:
            continue
        lk, lv, rk, rv = node_i[n, N_LK], node_i[n, N_LV], node_i[n, N_RK], node_i[n, N_RV]
        ldx, ldy, rdx, rdy = node_f[n, N_LDX], node_f[n, N_LDY], node_f[n, N_RDX], node_f[n, N_RDY]
        expanded[counts[C_EXPANDED]] = t
        counts[C_EXPANDED] += 1
        u, v, w = tri[t, e], tri[t, (e + 1) % 3], tri[t, (e + 2) % 3]
        rvx = root_i[ri, R_V]
        if DEBUG:
            print(
                "expand",
                n,
                "f",
                f,
                "t",
                t,
                "root",
                ri,
                rvx,
                root_f[ri, R_SIG],
                "g",
                root_f[ri, R_G],
                "u v w",
                u,
                v,
                w,
                "L",
                lk,
                lv,
                "R",
                rk,
                rv,
                "parent",
                node_i[n, N_PARENT],
            )
        sig = root_f[ri, R_SIG]
        g = root_f[ri, R_G]
        cx, cy = (sx, sy) if rvx < 0 else (xs[rvx], ys[rvx])
        if t == tg:
            _push_goal(
                cand_i,
                cand_f,
                counts,
                heap,
                ri,
                n,
                _goal_cost(
                    root_i, root_f, xs, ys, ri, sx, sy, gx, gy, lk, lv, ldx, ldy, rk, rv, rdx, rdy, u, v, w, re, False
                ),
            )
        if w == rvx:
            continue
        wx, wy = xs[w], ys[w]
        okr, wrx, wry = tangent(cx, cy, sig, wx, wy, -re)  # rays passing left of w (w on their right)
        okl, wlx, wly = tangent(cx, cy, sig, wx, wy, re)  # rays passing right of w
        # Left exit (u, w), sharing corner u; right exit (w, v), sharing corner v: the disc test of §V.
        k1, k2 = (e + 2) % 3, (e + 1) % 3
        n1, n2 = nbr[t, k1], nbr[t, k2]
        pass1 = n1 >= 0 and free[n1] and wid[t, e] >= need and math.hypot(wx - xs[u], wy - ys[u]) >= portal_need
        pass2 = n2 >= 0 and free[n2] and wid[t, k2] >= need and math.hypot(wx - xs[v], wy - ys[v]) >= portal_need
        rpx, rpy = root_f[ri, R_PX], root_f[ri, R_PY]
        # Cheap first: only a w beyond the goal, seen from the root, can cut a ray after the goal.
        if n1 != tg and n2 != tg and (wx - gx) * (gx - cx) + (wy - gy) * (gy - cy) > -re * math.hypot(gx - cx, gy - cy):
            _goal_past_w(
                xs,
                ys,
                tri,
                nbr,
                twin,
                free,
                cand_i,
                cand_f,
                counts,
                heap,
                root_i,
                root_f,
                n,
                ri,
                t,
                e,
                sx,
                sy,
                gx,
                gy,
                lk,
                lv,
                ldx,
                ldy,
                rk,
                rv,
                rdx,
                rdy,
                tg,
                re,
            )
        # A fan that w's circle empties for whole rays may still reach a goal just beyond the exit: the last
        # tangent ends at the goal, before the circle. Test the goal from here when an exit leads to its triangle.
        for nk, kk, ok_k in ((n1, k1, pass1), (n2, k2, pass2)):
            if nk == tg and ok_k:
                j = twin[t, kk]
                _push_goal(
                    cand_i,
                    cand_f,
                    counts,
                    heap,
                    ri,
                    n,
                    _goal_cost(
                        root_i,
                        root_f,
                        xs,
                        ys,
                        ri,
                        sx,
                        sy,
                        gx,
                        gy,
                        lk,
                        lv,
                        ldx,
                        ldy,
                        rk,
                        rv,
                        rdx,
                        rdy,
                        tri[tg, j],
                        tri[tg, (j + 1) % 3],
                        tri[tg, (j + 2) % 3],
                        re,
                        False,
                    ),
                )
        # A channel into a dead end is not worth a node, nor the corners that a wrap there would make roots of.
        pass1 = pass1 and not dead[3 * n1 + twin[t, k1]]
        pass2 = pass2 and not dead[3 * n2 + twin[t, k2]]
        if pass1 and okr:
            if rk == 0 or _cross(rdx, rdy, wrx, wry) > 0.0:
                r1k, r1v, r1x, r1y = 1, w, wrx, wry
            else:
                r1k, r1v, r1x, r1y = rk, rv, rdx, rdy
            if lk != 0 and _cross(r1x, r1y, ldx, ldy) < -ANGLE_EPS:
                # No whole ray passes, but a tangent to the next triangle's far corner may end before the bound
                # circles: try wrapping that corner from here.
                _shadows_at(
                    node_i,
                    node_f,
                    root_i,
                    root_f,
                    cand_i,
                    cand_f,
                    counts,
                    heap,
                    head,
                    xs,
                    ys,
                    tri,
                    nbr,
                    twin,
                    free,
                    wid,
                    corner,
                    n1,
                    twin[t, k1],
                    n,
                    ri,
                    lk,
                    lv,
                    ldx,
                    ldy,
                    r1k,
                    r1v,
                    r1x,
                    r1y,
                    sx,
                    sy,
                    gx,
                    gy,
                    tg,
                    re,
                    need,
                    portal_need,
                )
            else:
                _push_node(
                    node_i,
                    node_f,
                    counts,
                    heap,
                    xs,
                    ys,
                    tri,
                    ri,
                    n1,
                    twin[t, k1],
                    n,
                    lk,
                    lv,
                    ldx,
                    ldy,
                    r1k,
                    r1v,
                    r1x,
                    r1y,
                    g,
                    rpx,
                    rpy,
                    gx,
                    gy,
                    re,
                )
        if pass2 and okl:
            if lk == 0 or _cross(ldx, ldy, wlx, wly) < 0.0:
                l2k, l2v, l2x, l2y = 1, w, wlx, wly
            else:
                l2k, l2v, l2x, l2y = lk, lv, ldx, ldy
            if rk != 0 and _cross(rdx, rdy, l2x, l2y) < -ANGLE_EPS:
                _shadows_at(
                    node_i,
                    node_f,
                    root_i,
                    root_f,
                    cand_i,
                    cand_f,
                    counts,
                    heap,
                    head,
                    xs,
                    ys,
                    tri,
                    nbr,
                    twin,
                    free,
                    wid,
                    corner,
                    n2,
                    twin[t, k2],
                    n,
                    ri,
                    l2k,
                    l2v,
                    l2x,
                    l2y,
                    rk,
                    rv,
                    rdx,
                    rdy,
                    sx,
                    sy,
                    gx,
                    gy,
                    tg,
                    re,
                    need,
                    portal_need,
                )
            else:
                _push_node(
                    node_i,
                    node_f,
                    counts,
                    heap,
                    xs,
                    ys,
                    tri,
                    ri,
                    n2,
                    twin[t, k2],
                    n,
                    l2k,
                    l2v,
                    l2x,
                    l2y,
                    rk,
                    rv,
                    rdx,
                    rdy,
                    g,
                    rpx,
                    rpy,
                    gx,
                    gy,
                    re,
                )
        _shadows_at(
            node_i,
            node_f,
            root_i,
            root_f,
            cand_i,
            cand_f,
            counts,
            heap,
            head,
            xs,
            ys,
            tri,
            nbr,
            twin,
            free,
            wid,
            corner,
            t,
            e,
            n,
            ri,
            lk,
            lv,
            ldx,
            ldy,
            rk,
            rv,
            rdx,
            rdy,
            sx,
            sy,
            gx,
            gy,
            tg,
            re,
            need,
            portal_need,
        )
    return EXHAUSTED


@njit(cache=True)
def polyline_clearance(
    pts, bd, bd_ptr, bd_items, lox: float, loy: float, cell: float, nx: int, ny: int, reach: float, seen
) -> tuple[float, int, int]:
    """Distance (m) from polyline pts (K x 2) to the boundary edges bd (B x 4) within `reach`, else `reach`.

    An edge is listed in every grid cell its bounding box covers, so one within `reach` of a segment is listed in
    a cell within `reach` of it: each segment looks at the cells of its bounding box grown by `reach` whose
    centre is within `reach` plus half a cell diagonal of it, and measures their edges exactly (segment-segment
    distance), each once. `seen` (B int64, all -1 on entry) is scratch. Also returns the polyline segment and
    the edge where the distance is least (-1, -1 if nothing is within reach).
    """
    best = reach
    best_seg, best_edge = -1, -1
    near = reach + 0.7072 * cell  # a cell whose centre is farther holds no point within reach (half diagonal)
    for s in range(pts.shape[0] - 1):
        ax, ay, bx, by = pts[s, 0], pts[s, 1], pts[s + 1, 0], pts[s + 1, 1]
        i0 = max(0, math.floor((min(ax, bx) - reach - lox) / cell))
        i1 = min(nx - 1, math.floor((max(ax, bx) + reach - lox) / cell))
        j0 = max(0, math.floor((min(ay, by) - reach - loy) / cell))
        j1 = min(ny - 1, math.floor((max(ay, by) + reach - loy) / cell))
        for i in range(i0, i1 + 1):
            cx = lox + (i + 0.5) * cell
            for j in range(j0, j1 + 1):
                if _pt_seg(cx, loy + (j + 0.5) * cell, ax, ay, bx, by) > near:
                    continue
                c = i * ny + j
                for k in range(bd_ptr[c], bd_ptr[c + 1]):
                    edge = bd_items[k]
                    if seen[edge] == s:
                        continue
                    seen[edge] = s
                    ex0, ey0, ex1, ey1 = bd[edge, 0], bd[edge, 1], bd[edge, 2], bd[edge, 3]
                    # The gap between the two bounding boxes bounds the distance from below: most edges in the
                    # cells are farther than the nearest one found, and this skips their exact distance.
                    gap_x = max(0.0, max(min(ex0, ex1) - max(ax, bx), min(ax, bx) - max(ex0, ex1)))
                    gap_y = max(0.0, max(min(ey0, ey1) - max(ay, by), min(ay, by) - max(ey0, ey1)))
                    if gap_x * gap_x + gap_y * gap_y >= best * best:
                        continue
                    d = _seg_seg(ax, ay, bx, by, ex0, ey0, ex1, ey1)
                    if d < best:
                        best, best_seg, best_edge = d, s, edge
    return best, best_seg, best_edge


@njit(cache=True, inline="always")
def _pt_seg(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    ex, ey = bx - ax, by - ay
    den = ex * ex + ey * ey
    t = 0.0 if den == 0.0 else max(0.0, min(1.0, ((px - ax) * ex + (py - ay) * ey) / den))
    return math.hypot(px - ax - t * ex, py - ay - t * ey)


@njit(cache=True)
def _seg_seg(ax: float, ay: float, bx: float, by: float, cx: float, cy: float, dx: float, dy: float) -> float:
    o1 = _cross(bx - ax, by - ay, cx - ax, cy - ay)
    o2 = _cross(bx - ax, by - ay, dx - ax, dy - ay)
    o3 = _cross(dx - cx, dy - cy, ax - cx, ay - cy)
    o4 = _cross(dx - cx, dy - cy, bx - cx, by - cy)
    straddle = ((o1 > 0) != (o2 > 0) or o1 == 0 or o2 == 0) and ((o3 > 0) != (o4 > 0) or o3 == 0 or o4 == 0)
    # Collinear pairs pass the sign test without touching: require overlapping bounding boxes as well.
    boxes = (
        min(ax, bx) <= max(cx, dx)
        and min(cx, dx) <= max(ax, bx)
        and min(ay, by) <= max(cy, dy)
        and min(cy, dy) <= max(ay, by)
    )
    if straddle and boxes:
        return 0.0
    return min(
        min(_pt_seg(ax, ay, cx, cy, dx, dy), _pt_seg(bx, by, cx, cy, dx, dy)),
        min(_pt_seg(cx, cy, ax, ay, bx, by), _pt_seg(dx, dy, ax, ay, bx, by)),
    )


@njit(cache=True)
def candidate_nodes(cand: int, cand_i, root_i, root_f, node_i, xs, ys, sx: float, sy: float, gx: float, gy: float):
    """Circle nodes (K x 3: x, y, signed radius; start and goal have 0) and channel nodes' triangles of a candidate.

    The triangles come goal first (follow the node parents); the caller reverses them.
    """
    root, node = cand_i[cand, 0], cand_i[cand, 1]
    k = 0
    q = root
    while q > 0:
        k += 1
        q = root_i[q, R_PARENT]
    nodes = np.empty((k + 2, 3))
    nodes[0, 0], nodes[0, 1], nodes[0, 2] = sx, sy, 0.0
    nodes[k + 1, 0], nodes[k + 1, 1], nodes[k + 1, 2] = gx, gy, 0.0
    q = root
    i = k
    while q > 0:
        v = root_i[q, R_V]
        nodes[i, 0], nodes[i, 1], nodes[i, 2] = xs[v], ys[v], root_f[q, R_SIG]
        i -= 1
        q = root_i[q, R_PARENT]
    m = 0
    q = node
    while q >= 0:
        m += 1
        q = node_i[q, N_PARENT]
    channel = np.empty(m, np.int64)
    q = node
    m = 0
    while q >= 0:
        channel[m] = node_i[q, N_T]
        m += 1
        q = node_i[q, N_PARENT]
    return nodes, channel


@njit(cache=True)
def polyline(nodes, max_step: float):
    """`funnel.polyline` compiled: the path through circle nodes (K x 3) as points (m).

    Returns (False, empty) if a tangent is missing (two opposite circles closer than their radii allow).
    """
    k = nodes.shape[0]
    dirs = np.empty((k - 1, 2))
    for j in range(k - 1):
        ok, dx, dy = tangent(nodes[j, 0], nodes[j, 1], nodes[j, 2], nodes[j + 1, 0], nodes[j + 1, 1], nodes[j + 1, 2])
        if not ok:
            return False, np.zeros((0, 2))
        dirs[j, 0], dirs[j, 1] = dx, dy
    count = 2
    for j in range(1, k - 1):
        sweep = _sweep(dirs[j - 1, 0], dirs[j - 1, 1], dirs[j, 0], dirs[j, 1], nodes[j, 2])
        if sweep < 0.0:
            sweep = 0.0 if sweep > -1e-7 else sweep + 2.0 * math.pi
        count += 1 if sweep <= 1e-9 else max(1, math.ceil(sweep / max_step))
    pts = np.empty((count, 2))
    pts[0, 0], pts[0, 1] = nodes[0, 0], nodes[0, 1]
    i = 1
    for j in range(1, k - 1):
        cx, cy, sig = nodes[j, 0], nodes[j, 1], nodes[j, 2]
        side = 1.0 if sig > 0 else -1.0
        rho = abs(sig)
        dinx, diny = dirs[j - 1, 0], dirs[j - 1, 1]
        sweep = _sweep(dinx, diny, dirs[j, 0], dirs[j, 1], sig)
        if sweep < 0.0:
            sweep = 0.0 if sweep > -1e-7 else sweep + 2.0 * math.pi
        nx, ny = side * diny, -side * dinx
        if sweep <= 1e-9:
            pts[i, 0], pts[i, 1] = cx + rho * nx, cy + rho * ny
            i += 1
            continue
        m = max(1, math.ceil(sweep / max_step))
        step = sweep / m
        radius = rho / math.cos(0.5 * step)
        a0 = math.atan2(ny, nx)
        for q in range(m):
            a = a0 + side * (q + 0.5) * step
            pts[i, 0], pts[i, 1] = cx + radius * math.cos(a), cy + radius * math.sin(a)
            i += 1
    pts[i, 0], pts[i, 1] = nodes[k - 1, 0], nodes[k - 1, 1]
    return True, pts


@njit(cache=True)
def portal_components(tri, nbr, twin, free, wid, xs, ys, need: float, portal_need: float):
    """Connected components (a label per triangle edge slot, 3 T) of the portals under the disc test.

    A portal is an edge between two free triangles, at least 2 r long; two portals of one triangle are joined
    when the corner they share is at least `need` wide, i.e. the disc can go from one through the triangle to
    the other. Both slots of an edge get the same label; -1 where the edge is no portal. So the labels say at
    once whether any path of the search's model joins two triangles.
    """
    t_count = tri.shape[0]
    label = np.full(3 * t_count, -1, np.int64)
    stack = np.empty(3 * t_count, np.int64)
    current = 0
    for seed in range(3 * t_count):
        if label[seed] >= 0 or not is_portal(tri, nbr, free, xs, ys, seed // 3, seed % 3, portal_need):
            continue
        label[seed] = current
        label[3 * nbr[seed // 3, seed % 3] + twin[seed // 3, seed % 3]] = current
        top = 1
        stack[0] = seed
        while top > 0:
            top -= 1
            c = stack[top]
            for side in range(2):
                t, e = (c // 3, c % 3) if side == 0 else (nbr[c // 3, c % 3], twin[c // 3, c % 3])
                for k in ((e + 1) % 3, (e + 2) % 3):
                    if label[3 * t + k] >= 0 or not is_portal(tri, nbr, free, xs, ys, t, k, portal_need):
                        continue
                    corner = k if k == (e + 1) % 3 else e
                    if wid[t, corner] < need:
                        continue
                    label[3 * t + k] = current
                    label[3 * nbr[t, k] + twin[t, k]] = current
                    stack[top] = 3 * t + k
                    top += 1
        current += 1
    return label


def empty_workspace(nodes: int = 4096, roots: int = 1024, cands: int = 256) -> dict[str, np.ndarray]:
    """Fresh arrays for one query (grown by `grow` when `run` asks)."""
    return {
        "NI": np.empty((nodes, 8), np.int64),
        "NF": np.empty((nodes, 4)),
        "RI": np.empty((roots, 4), np.int64),
        "RF": np.empty((roots, 6)),
        "CI": np.empty((cands, 2), np.int64),
        "CF": np.empty(cands),
        "EXP": np.empty(nodes, np.int64),
        "CNT": np.zeros(5, np.int64),
        "HK": np.empty(nodes + cands),  # the heap (`heap_of`): keys, items, size
        "HI": np.empty(nodes + cands, np.int64),
        "HN": np.zeros(1, np.int64),
    }


def grow(ws: dict[str, np.ndarray]) -> None:
    """Double every array of the workspace, keeping its contents."""
    for key in ("NI", "NF", "RI", "RF", "CI", "CF", "EXP", "HK", "HI"):
        a = ws[key]
        bigger = np.empty((2 * a.shape[0], *a.shape[1:]), a.dtype)
        bigger[: a.shape[0]] = a
        ws[key] = bigger
