"""The funnel algorithm extended to circles of radius r (Kallmann, SCA 2010), and circle arcs as polylines.

A channel is given by its portals, the edges it crosses in order, each as (left, right) endpoint as seen when
travelling from the start to the goal. Every portal endpoint is an obstacle point; the path must keep distance r
from it on its own side: a left endpoint stays on the left of the path, a right endpoint on the right. A node is
`(x, y, sigma)` with sigma = +r (keep on the left), -r (keep on the right) or 0 (the start and the goal, which
the path goes through). The path between two nodes is their common tangent; at each node it follows the circle
of radius r, approximated by points outside the circle so that every chord stays at distance >= r.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

Node = tuple[float, float, float]


class FunnelBlockedError(Exception):
    """Two nodes on opposite sides are closer than 2 r: the channel is too narrow for the disc."""


def tangent(a: Node, b: Node) -> tuple[float, float]:
    """Unit direction of the segment from node a to node b that keeps each on its side at its radius."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    dist = math.hypot(dx, dy)
    k = b[2] - a[2]
    if dist <= abs(k) * (1.0 + 1e-12) or dist == 0.0:
        raise FunnelBlockedError(f"nodes ({a[0]:.4g}, {a[1]:.4g}) and ({b[0]:.4g}, {b[1]:.4g}) are too close")
    s = k / dist
    c = math.sqrt(1.0 - s * s)
    ux, uy = dx / dist, dy / dist
    # Rotate the centre line by -asin(k / dist): the tangent then has a at its signed radius on the left.
    return c * ux + s * uy, -s * ux + c * uy


def _cross(ax: float, ay: float, bx: float, by: float) -> float:
    return ax * by - ay * bx


def funnel(start: tuple[float, float], goal: tuple[float, float], lefts: Sequence[tuple[float, float]],
           rights: Sequence[tuple[float, float]], r: float) -> list[Node]:
    """Shortest path through the portals `(lefts[i], rights[i])` around circles of radius r (m).

    Returns the nodes the path wraps: the start, the corner circles in order, the goal. Raises FunnelBlockedError
    when a tangent does not exist (two opposite obstacle points closer than 2 r).
    """
    lnodes: list[Node] = [(p[0], p[1], r) for p in lefts] + [(goal[0], goal[1], 0.0)]
    rnodes: list[Node] = [(p[0], p[1], -r) for p in rights] + [(goal[0], goal[1], 0.0)]
    n = len(lnodes)
    apex: Node = (start[0], start[1], 0.0)
    path = [apex]
    left = right = apex  # a side equal to the apex is degenerate: it constrains nothing yet
    dl = dr = (0.0, 0.0)
    left_i = right_i = -1
    i = 0
    guard = 0
    while i < n:
        guard += 1
        if guard > 4 * n * n + 100:  # the restarts are bounded; this only stops a numerical cycle
            raise FunnelBlockedError("funnel did not converge")
        ln, rn = lnodes[i], rnodes[i]
        # Right side: a new right endpoint may narrow the funnel or cross over its left side.
        if rn[:2] != right[:2] and rn[:2] != apex[:2]:
            d = tangent(apex, rn)
            if right is apex or _cross(dr[0], dr[1], d[0], d[1]) >= 0.0:
                if left is apex or rn[:2] == left[:2] or _cross(dl[0], dl[1], d[0], d[1]) < 0.0:
                    right, dr, right_i = rn, d, i
                else:
                    path.append(left)
                    apex, i = left, left_i
                    left = right = apex
                    left_i = right_i = i
                    i += 1
                    continue
        if ln[:2] != left[:2] and ln[:2] != apex[:2]:
            d = tangent(apex, ln)
            if left is apex or _cross(dl[0], dl[1], d[0], d[1]) <= 0.0:
                if right is apex or ln[:2] == right[:2] or _cross(dr[0], dr[1], d[0], d[1]) > 0.0:
                    left, dl, left_i = ln, d, i
                else:
                    path.append(right)
                    apex, i = right, right_i
                    left = right = apex
                    left_i = right_i = i
                    i += 1
                    continue
        i += 1
    path.append((goal[0], goal[1], 0.0))
    return path


def polyline(nodes: Sequence[Node], max_step: float) -> list[tuple[float, float]]:
    """The path through `nodes` as points: tangents between circles, arcs as circumscribed polygons.

    Each arc of sweep s is cut into m = ceil(s / max_step) pieces; its points lie at radius r / cos(s / 2m), on
    the intersections of the circle's tangents, so every chord touches the circle and none cuts inside it.
    """
    dirs = [tangent(nodes[j], nodes[j + 1]) for j in range(len(nodes) - 1)]
    pts = [(nodes[0][0], nodes[0][1])]
    for j in range(1, len(nodes) - 1):
        cx, cy, sigma = nodes[j]
        side = 1.0 if sigma > 0 else -1.0
        rho = abs(sigma)
        din, dout = dirs[j - 1], dirs[j]
        turn = math.atan2(_cross(din[0], din[1], dout[0], dout[1]), din[0] * dout[0] + din[1] * dout[1])
        sweep = side * turn
        if sweep < 0.0:
            sweep = 0.0 if sweep > -1e-7 else sweep + 2.0 * math.pi
        # Outward normal at the incoming tangent point: the circle centre is on the `side` of the path.
        nx, ny = side * din[1], -side * din[0]
        if sweep <= 1e-9:
            pts.append((cx + rho * nx, cy + rho * ny))
            continue
        m = max(1, math.ceil(sweep / max_step))
        step = sweep / m
        radius = rho / math.cos(0.5 * step)
        a0 = math.atan2(ny, nx)
        for q in range(m):
            a = a0 + side * (q + 0.5) * step
            pts.append((cx + radius * math.cos(a), cy + radius * math.sin(a)))
    pts.append((nodes[-1][0], nodes[-1][1]))
    return pts
