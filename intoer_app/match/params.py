"""Tunable parameters of the matchers, with the defaults the app ships.

The defaults were chosen once on public data (see ``benchmarks/match_accuracy.py``) and
are used unchanged on every route: a user walking a new route has no ground truth to
tune anything with, which is why the hidden cost defaults to ``"auto"``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from intoer_app.config import check_fields, setting
from intoer_app.errors import ConfigError
from intoer_app.match.hidden_cost import C_CEIL, C_FLOOR, C_SHORT, KAPPA, hidden_cost_from_spread
from intoer_app.match.route_axis import GAP_FACTOR, MAX_FILL_S
from intoer_app.match.route_entry import FIX_CONFIDENCE, OFF_CONFIDENCE


# Costs are in distance units (d = 1 - cos, in [0, 2]); far beyond that they mean nothing
# and overflow the solvers' integer costs.
_COST = dict(lo=0, hi=100)


@dataclass(frozen=True)
class FlowParams:
    """Parameters of the data association graph (seed 002 Sec. 3.2 / 4.6) and its use.

    Costs are in distance units, ``d = 1 - cos`` of standardized descriptors, in [0, 2]
    (``match/similarity.py``): a matching node costs its ``d``, a hidden node ``c``.
    "Study (x)" below is a section of ``docs/accuracy_history.md``.

    ``c``: cost of entering a hidden (off-route) node, in the same units, or ``"auto"``
        to derive it from the route itself (``match/hidden_cost.py``). "auto" ships because
        a new route has no ground truth to tune a fixed value on (module doc), and no fixed
        c suited every pair (docs/accuracy_history.md, study (d)).
    ``k_plus_1``: children per node, i.e. the route may advance 0..k frames per query frame.
        4: the first design's; study (d) found 2-6 equal (mean F1 0.980-0.983), and paces
        up to 2 need at least 3.
    ``step_penalty``: extra cost ``penalty * |s - e|`` on a matching->matching edge that
        advances s route frames where the pace track expects e (0 = the paper's graph): a
        stretch matched to the route should move along it at the track's pace (0.3, see
        ``subdivide``; the offline matcher uses it per whole frame around each pace). Hidden (off-route)
        stretches move freely. On every public set it removed most near-miss errors
        (index off by 3-5) and spurious matches that stall on one look-alike frame.
        A half-integer pace alternates its two neighbouring steps for free, and so
        pace 0.5 may also stand still for free: that is how a pedestrian's stop (at a
        crossing, say) stays in place.
    ``still_cosine``: a query frame whose cosine with the previous one (standardized)
        is above this repeats its view (``similarity.novelty``: 1 at or below it, 0 for an
        identical frame). A camera that does not move -- a walker waiting at a crossing, a
        dark or featureless stretch -- is not taking a second independent look at the
        route, so such a frame's distances move towards ``c`` (its evidence counts
        ``novelty``), and standing still is free for it under every pace hypothesis
        (walking on at the hypothesis' pace stays free too: ``still_stand``).
        Without it a 26-frame featureless Nordland stretch "proved" one look-alike
        summer frame 26 times and held it 11 frames past the rejoining: Nordland F1
        0.977 -> 0.986 (docs/accuracy_history.md, study (h)). Walking frames on Gardens Point
        stay below 0.8 (median 0.33): nothing there changes. 1 = every frame counts.
    ``still_baseline_s``: online: "repeats its view" compares a frame with the one at
        least this many seconds before (the previous frame when frames have no clock):
        at 10 frames/s a walking camera's next frame looks almost the same, over a
        second it does not. 1.0: the spacing of the datasets' frames, so every figure
        measured on them is unchanged.
    ``still_stand``: online: how much a repeated view charges walking on (0: walking
        on at the track's pace stays free, as it always was; 1: the stand-still prior
        ``step_penalty * s``). 1 holds a walker's stop (Gardens Point day stop walk,
        tuning set, P 0.90 / R 0.84 -> 0.996 / 0.98, no other tuning walk changed) but
        also holds a train on Nordland's featureless stretches while it moves: the
        constant-pace Nordland pair fell F1 0.991 -> 0.914 (0.1: 0.954, 0.25: 0.931,
        0.5: 0.922), beyond the 0.01 the constant-pace table may lose. Kept at 0 until a
        rule tells a standing walker from a moving camera that sees little change.
    ``standing_drift``: online: a frame that repeats its view comes from a camera
        standing still when the view two ``still_baseline_s`` back differs from it at
        most this many times as much as the view one baseline back
        (``similarity.standing``: a standing camera's views differ by noise alone, a
        moving one's drift); walking on then costs the stand-still prior, as
        ``still_stand`` 1 does for every repeat. 0 = never. Tried at 1.2 on 2026-12-15
        (set before measuring: twice the time, at most a fifth more change; the tuning
        set's stop frames lie at 0.91-1.05, 5th-95th percentile) against a rule set
        before measuring (ship if no tuning walk gets worse and no pair of
        docs/accuracy.md loses more than 0.01 F1): the day stop walk P 0.901 / R 0.844
        -> 0.996 / 0.979, every other tuning walk the same; report-only, every stop walk
        rose (night F1 0.789 -> 0.956, corridor 0.715 -> 0.763, Nordland 0.804 ->
        0.926) and all 64 walks' position claims 896/959 -> 908/963 right. But the
        constant-pace Nordland pair fell F1 0.991 -> 0.970 (its first-third pair 0.955
        -> 0.954): 67 of its 101 changed answers lie in the dark stretch after its
        too-dark start (frames 131-197), where the view is noise whether the train moves
        or not, so it ships off. Telling standing from moving in the dark wants another
        sensor (the OAK-D's IMU), not the view.
    ``still_accel_std``, ``still_accel_samples``: online, with a camera that has an IMU
        (``Frame.motion``, ``match/standing.py``): the walker stands when the
        acceleration's magnitude varied less than this (m/s^2) over the last second, on
        at least this many readings; walking on then costs the stand-still prior,
        whatever the view does, and a moving walker stays free to walk on where the view
        repeats. Without a verdict (no IMU, too few readings) the view decides, as
        before. 0.3 m/s^2: between a standing wearer's sway and sensor noise (about
        0.02-0.15) and the shake of walking steps, even slow ones with a cane (0.5 and
        more), chosen before any use from typical figures of body-worn accelerometers,
        not measured here (no dataset of this project records an IMU); 20 readings: a
        fifth of a second's at the OAK's 100 Hz (``capture/oak.py``). What an ideal
        standing signal gives on the stop walks is in docs/honest_walks.md (day stop
        walk F1 0.871 -> 0.996).
    ``paces``: the walk's pace relative to the recording (route seconds per walk
        second) is unknown -- a blind pedestrian with a cane usually walks slower than
        the helper who recorded the route, and speeds up and slows down -- so the online
        matcher keeps one track per pace hypothesis, each with its own motion prior
        centred on ``pace * dt / spacing`` route frames, from the frames' own
        timestamps (``match/stream.py``). 0.5..2 in sixths up to 1.5 (each a whole
        number of sub-columns at ``subdivide`` 6). The range is the sliding window's four
        paces (a pace-1 prior alone had broken 0.5x and 2x walks, F1 0.2-0.6 on Gardens
        Point, e2b510a); the sixths were chosen with ``subdivide``, below.
    ``subdivide``: route columns per recorded frame (``online.SubColumns``): each pace
        then advances a whole number of columns per frame, so no track can drift at
        another pace for free (with whole frames, pace 1.5 alternated steps 1 and 2 at
        no cost and followed a 2x walk lagging behind it).
        Chosen with ``step_penalty`` and ``pace_switch_cost`` on the tuning set only
        (Gardens Point day honest walks, docs/honest_walks.md), by mean F1 over its 13
        non-stop walks, among settings that keep the demo walk's bar (P >= 0.95,
        tests/test_demo_embedder.py), from {4 with paces in quarters, 6 with paces in
        sixths} x step_penalty {0.2, 0.3, 0.4} x pace_switch_cost {0.5, 1.0, 1.5}:
        6 / 0.3 / 1.5 gave 0.905 (6 / 0.4 / 1.5: 0.908 but the demo walk fell to
        P 0.88; 4 / 0.2 / 1.5: 0.895; whole frames with paces 0.5..2 in halves, the
        sliding window's: 0.85). On that set: 2x walk F1 0.70 -> 0.91, 0.5x 0.74 ->
        0.94, 0.67x 0.64 -> 0.98, 1x 0.995 unchanged.
    ``candidates``: "auto" (shipped) steps, on a route of more than
        ``online.SPARSE_ABOVE`` columns, only the columns whose nodes can change an
        answer: the matched tracks that are cheaper than joining the route from the
        off-route node beside them, where they can reach in one frame, and
        ``index_window`` frames around the ``index_candidates`` frames the route's PCA
        index finds most alike to the frame (where a new track may start). The off-route
        nodes of every other column are kept exactly, as a step function
        (``match/hidden_row.py``). "all" steps every column (the recursion tested against
        OR-Tools): the exact mode "auto" is checked against. The same P / R / F1 on all
        8 accuracy pairs, and on the 64 honest walks forced to the restricted mode
        (``benchmarks/guidance_walks.py --sparse``) 63 identical on every figure and
        one F1 0.0018 lower (docs/performance.md); 20 and 2: the first sparse version's
        values, not tuned (with 200 candidates, every Gardens Point frame, no answer
        changed).
    ``beam``: candidates "auto": the most separate stretches of matched tracks each of two
        rankings carries on to the next frame (``match/beam.py``; 0: no limit, the
        restricted step's exact form). Set on 2026-12-15 for the bench's tiled long
        routes (issue 13: every place there 56 times; the 100k-frame route held 97
        stretches at the median frame), against a rule set before the runs: no figure
        of the 8 accuracy pairs and no walk of the honest protocols in restricted mode
        (``--sparse``) may change. None changed at 32 or 16 (the honest walks' routes
        hold at most 20 stretches, cut on one frame at 16; the Nordland pairs up to 75,
        cut on 463 of their 3,576 frames at 16), and the Nordland pairs not even at 8
        or 4. 16, of the values that keep every figure, is the one that meets the 5 ms
        target at 100k frames with room on this machine (push p50 in one process 2.7-3.1
        ms, 32: 4.0-4.8, none: 6.8-7.6), four times the least that changed nothing.
        Either ranking alone changed a Nordland pair at 32 (the module's doc).
    ``pace_prior``: offline matcher only: cost added to a whole walk explained at a pace
        other than 1. 0.75: with 0.5 the sliding window's F1 fell to 0.78 / 0.59 (Gardens
        Point right vs left, night vs left), with 0.75 it was 0.96 / 0.997 (docs/accuracy_history.md,
        study (d)); not measured again for the offline matcher.
    ``pace_cost``: online: cost per walk second of a track at a pace other than the
        recording's (0.025: what the sliding window of 30 frames charged per frame
        before, kept). Swept on the tuning set on 2026-12-15 (matcher F1 of the 13
        non-stop day walks; 0 / 0.005 / 0.01 / 0.015 / 0.02 / 0.025 / 0.05: mean 0.872 /
        0.902 / 0.910 / 0.913 / 0.911 / 0.905 / 0.882). 0.015 raised pace_1.5 0.925 ->
        0.970 and pace_var 0.508 -> 0.571 and changed no other day walk's F1 nor any
        pair of docs/accuracy.md, but it failed the rule set before the run (no tuning
        walk worse on any figure of the honest table): with other paces cheaper the
        first fix comes about 2 frames later, so 7 of the 16 day walks state one
        position fewer (a first "where am I?" answered "Position uncertain.";
        detour_a's claims 18/22 -> 17/21 right). Kept at 0.025. Measured after that
        decision (docs/honest_walks.md, so those walks can no longer judge it): the
        report-only night walks at other paces rose from F1 0.04-0.30 to 0.82-0.89.
    ``pace_switch_cost``: online: a track that changes pace by dv pays
        ``pace_switch_cost * dv`` (1.5 kept from the sliding window; 0.2 and 0.5 were
        tried on the tuning set and lost 0.05-0.25 F1 on constant paces for at most
        +0.1 on the varying pace).
    ``relocalize_cost``: online: every node's path cost is capped at this much above the
        cheapest node, so a walker who skipped part of the route is found again at a
        bounded price (the sliding window's ``window_memory`` cap, 3.0, applied every
        frame). 8.0: the same figures as 3.0 on every tuning walk, and a recording gap
        whose walked part resembles what follows stays "off route" 10+ frames longer
        (tests/test_match_memory_and_gaps.py).
    ``c_kappa``: with ``c = "auto"``, how many spreads of the route's far-frame cosines a
        match must beat (``hidden_cost.py``; 1.0: the first design's value, Gardens
        Point c = 0.96).
    ``c_floor``, ``c_ceil``: with ``c = "auto"``, the bounds the route's own ``c`` is
        kept within (0.85 and 0.99: the first design's, not tuned; no route of the
        datasets reaches either: Gardens Point 0.96, the corridor 0.92, Nordland 0.93).
    ``c_short``: with ``c = "auto"``, the ``c`` of a route too short to measure the
        spread on (about 20 s of recording or less, 22 frames at 1 frame/s: far-frame
        pairs are more than ``hidden_cost.FAR_GAP_S`` = 10 s apart): 0.95, the Gardens
        Point value, a middle choice (the first design's).
    ``gap_factor``, ``max_fill_s``: with ``fill_gaps``, a recording step this many times
        the usual spacing has frames missing in it, filled with at most this much
        walking (``route_axis.py``; 1.5 and 60 s, from the first design).
    ``entry_off_confidence``, ``entry_fix_confidence``: an "off route" answer this
        confident counts towards ``entry_after``; a matched answer this confident is the
        walk's first fix (``route_entry.py``; 0.5 and 0.7, study (i)).
    ``confidence_tau``: distance units of the confidence scale (``online`` module doc;
        0.2 = three frames of clear evidence give 0.95), kept from the first design.
    ``switch_cost``: extra cost on edges between a matching and a hidden node, so that
        leaving or rejoining the route takes a few frames of evidence, not one odd frame.
        0.3 since the pace hypotheses came in (0.2 before; docs/accuracy_history.md, matcher
        versions, no figure for the change); a lower one was worse everywhere with the
        sliding window (docs/accuracy_history.md, history). Swept with the streaming
        matcher on the tuning set on 2026-12-15 (docs/honest_walks.md): 0.15 lifted the
        varying pace 0.508 -> 0.667 but lowered 12 of the 17 day walks' F1 (mean 0.913 ->
        0.882), 0.5 gave 0.901; kept.
    ``f``: units of flow (the paper uses 1; 1 gives a single path).
    ``window``: query frames after the first fix during which the entry prior stays
        (``route_entry``). 30: the sliding window's W (study (d): its best mean F1,
        0.982), kept for this when the window went (52a6132); not tuned for it.
    ``prior_frames``: weight, in pseudo-frames, of the route's own statistics used as the
        prior of the query's running mean/std until the walk has given real frames.
        10: the first design's value, not tuned (study (c) measured the online statistics
        with it: recall@1 0.775, against 0.793 with the whole traverse's).
    ``ratio``: ratio-test threshold of the single-frame matcher (best/second-best distance
        in ``1 - cos`` units, accepted when below it). 0.9: the first design's, not tuned.
    ``min_confidence``: the online matcher answers "off route" for a matched frame whose
        confidence is below this (a wrong confident cue is worse than silence). 0.3 lifted
        off-route precision (0.70 -> 0.83, 0.82 -> 0.90 on the Gardens Point off-route
        file) at a recall cost of at most 0.04 on the aligned sets.
    ``scale``: integer scaling of costs for OR-Tools (costs are rounded to 1/scale).
        1000: the first design's value, not tuned. At most 10^5: the streaming matcher
        holds costs in 32 bits (``stream.COST``), and 100 distance units (the most any
        cost setting may be) must stay far below its out-of-reach value.
    ``solver``: ``"ortools"`` (the paper's min-cost flow, OR-Tools SimpleMinCostFlow) or
        ``"dp"`` (default: the same optimum computed as a shortest path over the same DAG,
        valid for ``f == 1``; tests check both against exhaustive enumeration). One unit
        of flow through a DAG is a shortest path, and the DP solves it in 1-8 ms per
        frame where OR-Tools takes 30 ms (N=200) to 440 ms (N=1788) at W=20.
    ``entry_prior``, ``entry_free``, ``entry_after``: a walk that began away from the
        route (``entry_after`` consecutive confident "off route" answers before any fix)
        is heading for the route's start, so joining the route beyond its first
        ``entry_free`` columns costs up to ``entry_prior``, rising over the next
        ``entry_free`` columns, until one window after the first fix
        (``match/route_entry.py``; online matcher only). A walk that starts on the
        route, anywhere along it, is unaffected. Gardens Point night walk with the first
        third of the route removed: first fix 36 -> 20 frames after reaching the start
        (docs/guidance.md). 0 = the paper's free entry. 0.5 / 10 / 10: the values it came
        with (64c27c5); 0.3 or 1.0, ``entry_free`` 5 or 20 and ``entry_after`` 5 or 20 gave the same
        20 frames. ``entry_after`` 10 lies between the at most 2 confident "off route"
        answers in a row of walks that start on the route and the 18-69 of the walks that
        start off it (docs/accuracy_history.md, study (i)).
    ``fill_gaps``: where the route's timestamps jump (a camera drop-out, refused frames,
        a part cut out), put unrecorded columns into the graph so that a path crosses
        the gap at walking pace instead of in one step (``match/route_axis.py``). Needs
        the route's timestamps (``make_matcher(..., route_times=...)``). On by default: on
        a route with such a hole it moved gp_detour_day's first "off route" from 34 frames
        to 3 (docs/accuracy_history.md, "Route time axis").
    """

    c: float | Literal["auto"] = setting(
        "auto", 'cost of an off-route (hidden) node in 1 - cos units; "auto" derives it from the route',
        **_COST)
    k_plus_1: int = setting(4, "children per node: the route may advance 0..k_plus_1 - 1 frames per query frame",
                            lo=1, hi=64)
    step_penalty: float = setting(0.3, "cost per route frame of advancing other than the pace track expects",
                                  **_COST)
    paces: tuple[float, ...] = setting(
        (0.5, 2 / 3, 5 / 6, 1.0, 7 / 6, 4 / 3, 1.5, 5 / 3, 2.0),
        "walk pace hypotheses, route seconds per walk second (each <= k_plus_1 - 1)", lo=0, min_items=1)
    pace_prior: float = setting(0.75, "offline matcher: cost of explaining a whole walk at a pace other than 1",
                                **_COST)
    switch_cost: float = setting(0.3, "extra cost of leaving or rejoining the route", **_COST)
    f: int = setting(1, "units of flow (1 = a single path; solver dp needs 1)", lo=1, hi=100)
    window: int = setting(30, "query frames after the first fix during which the entry prior stays",
                          lo=1, hi=100_000)
    prior_frames: float = setting(10.0, "weight in frames of the route's statistics as the query's prior",
                                  lo=0, hi=1e15)
    ratio: float = setting(0.9, "single-frame matcher: best/second-best distance ratio accepted below it",
                           lo=0, lo_open=True, hi=100)
    min_confidence: float = setting(0.3, 'a match less confident than this is answered "off route"',
                                    lo=0, hi=1)
    scale: int = setting(1000, "OR-Tools cost scaling (costs rounded to 1/scale)", lo=1, hi=10**5)
    solver: Literal["ortools", "dp"] = setting("dp", "dp = shortest path (fast), ortools = min-cost flow")
    fill_gaps: bool = setting(True, "cross gaps in the route's timestamps at walking pace")
    pace_switch_cost: float = setting(1.5, "online: cost per unit of pace change", **_COST)
    still_cosine: float = setting(0.8, "a frame this alike (cosine) to the previous one repeats its view",
                                  lo=0, hi=1)
    entry_prior: float = setting(0.5, "cost of joining the route beyond its start on a walk begun off it",
                                 **_COST)
    entry_free: int = setting(10, "route columns at its start that are free to join", lo=1, hi=100_000)
    entry_after: int = setting(10, 'confident "off route" answers before the entry prior applies',
                               lo=1, hi=100_000)
    pace_cost: float = setting(0.025, "online: cost per walk second at a pace other than 1", **_COST)
    relocalize_cost: float = setting(8.0, "cap on a node's path cost above the cheapest (finding a skip again)",
                                     **_COST)
    confidence_tau: float = setting(0.2, "distance units of the confidence scale", lo=0, lo_open=True, hi=100)
    subdivide: int = setting(6, "route columns per recorded frame", lo=1, hi=60)
    candidates: Literal["auto", "all"] = setting("auto", "auto = step only the columns that can change "
                                                 "an answer; all = every route column (exact check)")
    index_candidates: int = setting(20, "candidates auto: route frames the PCA index proposes",
                                    lo=1, hi=100_000)
    index_window: int = setting(2, "candidates auto: frames kept around each proposed one", lo=0, hi=100_000)
    beam: int = setting(16, "candidates auto: the most separate stretches of tracks carried on to the next "
                        "frame (0 = no limit)", lo=0, hi=10**9)
    still_accel_std: float = setting(0.3, "IMU: the walker stands when the acceleration's magnitude varies "
                                     "less than this over a second (m/s^2; 0 = never)", lo=0, hi=100)
    still_accel_samples: int = setting(20, "IMU: fewest readings in that second for a verdict", lo=2,
                                       hi=100_000)
    still_baseline_s: float = setting(1.0, '"repeats its view" compares with the frame this many seconds back',
                                      lo=0, hi=3600)
    still_stand: float = setting(0.0, "how much a repeated view charges walking on (0 free, 1 stand-still)",
                                 lo=0, hi=1)
    standing_drift: float = setting(0.0, "a repeated view is standing still when the view two baselines back "
                                    "differs at most this many times the one back (0 = never)", lo=0, hi=100)
    c_kappa: float = setting(KAPPA, 'c "auto": spreads of far-frame cosines a match must beat',
                             lo=0, lo_open=True, hi=100)
    c_floor: float = setting(C_FLOOR, 'c "auto": the least c a route may get', lo=0, hi=2)
    c_ceil: float = setting(C_CEIL, 'c "auto": the most c a route may get', lo=0, hi=2)
    c_short: float = setting(C_SHORT, 'c "auto": the c of a route too short to measure', lo=0, hi=2)
    gap_factor: float = setting(GAP_FACTOR, "fill_gaps: a step this many usual spacings long has frames missing",
                                lo=1, lo_open=True, hi=1000)
    max_fill_s: float = setting(MAX_FILL_S, "fill_gaps: most walking seconds filled into one gap",
                                lo=0, hi=3600)
    entry_off_confidence: float = setting(OFF_CONFIDENCE, 'an "off route" answer this confident counts towards'
                                          " entry_after", lo=0, hi=1)
    entry_fix_confidence: float = setting(FIX_CONFIDENCE, "a match this confident is the walk's first fix",
                                          lo=0, hi=1)

    def __post_init__(self) -> None:
        check_fields(self, "[match]")
        if any(v > self.k_plus_1 - 1 for v in self.paces):
            raise ConfigError(f"[match] paces must be in [0, k_plus_1 - 1] = [0, {self.k_plus_1 - 1}], "
                              f"got {list(self.paces)}")
        if len(self.paces) > 16:  # ``stream.Pointers.paces`` keeps a pace in 4 bits
            raise ConfigError(f"[match] paces: at most 16 paces, got {len(self.paces)}")
        if self.c_floor > self.c_ceil:
            raise ConfigError(f"[match] c_floor ({self.c_floor}) must not be above c_ceil ({self.c_ceil})")
        if self.solver == "dp" and self.f != 1:
            raise ConfigError("[match] solver 'dp' needs f == 1")

    def hidden_cost(self, spread: float | None) -> float:
        """``c`` for a route whose far-frame cosine spread is ``spread`` (None: too short
        to measure): the fixed value, or the ``c = "auto"`` rule within its declared
        bounds. The one place both matchers resolve it."""
        if self.c != "auto":
            return float(self.c)
        return hidden_cost_from_spread(spread, self.c_kappa, self.c_floor, self.c_ceil, self.c_short)

    def step_costs(self, novelty: np.ndarray | None = None) -> list:
        """Per-step matching->matching edge costs (k+1,), one array per pace hypothesis;
        with ``novelty`` (T,) one row per query row (T, k+1): a frame that repeats the
        view before it (novelty 0) is a walker standing still, under every hypothesis
        (the motion prior of pace 0), and in between the two priors mix."""
        from intoer_app.match.flow import motion_step_cost

        costs = [motion_step_cost(self.k_plus_1, self.step_penalty, v) for v in self.paces]
        if novelty is None or np.all(np.asarray(novelty) >= 1.0):
            return costs
        w = np.asarray(novelty, np.float64)[:, None]
        still = motion_step_cost(self.k_plus_1, self.step_penalty, 0.0)[None, :]
        return [w * c + (1.0 - w) * np.minimum(c, still) for c in costs]

    def with_(self, **changes: object) -> "FlowParams":
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)  # type: ignore[arg-type]
