"""Online matching: the paper's graph, solved as a stream, one step per query frame.

Each new frame adds a row of distances (``d = 1 - cos`` against every route frame, the
query standardized with running statistics). The forward recursion of
``match/stream.py`` advances the cheapest path cost of every node -- per pace
hypothesis (``FlowParams.paces``), route column and on/off route -- by that one row, and
the cheapest node of the newest row is the answer for the frame (route index when it is
a matching node, ``None`` = off route when hidden). The work per frame does not depend
on any window, and only frames up to the current one are used, so a live walk and a
replay give the same answers. The same recursion without the cap and the pace coupling
is the paper's min-cost flow (tested against OR-Tools, ``tests/test_match_stream.py``);
``offline.py`` keeps the paper's whole-walk graph (OR-Tools or its DP).

What the paper's graph does not do, each documented with its ``FlowParams`` field:
- motion in time: each pace expects ``pace * dt / spacing`` route frames per frame, from
  the frames' own timestamps and the route's recording spacing;
- sub-frame columns (``subdivide``): a slower or faster walk lies between recorded
  frames, and each pace gets a whole-column step (``SubColumns``);
- relocalization at a bounded price (``relocalize_cost``), pace changes at a price per
  unit of pace (``pace_switch_cost``);
- the route has a time axis: gaps in the recording become unrecorded columns
  (``match/route_axis.py``), crossed at walking pace and answered "off route";
- a walk that has shown it began away from the route is expected to enter it at its
  start (``match/route_entry.py``, ``FlowParams.entry_prior``).
The answer also carries the backtraced path of the newest frames
(``MatchResult.recent``): a departure or a rejoining shows up there several frames back.

Confidence: two margins (in distance units, ``d = 1 - cos``) over the newest row's
node costs say how much the answer would have to be wrong by:
- state margin: cheapest path ending "off route" minus cheapest ending "matched"
  (or the reverse for an off-route answer);
- position margin (matched answers only): cheapest path ending matched at a route frame
  more than ``2 k`` frames from the answer, minus the answer's path.
``confidence = 1 - exp(-min(margins) / tau)`` with tau = ``FlowParams.confidence_tau``,
so 0 means "a tie" and about 0.95 a margin of 3 tau (0.6: three frames of clear evidence).
"""

from __future__ import annotations

from collections import deque

import numpy as np

from intoer_app.match.base import check_query, check_route
from intoer_app.match.flow import DPResult, FlowPath, solve_dp_paces, solve_ortools
from intoer_app.match.hidden_cost import auto_hidden_cost
from intoer_app.match.params import FlowParams
from intoer_app.match.result import MatchResult
from intoer_app.match.route_axis import RouteAxis, usual_spacing
from intoer_app.match.route_entry import RouteEntry
from intoer_app.match.similarity import RunningStandardizer, discount_evidence, novelty, standardize
from intoer_app.match.stream import BIG, Pointers, StreamState, advance, backtrace, expected_steps, first_row, step_costs

RECENT_ROWS = 10  # rows of the backtraced path reported in MatchResult.recent
MAX_STEP = 32  # most route columns one frame may advance (a long gap is a camera_back reset)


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


def confidence_from_margins(bm: np.ndarray, bh: np.ndarray, column: int, matched: bool,
                            k_plus_1: int, scale: int, tau: float,
                            real: np.ndarray | None = None) -> float:
    """The module doc's margins from the cheapest cost of ending in each matched (bm)
    and hidden (bh) node of the newest row; ``real`` as in ``confidence_from_dp``."""
    bm, bh = bm.astype(np.float64), bh.astype(np.float64)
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
    return float(1.0 - np.exp(-margin / tau))


class SubColumns:
    """The route at ``u`` columns per frame: a walk slower or faster than the recording
    lies between recorded frames most of the time, and at half-frame resolution the
    paces 0.5, 1, 1.5 and 2 each advance a whole number of columns per frame, so each
    pace hypothesis has one free step and cannot drift at another pace for free (with
    whole frames, pace 1.5 alternated steps 1 and 2 at no cost and so followed a
    pace-2 walk lagging behind it). An in-between column costs the linear blend of its
    two frames' costs."""

    def __init__(self, n: int, u: int) -> None:
        self.u, self.n = int(u), int(n)
        t = np.arange((n - 1) * self.u + 1) / self.u
        self._lo = np.floor(t).astype(np.int64)
        self._fr = t - self._lo
        self._hi = np.minimum(self._lo + 1, n - 1)

    def spread(self, x: np.ndarray) -> np.ndarray:
        """Per-frame values -> per-column values (linear in between)."""
        if self.u == 1:
            return np.asarray(x, np.float64)
        x = np.asarray(x, np.float64)
        return x[self._lo] * (1.0 - self._fr) + x[self._hi] * self._fr

    def spread_mask(self, x: np.ndarray) -> np.ndarray:
        """A column is a recorded place when both its frames are."""
        return x[self._lo] & x[self._hi] if self.u > 1 else x

    def column(self, sub: int, cost: np.ndarray | None) -> int:
        """The frame a column stands for: the nearer one, the cheaper on a tie."""
        lo, hi, fr = int(self._lo[sub]), int(self._hi[sub]), float(self._fr[sub])
        if fr < 0.5:
            return lo
        if fr > 0.5 or cost is None:
            return hi if fr > 0.5 else lo
        return lo if cost[lo] <= cost[hi] else hi


class OnlineFlowMatcher:
    """The paper's graph solved as a stream, one step per frame (``match/stream.py``)."""

    def __init__(self, route_desc: np.ndarray, route_mean: np.ndarray, route_std: np.ndarray,
                 params: FlowParams | None = None, route_times: np.ndarray | None = None):
        self.params = p = params or FlowParams()
        self.route_z, self.c, self.axis, hidden = prepare_flow_route(
            route_desc, route_mean, route_std, p, route_times)
        n = self.axis.frame_of.size
        self._sub = SubColumns(n, p.subdivide)
        hid = np.broadcast_to(np.asarray(hidden, np.float64), (n,))
        self._hid = np.rint(self._sub.spread(hid) * p.scale).astype(np.int64)
        self._recorded = None if self.axis.recorded is None else self._sub.spread_mask(self.axis.recorded)
        self._sw = int(round(p.switch_cost * p.scale))
        # the route's own clock: seconds per column (None: no clock, count frames)
        self._spacing = usual_spacing(route_times) if p.fill_gaps or route_times is not None else None
        self._paces = np.asarray(p.paces, np.float64)
        # changing pace by dv costs pace_switch_cost * dv (0.5 -> 1.5 at once: 1 x cost)
        self._pace_switch = np.rint(np.abs(self._paces[:, None] - self._paces[None, :])
                                    * p.pace_switch_cost * p.scale).astype(np.int64)
        self._std = RunningStandardizer(route_mean, route_std, p.prior_frames)
        self._entry = RouteEntry(p.entry_prior, p.entry_free, p.entry_after, p.window)
        self._t = 0
        self.reset()

    def reset(self) -> None:
        """Forget the walk's position (after a camera gap): it is found again from new
        frames only. The query's running statistics are the walk's and are kept, and so
        is what the walk said about where it entered the route (a gap does not move the
        walker back to the start)."""
        self._state: StreamState | None = None
        self._ptrs: deque[Pointers] = deque(maxlen=RECENT_ROWS - 1)
        self._prev_z: np.ndarray | None = None
        self._last_time: float | None = None

    def _elapsed(self, timestamp: float) -> tuple[float, float]:
        """(dt, spacing) for the motion prior: the frames' own clock against the route's;
        with either clock missing (or standing still), one route frame per query frame
        at pace 1."""
        last, self._last_time = self._last_time, float(timestamp)
        if self._spacing is None or last is None or not timestamp > last:
            return 1.0, 1.0
        return float(timestamp) - last, self._spacing

    def push(self, desc: np.ndarray, timestamp: float = 0.0) -> MatchResult:
        p = self.params
        z = self._std.push(check_query(desc, self.route_z.shape[1]))
        sim = self.route_z @ z
        row = np.clip(1.0 - sim, 0.0, 2.0).astype(np.float32)
        new = novelty(self._prev_z, z, p.still_cosine)
        row = discount_evidence(row, self.c, new)
        self._prev_z = z
        cols = self.axis.expand(row, self.c).astype(np.float64)
        d = np.rint(self._sub.spread(cols) * p.scale).astype(np.int64)
        d = np.where(d < self._hid + 2 * self._sw, d, BIG)  # dominated: "off route" is cheaper
        dt, spacing = self._elapsed(timestamp)
        entry = self._entry.costs(self.axis.frame_of.size)
        entry = np.zeros(d.size, np.int64) if entry is None else \
            np.rint(self._sub.spread(entry) * p.scale).astype(np.int64)
        pace_cost = np.where(self._paces == 1.0, 0, int(round(p.pace_cost * dt * p.scale))).astype(np.int64)
        if self._state is None:
            self._state = first_row(d, self._hid, self._paces.size, pace_cost, entry)
        else:
            u = self._sub.u
            e = expected_steps(self._paces, dt, spacing / u)
            k_min = (p.k_plus_1 - 1) * u + 1
            sc = step_costs(e, p.step_penalty / u, 1.0 - new, p.scale, max_step=max(k_min, MAX_STEP * u))
            if sc.shape[1] < k_min:
                sc = np.pad(sc, ((0, 0), (0, k_min - sc.shape[1])), mode="edge")
            self._state, ptr = advance(
                self._state, d, self._hid, sc, self._sw, entry, pace_cost,
                self._pace_switch,
                int(round(p.relocalize_cost * p.scale)) if p.relocalize_cost > 0 else None)
            self._ptrs.append(ptr)
        pace, sub, on = self._state.best()
        bm, bh = self._state.m.min(axis=0), self._state.h.min(axis=0)
        conf = confidence_from_margins(bm, bh, sub, on, (p.k_plus_1 - 1) * self._sub.u + 1, p.scale,
                                       p.confidence_tau, self._recorded)
        col = self._sub.column(sub, cols)
        j = self.axis.route_index(col, on)
        self._entry.observe(j is not None, conf)
        if j is not None and conf < p.min_confidence:
            j = None
        path = backtrace(list(self._ptrs), (pace, sub, on))
        recent = tuple(self.axis.route_index(self._sub.column(c, None), m) for _, c, m in path[:-1])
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
