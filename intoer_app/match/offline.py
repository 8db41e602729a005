"""Offline matching as in the paper: the whole query sequence in one graph.

Every answer may use the whole walk, past and future, so this is for evaluating a
recorded session, not for a live walk. ``push`` buffers frames and answers with the last
row of the graph over all frames so far (a growing window); ``run`` solves one graph
over the whole sequence and, unlike the causal matchers, its answer for a frame can
differ from what ``push`` said at the time.
"""

from __future__ import annotations

import numpy as np

from intoer_app.match.base import check_query, check_route
from intoer_app.match.flow import DPResult, FlowPath, solve_dp_paces, solve_ortools
from intoer_app.match.hidden_cost import far_cosine_spread, far_gap
from intoer_app.match.online import confidence_from_margins
from intoer_app.match.params import FlowParams
from intoer_app.match.result import MatchResult
from intoer_app.match.route_axis import RouteAxis
from intoer_app.match.similarity import (
    RunningStandardizer,
    cosine_distance,
    discount_evidence,
    novelty_weights,
    standardize,
)


def resolve_hidden_cost(params: FlowParams, route_z: np.ndarray, route_times: np.ndarray | None = None) -> float:
    """The fixed ``c`` if given, else the route-derived one (``FlowParams.hidden_cost``;
    the route's spread measured only when it is needed, over frames ``far_gap`` apart)."""
    return params.hidden_cost(far_cosine_spread(route_z, far_gap(route_times)) if params.c == "auto" else None)


def prepare_flow_route(route_desc: np.ndarray, route_mean: np.ndarray, route_std: np.ndarray,
                       params: FlowParams, route_times: np.ndarray | None = None,
                       ) -> tuple[np.ndarray, float, RouteAxis, float | np.ndarray]:
    """What every flow matcher starts from: the standardized route, its hidden cost, its
    time axis (``params.fill_gaps``) and the graph's per-column hidden costs."""
    r = check_route(route_desc, route_mean, route_std)
    route_z = standardize(r, route_mean, route_std)
    c = resolve_hidden_cost(params, route_z, route_times)
    axis = RouteAxis(len(route_z), route_times if params.fill_gaps else None, params.gap_factor,
                     params.max_fill_s)
    return route_z, c, axis, axis.hidden_costs(c)


def confidence_from_dp(dp: DPResult, column: int, matched: bool, k_plus_1: int, scale: int,
                       real: np.ndarray | None = None) -> float:
    """The online module doc's margins; ``dp`` is the window's DP, the answer is (column, matched).
    ``real``: columns that are recorded route frames (``RouteAxis``); a path ending in an
    unrecorded column counts as "off route"."""
    return confidence_from_margins(dp.best_m[-1], dp.best_h[-1], column, matched, k_plus_1, scale,
                                   FlowParams.confidence_tau, real)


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


class OfflineFlowMatcher:
    """The paper's offline matching (evaluation only; see the module doc)."""

    def __init__(self, route_desc: np.ndarray, route_mean: np.ndarray, route_std: np.ndarray,
                 params: FlowParams | None = None, route_times: np.ndarray | None = None):
        self.params = params or FlowParams()
        self.route_z, self.c, self.axis, self._hidden = prepare_flow_route(
            route_desc, route_mean, route_std, self.params, route_times)
        self._mean, self._stdv = route_mean, route_std
        self._std = RunningStandardizer(route_mean, route_std, self.params.prior_frames)
        self._z: list[np.ndarray] = []

    def _solve(self, qz: np.ndarray):
        cost = cosine_distance(qz, self.route_z)
        new = novelty_weights(qz, self.params.still_cosine)
        seen = discount_evidence(cost, self.c, new)
        dp, path = solve_window(self.axis.expand(seen, self.c), self._hidden, self.params, None, new)
        return cost, dp, path

    def _answer(self, cost: np.ndarray, i: int, column: int, matched: bool) -> tuple[int | None, float]:
        """(route index or None, similarity of the chosen pair) for row ``i``."""
        j = self.axis.route_index(column, matched)
        frame = int(self.axis.frame_of[column])
        return j, float(1 - cost[i, frame]) if frame >= 0 else 0.0

    def push(self, desc: np.ndarray, timestamp: float = 0.0, motion=None) -> MatchResult:
        p = self.params
        self._z.append(self._std.push(check_query(desc, self.route_z.shape[1])))
        cost, dp, path = self._solve(np.stack(self._z))
        col, on = int(path.columns[-1]), bool(path.matched[-1])
        conf = confidence_from_dp(dp, col, on, p.k_plus_1, p.scale, self.axis.recorded) \
            if dp is not None else float(on)
        j, sim = self._answer(cost, -1, col, on)
        return MatchResult(len(self._z) - 1, j, conf, sim, int(np.argmin(cost[-1])), float(timestamp))

    def run(self, descs: np.ndarray) -> list[MatchResult]:
        """One graph over the whole sequence (standardized causally, as online)."""
        st = RunningStandardizer(self._mean, self._stdv, self.params.prior_frames)
        d = self.route_z.shape[1]
        qz = np.stack([st.push(check_query(x, d)) for x in np.asarray(descs, np.float32)])
        cost, _, path = self._solve(qz)
        out = []
        for i, (col, on) in enumerate(path.rows()):
            j, sim = self._answer(cost, i, col, on)
            out.append(MatchResult(i, j, 1.0 if j is not None else 0.0, sim, int(np.argmin(cost[i]))))
        return out
