"""The route's own time axis: stretches that were walked but not recorded.

The graph's motion prior counts route *columns* per query frame, which is only right
when consecutive route frames are equally far apart. A recording is not always like
that: the camera dropped out for half a minute, dark frames were refused, the helper
paused, or a part was cut out of the route. Between two such frames the walker covers
ground that has no pictures, and a graph that treats them as neighbours lets a path step
across the hole in one frame -- onto look-alike frames further on, while the walker is
really still in the unrecorded part (on Gardens Point with 40 frames cut out, the flow
followed frames past the cut for 20 frames).

So every gap in the recording's timestamps becomes as many *unrecorded columns* as frames
would have been taken there at the recording's usual spacing (at most a minute's worth). They cost the hidden cost
``c`` (no evidence either way, exactly what "off route" costs) and keep the motion prior,
so a path crosses them at the walker's pace, and a frame whose best explanation lies in
one is answered "off route": there is nothing recorded to say where it is.
"""

from __future__ import annotations

import numpy as np

GAP_FACTOR = 1.5  # a step this many times the usual spacing has frames missing in it
# A hole is filled with at most this much walking: a longer one is more likely a pause
# (the helper stood still while the camera was away) than a minute of unrecorded route,
# and every filled column is one the walker later crosses as "off route".
MAX_FILL_S = 60.0
NO_NODE = 10.0  # a cost no path pays (distances are <= 2)


def usual_spacing(timestamps) -> float | None:
    """Median step between consecutive recording times that moved forward (the
    recording's usual frame spacing), None when no step did."""
    if timestamps is None:
        return None
    dt = np.diff(np.asarray(timestamps, np.float64))
    dt = dt[dt > 0]
    return float(np.median(dt)) if dt.size else None


class RouteAxis:
    """Maps the graph's columns to route frames (``-1`` = unrecorded)."""

    def __init__(self, n_frames: int, timestamps: np.ndarray | None = None,
                 gap_factor: float = GAP_FACTOR, max_fill_s: float = MAX_FILL_S) -> None:
        self.frame_of = self._columns(n_frames, timestamps, gap_factor, max_fill_s)
        self.real = self.frame_of >= 0
        self.has_gaps = not bool(self.real.all())
        # for ``offline.confidence_from_dp``: None when every column is a recorded frame
        self.recorded = self.real if self.has_gaps else None

    @staticmethod
    def _columns(n: int, timestamps: np.ndarray | None, gap_factor: float, max_fill_s: float) -> np.ndarray:
        ident = np.arange(n, dtype=np.int64)
        if timestamps is None or n < 3:
            return ident
        ts = np.asarray(timestamps, np.float64)
        if ts.shape != (n,) or not np.all(np.isfinite(ts)):
            return ident
        dt = np.diff(ts)
        if np.count_nonzero(dt > 0) < 2 or np.any(dt < 0):
            return ident  # no usable clock (all equal, or not in order)
        usual = usual_spacing(ts)
        fill = np.where(dt >= gap_factor * usual, np.rint(dt / usual) - 1, 0)
        fill = np.clip(fill, 0, round(max_fill_s / usual)).astype(np.int64)
        if not fill.any():
            return ident
        out = np.full(n + int(fill.sum()), -1, np.int64)
        out[np.arange(n) + np.concatenate([[0], np.cumsum(fill)])] = ident
        return out

    def expand(self, cost: np.ndarray, hidden_cost: float) -> np.ndarray:
        """Cost rows over route frames -> rows over the graph's columns."""
        if not self.has_gaps:
            return cost
        out = np.full(cost.shape[:-1] + self.frame_of.shape, hidden_cost, dtype=cost.dtype)
        out[..., self.real] = cost
        return out

    def hidden_costs(self, hidden_cost: float) -> float | np.ndarray:
        """Per-column hidden cost: no hidden node inside a gap (its columns are crossed
        through their own nodes, at the walker's pace, never skipped)."""
        if not self.has_gaps:
            return hidden_cost
        return np.where(self.real, hidden_cost, NO_NODE)

    def route_index(self, column: int, matched: bool) -> int | None:
        """The answer for a path node: a route frame, or None (off route / unrecorded)."""
        return int(self.frame_of[column]) if matched and self.real[column] else None
