"""Choosing the hidden cost ``c`` for a route nobody has labelled.

``c`` is the distance above which the graph prefers "off route" to a match (seed 002
Sec. 4.6). The paper grid-searched it with ground truth; a user recording a new route
has none, so ``auto_hidden_cost`` derives it from the route's own descriptors.

Rule (measured on the public sets, see benchmarks/match_accuracy.py): with standardized
descriptors, an unrelated pair has cos ~ 0, i.e. ``d = 1 - cos`` ~ 1, whatever the
route; a true match under a condition change is clearly below it. What varies between
routes is how far below 1 the *best wrong* route frame gets: a route that looks the same
everywhere (a corridor) offers close impostors. So c is placed at the level of the best
impostor a route frame finds among route frames that are far from it in time
(|i - j| > ``gap``), a low quantile of those minima. Any stretch of the walk that only
matches this well is not better evidence than a look-alike elsewhere on the route.
"""

from __future__ import annotations

import numpy as np

from intoer_app.match.similarity import cosine_distance


def impostor_minima(route_z: np.ndarray, gap: int = 10, max_rows: int = 400) -> np.ndarray:
    """For (up to ``max_rows`` evenly spaced) route frames: the smallest ``1 - cos`` to a
    route frame more than ``gap`` frames away. Empty when the route is too short."""
    n = route_z.shape[0]
    if n <= 2 * gap + 1:
        return np.empty(0, np.float32)
    rows = np.unique(np.linspace(0, n - 1, min(n, max_rows)).astype(int))
    d = cosine_distance(route_z[rows], route_z)
    far = np.abs(rows[:, None] - np.arange(n)[None, :]) > gap
    return np.where(far, d, np.inf).min(axis=1)


def auto_hidden_cost(
    route_z: np.ndarray, gap: int = 10, quantile: float = 0.5, floor: float = 0.85, ceil: float = 1.0
) -> float:
    """The hidden cost for this route (see the module doc); clipped to [floor, ceil]
    because a very short or very repetitive route gives a poor estimate."""
    mins = impostor_minima(route_z, gap)
    if mins.size == 0:
        return ceil
    return float(np.clip(np.quantile(mins, quantile), floor, ceil))
