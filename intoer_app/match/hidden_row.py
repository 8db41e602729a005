"""The off-route (hidden) nodes of the whole route, kept as a step function.

The streaming recursion (``match/stream.py``) gives a hidden node of the new row

    h'[j] = c + min( min_{s < K} h[j - s], min_s m[j - s] + switch )

Far from any matched track only the first term counts, and it is a running minimum over
the K columns behind ``j``: the off-route cost beside the route is flat over long
stretches (every column "off route all along" costs the same), lower where a walker left
the route recently, and that lower stretch grows K - 1 columns a frame, the most a path
may advance. So the hidden row of every column is held as a few constant pieces, and one
frame of the recursion moves each piece's right end K - 1 columns: the exact hidden costs
of columns the sparse matcher does not step (``online.OnlineFlowMatcher``, candidates
"auto"), in work that follows the number of pieces, not the route's length.

One row per pace track, sharing the pieces' starts, and one frame also lets each pace
take over another's cost at the pace-switch price, as ``stream.advance`` does: so these
are the very costs stepping every column gives. Values are integers on the matcher's
relative scale (``stream.StreamState``). The step, the fold and the offer run compiled
where the install built ``match/kernel.py``'s library, with the same pieces out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from intoer_app.match import kernel
from intoer_app.match.stream import BIG, COST


@dataclass(frozen=True)
class HiddenRow:
    """Piece ``i`` covers columns ``starts[i]`` up to ``starts[i + 1]`` (the last up to
    ``n``) at cost ``values[p, i]`` for pace track ``p``; ``starts[0] == 0``."""

    starts: np.ndarray  # (S,) int64, increasing
    values: np.ndarray  # (P, S) COST
    n: int

    @classmethod
    def constant(cls, n: int, values: np.ndarray) -> "HiddenRow":
        """Every column at ``values[p]`` for pace ``p``."""
        return cls(np.zeros(1, np.int64), np.asarray(values, COST).reshape(-1, 1), int(n))

    def piece(self, cols: np.ndarray) -> np.ndarray:
        """The piece each of the columns ``cols`` lies in."""
        return np.maximum(np.searchsorted(self.starts, np.asarray(cols, np.int64), side="right") - 1, 0)

    def at(self, cols: np.ndarray) -> np.ndarray:
        """(P, len(cols)) costs of the columns ``cols`` (any order)."""
        return self.values[:, self.piece(cols)]

    def min(self) -> int:
        return int(self.values.min())

    def cheapest_column(self) -> int:
        return int(self.starts[int(np.argmin(self.values.min(axis=0)))])

    def step(self, k: int, add: np.ndarray, cap: int | None, switch: np.ndarray | None) -> "HiddenRow":
        """One frame: every column takes the cheapest of the ``k`` columns at or behind it
        (per pace), plus ``add[p]`` (the hidden cost and the pace's price, less what the row
        was shifted by), then each pace may take another's cost plus ``switch[from, to]``;
        capped."""
        if kernel.available():
            return HiddenRow(*kernel.hidden_step(self.starts, self.values, self.n, k, add, cap, switch), self.n)
        ends = np.append(self.starts[1:], self.n) + (k - 1)
        x = sorted_union(self.starts, ends[ends < self.n])
        lo, hi = self.piece(np.maximum(x - (k - 1), 0)), self.piece(x)
        v = _range_min(self.values, lo, hi)  # the pieces inside each column's window
        v += np.asarray(add, COST)[:, None]
        if switch is not None and v.shape[0] > 1:
            switch = np.asarray(switch, COST)
            out = v[0][None, :] + switch[0][:, None]
            for q in range(1, v.shape[0]):  # one pass per pace taken from: no (P, P, S) array
                np.minimum(out, v[q][None, :] + switch[q][:, None], out=out)
            v = out
        if cap is not None:
            np.minimum(v, cap, out=v)
        return _merged(x, v, self.n)

    def offer(self, cols: np.ndarray, h: np.ndarray, flags: np.ndarray, jump: int) -> None:
        """Each node of the layout ``cols`` (-1: a blocker, offered nothing) takes this row's
        cost where it is cheaper than ``h`` (P, len(cols)), in place, and gets the ``jump``
        flag (a path from a column not stepped, followed back as a jump)."""
        if kernel.available() and h.flags.c_contiguous and flags.flags.c_contiguous:
            kernel.hidden_offer(self.starts, self.values, cols, h, flags, jump)
            return
        ok = cols >= 0
        piece, blocker = self.piece(np.where(ok, cols, 0)), ~ok
        for p in range(h.shape[0]):  # one pace at a time: a (P, N) temporary of a wide row is large
            hb = self.values[p, piece]
            hb[blocker] = BIG
            take = hb < h[p]
            np.copyto(h[p], hb, where=take)
            flags[p, take] |= np.uint8(jump)

    def fold(self, cols: np.ndarray, values: np.ndarray, where: np.ndarray | None = None) -> "HiddenRow":
        """The row with ``values`` (P, len(cols)) at the sorted columns ``cols`` where they
        are cheaper (only at the columns ``where`` says, None: all; never at a column
        below 0, a layout's blocker)."""
        if kernel.available():
            out = kernel.hidden_fold(self.starts, self.values, self.n, cols, values, where)
            return self if out is None else HiddenRow(*out, self.n)
        cols, values = np.asarray(cols, np.int64), np.asarray(values, COST)
        piece = self.piece(cols)
        lower = np.zeros(cols.size, bool)
        for v, row in zip(values, self.values):  # one pace at a time: (P, N) is large at the free start
            lower |= v < row[piece]
        lower &= cols >= 0  # a layout's blockers
        if where is not None:
            lower &= where
        if not lower.any():
            return self
        c, v = cols[lower], values[:, lower]
        x = sorted_union(self.starts, c, c + 1)
        x = x[x < self.n]
        out = self.at(x)
        j = np.searchsorted(x, c)
        out[:, j] = np.minimum(out[:, j], v)
        return _merged(x, out, self.n)


def sorted_union(*parts: np.ndarray) -> np.ndarray:
    """``np.unique`` of the concatenation of sorted integer arrays: a stable sort merges
    their runs in linear time, where ``np.unique`` hashes (a third of the off-route row's
    time on a one-hour route)."""
    c = np.concatenate(parts)
    c.sort(kind="stable")
    keep = np.empty(c.size, bool)
    keep[:1] = True
    np.not_equal(c[1:], c[:-1], out=keep[1:])
    return c[keep]


def _range_min(values: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(P, X) min of ``values[:, lo[i]..hi[i]]`` (inclusive, lo <= hi): a sparse table of
    minima over 1, 2, 4, ... pieces, so a window over w pieces takes two looks at the
    table instead of w passes."""
    j = np.frexp(hi - lo + 1)[1].astype(np.int64) - 1  # floor(log2(width)), exact for integers
    levels = [values]
    for e in range(1, int(j.max(initial=0)) + 1):
        prev, h = levels[-1], 1 << (e - 1)
        nxt = prev.copy()
        np.minimum(nxt[:, :-h], prev[:, h:], out=nxt[:, :-h])
        levels.append(nxt)
    table = np.stack(levels)  # (J, P, S)
    a = table[j, :, lo]
    b = table[j, :, hi - (1 << j) + 1]
    return np.minimum(a, b).T.copy()


def _merged(x: np.ndarray, v: np.ndarray, n: int) -> HiddenRow:
    """Pieces at sorted starts ``x`` (x[0] == 0), (P, S) values, equal neighbours joined."""
    keep = np.ones(x.size, bool)
    keep[1:] = (v[:, 1:] != v[:, :-1]).any(axis=0)
    return HiddenRow(x[keep].astype(np.int64), v[:, keep].astype(COST), n)
