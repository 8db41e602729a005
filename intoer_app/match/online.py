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

import math
from collections import deque

import numpy as np

from intoer_app.match import kernel
from intoer_app.match.base import check_query, check_route_rows
from intoer_app.match.beam import beam_keep
from intoer_app.match.hidden_cost import far_gap
from intoer_app.match.hidden_row import HiddenRow, sorted_union
from intoer_app.match.route_vectors import CodeMap, RouteIndex, RouteVectors
from intoer_app.match.params import FlowParams
from intoer_app.match.result import MatchResult
from intoer_app.match.route_axis import RouteAxis, usual_spacing
from intoer_app.match.route_entry import RouteEntry
from intoer_app.match.similarity import RunningStandardizer, discount_evidence, novelty, standing
from intoer_app.match.standing import imu_standing
from intoer_app.match.stream import BIG, COST, JUMP_H, Pointers, StreamState, advance, backtrace, expected_steps, first_row, step_costs

VIEW_HISTORY = 64  # query views kept for the stand-still baseline (over 6 s at 10 frames/s)
# sub-columns: below this, stepping every column is faster (measured 2026-12-15 on real
# Nordland routes of 200-600 frames: every column 2.2 / 2.8 / 3.2 / 3.6 ms a frame, the
# sparse step 2.5 / 2.7 / 2.7 / 2.9 ms; the crossover is near 300 frames)
SPARSE_ABOVE = 1800
RECENT_ROWS = 10  # rows of the backtraced path reported in MatchResult.recent
MAX_STEP = 32  # most route columns one frame may advance (a long gap is a camera_back reset)


def confidence_from_margins(bm: np.ndarray, bh: np.ndarray, column: int, matched: bool,
                            k_plus_1: int, scale: int, tau: float,
                            real: np.ndarray | None = None, cols: np.ndarray | None = None,
                            elsewhere: int | None = None) -> float:
    """The module doc's margins from the cheapest cost of ending in each matched (bm)
    and hidden (bh) node of the newest row: (L,), or (P, L) with a cost per pace (each
    column's cheapest counts). ``real``: the columns that are recorded route frames
    (``RouteAxis``); a path ending in an unrecorded column counts as "off route".
    ``cols``: the route column of each entry (-1: none) when only some are held, and
    ``elsewhere`` the least a matched node of a column not held may cost (an alternative
    to either answer)."""
    reach = 2 * (k_plus_1 - 1)
    if kernel.available() and kernel.int_rows(bm, bh):
        cm, ch, far, own, recorded = kernel.margin_terms(bm, bh, column, reach, real, cols)
    else:
        cm, ch, far, own, recorded = margin_terms(bm, bh, column, reach, real, cols)
    if not (matched and recorded):
        margin = cm - ch if elsewhere is None else min(cm, elsewhere) - ch
    else:
        margin = ch - cm
        if math.isfinite(far):
            margin = min(margin, far - own)
        if elsewhere is not None:
            margin = min(margin, elsewhere - own)
    margin = max(margin, 0.0) / scale
    return float(1.0 - np.exp(-margin / tau))


def margin_terms(bm: np.ndarray, bh: np.ndarray, column: int, reach: int, real: np.ndarray | None,
                 cols: np.ndarray | None) -> tuple[float, float, float, float, bool]:
    """What the margins compare: the cheapest matched node of a recorded column, the
    cheapest hidden one (a matched node of an unrecorded column counts as hidden), the
    cheapest matched node of a recorded column more than ``reach`` columns from the
    answer's, the answer's own matched cost (inf: none), and whether the answer's column
    is recorded (``confidence_from_margins``' arguments)."""
    bm, bh = np.asarray(bm), np.asarray(bh)
    if bm.ndim == 2:
        bm, bh = bm.min(axis=0), bh.min(axis=0)
    bm, bh = bm.astype(np.float64), bh.astype(np.float64)
    if cols is not None:
        bm, bh = np.where(cols >= 0, bm, np.inf), np.where(cols >= 0, bh, np.inf)
        if real is not None:
            real = np.where(cols >= 0, real, True)
    recorded = True
    if real is not None and not real.all():
        bh = np.concatenate([bh, bm[~real]])
        bm = np.where(real, bm, np.inf)
        recorded = bool(real[column])
    at = np.arange(bm.size) if cols is None else cols
    far = (np.abs(at - at[column]) > reach) & np.isfinite(bm)
    return (float(bm.min()), float(bh.min()), float(bm[far].min()) if far.any() else np.inf,
            float(bm[column]), recorded)


class SubColumns:
    """The route at ``u`` columns per frame: a walk slower or faster than the recording
    lies between recorded frames most of the time, and at ``u`` = 6 the paces in sixths
    (``FlowParams.paces``) each advance a whole number of columns per frame, so each
    pace hypothesis has one free step and cannot drift at another pace for free (with
    whole frames, pace 1.5 alternated steps 1 and 2 at no cost and so followed a
    pace-2 walk lagging behind it). An in-between column costs the linear blend of its
    two frames' costs."""

    def __init__(self, n: int, u: int) -> None:
        self.u = int(u)
        t = np.arange((n - 1) * self.u + 1) / self.u
        self._lo = np.floor(t).astype(np.int64)
        self._fr = t - self._lo
        self._hi = np.minimum(self._lo + 1, n - 1)

    def spread(self, x: np.ndarray) -> np.ndarray:
        """Per-frame values -> per-column values (linear in between)."""
        return self.spread_at(x, None)

    @property
    def n_sub(self) -> int:
        return int(self._lo.size)

    @property
    def lo(self) -> np.ndarray:
        return self._lo

    @property
    def fr(self) -> np.ndarray:
        return self._fr

    @property
    def hi(self) -> np.ndarray:
        return self._hi

    def spread_at(self, x: np.ndarray, at: np.ndarray | None) -> np.ndarray:
        """``spread(x)[at]`` without building the whole spread (None: every column)."""
        x = np.asarray(x, np.float64)
        if self.u == 1:
            return x if at is None else x[at]
        if at is None:
            return x[self._lo] * (1.0 - self._fr) + x[self._hi] * self._fr
        fr = self._fr[at]
        return x[self._lo[at]] * (1.0 - fr) + x[self._hi[at]] * fr

    def spread_mask(self, x: np.ndarray) -> np.ndarray:
        """A column is a recorded place when both its frames are."""
        return x[self._lo] & x[self._hi] if self.u > 1 else x

    def column(self, sub: int, cost: np.ndarray | None) -> int:
        """The frame a column stands for: the nearer one, the cheaper on a tie."""
        lo, hi, fr = int(self._lo[sub]), int(self._hi[sub]), float(self._fr[sub])
        if fr != 0.5:
            return lo if fr < 0.5 else hi
        return lo if cost is None or cost[lo] <= cost[hi] else hi


class OnlineFlowMatcher:
    """The paper's graph solved as a stream, one step per frame (``match/stream.py``).

    ``route_desc``: decoded float descriptors, or the route's stored uint8 codes with
    ``code_map`` (``route_vectors.CodeMap``): the route is then never expanded to floats.
    ``FlowParams.candidates``: "auto" (shipped) steps only the columns whose nodes can
    change an answer -- the matched tracks worth keeping (``_prune``), where they can
    reach in one frame, and around the ``index_candidates`` frames the route index finds
    most alike to the frame -- and keeps every column's off-route nodes as a step
    function (``HiddenRow``), so the work per frame follows the walk, not the route;
    on a route of many look-alike places the beam (``match/beam.py``) bounds how many
    tracks are carried on. "all" steps every route column every frame, the exact mode
    it is checked against."""

    def __init__(self, route_desc: np.ndarray, route_mean: np.ndarray, route_std: np.ndarray,
                 params: FlowParams | None = None, route_times: np.ndarray | None = None,
                 code_map: CodeMap | None = None, prepared: RouteIndex | None = None):
        self.params = p = params or FlowParams()
        rows = check_route_rows(route_desc, route_mean, route_std)
        self.route = RouteVectors(rows, route_mean, route_std, code_map, prepared, far_gap(route_times))
        self.c = p.hidden_cost(self.route.spread)
        self.axis = RouteAxis(len(self.route), route_times if p.fill_gaps else None, p.gap_factor,
                              p.max_fill_s)
        n = self.axis.frame_of.size
        self._sub = SubColumns(n, p.subdivide)
        hid = np.broadcast_to(np.asarray(self.axis.hidden_costs(self.c), np.float64), (n,))
        self._hid = np.rint(self._sub.spread(hid) * p.scale).astype(COST)
        self._recorded = None if self.axis.recorded is None else self._sub.spread_mask(self.axis.recorded)
        self._sw = int(round(p.switch_cost * p.scale))
        self._cap = int(round(p.relocalize_cost * p.scale)) if p.relocalize_cost > 0 else None
        # the route's own clock: seconds per column (None: no clock, count frames)
        self._spacing = usual_spacing(route_times)
        self._paces = np.asarray(p.paces, np.float64)
        # changing pace by dv costs pace_switch_cost * dv (0.5 -> 1.5 at once: 1 x cost)
        self._pace_switch = np.rint(np.abs(self._paces[:, None] - self._paces[None, :])
                                    * p.pace_switch_cost * p.scale).astype(COST)
        self._std = RunningStandardizer(route_mean, route_std, p.prior_frames)
        self._entry = RouteEntry(p.entry_prior, p.entry_free, p.entry_after, p.window,
                                 p.entry_off_confidence, p.entry_fix_confidence)
        # the hidden row of columns not stepped is a step function of a constant hidden
        # cost (a route with recording gaps has unrecorded columns: every column is stepped)
        self._sparse = (p.candidates == "auto" and self._sub.n_sub > SPARSE_ABOVE
                        and bool(np.all(self._hid == self._hid[0])))
        self._col_of_frame = np.flatnonzero(self.axis.real)  # graph column of each route frame
        # the compiled costs' route side, handed over once (8-bit codes only)
        self._costs = kernel.RouteCosts(self.route.rows, self.route.norm, self._col_of_frame, n, self._sub.lo,
                                        self._sub.hi, self._sub.fr, self._sub.u, self._hid, self.c, p.scale,
                                        self._sw) if kernel.available() and self.route.rows.dtype == np.uint8 else None
        self._t = 0
        self.reset()

    @property
    def route_z(self) -> np.ndarray:
        """The standardized route as floats (for small routes and tests only)."""
        return self.route.z(np.arange(len(self.route)))

    def reset(self) -> None:
        """Forget the walk's position (after a camera gap): it is found again from new
        frames only. The query's running statistics are the walk's and are kept, and so
        is what the walk said about where it entered the route (a gap does not move the
        walker back to the start)."""
        self._state: StreamState | None = None
        self._ptrs: deque[Pointers] = deque(maxlen=RECENT_ROWS - 1)
        self._views: deque[tuple[float, np.ndarray]] = deque(maxlen=VIEW_HISTORY)
        self._last_time: float | None = None
        self._bg: HiddenRow | None = None  # sparse: the hidden row of every column

    def _views_before(self, timestamp: float) -> tuple[np.ndarray | None, np.ndarray | None]:
        """The views to compare this frame with for "standing still": the newest one at
        least ``still_baseline_s`` older (at 10 frames/s a walker's view changes little
        from one frame to the next, over a second it does) and the newest one at least
        a baseline older than that, or the previous two frames when the frames have no
        clock."""
        if not self._views:
            return None, None
        if not timestamp > self._views[-1][0]:  # no clock: frame to frame
            return self._views[-1][1], self._views[-2][1] if len(self._views) > 1 else None
        b = self.params.still_baseline_s
        t1, before = self._view_at(timestamp - b)
        # a baseline before that one (with frames two baselines apart, not the same one)
        return before, None if t1 is None else self._view_at(t1 - b)[1]

    def _view_at(self, t_max: float) -> tuple[float | None, np.ndarray | None]:
        """The newest view at or before ``t_max``, and its time."""
        for t, z in reversed(self._views):
            if t <= t_max + 1e-9:
                return t, z
        return None, None

    def _elapsed(self, timestamp: float) -> tuple[float, float]:
        """(dt, spacing) for the motion prior: the frames' own clock against the route's;
        with either clock missing (or standing still), one route frame per query frame
        at pace 1."""
        last, self._last_time = self._last_time, float(timestamp)
        if self._spacing is None or last is None or not timestamp > last:
            return 1.0, 1.0
        return float(timestamp) - last, self._spacing

    def _steps(self, dt: float, spacing: float, novelty_: float, standing_: bool) -> np.ndarray:
        p, u = self.params, self._sub.u
        k_min = (p.k_plus_1 - 1) * u + 1
        stand = 1.0 if standing_ else p.still_stand
        if kernel.available():
            return kernel.step_costs(self._paces, dt, spacing / u, p.step_penalty / u, 1.0 - novelty_, stand,
                                     p.scale, max(k_min, MAX_STEP * u), k_min)
        e = expected_steps(self._paces, dt, spacing / u)
        sc = step_costs(e, p.step_penalty / u, 1.0 - novelty_, p.scale, max_step=max(k_min, MAX_STEP * u),
                        stand=stand)
        if sc.shape[1] < k_min:  # the last step's cost repeated (np.pad "edge", without its overhead)
            sc = np.concatenate([sc, np.repeat(sc[:, -1:], k_min - sc.shape[1], axis=1)], axis=1)
        return sc

    def _candidates(self, zq: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The layout of the sub-columns to step this frame (see the class doc), and the
        index's frames."""
        p, u = self.params, self._sub.u
        near = self.route.nearest(zq, p.index_candidates)
        if self._state is None:
            # the paper's free start: a track may begin anywhere at the first frame
            # without the switch cost, so the first frame steps every column (a
            # first frame of the index's columns only -- every later track joining
            # from off the route -- answered a walk begun 596 frames before the
            # Nordland route differently in 30 frames, F1 0.943 against 0.955, and
            # starting every track with the switch cost in both modes lost 0.02-0.05
            # F1 on the night pairs, whose thin margins need the free start)
            return np.arange(self._sub.n_sub), near
        centre = self._col_of_frame[near] * u
        w = p.index_window * u
        starts, ends = [centre - w], [centre + w + 1]
        held = self._state.cols[self._state.cols >= 0]  # where the tracks held can reach
        if self._entry.active:  # a walk heading for the route's start may join it there
            starts.append(np.zeros(1, np.int64))
            ends.append(np.array([self._entry_columns()]))
        c = self._bg.cheapest_column()  # the cheapest off-route node is always stepped
        starts.append(np.array([c]))
        ends.append(np.array([c + 1]))
        if kernel.available():
            return kernel.held_layout(held, k, np.concatenate(starts), np.concatenate(ends), k, self._sub.n_sub), near
        return spans_layout(np.concatenate(starts + [held]), np.concatenate(ends + [held + k]), k,
                            self._sub.n_sub), near

    def push(self, desc: np.ndarray, timestamp: float = 0.0, motion=None) -> MatchResult:
        """One frame's answer. ``motion``: the camera's ``Motion`` from its IMU, if any:
        standing (``imu_standing``), walking on costs the stand-still prior whatever the
        view does; moving, it stays free even where the view repeats (featureless
        ground); without a verdict the view decides (``standing_drift``)."""
        p = self.params
        z = self._std.push(check_query(desc, self.route.dim))
        before, further = self._views_before(timestamp)
        new = novelty(before, z, p.still_cosine)
        self._views.append((float(timestamp), z))
        dt, spacing = self._elapsed(timestamp)
        imu = imu_standing(motion, p.still_accel_std, p.still_accel_samples)
        if imu:  # held whatever the view does
            sc = self._steps(dt, spacing, 0.0, True)
        else:  # moving (False) stays free to walk on; no verdict (None): the view decides
            sc = self._steps(dt, spacing, new, imu is None and new < 1.0
                             and standing(z, before, further, p.standing_drift))
        if self._sparse:
            real, near = self._candidates(z, sc.shape[1])
        else:
            real, near = None, None
        # distances of the frames this step needs (all of them when stepping every column)
        frames = None
        if real is not None:
            stepped = real[real >= 0]
            cols_needed = sorted_union(self._sub.lo[stepped], self._sub.hi[stepped])
            frames = self.axis.frame_of[cols_needed]
            frames = frames[frames >= 0]
        sim, col_cost, d, hid = self._matching_costs(z, frames, real, new)
        entry_cols = self._entry.costs(self.axis.frame_of.size)
        if entry_cols is None:
            entry = entry_ahead = np.zeros(d.size, COST)
        else:
            at = None if real is None else np.where(real >= 0, real, 0)
            entry = np.rint(self._sub.spread_at(entry_cols, at) * p.scale).astype(COST)
            # what joining costs where a track may be one frame on (the entry prior rises)
            entry_ahead = entry if at is None else np.rint(self._sub.spread_at(
                entry_cols, np.minimum(at + sc.shape[1] - 1, self._sub.n_sub - 1)) * p.scale).astype(COST)
            if real is not None:
                entry[real < 0] = 0
        pace_cost = np.where(self._paces == 1.0, 0, int(round(p.pace_cost * dt * p.scale))).astype(COST)
        if self._state is None:
            st = first_row(d, hid, self._paces.size, pace_cost, entry)
            self._state = StreamState(st.m, st.h, st.base, real)
            if real is not None:
                self._bg = HiddenRow.constant(self._sub.n_sub, self._hid[0] + pace_cost)
        else:
            prev, held = self._gather(real)
            self._state = prev  # let the previous layout's arrays go before the step
            st, ptr = advance(prev, d, hid, sc, self._sw, entry, pace_cost, self._pace_switch, self._cap)
            ptr.cols, ptr.held = real, held
            st = StreamState(st.m, st.h, st.base, real)
            if real is not None:
                lo = st.base - prev.base
                st = self._with_background(st, ptr, lo, sc.shape[1], pace_cost)
            self._ptrs.append(ptr)
            self._state = st
        # the answer reads every node stepped this frame; only then are the ones that
        # cannot change any later answer let go
        res = self._answer(z, sim, frames, near, col_cost, timestamp, new, imu)
        newest = self._ptrs[-1] if self._ptrs and self._ptrs[-1].cols is real and real is not None else None
        self._state, newest = self._prune(self._state, entry_ahead, newest, sc.shape[1])
        if newest is not None:
            self._ptrs[-1] = newest
        return res

    def _matching_costs(self, z: np.ndarray, frames: np.ndarray | None, real: np.ndarray | None,
                        novelty_: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The frame's cosines with the route frames ``frames`` (None: all), the cost of
        every graph column (the hidden cost where no frame was compared), and the
        matched and off-route costs of the layout ``real`` (None: every sub-column): a
        matched node dearer than "off route" beside it plus twice the switch cost can
        never be on a cheapest path, and costs out of reach (as does a blocker). A repeated
        view's evidence counts ``novelty_`` (``discount_evidence``). One compiled pass on
        8-bit codes (``kernel.RouteCosts``), the same bits."""
        p = self.params
        if self._costs is not None and kernel.available():
            wq, s, base = self.route.query_vector(z)
            return self._costs(frames, wq, s, base, novelty_, real)
        sim = self.route.cos(z, frames)
        col_cost = np.full(self.axis.frame_of.size, self.c, np.float64)
        frame_cost = np.clip(1.0 - sim, 0.0, 2.0).astype(np.float32)
        frame_cost = discount_evidence(frame_cost, self.c, novelty_)
        col_cost[self._col_of_frame if frames is None else self._col_of_frame[frames]] = frame_cost
        at = None if real is None else np.where(real >= 0, real, 0)
        d = np.rint(self._sub.spread_at(col_cost, at) * p.scale).astype(COST)
        hid = self._hid if at is None else self._hid[at]
        d = np.where(d < hid + 2 * self._sw, d, BIG)
        if real is not None:
            blocker = real < 0
            d[blocker], hid = BIG, np.where(blocker, BIG, hid)
        return sim, col_cost, d, hid

    def _gather(self, real: np.ndarray | None) -> tuple[StreamState, np.ndarray | None]:
        """The previous row's costs laid out on this step's columns: a matched node not
        held costs the cap (or is out of reach without one), a hidden node not held what
        the hidden row says (``HiddenRow``), a blocker is out of reach."""
        st = self._state
        if real is None and st.cols is None:
            return st, None
        cap = self._cap if self._cap is not None else BIG
        if kernel.available():
            m, h, held = kernel.gather(real, self._bg.starts, self._bg.values, st.cols, st.m, st.h, cap)
            return StreamState(m, h, st.base, real), held
        n_p, L = st.m.shape[0], real.size
        pos = np.flatnonzero(real >= 0)
        m = np.full((n_p, L), BIG, COST)
        h = np.full((n_p, L), BIG, COST)
        m[:, pos] = cap
        piece = self._bg.piece(real[pos])
        held = np.zeros(L, bool)
        have = st.cols
        at, src = pos[:0], pos[:0]
        if have.size:
            idx = np.minimum(np.searchsorted(have, real[pos]), have.size - 1)
            found = have[idx] == real[pos]
            at, src = pos[found], idx[found]
            held[at] = True
        for p in range(n_p):  # one pace at a time: a (P, N) temporary of a wide row is large
            h[p, pos] = np.minimum(self._bg.values[p, piece], cap)
            m[p, at] = st.m[p, src]
            h[p, at] = st.h[p, src]
        return StreamState(m, h, st.base, real), held

    def _with_background(self, st: StreamState, ptr: Pointers, lo: int, k: int,
                         pace_cost: np.ndarray) -> StreamState:
        """Advance the hidden row of every column by the same frame (``HiddenRow.step``;
        ``lo``: what ``advance`` took off), give each stepped column the hidden cost the
        row offers where it is cheaper (a path from a column not stepped: followed back
        as a jump), then fold the stepped columns' hidden costs into the row."""
        bg = self._bg.step(k, self._hid[0] + pace_cost - lo, self._cap,
                           self._pace_switch if self._paces.size > 1 else None)
        real, h = st.cols, st.h  # the step's own array, in place
        bg.offer(real, h, ptr.flags, JUMP_H)
        self._bg = bg.fold(real, h, real >= 0)
        return StreamState(st.m, h, st.base, real)

    def _prune(self, st: StreamState, entry_ahead: np.ndarray, newest: Pointers | None,
               reach: int) -> tuple[StreamState, Pointers | None]:
        """Keep only the columns whose matched nodes can change a later answer (sparse
        only). A column not held starts the next frame from the hidden row, so a matched
        node is worth keeping while its own track is cheaper than joining the route there
        from the hidden node beside it (plus the switch cost and the entry cost a frame
        on): otherwise every path through it is matched by one through that hidden node.
        No bound on how far above the cheapest node it is: a track far above it may
        still become the answer (a walk begun before the route rejoins it at its start
        through a track that starts about 5 units above the off-route node beside the
        far end). Hidden costs live on in the hidden row (``_with_background``). The
        newest pointer row, when it is laid out on the same columns, keeps the same
        positions (``Pointers.kept``; None when it has nothing to let go). Then the beam
        (``match/beam.py``) bounds how many separate stretches are carried on; the
        pointer row keeps the positions it drops (a backtrace enters it at held ones)."""
        if st.cols is None:
            return st, None
        st, newest = self._prune_unworthy(st, entry_ahead, newest)
        protect = self._entry_columns() if self._entry.active else 0
        at = beam_keep(st.cols, st.m, st.h, reach, self.params.beam, protect)
        return (st if at is None else st.taken(at)), newest

    def _entry_columns(self) -> int:
        """Route columns from the start where a walk heading for the route may join it:
        the free stretch and the one where the entry prior rises (``route_entry.py``)."""
        return 2 * self.params.entry_free * self._sub.u + 1

    def _prune_unworthy(self, st: StreamState, entry_ahead: np.ndarray,
                        newest: Pointers | None) -> tuple[StreamState, Pointers | None]:
        """``_prune``'s first part: the columns whose matched nodes cannot change a later
        answer let go."""
        if kernel.available() and kernel.int_rows(st.m, st.h):
            arrays = None if newest is None else (newest.s_m, newest.s_h, newest.flags, newest.paces)
            m, h, cols, keep, kept, slot = kernel.prune(st.m, st.h, st.cols, entry_ahead, self._sw, self._cap, arrays)
            if newest is not None and not keep.all():
                newest = newest.compacted(kept, slot)
            else:
                newest = None
            return StreamState(m, h, st.base, cols), newest
        keep = np.zeros(st.cols.size, bool)
        for m, h in zip(st.m, st.h):  # one pace at a time: a (P, N) temporary is large
            worth = m < h + self._sw + entry_ahead
            if self._cap is not None:
                worth &= m < self._cap
            keep |= worth
        keep &= st.cols >= 0
        kept = st.taken(np.flatnonzero(keep))
        return kept, None if newest is None or keep.all() else newest.kept(keep)

    def _unseen_cost(self, near: np.ndarray | None, col_cost: np.ndarray) -> int | None:
        """Sparse only: about the least a matched node of a column not stepped this frame
        can cost, the confidence margins' stand-in for those columns. Such a node joins
        from an off-route node (at least the cheapest) at a distance no smaller than the
        farthest the index proposed; taking the cheapest off-route node anywhere keeps
        it low, so a sparse answer is no more confident than stepping every column makes
        it, as long as the index proposes the route's nearest frames."""
        if near is None:
            return None
        d_far = int(np.rint(col_cost[self._col_of_frame[near]].max() * self.params.scale))
        low = self._bg.min() + self._sw + d_far - int(self._hid[0])
        return max(low if self._cap is None else min(low, self._cap), 0)

    def _answer(self, z, sim, frames, near, col_cost, timestamp, novelty_: float,
                standing_: bool | None) -> MatchResult:
        p, st = self.params, self._state
        pace, sub, on = st.best()
        k_sub = (p.k_plus_1 - 1) * self._sub.u + 1
        recorded = None if self._recorded is None else self._recorded[st.cols if st.cols is not None else slice(None)]
        conf = confidence_from_margins(st.m, st.h, st.index_of(sub), on, k_sub, p.scale, p.confidence_tau,
                                       recorded, st.cols, self._unseen_cost(near, col_cost))
        col = self._sub.column(sub, col_cost)
        j = self.axis.route_index(col, on)
        self._entry.observe(j is not None, conf)
        unsure = j is not None and conf < p.min_confidence
        if unsure:
            j = None
        path = backtrace(list(self._ptrs), (pace, sub, on))
        recent = tuple(self.axis.route_index(self._sub.column(c, None), m) for _, c, m in path[:-1])
        frame = int(self.axis.frame_of[col])
        if near is None:
            best, similarity = int(np.argmax(sim)), float(sim[frame]) if frame >= 0 else 0.0
        else:
            # ``frames`` is sorted and holds every frame the index proposed
            best = int(near[int(np.argmax(sim[np.searchsorted(frames, near)]))])
            k = int(np.searchsorted(frames, frame))
            similarity = float(sim[k]) if frame >= 0 and k < frames.size and frames[k] == frame else 0.0
        res = MatchResult(
            query_index=self._t,
            route_index=j,
            confidence=conf,
            similarity=similarity,
            best_index=int(best),
            timestamp=float(timestamp),
            recent=recent + (j,),
            unsure=unsure,
            novelty=float(novelty_),
            standing=standing_,
        )
        self._t += 1
        return res

    def run(self, descs: np.ndarray) -> list[MatchResult]:
        return [self.push(x) for x in np.asarray(descs, np.float32)]


def spans_layout(starts: np.ndarray, ends: np.ndarray, k: int, n: int) -> np.ndarray:
    """Column spans ``[starts[i], ends[i])`` (any order, clipped to ``0..n``) -> the compact
    layout one step runs on: spans less than ``k`` columns apart are joined (a path may
    step between them), the others are kept apart by ``k`` blockers (-1), which no step
    can cross."""
    a, b = np.clip(starts, 0, n), np.clip(ends, 0, n)
    keep = b > a
    a, b = a[keep], b[keep]
    if a.size == 0:
        return np.zeros(0, np.int64)
    order = np.argsort(a, kind="stable")
    if kernel.available():
        return kernel.spans_layout(a[order], b[order], k)
    a, b = a[order], np.maximum.accumulate(b[order])
    new_run = np.ones(a.size, bool)
    new_run[1:] = a[1:] - b[:-1] >= k  # a gap of k or more columns: a separate run
    lo = a[new_run]
    hi = np.maximum.reduceat(b, np.flatnonzero(new_run))
    size = hi - lo
    width = size + k
    width[-1] = size[-1]  # k blockers after every run but the last
    first = np.concatenate([[0], np.cumsum(width)[:-1]])
    total = int(width.sum())
    rid = np.repeat(np.arange(lo.size), width)
    off = np.arange(total) - first[rid]
    return np.where(off < size[rid], lo[rid] + off, -1).astype(np.int64)
