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
from intoer_app.match.similarity import (
    RunningStandardizer,
    cosine_distance,
    discount_evidence,
    novelty_weights,
)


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

    def push(self, desc: np.ndarray, timestamp: float = 0.0) -> MatchResult:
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
