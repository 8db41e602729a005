"""The paper's graph solved as a stream: one forward step per query frame.

The min-cost flow of seed 002 (``match/flow.py``) over a window of query rows is, for one
unit of flow, a shortest path through a layered DAG: per query row, a matching and a
hidden node for every route column. A shortest path through a layered DAG is computed
row by row, and the cost of the cheapest path ending in each node of the newest row is
all that the next row needs. So instead of re-solving a window of W rows for every new
frame, the matcher keeps those per-node costs and advances them by one row per frame:
O(paces x N x K) work per frame whatever the window, the route's whole past is
remembered, and the path of the last few frames comes from a fixed-lag backtrace.

State, per pace hypothesis p and route column j: ``m[p, j]`` the cheapest way to be
matched at j now, ``h[p, j]`` to be off route "beside" j (the hidden node). One step, with
the new frame's distance row ``d`` and hidden costs ``c``:

    m'[p, j] = d[j] + min( min_s m[p, j - s] + step[p, s],
                           min_s h[p, j - s] + switch + entry[j] )
    h'[p, j] = c[j] + min( min_s h[p, j - s], min_s m[p, j - s] + switch )

then each pace may take over from another pace at the same node (``pace_switch``, in
proportion to the change of pace, so a walker who slows down or speeds up is followed),
a pace other than the recording's pays ``pace_cost`` for the frame, and every cost is
taken relative to the cheapest node and capped at ``relocalize`` (any node can be
reached at that price: a walker who skipped part of the route, or was carried elsewhere,
is found again). Without the cap and the pace coupling this is exactly the paper's
graph with the motion prior, solved as OR-Tools' min-cost flow (``tests/test_match_stream.py``
checks cost and path against ``flow.solve_ortools``).

Motion in time, not frames: ``step[p, s]`` is the motion prior around the expected
advance ``e = pace_p * dt / spacing`` route frames, from the frames' own timestamps
(``dt``) and the route's recording spacing, so a walk at 4 frames/s on a route recorded
at 10 frames/s moves 2.5 columns per frame at pace 1, and dropped frames simply make a
longer step.

All costs are integers (``scale`` per distance unit) so that ties break one way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

BIG = np.iinfo(np.int64).max // 8


def expected_steps(paces: np.ndarray, dt: float, spacing: float) -> np.ndarray:
    """Route columns a walker at each pace covers in ``dt`` seconds."""
    return np.asarray(paces, np.float64) * max(dt, 0.0) / spacing


def step_costs(expected: np.ndarray, penalty: float, still: float, scale: int,
               max_step: int, stand: float = 1.0) -> np.ndarray:
    """Integer (P, K) motion prior: ``penalty * (|s - e| - min_s |s - e|)`` for advances
    ``s = 0..K-1``, so walking on at the expected advance is free and a half step lets
    its two neighbours tie. ``still`` (0..1, ``1 - similarity.novelty``): how much this
    frame repeats the last view. A repeated view makes standing still free; walking on
    at the track's pace costs ``stand`` of the stand-still prior ``penalty * s``
    (``FlowParams.still_stand``: 0 keeps it free, for a camera that moves over
    featureless ground; 1 holds a walker's stop)."""
    k = int(min(max_step, np.ceil(expected.max()) + 2))
    s = np.arange(max(k, 2), dtype=np.float64)
    d = np.abs(s[None, :] - expected[:, None])
    cost = penalty * (d - d.min(axis=1, keepdims=True))
    if still > 0:
        prior = penalty * s[None, :]
        repeat = stand * prior + (1.0 - stand) * np.minimum(cost, prior)
        cost = (1.0 - still) * cost + still * repeat
    return np.rint(cost * scale).astype(np.int64)


def shift_min(b: np.ndarray, sc: np.ndarray, big: int = BIG) -> tuple[np.ndarray, np.ndarray]:
    """min over s of ``b[:, j - s] + sc[:, s]`` (j - s >= 0), each sum capped at ``big``
    (out of reach), and the s that gives it (smallest s on ties), for b (P, N) and sc
    (P, K). Also the step of the whole-window DP (``flow.solve_dp_paces``). In place, two
    scratch arrays and none per shift: at the free start of a one-hour route each (P, N)
    array is 16 MB."""
    p, n = b.shape
    best = np.minimum(b + sc[:, :1], big)
    arg = np.zeros((p, n), np.uint8)
    cand = np.empty_like(best)
    better = np.empty((p, n), bool)
    for s in range(1, min(sc.shape[1], n)):
        c, bs, bt = cand[:, s:], best[:, s:], better[:, s:]
        np.add(b[:, :-s], sc[:, s:s + 1], out=c)
        np.minimum(c, big, out=c)
        np.less(c, bs, out=bt)
        np.copyto(bs, c, where=bt)
        np.copyto(arg[:, s:], s, where=bt)
    return best, arg


def window_min(b: np.ndarray, k: int, big: int = BIG) -> tuple[np.ndarray, np.ndarray]:
    """``shift_min`` with free steps: min over ``0 <= s < k`` of ``b[:, j - s]`` (capped at
    ``big``) and the smallest such s, by doubling windows (log k passes instead of k)."""
    p, n = b.shape
    k = max(1, min(int(k), n))
    best, arg = b.copy(), np.zeros((p, n), np.uint8)
    better = np.empty((p, n), bool)

    def merge(w: int) -> None:
        # [j - w + 1, j] u [j - 2w + 1, j - w]; the copies read the old values first
        cand, carg = best[:, :-w].copy(), arg[:, :-w] + np.uint8(w)
        bt = better[:, w:]
        np.less(cand, best[:, w:], out=bt)
        np.copyto(best[:, w:], cand, where=bt)
        np.copyto(arg[:, w:], carg, where=bt)

    w = 1
    while 2 * w <= k:  # windows of width w -> 2w
        merge(w)
        w *= 2
    if w < k:  # two overlapping windows of width w cover [j - k + 1, j]; ties keep the nearer
        merge(k - w)
    return np.minimum(best, big), arg


# bits of ``Pointers.flags``
M_FROM_M, H_FROM_M, JUMP_M, JUMP_H = 1, 2, 4, 8


@dataclass
class Pointers:
    """How each node of one row was reached: the advance ``s`` from the previous row,
    the pace the node took over from, and in ``flags`` whether the node came from a
    matched node (``M_FROM_M`` for the matched node, ``H_FROM_M`` for the hidden one)
    and whether the relocalization cap (or the off-route row, for a hidden node)
    replaced its cost (``JUMP_M``, ``JUMP_H``). Four booleans in one byte: at the free
    start of a one-hour route a row is 9 x 216k nodes and nine rows are kept."""

    s_m: np.ndarray  # (P, N) uint8, advance into the matched node
    s_h: np.ndarray  # (P, N) uint8, advance into the hidden node
    flags: np.ndarray  # (P, N) uint8, the bits above
    pace_m: np.ndarray  # (P, N) uint8: pace whose node this one took over
    pace_h: np.ndarray
    best: tuple[int, int, bool]  # the previous row's cheapest node (pace, column, matched)
    cols: np.ndarray | None = None  # route column of each position, as ``StreamState.cols``
    held: np.ndarray | None = None  # (N,) bool: the position's previous-row node was held

    @staticmethod
    def pack(m_from_m: np.ndarray, h_from_m: np.ndarray, jump_m: np.ndarray | None,
             jump_h: np.ndarray | None) -> np.ndarray:
        """``flags`` from the four (P, N) booleans (None: never)."""
        flags = m_from_m.astype(np.uint8)
        flags |= h_from_m.astype(np.uint8) << 1
        for bit, x in ((JUMP_M, jump_m), (JUMP_H, jump_h)):
            if x is not None:
                flags |= x.astype(np.uint8) * np.uint8(bit)
        return flags

    def add_jump_h(self, take: np.ndarray) -> None:
        """Hidden nodes whose cost the off-route row replaced (a jump when followed back)."""
        self.flags |= take.astype(np.uint8) * np.uint8(JUMP_H)

    def flag(self, bit: int) -> np.ndarray:
        """(P, N) bool of one bit."""
        return (self.flags & bit) != 0

    def index_of(self, column: int) -> int:
        if self.cols is None:
            return int(column)
        return _find(self.cols, column)


@dataclass
class StreamState:
    """Per-node path costs of the newest row (integer, relative to its cheapest node)."""

    m: np.ndarray  # (P, N) int64
    h: np.ndarray  # (P, N) int64
    base: int = 0  # what was taken off to make the costs relative (their absolute level)
    # the route column of each position (-1: a blocker between runs); None = identity,
    # every column held (see ``online.OnlineFlowMatcher``'s candidate columns)
    cols: np.ndarray | None = None

    def column(self, k: int) -> int:
        return int(k) if self.cols is None else int(self.cols[k])

    def best(self) -> tuple[int, int, bool]:
        """Cheapest node (pace, column, matched); on a tie matched beats hidden only when
        strictly cheaper (the graph's rule: ties go to "off route"), then lowest pace and
        column. The column is the route's (not the position in a compact layout)."""
        pm, jm = np.unravel_index(int(np.argmin(self.m)), self.m.shape)
        ph, jh = np.unravel_index(int(np.argmin(self.h)), self.h.shape)
        if self.m[pm, jm] < self.h[ph, jh]:
            return int(pm), self.column(jm), True
        return int(ph), self.column(jh), False

    def index_of(self, column: int) -> int:
        """Position of a route column in this state (-1: not held)."""
        if self.cols is None:
            return int(column) if 0 <= column < self.m.shape[1] else -1
        return _find(self.cols, column)


def first_row(d: np.ndarray, c: np.ndarray, n_paces: int, pace_cost: np.ndarray,
              entry: np.ndarray) -> StreamState:
    """The paper's free start: every node of the first row costs its own node."""
    m = np.broadcast_to(d + entry, (n_paces, d.size)) + pace_cost[:, None]
    h = np.broadcast_to(c, (n_paces, d.size)) + pace_cost[:, None]
    return StreamState(np.array(m, np.int64), np.array(h, np.int64))


def advance(st: StreamState, d: np.ndarray, c: np.ndarray, sc: np.ndarray, switch: int,
            entry: np.ndarray, pace_cost: np.ndarray, pace_switch: np.ndarray | None,
            relocalize: int | None) -> tuple[StreamState, Pointers]:
    """One query row (see the module doc). ``d``, ``c``, ``entry``: integer (N,) costs
    of the new row's matching nodes, hidden nodes and of joining the route at each
    column; ``sc`` (P, K) the motion prior; ``pace_cost`` (P,) this frame's price of
    each pace; ``pace_switch`` (P, P) integer cost of a track at one pace continuing at
    another, None = paces never exchange; ``relocalize`` None = no cap."""
    k = sc.shape[1]
    # in place where a value is used once: at the free start every column is stepped
    # (9 x 216k nodes on a one-hour route) and each (P, N) temporary is 16 MB
    mm, a_mm = shift_min(st.m, sc)
    hh, a_hh = window_min(st.h, k)
    hm = hh + switch
    np.minimum(hm, BIG, out=hm)
    hm += entry[None, :]
    from_m = mm <= hm
    not_from_m = ~from_m
    m, s_m = mm, a_mm  # m = where(from_m, mm, hm), s_m likewise
    np.copyto(m, hm, where=not_from_m)
    np.copyto(s_m, a_hh, where=not_from_m)
    del hm, not_from_m
    m += d[None, :]
    np.minimum(m, BIG, out=m)
    mh, a_mh = window_min(st.m, k)
    mh += switch
    np.minimum(mh, BIG, out=mh)
    h_from_m = mh < hh
    h, s_h = hh, a_hh  # h = where(h_from_m, mh, hh), s_h likewise (s_m has read a_hh)
    np.copyto(h, mh, where=h_from_m)
    np.copyto(s_h, a_mh, where=h_from_m)
    del mh
    h += c[None, :]
    np.minimum(h, BIG, out=h)
    n_p = m.shape[0]
    pace_m = np.broadcast_to(np.arange(n_p, dtype=np.uint8)[:, None], m.shape).copy()
    pace_h = pace_m.copy()
    if pace_switch is not None and n_p > 1:
        m, pace_m = _take_over(m, pace_m, pace_switch)
        h, pace_h = _take_over(h, pace_h, pace_switch)
    m += pace_cost[:, None]
    h += pace_cost[:, None]
    lo = min(int(m.min()), int(h.min()))
    m -= lo
    h -= lo
    jump_m = jump_h = None
    if relocalize is not None:
        jump_m, jump_h = m > relocalize, h > relocalize
        np.minimum(m, relocalize, out=m)
        np.minimum(h, relocalize, out=h)
    flags = Pointers.pack(from_m, h_from_m, jump_m, jump_h)
    return StreamState(m, h, st.base + lo), Pointers(s_m, s_h, flags, pace_m, pace_h, st.best())


def _take_over(x: np.ndarray, src: np.ndarray, switch: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each pace's node may take another pace's cost at the same node plus
    ``switch[from, to]``; returns the costs and, per node, the pace it now continues
    (on a tie a node keeps its own pace, then the lowest pace that gives the cost).
    One pass per pace taken from, over every pace at once: (P, N) memory, not (P, P, N)."""
    out, arg = x.copy(), src.copy()
    cand = np.empty_like(out)
    take = np.empty(out.shape, bool)
    for q in range(x.shape[0]):
        np.add(x[q][None, :], switch[q][:, None], out=cand)
        np.less(cand, out, out=take)
        np.copyto(out, cand, where=take)
        np.copyto(arg, q, where=take, casting="unsafe")
    return out, arg


def backtrace(ptrs: list[Pointers], end: tuple[int, int, bool]) -> list[tuple[int, int, bool]]:
    """Nodes (pace, column, matched) of the path ending at ``end`` in the newest row,
    oldest first, one per row in ``ptrs`` plus the row before the first (so len + 1).
    A node reached through the cap continues from the previous row's cheapest node."""
    out = [end]
    p, j, on = end
    for ptr in reversed(ptrs):
        k = ptr.index_of(j)
        if k < 0 or ptr.flags[p, k] & (JUMP_M if on else JUMP_H):
            p, j, on = ptr.best
            out.append((p, j, on))
            continue
        p = int(ptr.pace_m[p, k] if on else ptr.pace_h[p, k])
        s = int(ptr.s_m[p, k] if on else ptr.s_h[p, k])
        came_on = bool(ptr.flags[p, k] & (M_FROM_M if on else H_FROM_M))
        if ptr.held is not None and not ptr.held[k - s]:
            p, j, on = ptr.best  # came from a column that was not held: a jump
        else:
            j, on = j - s, came_on
        out.append((p, j, on))
    return out[::-1]


def _find(sorted_cols: np.ndarray, column: int) -> int:
    """Position of ``column`` in an array whose non-negative entries are sorted."""
    real = sorted_cols >= 0
    pos = np.flatnonzero(real)
    k = int(np.searchsorted(sorted_cols[pos], column))
    return int(pos[k]) if k < pos.size and sorted_cols[pos[k]] == column else -1
