"""Offline matching as in the paper: the whole query sequence in one graph.

Every answer may use the whole walk, past and future, so this is for evaluating a
recorded session, not for a live walk. ``push`` buffers frames and answers with the last
row of the graph over all frames so far (a growing window); ``run`` solves one graph
over the whole sequence and, unlike the causal matchers, its answer for a frame can
differ from what ``push`` said at the time.
"""

from __future__ import annotations

import numpy as np

from intoer_app.match.base import check_query
from intoer_app.match.online import confidence_from_dp, prepare_flow_route, solve_window
from intoer_app.match.params import FlowParams
from intoer_app.match.result import MatchResult
from intoer_app.match.similarity import RunningStandardizer, cosine_distance


class OfflineFlowMatcher:
    """The paper's offline matching (evaluation only; see the module doc)."""

    def __init__(self, route_desc: np.ndarray, route_mean: np.ndarray, route_std: np.ndarray,
                 params: FlowParams | None = None):
        self.params = params or FlowParams()
        self.route_z, self.c = prepare_flow_route(route_desc, route_mean, route_std, self.params)
        self._mean, self._stdv = route_mean, route_std
        self._std = RunningStandardizer(route_mean, route_std, self.params.prior_frames)
        self._z: list[np.ndarray] = []

    def _solve(self, qz: np.ndarray) -> tuple[np.ndarray, list]:
        p = self.params
        cost = cosine_distance(qz, self.route_z)
        _, path = solve_window(cost, self.c, p)
        return cost, path.rows()

    def push(self, desc: np.ndarray, timestamp: float = 0.0) -> MatchResult:
        p = self.params
        self._z.append(self._std.push(check_query(desc, self.route_z.shape[1])))
        qz = np.stack(self._z)
        cost = cosine_distance(qz, self.route_z)
        dp, path = solve_window(cost, self.c, p)
        j, m = int(path.columns[-1]), bool(path.matched[-1])
        conf = confidence_from_dp(dp, j, m, p.k_plus_1, p.scale) if dp is not None else float(m)
        return MatchResult(len(self._z) - 1, j if m else None, conf, float(1 - cost[-1, j]),
                           int(np.argmin(cost[-1])), float(timestamp))

    def run(self, descs: np.ndarray) -> list[MatchResult]:
        """One graph over the whole sequence (standardized causally, as online)."""
        st = RunningStandardizer(self._mean, self._stdv, self.params.prior_frames)
        d = self.route_z.shape[1]
        qz = np.stack([st.push(check_query(x, d)) for x in np.asarray(descs, np.float32)])
        cost, rows = self._solve(qz)
        return [MatchResult(i, j if m else None, 1.0 if m else 0.0, float(1 - cost[i, j]),
                            int(np.argmin(cost[i]))) for i, (j, m) in enumerate(rows)]
