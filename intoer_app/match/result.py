"""What the matcher tells the rest of the app about one query frame."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class MatchResult:
    """The matcher's answer for query frame ``query_index``.

    ``route_index`` is the matched route frame, or ``None`` when the frame has no
    position: judged off route (the flow went through a hidden node), or ``unsure``, when
    the cheapest path is on the route but its place is not known well enough to state
    (confidence below the matcher's ``min_confidence``). ``confidence`` in [0, 1] is how
    much the answer may be trusted; the cue policy stays silent about position when it
    is low. ``novelty`` (0..1, ``similarity.novelty``) is how much new evidence the frame
    brought: about 0 when it repeats the view before it (a walker standing still), so
    that an unsure answer then is not taken as a sign of having left the route.
    ``standing`` is the IMU's verdict for the frame (``match/standing.py``): True when
    the walker stands, False when moving, None without one (no IMU, too few readings,
    or a matcher that does not use it).
    ``similarity`` is the raw standardized cosine similarity of the chosen pair (for
    diagnostics), ``best_index`` the single-frame nearest neighbour.

    ``recent`` is the window solution's answer for the newest few query frames, oldest
    first, ending with this frame's (route index or ``None``). A sequence matcher
    revises earlier frames as new ones arrive, so when the walker leaves (or rejoins)
    the route the whole departure shows up here at once, several frames back, while the
    per-frame answers only ever report the newest frame. Empty for matchers without a
    window.
    """

    query_index: int
    route_index: int | None
    confidence: float
    similarity: float = 0.0
    best_index: int | None = None
    timestamp: float = 0.0
    recent: tuple[int | None, ...] = ()
    unsure: bool = False
    novelty: float = 1.0
    standing: bool | None = None

    @property
    def on_route(self) -> bool:
        return self.route_index is not None
