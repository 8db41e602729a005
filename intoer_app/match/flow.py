"""The data association graph of seed 002 (Sec. 3.2, Fig. 12) and its min-cost flow.

Graph: for every query row i and route frame j there is a matching node m(i, j) and a
hidden node h(i, j). Arcs go from (i, j) to (i+1, j+s) for 0 <= s <= k (j+s < N); each
arc is the four edges m->m, m->h, h->m, h->h. The cost of an edge is the cost of the node
it points to: the descriptor cost ``match_cost[i, j]`` into a matching node, the hidden
cost ``c`` into a hidden node. Capacities: f+1 on hidden->hidden edges, 1 elsewhere. The
source feeds every node of the first row, every node of the last row drains to the sink,
and the source supplies f units. OR-Tools' ``SimpleMinCostFlow`` solves it.

Two deliberate details:
- The paper gives source edges cost 0 but also says edges *into* a matching node cost the
  descriptor distance. Source edges point into first-row nodes, so they carry the node's
  cost here; with cost 0 the first row would be matched for free.
- A matching node whose cost is >= the hidden cost at the same (i, j) has exactly the same
  arcs as that hidden node but costs more, so no optimum needs it: it is left out (ties go
  to "off route"; with a switch cost the margin is 2 x switch cost, see below). This keeps the graph small (most pairs are not matches) without
  changing the optimal cost. The hidden grid is kept whole: it carries the walk's
  continuity through off-route stretches.

OR-Tools needs integer costs: costs are multiplied by ``scale`` and rounded, then each row
is shifted by a constant so nothing is negative; every source-to-sink path crosses each
row once, so the shift adds the same amount to every path and the optimum is unchanged.

Two optional edge costs extend the paper's graph (both 0 reproduces it exactly): a
motion prior ``step_cost[s]`` on matching->matching edges that advance s frames, and a
``switch_cost`` on edges between a matching and a hidden node. A matching node is then
dominated, and left out, only when its cost is >= hidden cost + 2 x switch cost.
The step costs may differ per query row (``FlowParams.step_costs``: a frame that repeats
the view before it carries a stand-still prior). An optional per-column ``entry`` cost is
added to every way of joining the route at that column: hidden->matching edges, and the
source edges into the first row's matching nodes when the window starts free
(``match/route_entry.py``).

For f == 1 the min-cost flow is a shortest path in a DAG; ``solve_dp`` computes that same
optimum by dynamic programming (used for speed, for confidence margins, and as a check).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from intoer_app.errors import IntoerError
from intoer_app.match.stream import shift_min, window_min


class FlowError(IntoerError):
    """The min-cost flow solver did not find an optimal flow."""


@dataclass(frozen=True)
class FlowPath:
    """Optimal path: per row the route column and whether it went through the matching
    node. ``cost`` is the total integer cost (scaled, before the per-row shift)."""

    columns: np.ndarray  # (T,) int
    matched: np.ndarray  # (T,) bool
    cost: int

    def rows(self) -> list[tuple[int, bool]]:
        return [(int(j), bool(m)) for j, m in zip(self.columns, self.matched)]


def integer_costs(
    match_cost: np.ndarray, hidden_cost: float | np.ndarray, scale: int
) -> tuple[np.ndarray, np.ndarray]:
    """Scaled, rounded costs (int64) for matching and hidden nodes, both (T, N)."""
    m = np.rint(np.asarray(match_cost, np.float64) * scale).astype(np.int64)
    h = np.rint(np.broadcast_to(np.asarray(hidden_cost, np.float64), m.shape) * scale).astype(np.int64)
    return m, np.ascontiguousarray(h)


def _step_costs(step_cost: np.ndarray | None, k_plus_1: int, scale: int) -> np.ndarray:
    """Integer per-step edge costs, length k+1 (zeros when none are given), or one such
    row per query row (T, k+1): the cost of the steps that lead *into* that row."""
    if step_cost is None:
        return np.zeros(k_plus_1, np.int64)
    sc = np.asarray(step_cost, np.float64)
    if sc.shape[-1:] != (k_plus_1,) or sc.ndim > 2:
        raise FlowError(f"flow graph: step_cost needs {k_plus_1} values per row, got shape {sc.shape}")
    return np.rint(sc * scale).astype(np.int64)


def _entry_costs(entry: np.ndarray | None, n: int) -> np.ndarray:
    """Integer (n,) costs of joining the route at each column (zeros when none)."""
    if entry is None:
        return np.zeros(n, np.int64)
    e = np.asarray(entry, np.int64)
    if e.shape != (n,) or np.any(e < 0):
        raise FlowError(f"flow graph: entry costs need {n} values >= 0, got shape {e.shape}")
    return e


def _per_row(sc: np.ndarray, t: int) -> np.ndarray:
    """(K,) or (T, K) integer step costs -> (T, K)."""
    if sc.ndim == 2 and sc.shape[0] != t:
        raise FlowError(f"flow graph: step_cost has {sc.shape[0]} rows for {t} query rows")
    return np.broadcast_to(sc, (t, sc.shape[-1]))


def motion_step_cost(k_plus_1: int, penalty: float, pace: float = 1.0) -> np.ndarray:
    """``penalty * (|s - pace| - min_s |s - pace|)``: walking on at ``pace`` route frames
    per query frame is free (for a half-integer pace both neighbouring steps are free, so
    e.g. pace 0.5 alternates 0/1 at no cost), other steps cost a little, so near-ties
    along the route go to a steady walk instead of a path that stalls on one look-alike
    frame."""
    d = np.abs(np.arange(k_plus_1) - float(pace))
    return penalty * (d - d.min())


def best_over_paces(results: list["DPResult"], offsets: list[int] | None = None) -> "DPResult":
    """Several pace hypotheses solved on the same window: the cheapest path (plus the
    hypothesis' integer ``offset``, its prior cost) wins, and the per-node tables are the
    element-wise minimum (the cheapest explanation of each node under any pace), which is
    what the confidence margins need."""
    offsets = offsets or [0] * len(results)
    best = min(range(len(results)), key=lambda i: results[i].path.cost + offsets[i])
    bm = np.minimum.reduce([r.best_m + o for r, o in zip(results, offsets)])
    bh = np.minimum.reduce([r.best_h + o for r, o in zip(results, offsets)])
    return DPResult(bm, bh, results[best].path)


def _node_ids(t: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    base = 2 + 2 * np.arange(t * n, dtype=np.int64).reshape(t, n)
    return base, base + 1  # matching, hidden; 0 = source, 1 = sink


def solve_ortools(
    match_cost: np.ndarray,
    hidden_cost: float | np.ndarray,
    k_plus_1: int = 4,
    f: int = 1,
    scale: int = 1000,
    step_cost: np.ndarray | None = None,
    switch_cost: float = 0.0,
    start: tuple[np.ndarray, np.ndarray] | None = None,
    entry: np.ndarray | None = None,
) -> FlowPath:
    """Build the graph (vectorized) and solve it with OR-Tools; see the module doc.

    Two optional edge costs (distance units; both zero = the paper's graph):
    ``step_cost[s]`` is added to matching->matching edges that advance s route frames (a
    motion prior for a stretch matched to the route); ``switch_cost`` to matching->hidden
    and hidden->matching edges (leaving or rejoining the route needs evidence).
    ``start``: integer (n,) extra costs on the source edges into the first row's
    matching and hidden nodes (where a slid window starts; ``solve_dp_paces``).
    ``step_cost`` may hold one row per query row (T, k+1): the costs into that row.
    ``entry``: integer (n,) extra cost of joining the route at each column (see the
    module doc)."""
    mi, hi = integer_costs(match_cost, hidden_cost, scale)
    sc = _step_costs(step_cost, k_plus_1, scale)
    sw = int(round(switch_cost * scale))
    if sw < 0:
        raise FlowError("flow graph: switch_cost must be >= 0")
    t, n = mi.shape
    if t == 0 or n == 0:
        raise FlowError("flow graph: empty cost matrix")
    sc = _per_row(sc, t)
    shift = np.minimum(mi.min(axis=1), hi.min(axis=1))[:, None]
    mc, hc = mi - shift, hi - shift
    keep = mi < hi + 2 * sw
    mid, hid = _node_ids(t, n)
    tails, heads, caps, costs = [], [], [], []

    def add(tl: np.ndarray, hd: np.ndarray, cap: int, cost: np.ndarray) -> None:
        if tl.size:
            tails.append(tl)
            heads.append(hd)
            caps.append(np.full(tl.size, cap, np.int64))
            costs.append(cost)

    ent = _entry_costs(entry, n)
    st_m, st_h = (ent, np.zeros(n, np.int64)) if start is None else \
        (np.asarray(start[0], np.int64), np.asarray(start[1], np.int64))
    add(np.zeros(n, np.int64), hid[0], 1, hc[0] + st_h)
    k0 = np.flatnonzero(keep[0])
    add(np.zeros(k0.size, np.int64), mid[0, k0], 1, mc[0, k0] + st_m[k0])
    for s in range(min(k_plus_1, n)):
        a, b = slice(0, n - s), slice(s, n)  # column j -> j + s
        src_h, dst_h = hid[:-1, a], hid[1:, b]
        mcs, hcs = mc[1:, b].ravel(), hc[1:, b].ravel()
        add(src_h.ravel(), dst_h.ravel(), f + 1, hcs)
        km_src, km_dst = keep[:-1, a], keep[1:, b]
        sel = km_dst.ravel()
        join = np.broadcast_to(ent[b], (t - 1, n - s)).ravel()
        add(src_h.ravel()[sel], mid[1:, b].ravel()[sel], 1, mcs[sel] + sw + join[sel])
        sel = km_src.ravel()
        add(mid[:-1, a].ravel()[sel], dst_h.ravel()[sel], 1, hcs[sel] + sw)
        sel = (km_src & km_dst).ravel()
        step = np.repeat(sc[1:, s], n - s)  # the step's cost into each row, per edge
        add(mid[:-1, a].ravel()[sel], mid[1:, b].ravel()[sel], 1, mcs[sel] + step[sel])
    add(hid[-1], np.ones(n, np.int64), 1, np.zeros(n, np.int64))
    kl = np.flatnonzero(keep[-1])
    add(mid[-1, kl], np.ones(kl.size, np.int64), 1, np.zeros(kl.size, np.int64))

    tail, head = np.concatenate(tails), np.concatenate(heads)
    # imported here: the online navigator never solves with OR-Tools, and loading it
    # costs a small board 16 MB and a start-up
    from ortools.graph.python import min_cost_flow

    solver = min_cost_flow.SimpleMinCostFlow()
    arcs = solver.add_arcs_with_capacity_and_unit_cost(tail, head, np.concatenate(caps), np.concatenate(costs))
    solver.set_node_supply(0, f)
    solver.set_node_supply(1, -f)
    status = solver.solve()
    if status != solver.OPTIMAL:
        raise FlowError(f"flow graph ({t}x{n}): OR-Tools status {status}")
    flows = solver.flows(arcs)
    used = (flows > 0) & (head >= 2)
    node = head[used] - 2
    rows, cols, hidden = node // 2 // n, node // 2 % n, node % 2 == 1
    # For f > 1 several units cross a row: report per row the cheapest node carrying flow.
    node_cost = np.where(hidden, hi[rows, cols], mi[rows, cols])
    order = np.lexsort((node_cost, rows))
    first = np.ones(order.size, bool)
    first[1:] = rows[order][1:] != rows[order][:-1]
    pick = order[first]
    if pick.size != t:
        raise FlowError(f"flow graph ({t}x{n}): solution does not cross every row")
    columns, matched = cols[pick], ~hidden[pick]
    total = int(np.where(matched, mi[np.arange(t), columns], hi[np.arange(t), columns]).sum())
    if f == 1:
        both = matched[:-1] & matched[1:]
        total += int(sc[np.arange(1, t), np.diff(columns)][both].sum()) + sw * int((matched[:-1] != matched[1:]).sum())
        total += int(ent[columns[1:]][matched[1:] & ~matched[:-1]].sum())
        total += int(st_m[columns[0]] if matched[0] else st_h[columns[0]])
    else:
        total = int(solver.optimal_cost() + f * int(shift.sum()))
    return FlowPath(columns=columns.astype(np.int64), matched=matched, cost=total)


@dataclass(frozen=True)
class DPResult:
    """Shortest-path tables: ``best_m``/``best_h`` [i, j] = cheapest cost of a path from
    the first row that ends in that node (integer, unshifted); ``path`` the optimum."""

    best_m: np.ndarray
    best_h: np.ndarray
    path: FlowPath
    # per pace hypothesis, the cheapest cost of arriving at each node of the second row
    # (before that node's own cost): what the next, slid window starts from
    arrival: tuple[np.ndarray, np.ndarray] | None = None


def _left_window_min(b: np.ndarray, sc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each j: min over b[j-s] + sc[s], 0 <= s < len(sc), j-s >= 0, and its column."""
    best, s = shift_min(b[None], np.asarray(sc)[None], np.iinfo(np.int64).max // 4)
    return best[0], np.arange(b.size) - s[0]


def solve_dp(
    match_cost: np.ndarray, hidden_cost: float | np.ndarray, k_plus_1: int = 4, scale: int = 1000,
    step_cost: np.ndarray | None = None, switch_cost: float = 0.0,
) -> DPResult:
    """The f = 1 optimum of the same graph (same integer costs, same pruning rule)."""
    mi, hi = integer_costs(match_cost, hidden_cost, scale)
    sc = _step_costs(step_cost, k_plus_1, scale)
    free = np.zeros_like(sc)
    sw = int(round(switch_cost * scale))
    t, n = mi.shape
    if t == 0 or n == 0:
        raise FlowError("flow graph: empty cost matrix")
    big = np.iinfo(np.int64).max // 4
    mi_eff = np.where(mi < hi + 2 * sw, mi, big)
    best_m = np.empty((t, n), np.int64)
    best_h = np.empty((t, n), np.int64)
    # back-pointers: previous column and whether the previous node was a matching node
    col_m, col_h = np.empty((t, n), np.int64), np.empty((t, n), np.int64)
    was_m_m, was_m_h = np.empty((t, n), bool), np.empty((t, n), bool)
    best_m[0], best_h[0] = mi_eff[0], hi[0]
    for i in range(1, t):
        pm, ph = best_m[i - 1], np.minimum(best_h[i - 1], big)
        mm, amm = _left_window_min(pm, sc)
        hm, ahm = _left_window_min(np.minimum(ph + sw, big), free)
        mh, amh = _left_window_min(np.minimum(pm + sw, big), free)
        hh, ahh = _left_window_min(ph, free)
        from_m = mm <= hm
        best_m[i] = np.minimum(mi_eff[i] + np.where(from_m, mm, hm), big)
        col_m[i], was_m_m[i] = np.where(from_m, amm, ahm), from_m
        from_m = mh < hh
        best_h[i] = np.minimum(hi[i] + np.where(from_m, mh, hh), big)
        col_h[i], was_m_h[i] = np.where(from_m, amh, ahh), from_m
    jm, jh = int(np.argmin(best_m[-1])), int(np.argmin(best_h[-1]))
    state = bool(best_m[-1, jm] < best_h[-1, jh])
    j = jm if state else jh
    cost = int(best_m[-1, jm] if state else best_h[-1, jh])
    cols = np.empty(t, np.int64)
    matched = np.empty(t, bool)
    for i in range(t - 1, -1, -1):
        cols[i], matched[i] = j, state
        if i:
            j, state = (int(col_m[i, j]), bool(was_m_m[i, j])) if state else (int(col_h[i, j]), bool(was_m_h[i, j]))
    return DPResult(best_m, best_h, FlowPath(cols, matched, cost))


def solve_dp_paces(
    match_cost: np.ndarray, hidden_cost: float | np.ndarray, k_plus_1: int, scale: int,
    step_costs: list[np.ndarray], switch_cost: float = 0.0, offsets: list[int] | None = None,
    start: tuple[np.ndarray, np.ndarray] | None = None, entry: np.ndarray | None = None,
) -> DPResult:
    """``best_over_paces`` of ``solve_dp`` for every step-cost hypothesis, computed in one
    vectorized pass (same integer arithmetic, same tie rules; tests check equality).

    ``step_costs``: per hypothesis (k+1,), or (T, k+1) with the costs into each row.
    ``start``: integer (P, n) costs of arriving at the first row's matching and hidden
    nodes, per hypothesis (a window that slid on starts where the previous one said the
    walk was; they replace ``offsets``, which they already hold). None: the paper's free
    start, every first-row node reachable at no cost. ``entry``: see ``solve_ortools``."""
    mi, hi = integer_costs(match_cost, hidden_cost, scale)
    t, n = mi.shape
    if t == 0 or n == 0:
        raise FlowError("flow graph: empty cost matrix")
    # (T, P, K): the steps' costs into each row, per hypothesis
    sc = np.stack([_per_row(_step_costs(x, k_plus_1, scale), t) for x in step_costs], axis=1)
    npace = sc.shape[1]
    at = np.arange(n)[None, :]
    sw = int(round(switch_cost * scale))
    off = np.asarray(offsets if offsets is not None else [0] * npace, np.int64)[:, None]
    big = np.iinfo(np.int64).max // 4
    mi_eff = np.where(mi < hi + 2 * sw, mi, big)
    bm = np.empty((t, npace, n), np.int64)
    bh = np.empty((t, npace, n), np.int64)
    col_m, col_h = np.empty((t, npace, n), np.int64), np.empty((t, npace, n), np.int64)
    was_m_m, was_m_h = np.empty((t, npace, n), bool), np.empty((t, npace, n), bool)
    ent = _entry_costs(entry, n)
    if start is None:
        bm[0], bh[0] = np.minimum(mi_eff[0] + ent, big)[None] + off, hi[0][None] + off
    else:
        bm[0] = np.minimum(mi_eff[0][None] + start[0], big)
        bh[0] = np.minimum(hi[0][None] + start[1], big)
    arrival = None
    for i in range(1, t):
        pm, ph = bm[i - 1], bh[i - 1]
        mm, amm = shift_min(pm, sc[i], big)
        hm, ahm = window_min(np.minimum(ph + sw, big), k_plus_1, big)
        hm = np.minimum(hm + ent[None], big)
        mh, amh = window_min(np.minimum(pm + sw, big), k_plus_1, big)
        hh, ahh = window_min(ph, k_plus_1, big)
        amm, ahm, amh, ahh = (at - x.astype(np.int64) for x in (amm, ahm, amh, ahh))  # advance -> column
        fm = mm <= hm
        into_m = np.where(fm, mm, hm)
        bm[i] = np.minimum(mi_eff[i][None] + into_m, big)
        col_m[i], was_m_m[i] = np.where(fm, amm, ahm), fm
        fm = mh < hh
        into_h = np.where(fm, mh, hh)
        bh[i] = np.minimum(hi[i][None] + into_h, big)
        col_h[i], was_m_h[i] = np.where(fm, amh, ahh), fm
        if i == 1:
            arrival = (np.minimum(into_m, big), np.minimum(into_h, big))
    # winner: the hypothesis with the cheapest path (first on ties), as best_over_paces
    lm, lh = bm[-1].min(axis=1), bh[-1].min(axis=1)
    pbest = int(np.argmin(np.minimum(lm, lh)))
    jm, jh = int(np.argmin(bm[-1, pbest])), int(np.argmin(bh[-1, pbest]))
    state = bool(bm[-1, pbest, jm] < bh[-1, pbest, jh])
    j = jm if state else jh
    cost = int(bm[-1, pbest, jm] if state else bh[-1, pbest, jh])
    if start is None:
        cost -= int(off[pbest, 0])
    cols, matched = np.empty(t, np.int64), np.empty(t, bool)
    for i in range(t - 1, -1, -1):
        cols[i], matched[i] = j, state
        if i:
            if state:
                j, state = int(col_m[i, pbest, j]), bool(was_m_m[i, pbest, j])
            else:
                j, state = int(col_h[i, pbest, j]), bool(was_m_h[i, pbest, j])
    return DPResult(bm.min(axis=1), bh.min(axis=1), FlowPath(cols, matched, cost), arrival)
