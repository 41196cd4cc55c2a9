"""Dead ends of the triangulation: the portals a search towards a given goal need never cross (numba).

The search's channels never leave a triangle through the edge they entered it by (every successor of a node
lies beyond one of its triangle's two other edges). So a channel that enters a part of the free space hanging
from the rest by a single portal, and shaped as a tree, can never come out of it again: unless the goal is in
there, whatever it finds there is wasted. In a maze whose free space is one tree, that is every branch off the
way to the goal, and without this the A* opens most of them (its heuristic, the straight line, does not know
the walls). Demyen and Buro's TRA* (AAAI 2006) abstracts a triangulation the same way: the tree parts first.

The trees are found once per mesh and clearance by peeling leaves off the portal graph (a triangle per node,
an edge per portal at least 2 r long between free triangles; the corner widths are left out, so the graph can
only have more edges than the search uses, and what is a tree here is one there). Each peeled triangle knows
the neighbour it hung from (its parent) and its interval in a depth-first order, so "the goal is below this
triangle" is one comparison. Per query `dead_entries` marks the directed portals to skip:

- into a peeled triangle from its parent, when the goal is not below it;
- out of a peeled triangle to its parent, when the goal is below it and the whole component is a tree (no
  cycle to come back around; where the tree hangs from a cycle, going round it and back is left to the search).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit


class Forest(NamedTuple):
    """The tree parts of the portal graph of one mesh at one clearance (arrays over the T triangles).

    `down[c]` is the edge slot 3 c + e by which peeled triangle c is entered from its parent, `up[c]` the slot
    by which the parent is entered from c (both -1 where c is not peeled or has no parent); `tin[c]`/`tout[c]`
    its depth-first interval (-1 where not peeled); `whole[c]` whether its component is a tree.
    """

    down: np.ndarray
    up: np.ndarray
    tin: np.ndarray
    tout: np.ndarray
    whole: np.ndarray


@njit(cache=True)
def is_portal(tri, nbr, free, xs, ys, t: int, k: int, portal_need: float) -> bool:
    """Whether edge k of triangle t joins two free triangles and is at least `portal_need` (m) long."""
    n = nbr[t, k]
    if not free[t] or n < 0 or not free[n]:
        return False
    a, b = tri[t, k], tri[t, (k + 1) % 3]
    return math.hypot(xs[b] - xs[a], ys[b] - ys[a]) >= portal_need


@njit(cache=True)
def _peel(tri, nbr, free, xs, ys, portal_need: float):
    """Peel leaves off the portal graph: (parent triangle or -1, parent's edge slot, peeled flags)."""
    t_count = tri.shape[0]
    degree = np.zeros(t_count, np.int64)
    portal = np.zeros((t_count, 3), np.bool_)
    for t in range(t_count):
        for k in range(3):
            if is_portal(tri, nbr, free, xs, ys, t, k, portal_need):
                portal[t, k] = True
                degree[t] += 1
    parent = np.full(t_count, -1, np.int64)
    parent_slot = np.full(t_count, -1, np.int64)  # the slot of c's edge towards its parent
    peeled = np.zeros(t_count, np.bool_)
    queue = np.empty(t_count, np.int64)
    top = 0
    for t in range(t_count):
        if free[t] and degree[t] <= 1:
            queue[top] = t
            top += 1
    while top > 0:
        top -= 1
        c = queue[top]
        if peeled[c]:
            continue
        peeled[c] = True
        for k in range(3):
            n = nbr[c, k]
            if not portal[c, k] or peeled[n]:
                continue
            parent[c] = n  # the one neighbour left when c became a leaf
            parent_slot[c] = k
            degree[n] -= 1
            if degree[n] == 1:
                queue[top] = n
                top += 1
    return parent, parent_slot, peeled


@njit(cache=True)
def _intervals(parent, peeled):
    """Depth-first intervals of the peeled triangles under their parents, and whether each tree is whole."""
    t_count = parent.shape[0]
    count = np.zeros(t_count + 1, np.int64)
    for c in range(t_count):
        if peeled[c] and parent[c] >= 0 and peeled[parent[c]]:
            count[parent[c] + 1] += 1
    start = np.cumsum(count)
    children = np.empty(start[-1], np.int64)
    fill = start[:-1].copy()
    for c in range(t_count):
        if peeled[c] and parent[c] >= 0 and peeled[parent[c]]:
            children[fill[parent[c]]] = c
            fill[parent[c]] += 1
    tin = np.full(t_count, -1, np.int64)
    tout = np.full(t_count, -1, np.int64)
    whole = np.zeros(t_count, np.bool_)
    stack = np.empty(t_count, np.int64)
    nxt = np.zeros(t_count, np.int64)  # the next child of each triangle on the stack to visit
    clock = 0
    for root in range(t_count):
        if not peeled[root] or (parent[root] >= 0 and peeled[parent[root]]):
            continue
        is_whole = parent[root] < 0  # the last triangle peeled off a component had no neighbour left
        stack[0] = root
        top = 1
        tin[root] = clock
        clock += 1
        whole[root] = is_whole
        while top > 0:
            c = stack[top - 1]
            if start[c] + nxt[c] < start[c + 1]:
                child = children[start[c] + nxt[c]]
                nxt[c] += 1
                tin[child] = clock
                clock += 1
                whole[child] = is_whole
                stack[top] = child
                top += 1
            else:
                tout[c] = clock
                top -= 1
    return tin, tout, whole


def forest(search_arrays: tuple, portal_need: float) -> Forest:
    """The tree parts of a mesh's portal graph for portals at least `portal_need` (m) long (2 r)."""
    xs, ys, tri, nbr, twin, free = search_arrays[:6]
    parent, parent_slot, peeled = _peel(tri, nbr, free, xs, ys, float(portal_need))
    tin, tout, whole = _intervals(parent, peeled)
    has_parent = parent >= 0
    ids = np.arange(len(tri))
    down = np.full(len(tri), -1, np.int64)
    up = np.full(len(tri), -1, np.int64)
    slot = parent_slot[has_parent]
    down[has_parent] = 3 * ids[has_parent] + slot
    up[has_parent] = 3 * parent[has_parent] + twin[ids[has_parent], slot]
    return Forest(down, up, tin, tout, whole)


@njit(cache=True)
def _mark(down, up, tin, tout, whole, tg: int, dead) -> None:
    goal_at = tin[tg]
    for c in range(down.shape[0]):
        if down[c] < 0:
            continue
        below = goal_at >= 0 and tin[c] <= goal_at < tout[c]
        if not below:
            dead[down[c]] = True
        elif whole[c]:
            dead[up[c]] = True


def dead_entries(trees: Forest, tg: int) -> np.ndarray:
    """Which channels a search towards a goal in triangle `tg` can drop: they could never reach it.

    Returns a flag per edge slot 3 t + e (bool, 3 T): entering triangle t by its edge e is dead.
    """
    dead = np.zeros(3 * len(trees.down), np.bool_)
    _mark(trees.down, trees.up, trees.tin, trees.tout, trees.whole, int(tg), dead)
    return dead
