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
A third, optional extension (``lower_step_repeat``, off by default) charges a
half-integer pace for repeating its lower step; it adds a node kind per pair, "matched,
arrived by the lower step", so that the charge depends only on the edge taken.

For f == 1 the min-cost flow is a shortest path in a DAG; ``solve_dp`` computes that same
optimum by dynamic programming (used for speed, for confidence margins, and as a check).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ortools.graph.python import min_cost_flow

from intoer_app.errors import IntoerError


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


def _per_row(sc: np.ndarray, t: int) -> np.ndarray:
    """(K,) or (T, K) integer step costs -> (T, K)."""
    if sc.ndim == 2 and sc.shape[0] != t:
        raise FlowError(f"flow graph: step_cost has {sc.shape[0]} rows for {t} query rows")
    return np.broadcast_to(sc, (t, sc.shape[-1]))


def motion_step_cost(k_plus_1: int, penalty: float, pace: float = 1.0) -> np.ndarray:
    """``penalty * (|s - pace| - min_s |s - pace|)``: walking on at ``pace`` route frames
    per query frame is free (for a half-integer pace both neighbouring steps are free, so
    e.g. pace 0.5 alternates 0/1 at no cost; ``lower_step_repeat`` stops it repeating the
    lower one for free), other steps cost a little, so near-ties along the route go to a
    steady walk instead of a path that stalls on one look-alike frame."""
    d = np.abs(np.arange(k_plus_1) - float(pace))
    return penalty * (d - d.min())


def lower_step_repeat(penalty: float, pace: float, factor: float = 1.0) -> tuple[int, float] | None:
    """For a half-integer pace: (its lower step, ``factor * penalty``, the extra cost of
    taking it twice in a row), else None (or when ``factor`` is 0).

    Alternating 0, 1, 0, 1 is how a walk at half the recorded pace looks and stays free;
    0, 0, 0 is standing still, free under pace 0.5 unless this charges it. Charging it
    (``FlowParams.lower_step_repeat`` = 1) stopped the pace-0.5 track sitting on one
    look-alike summer frame through a featureless Nordland winter stretch, but made a
    pedestrian's real stop drift on at pace 0.5 (docs/accuracy.md, study (h)): off by
    default."""
    lower = int(np.floor(pace))
    if pace - lower != 0.5 or factor <= 0:
        return None
    return lower, float(factor * penalty)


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


def _node_ids(t: int, n: int, kinds: int = 2) -> list[np.ndarray]:
    """Node ids per kind (matching, hidden[, matching reached by a repeated lower step]);
    0 = source, 1 = sink."""
    base = 2 + kinds * np.arange(t * n, dtype=np.int64).reshape(t, n)
    return [base + k for k in range(kinds)]


def _repeat_count(columns: np.ndarray, matched: np.ndarray, lower: int) -> int:
    """How many times a matched path took the lower step right after taking it."""
    on = matched[:-1] & matched[1:]
    low = on & (np.diff(columns) == lower)
    return int((low[:-1] & low[1:]).sum())


def solve_ortools(
    match_cost: np.ndarray,
    hidden_cost: float | np.ndarray,
    k_plus_1: int = 4,
    f: int = 1,
    scale: int = 1000,
    step_cost: np.ndarray | None = None,
    switch_cost: float = 0.0,
    start: tuple[np.ndarray, np.ndarray] | None = None,
    repeat: tuple[int, float] | None = None,
) -> FlowPath:
    """Build the graph (vectorized) and solve it with OR-Tools; see the module doc.

    Two optional edge costs (distance units; both zero = the paper's graph):
    ``step_cost[s]`` is added to matching->matching edges that advance s route frames (a
    motion prior for a stretch matched to the route); ``switch_cost`` to matching->hidden
    and hidden->matching edges (leaving or rejoining the route needs evidence).
    ``start``: integer (n,) extra costs on the source edges into the first row's
    matching and hidden nodes (where a slid window starts; ``solve_dp_paces``).
    ``repeat``: (lower step, extra cost), ``lower_step_repeat``: every pair gets a third
    node, "matched, arrived by the lower step"; the lower step leads matching nodes into
    it, and from it again at the extra cost."""
    mi, hi = integer_costs(match_cost, hidden_cost, scale)
    sc = _step_costs(step_cost, k_plus_1, scale)
    sw = int(round(switch_cost * scale))
    if sw < 0:
        raise FlowError("flow graph: switch_cost must be >= 0")
    t, n = mi.shape
    if t == 0 or n == 0:
        raise FlowError("flow graph: empty cost matrix")
    low, rep = (-1, 0) if repeat is None else (int(repeat[0]), int(round(repeat[1] * scale)))
    sc = _per_row(sc, t)
    shift = np.minimum(mi.min(axis=1), hi.min(axis=1))[:, None]
    mc, hc = mi - shift, hi - shift
    keep = mi < hi + 2 * sw
    ids = _node_ids(t, n, 3 if low >= 0 else 2)
    mid, hid = ids[0], ids[1]
    matching = ids[::2]  # the matching node, and the lower-step one when there is one
    tails, heads, caps, costs = [], [], [], []

    def add(tl: np.ndarray, hd: np.ndarray, cap: int, cost: np.ndarray) -> None:
        if tl.size:
            tails.append(tl)
            heads.append(hd)
            caps.append(np.full(tl.size, cap, np.int64))
            costs.append(cost)

    st_m, st_h = (np.zeros(n, np.int64),) * 2 if start is None else \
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
        add(src_h.ravel()[sel], mid[1:, b].ravel()[sel], 1, mcs[sel] + sw)
        sel = km_src.ravel()
        both = (km_src & km_dst).ravel()
        dst_m = ids[2] if s == low else mid
        for k, src in enumerate(matching):
            add(src[:-1, a].ravel()[sel], dst_h.ravel()[sel], 1, hcs[sel] + sw)
            extra = rep if (s == low and k == 1) else 0
            step = np.repeat(sc[1:, s], n - s)  # the step's cost into each row, per edge
            add(src[:-1, a].ravel()[both], dst_m[1:, b].ravel()[both], 1, mcs[both] + step[both] + extra)
    add(hid[-1], np.ones(n, np.int64), 1, np.zeros(n, np.int64))
    kl = np.flatnonzero(keep[-1])
    for src in matching:
        add(src[-1, kl], np.ones(kl.size, np.int64), 1, np.zeros(kl.size, np.int64))

    tail, head = np.concatenate(tails), np.concatenate(heads)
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
    kinds = len(ids)
    rows, cols, hidden = node // kinds // n, node // kinds % n, node % kinds == 1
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
        total += int(st_m[columns[0]] if matched[0] else st_h[columns[0]])
        if low >= 0:
            total += rep * _repeat_count(columns, matched, low)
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
    big = np.iinfo(np.int64).max // 4
    n = b.size
    best = np.minimum(b + sc[0], big)
    arg = np.arange(n)
    for s in range(1, min(sc.size, n)):
        cand = np.full(n, big, np.int64)
        cand[s:] = np.minimum(b[:-s] + sc[s], big)
        better = cand < best
        best = np.where(better, cand, best)
        arg = np.where(better, np.arange(n) - s, arg)
    return best, arg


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


def _shift_min(b: np.ndarray, sc: np.ndarray, big: int) -> tuple[np.ndarray, np.ndarray]:
    """Batched ``_left_window_min``: b (P, n), sc (P, K) -> min over s of b[:, j-s] +
    sc[:, s] and the argmin column, both (P, n). First minimum wins (smallest s)."""
    p, n = b.shape
    k = sc.shape[1]
    pad = np.full((p, n + k - 1), big, np.int64)
    pad[:, k - 1:] = b
    cand = np.stack([pad[:, k - 1 - s : k - 1 - s + n] for s in range(k)])  # (K, P, n)
    cand = np.minimum(cand + sc.T[:, :, None], big)
    s = np.argmin(cand, axis=0)
    return np.take_along_axis(cand, s[None], 0)[0], np.arange(n)[None, :] - s


def _shifted(b: np.ndarray, steps: np.ndarray, big: int) -> np.ndarray:
    """Row p of ``b`` (P, n) moved right by ``steps[p]`` columns, ``big`` where nothing
    comes from: out[p, j] = b[p, j - steps[p]]."""
    out = np.full_like(b, big)
    for p, s in enumerate(steps):
        out[p, s:] = b[p, : b.shape[1] - s]
    return out


def solve_dp_paces(
    match_cost: np.ndarray, hidden_cost: float | np.ndarray, k_plus_1: int, scale: int,
    step_costs: list[np.ndarray], switch_cost: float = 0.0, offsets: list[int] | None = None,
    start: tuple[np.ndarray, np.ndarray] | None = None,
    repeats: list[tuple[int, float] | None] | None = None,
) -> DPResult:
    """``best_over_paces`` of ``solve_dp`` for every step-cost hypothesis, computed in one
    vectorized pass (same integer arithmetic, same tie rules; tests check equality
    without ``repeats``, and against OR-Tools and enumeration with them).

    ``start``: integer (P, n) costs of arriving at the first row's matching and hidden
    nodes, per hypothesis (a window that slid on starts where the previous one said the
    walk was; they replace ``offsets``, which they already hold). None: the paper's free
    start, every first-row node reachable at no cost.
    ``repeats``: per hypothesis ``lower_step_repeat`` (or None); a matching node reached
    by the lower step is a state of its own ("L"), as in ``solve_ortools``."""
    mi, hi = integer_costs(match_cost, hidden_cost, scale)
    t, n = mi.shape
    if t == 0 or n == 0:
        raise FlowError("flow graph: empty cost matrix")
    # (T, P, K): the steps' costs into each row, per hypothesis (one row each, or per row)
    sc = np.stack([_per_row(_step_costs(x, k_plus_1, scale), t) for x in step_costs], axis=1)
    npace = sc.shape[1]
    big = np.iinfo(np.int64).max // 4
    free = np.zeros_like(sc[0])
    sw = int(round(switch_cost * scale))
    off = np.asarray(offsets if offsets is not None else [0] * npace, np.int64)[:, None]
    # steps into "M": any step but a hypothesis' lower one; into "L": the lower one
    # (``low``, -1 = none), from M at its step cost, from L at that plus ``rep``
    sc_m = sc.copy()
    low, rep = np.full(npace, -1, np.int64), np.zeros(npace, np.int64)
    for p, r in enumerate(repeats or []):
        if r is not None and 0 <= r[0] < sc.shape[2]:
            low[p], rep[p] = r[0], int(round(r[1] * scale))
            sc_m[:, p, r[0]] = big
    with_l = np.flatnonzero(low >= 0)
    sc_low = sc[:, with_l, low[with_l]][:, :, None] if with_l.size else None  # (T, L, 1)
    mi_eff = np.where(mi < hi + 2 * sw, mi, big)
    shape = (t, npace, n)
    bm, bh = np.empty(shape, np.int64), np.empty(shape, np.int64)
    # back-pointers: previous column, and whether the previous node was a matching one
    # (M or L: the cheaper of the two there, found when tracing back); L came from L?
    col_m, col_h = np.empty(shape, np.int64), np.empty(shape, np.int64)
    was_m_m, was_m_h = np.empty(shape, bool), np.empty(shape, bool)
    bl = col_l = was_l_l = None  # the L state, only when some hypothesis has a repeat rule
    if with_l.size:
        bl = np.full(shape, big, np.int64)
        col_l, was_l_l = np.zeros(shape, np.int64), np.zeros(shape, bool)
    if start is None:
        bm[0], bh[0] = mi_eff[0][None] + off, hi[0][None] + off
    else:
        bm[0] = np.minimum(mi_eff[0][None] + start[0], big)
        bh[0] = np.minimum(hi[0][None] + start[1], big)
    arrival = None
    for i in range(1, t):
        pm, ph = bm[i - 1], bh[i - 1]
        pl = bl[i - 1] if bl is not None else None
        pml = np.minimum(pm, pl) if pl is not None else pm
        mm, amm = _shift_min(pml, sc_m[i], big)
        hm, ahm = _shift_min(np.minimum(ph + sw, big), free, big)
        fm = mm <= hm
        into_m = np.where(fm, mm, hm)
        bm[i] = np.minimum(mi_eff[i][None] + into_m, big)
        col_m[i], was_m_m[i] = np.where(fm, amm, ahm), fm
        into_l = None
        if pl is not None:
            lm, ll = _shifted(pm[with_l], low[with_l], big), _shifted(pl[with_l], low[with_l], big)
            lm, ll = np.minimum(lm + sc_low[i], big), np.minimum(ll + sc_low[i] + rep[with_l][:, None], big)
            fl = ll < lm
            into_l = np.where(fl, ll, lm)
            bl[i, with_l] = np.minimum(mi_eff[i][None] + into_l, big)
            col_l[i, with_l] = np.arange(n)[None, :] - low[with_l][:, None]
            was_l_l[i, with_l] = fl
        mh, amh = _shift_min(np.minimum(pml + sw, big), free, big)
        hh, ahh = _shift_min(ph, free, big)
        fm = mh < hh
        into_h = np.where(fm, mh, hh)
        bh[i] = np.minimum(hi[i][None] + into_h, big)
        col_h[i], was_m_h[i] = np.where(fm, amh, ahh), fm
        if i == 1:
            am = into_m.copy()
            if into_l is not None:
                am[with_l] = np.minimum(am[with_l], into_l)
            arrival = (np.minimum(am, big), np.minimum(into_h, big))
    bml = np.minimum(bm, bl) if bl is not None else bm
    # winner: the hypothesis with the cheapest path (first on ties), as best_over_paces
    lm_, lh_ = bml[-1].min(axis=1), bh[-1].min(axis=1)
    pbest = int(np.argmin(np.minimum(lm_, lh_)))
    jm, jh = int(np.argmin(bml[-1, pbest])), int(np.argmin(bh[-1, pbest]))
    matched_end = bool(bml[-1, pbest, jm] < bh[-1, pbest, jh])
    j = jm if matched_end else jh
    cost = int(bml[-1, pbest, jm] if matched_end else bh[-1, pbest, jh])
    if start is None:
        cost -= int(off[pbest, 0])

    def matching_state(i: int, j: int) -> int:
        """0 = M, 1 = L: the cheaper matching node at (i, j) (M on ties, as the forward pass)."""
        return 1 if bl is not None and bl[i, pbest, j] < bm[i, pbest, j] else 0

    state = matching_state(t - 1, j) if matched_end else 2
    cols, matched = np.empty(t, np.int64), np.empty(t, bool)
    for i in range(t - 1, -1, -1):
        cols[i], matched[i] = j, state != 2
        if not i:
            break
        if state == 1:
            j, prev_l = int(col_l[i, pbest, j]), bool(was_l_l[i, pbest, j])
            state = 1 if prev_l else 0
            continue
        from_m = bool(was_m_m[i, pbest, j] if state == 0 else was_m_h[i, pbest, j])
        j = int(col_m[i, pbest, j] if state == 0 else col_h[i, pbest, j])
        state = matching_state(i - 1, j) if from_m else 2
    return DPResult(bml.min(axis=1), bh.min(axis=1), FlowPath(cols, matched, cost), arrival)
