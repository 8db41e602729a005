"""What the matcher tells the rest of the app about one query frame."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class MatchResult:
    """The matcher's answer for query frame ``query_index``.

    ``route_index`` is the matched route frame, or ``None`` when the frame is judged off
    route (the flow went through a hidden node). ``confidence`` in [0, 1] is how much the
    position may be trusted; the cue policy stays silent about position when it is low.
    ``similarity`` is the raw standardized cosine similarity of the chosen pair (for
    diagnostics), ``best_index`` the single-frame nearest neighbour.
    """

    query_index: int
    route_index: int | None
    confidence: float
    similarity: float = 0.0
    best_index: int | None = None
    timestamp: float = 0.0

    @property
    def on_route(self) -> bool:
        return self.route_index is not None
