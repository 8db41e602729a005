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

All costs are integers (``scale`` per distance unit) so that ties break one way, held in
32 bits (``COST``): at the free start of a one-hour route every (P, N) array is 8 MB
instead of 16, and the step reads half the memory. ``BIG`` (out of reach) is 2^29, so a
sum of three capped values still fits; costs are relative to the newest row's cheapest
node, and a node 2^29 above it (5 x 10^5 distance units at ``scale`` 1000, more than
10^5 frames of the worst distance) could never be an answer again.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from intoer_app.match import kernel

COST = np.int32
BIG = 2**29


def expected_steps(paces: np.ndarray, dt: float, spacing: float) -> np.ndarray:
    """Route columns a walker at each pace covers in ``dt`` seconds."""
    return np.asarray(paces, np.float64) * max(dt, 0.0) / spacing


def step_costs(expected: np.ndarray, penalty: float, still: float, scale: int,
               max_step: int, stand: float = 1.0) -> np.ndarray:
    """``COST`` (P, K) motion prior: ``penalty * (|s - e| - min_s |s - e|)`` for advances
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
    return np.rint(cost * scale).astype(COST)


def shift_min(b: np.ndarray, sc: np.ndarray, big: int = BIG) -> tuple[np.ndarray, np.ndarray]:
    """min over s of ``b[:, j - s] + sc[:, s]`` (j - s >= 0), each sum capped at ``big``
    (out of reach), and the s that gives it (smallest s on ties), for b (P, N) and sc
    (P, K). Also the step of the whole-window DP (``flow.solve_dp_paces``). In place, two
    scratch arrays and none per shift: a wide row's (P, N) arrays are large."""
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


BLOCK = 16384  # columns stepped at a time in a wide row (``advance``)
CACHE_LOOKUP_BELOW = 65536  # a pointer row at most this wide keeps its held columns for lookups

# bits of ``Pointers.flags``
M_FROM_M, H_FROM_M, JUMP_M, JUMP_H = 1, 2, 4, 8


@dataclass
class Pointers:
    """How each node of one row was reached: the advance ``s`` from the previous row,
    the pace the node took over from, and in ``flags`` whether the node came from a
    matched node (``M_FROM_M`` for the matched node, ``H_FROM_M`` for the hidden one)
    and whether the relocalization cap (or the off-route row, for a hidden node)
    replaced its cost (``JUMP_M``, ``JUMP_H``). Four booleans in one byte and two paces
    in another: at the free start of a one-hour route a row is 9 x 216k nodes and nine
    rows are kept."""

    s_m: np.ndarray  # (P, N) uint8, advance into the matched node
    s_h: np.ndarray  # (P, N) uint8, advance into the hidden node
    flags: np.ndarray  # (P, N) uint8, the bits above
    paces: np.ndarray  # (P, N) uint8: the pace whose node this one took over, matched
    # node in the low 4 bits, hidden node in the high 4 (``FlowParams``: at most 16 paces)
    best: tuple[int, int, bool]  # the previous row's cheapest node (pace, column, matched)
    cols: np.ndarray | None = None  # route column of each position, as ``StreamState.cols``
    held: np.ndarray | None = None  # (N,) bool: the position's previous-row node was held
    # (N,) int32: the row of the (P, N') arrays holding each position (-1: none), after
    # ``kept``; None = one row per position
    slot: np.ndarray | None = None
    _held_cols: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False, compare=False)

    def kept(self, keep: np.ndarray) -> "Pointers":
        """The pointers of the positions ``keep`` only. Once a row is pruned
        (``online.OnlineFlowMatcher._prune``) a later backtrace enters it only at a
        held position, so the rest are never read; at the free start of a one-hour
        route the rows kept for the recent path are the matcher's largest arrays."""
        at = np.flatnonzero(keep)
        slot = np.full(keep.size, -1, np.int32)
        slot[at] = np.arange(at.size, dtype=np.int32)
        return self.compacted(tuple(a.take(at, axis=1) for a in (self.s_m, self.s_h, self.flags, self.paces)), slot)

    def compacted(self, arrays: tuple[np.ndarray, ...], slot: np.ndarray) -> "Pointers":
        """These pointers with the kept positions' (s_m, s_h, flags, paces) ``arrays`` and
        ``slot`` (``kept``'s, or the compiled prune's); the layout's lookup is kept."""
        if self.slot is not None:
            raise ValueError("Pointers.kept applies once, to a row laid out by position")
        return Pointers(*arrays, self.best, self.cols, self.held, slot, self._held_cols)

    def flag(self, bit: int) -> np.ndarray:
        """(P, N) bool of one bit."""
        return (self.flags & bit) != 0

    def index_of(self, column: int) -> int:
        if self.cols is None:
            return int(column)
        if self.cols.size > CACHE_LOOKUP_BELOW:  # the free start's rows: no copy kept
            return _position_of(_held_positions(self.cols), column)
        if self._held_cols is None:  # a row is looked up by the next nine backtraces
            self._held_cols = _held_positions(self.cols)
        return _position_of(self._held_cols, column)


@dataclass
class StreamState:
    """Per-node path costs of the newest row (integer, relative to its cheapest node)."""

    m: np.ndarray  # (P, N) COST
    h: np.ndarray  # (P, N) COST
    base: int = 0  # what was taken off to make the costs relative (their absolute level)
    # the route column of each position (-1: a blocker between runs); None = identity,
    # every column held (see ``online.OnlineFlowMatcher``'s candidate columns)
    cols: np.ndarray | None = None
    # best()'s answer, once asked: the answer reads it, and the next step again (as where
    # its row came from) when nothing was let go in between
    _best: tuple[int, int, bool] | None = field(default=None, repr=False, compare=False)

    def column(self, k: int) -> int:
        return int(k) if self.cols is None else int(self.cols[k])

    def taken(self, at: np.ndarray) -> "StreamState":
        """The state at the positions ``at`` of its layout only (``take`` by index: 2.5x
        faster than a boolean mask on axis 1)."""
        return StreamState(self.m.take(at, axis=1), self.h.take(at, axis=1), self.base, self.cols[at])

    def best(self) -> tuple[int, int, bool]:
        """Cheapest node (pace, column, matched); on a tie matched beats hidden only when
        strictly cheaper (the graph's rule: ties go to "off route"), then lowest pace and
        column. The column is the route's (not the position in a compact layout). The
        costs must not change once it is asked (a step makes a new state)."""
        if self._best is None:
            pm, jm = np.unravel_index(int(np.argmin(self.m)), self.m.shape)
            ph, jh = np.unravel_index(int(np.argmin(self.h)), self.h.shape)
            if self.m[pm, jm] < self.h[ph, jh]:
                self._best = int(pm), self.column(jm), True
            else:
                self._best = int(ph), self.column(jh), False
        return self._best

    def index_of(self, column: int) -> int:
        """Position of a route column in this state (-1: not held)."""
        if self.cols is None:
            return int(column) if 0 <= column < self.m.shape[1] else -1
        return _position_of(_held_positions(self.cols), column)


def first_row(d: np.ndarray, c: np.ndarray, n_paces: int, pace_cost: np.ndarray,
              entry: np.ndarray) -> StreamState:
    """The paper's free start: every node of the first row costs its own node."""
    m, h = np.empty((n_paces, d.size), COST), np.empty((n_paces, d.size), COST)
    np.add(np.asarray(d, COST) + np.asarray(entry, COST), np.asarray(pace_cost, COST)[:, None], out=m)
    np.add(np.asarray(c, COST), np.asarray(pace_cost, COST)[:, None], out=h)
    return StreamState(m, h)


def advance(st: StreamState, d: np.ndarray, c: np.ndarray, sc: np.ndarray, switch: int,
            entry: np.ndarray, pace_cost: np.ndarray, pace_switch: np.ndarray | None,
            relocalize: int | None, block: int = BLOCK) -> tuple[StreamState, Pointers]:
    """One query row (see the module doc). ``d``, ``c``, ``entry``: integer (N,) costs
    of the new row's matching nodes, hidden nodes and of joining the route at each
    column; ``sc`` (P, K) the motion prior; ``pace_cost`` (P,) this frame's price of
    each pace; ``pace_switch`` (P, P) integer cost of a track at one pace continuing at
    another, None = paces never exchange; ``relocalize`` None = no cap.

    A node of the new row depends on the K columns at or behind it only, so a wide row
    is stepped ``block`` columns at a time, each with the K - 1 columns before it, and
    written over ``st``'s own arrays (``st`` is consumed): at the free start of a
    one-hour route every column is stepped (9 x 216k nodes), and the step then holds
    one row of costs and a block's temporaries instead of two rows and a dozen. The
    compiled step (``match/kernel.py``, where the install built it) does the same
    arithmetic over the whole row in place, with the same answers."""
    d, c, entry, sc, pace_cost = (np.asarray(d, COST), np.asarray(c, COST), np.asarray(entry, COST),
                                  np.asarray(sc, COST), np.asarray(pace_cost, COST))
    n_p, n = st.m.shape
    k = sc.shape[1]
    came_from = st.best()
    if kernel.available():  # in place, one pass, no temporaries: no blocks needed
        m, h, s_m, s_h, flags, paces = kernel.step_columns(st.m, st.h, d, c, sc, switch, entry, pace_cost,
                                                           pace_switch)
    elif n <= block:
        m, h, s_m, s_h, flags, paces = _step_columns(st.m, st.h, d, c, sc, switch, entry, pace_cost,
                                                     pace_switch)
    else:
        m, h = st.m, st.h
        s_m, s_h, flags, paces = (np.empty((n_p, n), np.uint8) for _ in range(4))
        behind_m = behind_h = np.zeros((n_p, 0), COST)  # the old columns before the block
        for a in range(0, n, block):
            b = min(a + block, n)
            old_m, old_h = np.concatenate([behind_m, m[:, a:b]], 1), np.concatenate([behind_h, h[:, a:b]], 1)
            a0 = a - behind_m.shape[1]
            part = _step_columns(old_m, old_h, d[a0:b], c[a0:b], sc, switch, entry[a0:b], pace_cost, pace_switch)
            tail = max(old_m.shape[1] - (k - 1), 0)
            behind_m, behind_h = old_m[:, tail:], old_h[:, tail:]
            for out, x in zip((m, h, s_m, s_h, flags, paces), part):
                out[:, a:b] = x[:, a - a0:]
    lo = settle(m, h, flags, relocalize)
    return StreamState(m, h, st.base + lo), Pointers(s_m, s_h, flags, paces, came_from)


def settle(m: np.ndarray, h: np.ndarray, flags: np.ndarray, relocalize: int | None) -> int:
    """The new row made relative to its cheapest node, in place (returns what was taken
    off), then every node above ``relocalize`` (None: no cap) set to it and flagged
    (``JUMP_M``, ``JUMP_H``): such a node's path is "found again" rather than followed."""
    if kernel.available() and kernel.int_rows(m, h) and flags.flags.c_contiguous:
        return kernel.settle(m, h, flags, relocalize)
    lo = min(int(m.min()), int(h.min())) if m.size else 0
    m -= lo
    h -= lo
    if relocalize is not None:
        over = np.empty(m.shape, bool)
        for x, bit in ((m, JUMP_M), (h, JUMP_H)):
            np.greater(x, relocalize, out=over)
            # |= bit where over, as whole-row arithmetic (a boolean-mask assignment took
            # 0.7 ms on a 9 x 12,000 row)
            np.bitwise_or(flags, over.view(np.uint8) * np.uint8(bit), out=flags)
            np.minimum(x, relocalize, out=x)
    return lo


def _step_columns(m0: np.ndarray, h0: np.ndarray, d: np.ndarray, c: np.ndarray, sc: np.ndarray,
                  switch: int, entry: np.ndarray, pace_cost: np.ndarray,
                  pace_switch: np.ndarray | None) -> tuple[np.ndarray, ...]:
    """The recursion over consecutive columns (the first K - 1 see less of the row behind
    them than the whole row would give): costs before they are made relative, the
    advances, the ``M_FROM_M`` / ``H_FROM_M`` flags and the paces taken over (packed as
    ``Pointers.paces``)."""
    k = sc.shape[1]
    # in place where a value is used once: each (P, N) temporary of a wide row is large
    mm, a_mm = shift_min(m0, sc)
    hh, a_hh = window_min(h0, k)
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
    mh, a_mh = window_min(m0, k)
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
    flags = from_m.view(np.uint8) | (h_from_m.view(np.uint8) << 1)
    return m, h, s_m, s_h, flags, pace_m | (pace_h << 4)


def _take_over(x: np.ndarray, src: np.ndarray, switch: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each pace's node may take another pace's cost at the same node plus
    ``switch[from, to]``; returns the costs and, per node, the pace it now continues
    (on a tie a node keeps its own pace, then the lowest pace that gives the cost).
    One pass per pace taken from, over every pace at once: (P, N) memory, not (P, P, N)."""
    out, arg = x.copy(), src.copy()
    switch = np.asarray(switch, x.dtype)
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
        r = k if ptr.slot is None or k < 0 else int(ptr.slot[k])
        if r < 0 or ptr.flags[p, r] & (JUMP_M if on else JUMP_H):
            p, j, on = ptr.best
            out.append((p, j, on))
            continue
        p = int(ptr.paces[p, r] & 15 if on else ptr.paces[p, r] >> 4)
        s = int(ptr.s_m[p, r] if on else ptr.s_h[p, r])
        came_on = bool(ptr.flags[p, r] & (M_FROM_M if on else H_FROM_M))
        if ptr.held is not None and not ptr.held[k - s]:
            p, j, on = ptr.best  # came from a column that was not held: a jump
        else:
            j, on = j - s, came_on
        out.append((p, j, on))
    return out[::-1]


def _held_positions(cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The positions of a layout's route columns (its non-negative entries, which are
    sorted) and those columns."""
    pos = np.flatnonzero(cols >= 0)
    return pos, cols[pos]


def _position_of(held: tuple[np.ndarray, np.ndarray], column: int) -> int:
    """Position of ``column`` in a layout, from ``_held_positions`` (-1: not held)."""
    pos, cols = held
    k = int(np.searchsorted(cols, column))
    return int(pos[k]) if k < cols.size and cols[k] == column else -1
