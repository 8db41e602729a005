"""Online matching: the paper's graph over a sliding window of the last W query frames.

Each new frame adds a row of distances (``d = 1 - cos`` against every route frame, the
query standardized with running statistics); the window graph (W = 30 by default,
about 30 s of walking at 1 frame/s) is solved once per pace hypothesis
(``FlowParams.paces``) and the *last* row's node of the cheapest solution is the answer
for that frame (route index when it went through a matching node,
``None`` = off route when through a hidden node). Only frames up to the current one are
used, so a live walk and a replay give the same answers.

Three things the paper's sliding window does not do (each can be switched off):
- the window remembers: when it slides, its new first row starts from what the previous
  window said about that frame (``window_memory``, ``FlowParams.window_memory``), not
  from a free start where every route frame is equally likely;
- the route has a time axis: gaps in the recording become unrecorded columns
  (``match/route_axis.py``), crossed at walking pace and answered "off route";
- a walk that has shown it began away from the route is expected to enter it at its
  start (``match/route_entry.py``, ``FlowParams.entry_prior``).
The answer also carries the window solution for the newest frames
(``MatchResult.recent``): a departure or a rejoining shows up there several frames back.

Confidence: the same graph also gives, by dynamic programming, the cheapest path ending
in each node of the last row. Two margins (in distance units, ``d = 1 - cos``) say how
much the answer would have to be wrong by:
- state margin: cheapest path ending "off route" minus cheapest ending "matched"
  (or the reverse for an off-route answer);
- position margin (matched answers only): cheapest path ending matched at a route frame
  more than ``2 k`` frames from the answer, minus the answer's path.
``confidence = 1 - exp(-min(margins) / tau)`` with tau = ``CONF_TAU`` distance units, so
0 means "a tie" and about 0.95 a margin of 3 tau (0.6: three frames of clear evidence).
"""

from __future__ import annotations

from collections import deque

import numpy as np

from intoer_app.match.base import check_query, check_route
from intoer_app.match.flow import DPResult, FlowPath, solve_dp_paces, solve_ortools
from intoer_app.match.hidden_cost import auto_hidden_cost
from intoer_app.match.params import FlowParams
from intoer_app.match.result import MatchResult
from intoer_app.match.route_axis import RouteAxis
from intoer_app.match.route_entry import RouteEntry
from intoer_app.match.similarity import RunningStandardizer, discount_evidence, novelty, standardize

CONF_TAU = 0.2
RECENT_ROWS = 10  # rows of the window solution reported in MatchResult.recent


def resolve_hidden_cost(params: FlowParams, route_z: np.ndarray) -> float:
    """The fixed ``c`` if given, else the route-derived one."""
    return auto_hidden_cost(route_z) if params.c == "auto" else float(params.c)


def prepare_flow_route(route_desc: np.ndarray, route_mean: np.ndarray, route_std: np.ndarray,
                       params: FlowParams, route_times: np.ndarray | None = None,
                       ) -> tuple[np.ndarray, float, RouteAxis, float | np.ndarray]:
    """What every flow matcher starts from: the standardized route, its hidden cost, its
    time axis (``params.fill_gaps``) and the graph's per-column hidden costs."""
    r = check_route(route_desc, route_mean, route_std)
    route_z = standardize(r, route_mean, route_std)
    c = resolve_hidden_cost(params, route_z)
    axis = RouteAxis(len(route_z), route_times if params.fill_gaps else None)
    return route_z, c, axis, axis.hidden_costs(c)


def confidence_from_dp(dp: DPResult, column: int, matched: bool, k_plus_1: int, scale: int,
                       real: np.ndarray | None = None) -> float:
    """See the module doc; ``dp`` is the window's DP, the answer is (column, matched).
    ``real``: columns that are recorded route frames (``RouteAxis``); a path ending in an
    unrecorded column counts as "off route"."""
    bm, bh = dp.best_m[-1].astype(np.float64), dp.best_h[-1].astype(np.float64)
    if real is not None and not real.all():
        bh = np.concatenate([bh, bm[~real]])
        bm = np.where(real, bm, np.inf)
        matched = matched and bool(real[column])
    cm, ch = bm.min(), bh.min()
    if not matched:
        margin = cm - ch
    else:
        margin = ch - cm
        far = np.abs(np.arange(bm.size) - column) > 2 * (k_plus_1 - 1)
        far &= np.isfinite(bm)
        if far.any():
            margin = min(margin, bm[far].min() - bm[column])
    margin = max(margin, 0.0) / scale
    return float(1.0 - np.exp(-margin / CONF_TAU))


def pace_offsets(p: FlowParams) -> list[int]:
    """Integer prior cost of explaining a window at each pace hypothesis."""
    return [0 if v == 1.0 else int(round(p.pace_prior * p.scale)) for v in p.paces]


def solve_window(cost: np.ndarray, c: float | np.ndarray, p: FlowParams,
                 start: tuple[np.ndarray, np.ndarray] | None = None,
                 novelty: np.ndarray | None = None, entry: np.ndarray | None = None,
                 ) -> tuple[DPResult | None, FlowPath]:
    """Solve one graph under every pace hypothesis; the cheapest path wins. Returns the
    combined DP tables (None when f > 1, where the DP does not apply) and the path, from
    OR-Tools or the DP per ``p.solver``. ``start``: see ``solve_dp_paces``; ``novelty``:
    per row, see ``FlowParams.step_costs``; ``entry``: per column, the extra cost (distance
    units) of joining the route there (``route_entry.RouteEntry.costs``)."""
    dp = None
    offsets = pace_offsets(p)
    steps = p.step_costs(novelty)
    join = None if entry is None else np.rint(np.asarray(entry) * p.scale).astype(np.int64)
    if p.f == 1:
        dp = solve_dp_paces(cost, c, p.k_plus_1, p.scale, steps, p.switch_cost, offsets, start, join)
    if p.solver == "ortools":
        paths = [solve_ortools(cost, c, p.k_plus_1, p.f, p.scale, sc, p.switch_cost,
                               None if start is None else (start[0][i], start[1][i]), join)
                 for i, sc in enumerate(steps)]
        if start is not None:
            offsets = [0] * len(paths)  # the seeds hold the pace prior already
        return dp, paths[int(np.argmin([q.cost + o for q, o in zip(paths, offsets)]))]
    return dp, dp.path  # type: ignore[union-attr]


def window_memory(arrival: tuple[np.ndarray, np.ndarray] | None,
                  p: FlowParams) -> tuple[np.ndarray, np.ndarray] | None:
    """Seeds for a slid window's first row from what the previous window said about it.

    Each pace hypothesis keeps its own track from window to window: a hypothesis other
    than the recording's pace pays its prior spread over the window (``pace_prior /
    window`` per frame, what one free-start window charged), and may take over from
    the cheapest track at ``pace_switch_cost``. All seeds are relative to the cheapest
    node and capped at ``window_memory``: any place can still be reached at that price
    (relocalization). None = the paper's free start."""
    if arrival is None or p.window_memory <= 0:
        return None
    off = np.asarray(pace_offsets(p), np.int64)[:, None]
    per_frame = off // max(p.window, 1)
    switch = np.where(off > 0, int(round(p.pace_switch_cost * p.scale)), 0)
    am, ah = arrival
    am = np.minimum(am + per_frame, am.min(axis=0)[None] + switch)
    ah = np.minimum(ah + per_frame, ah.min(axis=0)[None] + switch)
    lo = min(int(am.min()), int(ah.min()))
    cap = int(round(p.window_memory * p.scale))
    return np.minimum(am - lo, cap), np.minimum(ah - lo, cap)


class OnlineFlowMatcher:
    """Sliding-window flow matcher (see the module doc)."""

    def __init__(self, route_desc: np.ndarray, route_mean: np.ndarray, route_std: np.ndarray,
                 params: FlowParams | None = None, route_times: np.ndarray | None = None):
        self.params = params or FlowParams()
        self.route_z, self.c, self.axis, self._hidden = prepare_flow_route(
            route_desc, route_mean, route_std, self.params, route_times)
        self._std = RunningStandardizer(route_mean, route_std, self.params.prior_frames)
        self._rows: deque[np.ndarray] = deque(maxlen=self.params.window)
        self._novelty: deque[float] = deque(maxlen=self.params.window)  # per row
        self._t = 0
        self._start: tuple[np.ndarray, np.ndarray] | None = None  # seeds of the first row
        self._arrival: tuple[np.ndarray, np.ndarray] | None = None  # last solve's row 1
        self._prev_z: np.ndarray | None = None  # the previous query frame (novelty)
        p = self.params
        self._entry = RouteEntry(p.entry_prior, p.entry_free, p.entry_after, p.window)

    def reset(self) -> None:
        """Forget the window (after a camera gap): the position is found again from new
        frames only. The query's running statistics are the walk's and are kept, and so
        is what the walk said about where it entered the route (a gap does not move the
        walker back to the start)."""
        self._rows.clear()
        self._novelty.clear()
        self._start = self._arrival = self._prev_z = None

    def push(self, desc: np.ndarray, timestamp: float = 0.0) -> MatchResult:
        p = self.params
        z = self._std.push(check_query(desc, self.route_z.shape[1]))
        sim = self.route_z @ z
        row = np.clip(1.0 - sim, 0.0, 2.0).astype(np.float32)
        new = novelty(self._prev_z, z, p.still_cosine)
        row = discount_evidence(row, self.c, new)
        self._prev_z = z
        if len(self._rows) == self._rows.maxlen:  # the window slides: row 1 becomes row 0
            self._start = window_memory(self._arrival, p)
        self._rows.append(self.axis.expand(row, self.c))
        self._novelty.append(new)
        cost = np.stack(self._rows)
        dp, path = solve_window(cost, self._hidden, p, self._start, np.asarray(self._novelty),
                                self._entry.costs(cost.shape[1]))
        self._arrival = dp.arrival if dp is not None else None
        col, on = int(path.columns[-1]), bool(path.matched[-1])
        conf = confidence_from_dp(dp, col, on, p.k_plus_1, p.scale, self.axis.recorded) \
            if dp is not None else float(on)
        j = self.axis.route_index(col, on)
        self._entry.observe(j is not None, conf)
        if j is not None and conf < p.min_confidence:
            j = None
        tail = range(max(0, len(path.columns) - RECENT_ROWS), len(path.columns) - 1)
        recent = tuple(self.axis.route_index(int(path.columns[i]), bool(path.matched[i])) for i in tail)
        res = MatchResult(
            query_index=self._t,
            route_index=j,
            confidence=conf,
            similarity=float(sim[self.axis.frame_of[col]]) if self.axis.real[col] else 0.0,
            best_index=int(np.argmax(sim)),
            timestamp=float(timestamp),
            recent=recent + (j,),
        )
        self._t += 1
        return res

    def run(self, descs: np.ndarray) -> list[MatchResult]:
        return [self.push(x) for x in np.asarray(descs, np.float32)]
