"""Online matching: the paper's graph over a sliding window of the last W query frames.

Each new frame adds a row of distances (``d = 1 - cos`` against every route frame, the
query standardized with running statistics); the window graph (W = 30 by default,
about 30 s of walking at 1 frame/s) is solved once per pace hypothesis
(``FlowParams.paces``) and the *last* row's node of the cheapest solution is the answer
for that frame (route index when it went through a matching node,
``None`` = off route when through a hidden node). Only frames up to the current one are
used, so a live walk and a replay give the same answers.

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
from intoer_app.match.similarity import RunningStandardizer, standardize

CONF_TAU = 0.2


def resolve_hidden_cost(params: FlowParams, route_z: np.ndarray) -> float:
    """The fixed ``c`` if given, else the route-derived one."""
    return auto_hidden_cost(route_z) if params.c == "auto" else float(params.c)


def prepare_flow_route(route_desc: np.ndarray, route_mean: np.ndarray, route_std: np.ndarray,
                       params: FlowParams) -> tuple[np.ndarray, float]:
    """What every flow matcher starts from: the standardized route and its hidden cost."""
    r = check_route(route_desc, route_mean, route_std)
    route_z = standardize(r, route_mean, route_std)
    return route_z, resolve_hidden_cost(params, route_z)


def confidence_from_dp(dp: DPResult, column: int, matched: bool, k_plus_1: int, scale: int) -> float:
    """See the module doc; ``dp`` is the window's DP, the answer is (column, matched)."""
    bm, bh = dp.best_m[-1].astype(np.float64), dp.best_h[-1].astype(np.float64)
    cm, ch = bm.min(), bh.min()
    if not matched:
        margin = cm - ch
    else:
        margin = ch - cm
        far = np.abs(np.arange(bm.size) - column) > 2 * (k_plus_1 - 1)
        if far.any():
            margin = min(margin, bm[far].min() - bm[column])
    margin = max(margin, 0.0) / scale
    return float(1.0 - np.exp(-margin / CONF_TAU))


def solve_window(cost: np.ndarray, c: float, p: FlowParams) -> tuple[DPResult | None, FlowPath]:
    """Solve one graph under every pace hypothesis; the cheapest path wins. Returns the
    combined DP tables (None when f > 1, where the DP does not apply) and the path, from
    OR-Tools or the DP per ``p.solver``."""
    dp = None
    offsets = [0 if v == 1.0 else int(round(p.pace_prior * p.scale)) for v in p.paces]
    if p.f == 1:
        dp = solve_dp_paces(cost, c, p.k_plus_1, p.scale, p.step_costs(), p.switch_cost, offsets)
    if p.solver == "ortools":
        paths = [solve_ortools(cost, c, p.k_plus_1, p.f, p.scale, sc, p.switch_cost) for sc in p.step_costs()]
        return dp, paths[int(np.argmin([q.cost + o for q, o in zip(paths, offsets)]))]
    return dp, dp.path  # type: ignore[union-attr]


class OnlineFlowMatcher:
    """Sliding-window flow matcher (see the module doc)."""

    def __init__(self, route_desc: np.ndarray, route_mean: np.ndarray, route_std: np.ndarray,
                 params: FlowParams | None = None):
        self.params = params or FlowParams()
        self.route_z, self.c = prepare_flow_route(route_desc, route_mean, route_std, self.params)
        self._std = RunningStandardizer(route_mean, route_std, self.params.prior_frames)
        self._rows: deque[np.ndarray] = deque(maxlen=self.params.window)
        self._t = 0

    def reset(self) -> None:
        """Forget the window (after a camera gap): the position is found again from new
        frames only. The query's running statistics are the walk's and are kept."""
        self._rows.clear()

    def push(self, desc: np.ndarray, timestamp: float = 0.0) -> MatchResult:
        p = self.params
        z = self._std.push(check_query(desc, self.route_z.shape[1]))
        sim = self.route_z @ z
        self._rows.append(np.clip(1.0 - sim, 0.0, 2.0).astype(np.float32))
        cost = np.stack(self._rows)
        dp, path = solve_window(cost, self.c, p)
        j, matched = int(path.columns[-1]), bool(path.matched[-1])
        conf = confidence_from_dp(dp, j, matched, p.k_plus_1, p.scale) if dp is not None else float(matched)
        if matched and conf < p.min_confidence:
            matched = False
        res = MatchResult(
            query_index=self._t,
            route_index=j if matched else None,
            confidence=conf,
            similarity=float(sim[j]),
            best_index=int(np.argmax(sim)),
            timestamp=float(timestamp),
        )
        self._t += 1
        return res

    def run(self, descs: np.ndarray) -> list[MatchResult]:
        return [self.push(x) for x in np.asarray(descs, np.float32)]
