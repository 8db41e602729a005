"""Bounded work a frame on a route that repeats itself: the beam of held tracks.

The restricted step (``online.OnlineFlowMatcher``, candidates "auto") carries on every
matched track cheaper than joining the route from the off-route node beside it, however
far above the cheapest it is. Where the route passes many places that look alike, that
is many tracks, and each frame's cosines, step, off-route row and prune grow with them.
Counting as separate the stretches a step cannot join (``reach`` apart: 32 route frames
at the shipped settings), the bench's 100k-frame route (tiled from the 1,771 Nordland
summer frames, so every place is there 56 times) holds 97 at the median frame, 595 at
the 95th percentile and 845 at most; its 10k-frame route 25, 62 and 83; the real
1,771-frame Nordland route, winter walked on summer frame for frame, 1, 11 and 19; the
two Nordland pairs of docs/accuracy.md, through the product path, up to 75 (2026-12-15).

The beam carries on the first ``FlowParams.beam`` stretches of two rankings: by their
cheapest matched node (the tracks that may be the next answer), and by how far their
matched nodes beat the off-route node beside them (what the prune's own test values: a
track well worth its place though far above the cheapest); and every stretch at the
route's start while a walk heading for it may join there (``route_entry.py``). Either
ranking alone changed an answer the unbounded matcher gives (2026-12-15, beam 32): by
the cheapest node, the Nordland pair with the route's first third removed lost the
true track while it entered the route at its start (14 frames, two of them a wrong
position; F1 0.955 -> 0.949); by the margin, the whole Nordland pair fell 0.991 ->
0.990. With both, neither pair changed at 32, 16, 8 or 4.

What the beam drops is only matched nodes: the off-route costs of their columns live on
in the off-route row (``hidden_row.py``), and a dropped place the index proposes again
is stepped again, joining from the off-route node beside it. The answer and its margins
are read from the whole row before the beam applies; the position margin's cheapest
rival (a node more than twice the 19 columns of the k + 1 children from the answer)
lies in the answer's own stretch or in the next cheapest one, and both are kept, so the
next frame's margins start from the same rivals. What exactness gives up: a dropped
track that would have become the cheapest later starts again from the off-route node,
a switch cost dearer.
"""

from __future__ import annotations

import numpy as np


def beam_keep(cols: np.ndarray, m: np.ndarray, h: np.ndarray, reach: int, limit: int,
              protect: int) -> np.ndarray | None:
    """Positions of the held layout ``cols`` (sorted route columns; matched and off-route
    costs ``m``, ``h`` (P, N)) to carry on, or None for all of them. A stretch is a run of
    columns less than ``reach`` apart (what one step joins: ``online.spans_layout``).
    Kept (0 ``limit``: every stretch): the ``limit`` stretches with the cheapest matched
    node, the ``limit`` whose matched nodes beat the off-route node beside them by the
    most (ties to the earlier stretch), and every stretch that begins below column
    ``protect``."""
    if limit <= 0 or cols.size == 0:
        return None
    breaks = np.flatnonzero(np.diff(cols) >= reach) + 1
    if breaks.size < limit:
        return None
    starts = np.concatenate([np.zeros(1, np.int64), breaks])
    cheapest, margin = m[0].copy(), m[0] - h[0]  # costs at most BIG = 2**29: the difference fits int32
    for p in range(1, m.shape[0]):  # one pace at a time: no (P, N) temporary at the free start
        np.minimum(cheapest, m[p], out=cheapest)
        np.minimum(margin, m[p] - h[p], out=margin)
    keep = np.zeros(starts.size, bool)
    for score in (cheapest, margin):
        keep[np.lexsort((starts, np.minimum.reduceat(score, starts)))[:limit]] = True
    keep |= cols[starts] < protect
    if keep.all():
        return None
    return np.flatnonzero(np.repeat(keep, np.diff(np.append(starts, cols.size))))
