"""Tunable parameters of the matchers, with the defaults the app ships.

The defaults were chosen once on public data (see ``benchmarks/match_accuracy.py``) and
are used unchanged on every route: a user walking a new route has no ground truth to
tune anything with, which is why the hidden cost defaults to ``"auto"``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from intoer_app.errors import ConfigError


@dataclass(frozen=True)
class FlowParams:
    """Parameters of the data association graph (seed 002 Sec. 3.2 / 4.6) and its use.

    Costs are in distance units, ``d = 1 - cos`` of standardized descriptors, in [0, 2]
    (``match/similarity.py``): a matching node costs its ``d``, a hidden node ``c``.

    ``c``: cost of entering a hidden (off-route) node, in the same units, or ``"auto"``
        to derive it from the route itself (``match/hidden_cost.py``).
    ``k_plus_1``: children per node, i.e. the route may advance 0..k frames per query frame.
    ``step_penalty``: extra cost ``penalty * |s - 1|`` on a matching->matching edge that
        advances s route frames per query frame (0 = the paper's graph): a stretch matched
        to the route should move along it at about the recording's pace. Hidden (off-route)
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
        ``novelty``), and standing still is free under every pace hypothesis for it (a
        walker whose view stands still is most likely standing still; walking on at the
        hypothesis' pace stays free too, in case the stretch is only featureless).
        Without it a 26-frame featureless Nordland stretch "proved" one look-alike
        summer frame 26 times and held it 11 frames past the rejoining: Nordland F1
        0.977 -> 0.986 (docs/accuracy.md, study (h)). Walking frames on Gardens Point
        stay below 0.8 (median 0.33): nothing there changes. 1 = every frame counts.
    ``paces``: the walk's pace relative to the recording is unknown (the user may walk
        slower, or the camera run at another frame rate), so each window is solved once
        per pace hypothesis (route frames per query frame) with the motion prior centred
        on it, and the cheapest solution wins. Without this a pace-1 prior broke walks
        replayed at 0.5x or 2x (F1 0.2-0.6 on Gardens Point).
    ``pace_prior``: cost added to a window explained at a pace other than 1 (the
        recording's), so the permissive half-integer paces only win when the walk really
        is slower or faster, not to let a path wiggle onto look-alike frames.
    ``switch_cost``: extra cost on edges between a matching and a hidden node, so that
        leaving or rejoining the route takes a few frames of evidence, not one odd frame.
    ``f``: units of flow (the paper uses 1; 1 gives a single path).
    ``window``: query frames in the online sliding window.
    ``prior_frames``: weight, in pseudo-frames, of the route's own statistics used as the
        prior of the query's running mean/std until the walk has given real frames.
    ``ratio``: ratio-test threshold of the single-frame matcher (best/second-best distance
        in ``1 - cos`` units, accepted when below it).
    ``min_confidence``: the online matcher answers "off route" for a matched frame whose
        confidence is below this (a wrong confident cue is worse than silence). 0.3 lifted
        off-route precision (0.70 -> 0.83, 0.82 -> 0.90 on the Gardens Point off-route
        file) at a recall cost of at most 0.04 on the aligned sets.
    ``scale``: integer scaling of costs for OR-Tools (costs are rounded to 1/scale).
    ``solver``: ``"ortools"`` (the paper's min-cost flow, OR-Tools SimpleMinCostFlow) or
        ``"dp"`` (default: the same optimum computed as a shortest path over the same DAG,
        valid for ``f == 1``; tests check both against exhaustive enumeration). One unit
        of flow through a DAG is a shortest path, and the DP solves it in 1-8 ms per
        frame where OR-Tools takes 30 ms (N=200) to 440 ms (N=1788) at W=20.
    ``window_memory``: a window that slides on starts where the previous one said the
        walk was (its cheapest ways into the new first row), instead of the paper's free
        start, relative costs capped at this value (0 = free start). With a free start
        every window may explain its 30 frames from scratch -- e.g. as "off route, then
        the look-alike frames after a cut" on a night walk whose true matches are barely
        below ``c`` -- and forgets which pace it had settled on. The cap is the price of
        relocalizing anywhere else. Gardens Point day pair F1 0.956 -> 0.997, off-route
        file precision 0.83 -> 0.98 (docs/accuracy.md, study (g)).
    ``pace_switch_cost``: with ``window_memory``, each pace hypothesis keeps its own
        track; taking over from the cheapest track at another pace costs this (walks at
        0.5x / 2x keep their accuracy, a 1x walk stops flickering between paces).
    ``entry_prior``, ``entry_free``, ``entry_after``: a walk that began away from the
        route (``entry_after`` consecutive confident "off route" answers before any fix)
        is heading for the route's start, so joining the route beyond its first
        ``entry_free`` columns costs up to ``entry_prior``, rising over the next
        ``entry_free`` columns, until one window after the first fix
        (``match/route_entry.py``; online matcher only). A walk that starts on the
        route, anywhere along it, is unaffected. Gardens Point night walk with the first
        third of the route removed: first fix 36 -> 20 frames after reaching the start
        (docs/guidance.md). 0 = the paper's free entry.
    ``fill_gaps``: where the route's timestamps jump (a camera drop-out, refused frames,
        a part cut out), put unrecorded columns into the graph so that a path crosses
        the gap at walking pace instead of in one step (``match/route_axis.py``). Needs
        the route's timestamps (``make_matcher(..., route_times=...)``).
    """

    c: float | Literal["auto"] = "auto"
    k_plus_1: int = 4
    step_penalty: float = 0.2
    paces: tuple[float, ...] = (0.5, 1.0, 1.5, 2.0)
    pace_prior: float = 0.75
    switch_cost: float = 0.3
    f: int = 1
    window: int = 30
    prior_frames: float = 10.0
    ratio: float = 0.9
    min_confidence: float = 0.3
    scale: int = 1000
    solver: Literal["ortools", "dp"] = "dp"
    fill_gaps: bool = True
    window_memory: float = 3.0
    pace_switch_cost: float = 1.5
    still_cosine: float = 0.8
    entry_prior: float = 0.5
    entry_free: int = 10
    entry_after: int = 10

    def __post_init__(self) -> None:
        if self.k_plus_1 < 1:
            raise ConfigError(f"match params: k_plus_1 must be >= 1, got {self.k_plus_1}")
        if self.step_penalty < 0:
            raise ConfigError(f"match params: step_penalty must be >= 0, got {self.step_penalty}")
        if not self.paces or any(not 0 <= v <= self.k_plus_1 - 1 for v in self.paces):
            raise ConfigError(f"match params: paces must be in [0, k_plus_1 - 1], got {self.paces}")
        if self.switch_cost < 0:
            raise ConfigError(f"match params: switch_cost must be >= 0, got {self.switch_cost}")
        if self.f < 1:
            raise ConfigError(f"match params: f must be >= 1, got {self.f}")
        if self.window < 1:
            raise ConfigError(f"match params: window must be >= 1, got {self.window}")
        if not 0.0 <= self.still_cosine <= 1.0:
            raise ConfigError(f"match params: still_cosine must be in [0, 1], got {self.still_cosine}")
        if self.window_memory < 0 or self.pace_switch_cost < 0:
            raise ConfigError("match params: window_memory and pace_switch_cost must be >= 0")
        if self.entry_prior < 0 or self.entry_free < 1 or self.entry_after < 1:
            raise ConfigError("match params: entry_prior must be >= 0, entry_free and entry_after >= 1")
        if self.prior_frames < 0:
            raise ConfigError(f"match params: prior_frames must be >= 0, got {self.prior_frames}")
        if self.c != "auto" and not isinstance(self.c, (int, float)):
            raise ConfigError(f"match params: c must be a number or 'auto', got {self.c!r}")
        if self.solver not in ("ortools", "dp"):
            raise ConfigError(f"match params: solver must be 'ortools' or 'dp', got {self.solver!r}")
        if self.solver == "dp" and self.f != 1:
            raise ConfigError("match params: solver 'dp' needs f == 1")
        if self.scale < 1:
            raise ConfigError(f"match params: scale must be >= 1, got {self.scale}")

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
