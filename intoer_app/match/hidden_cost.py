"""Choosing the hidden cost ``c`` for a route nobody has labelled.

``c`` is the distance above which the graph prefers "off route" to a match (seed 002
Sec. 4.6). The paper grid-searched it with ground truth; a user recording a new route
has none, so ``auto_hidden_cost`` derives it from the route's own descriptors.

Rule: after per-traverse standardization, two unrelated frames have cos ~ 0, i.e.
``d = 1 - cos`` ~ 1, and their cosines scatter around 0 with a spread that depends on
the route (how many independent directions its descriptors really use: a corridor
or a train line look alike everywhere and scatter wider than a campus walk). The route
shows that spread itself: the cosines between its own frames more than ``FAR_GAP_S``
seconds apart (different places; ``far_gap``). A match must be at least ``kappa`` such
spreads more similar than unrelated frames:

    c = 1 - kappa * spread(cos of far-apart route frames),   spread = 1.4826 * MAD

clipped to [floor, ceil]. With kappa = 1 this gives c = 0.96 on Gardens Point (0.96
on its first 100 frames), 0.92 on the corridor and 0.93 on Nordland; the benchmark
(benchmarks/match_accuracy.py) measures the result.
"""

from __future__ import annotations

import numpy as np

from intoer_app.match.route_axis import usual_spacing

KAPPA = 1.0
C_FLOOR, C_CEIL = 0.85, 0.99  # the first design's bounds (FlowParams.c_floor / c_ceil)
C_SHORT = 0.95  # a route too short to measure: the Gardens Point value, a middle choice
# Frames this far apart in time show different places: 10 s of walking, the 10 frames the
# rule was set with at the public datasets' 1 frame/s. Counted in frames, the gap would
# make a route recorded at 10 frames/s (the live camera's rate) count views 1 s apart as
# unrelated, which widens the spread and lowers c: on Gardens Point's day_left (1 frame/s),
# counting views 1-10 s apart as unrelated too gives c 0.959 instead of 0.962 on the
# whole route and 0.940 instead of 0.952 on its last 80 frames.
FAR_GAP_S = 10.0
FAR_GAP_FRAMES = 10  # the same, for a route without a clock


def far_gap(route_times=None) -> int:
    """Frames more than this apart count as different places: ``FAR_GAP_S`` at the
    route's own frame spacing (``FAR_GAP_FRAMES`` without timestamps)."""
    spacing = usual_spacing(route_times)
    if spacing is None:
        return FAR_GAP_FRAMES
    return max(1, int(round(FAR_GAP_S / spacing)))


def far_cosine_spread(route_z: np.ndarray, gap: int = FAR_GAP_FRAMES, max_rows: int = 400) -> float | None:
    """Robust spread of cosines between route frames more than ``gap`` frames apart
    (up to ``max_rows`` evenly spaced rows); None when the route is too short."""
    n = route_z.shape[0]
    return _far_spread(lambda f: route_z[f], n, gap, max_rows, n)


def far_cosine_spread_vectors(rv, gap: int = FAR_GAP_FRAMES, max_rows: int = 400, max_cols: int = 2000) -> float | None:
    """``far_cosine_spread`` for a route held as ``RouteVectors``: the same rows against
    every column up to ``max_cols`` route frames (evenly spaced beyond), so a long route
    costs a bounded start-up (the same value as the float version up to 2000 frames)."""
    return _far_spread(rv.z, len(rv), gap, max_rows, max_cols)


def _far_spread(z_of, n: int, gap: int, max_rows: int, max_cols: int) -> float | None:
    if n <= 2 * gap + 2:
        return None
    rows = np.unique(np.linspace(0, n - 1, min(n, max_rows)).astype(int))
    cols = np.arange(n) if n <= max_cols else np.unique(np.linspace(0, n - 1, max_cols).astype(int))
    cos = z_of(rows) @ z_of(cols).T
    far = np.abs(rows[:, None] - cols[None, :]) > gap
    v = cos[far]
    v = v[np.isfinite(v) & (v != 0.0)]  # zero rows = skipped frames
    if v.size < 10:
        return None
    med = np.median(v)
    return float(1.4826 * np.median(np.abs(v - med)))


def hidden_cost_from_spread(spread: float | None, kappa: float = KAPPA, floor: float = C_FLOOR,
                            ceil: float = C_CEIL, short: float = C_SHORT) -> float:
    """The module doc's rule from a measured spread (None: the route is too short to
    tell, and ``short`` is the answer)."""
    if spread is None:
        return short
    return float(np.clip(1.0 - kappa * spread, floor, ceil))


def auto_hidden_cost(route_z: np.ndarray, kappa: float = KAPPA, gap: int = FAR_GAP_FRAMES, floor: float = C_FLOOR,
                     ceil: float = C_CEIL, short: float = C_SHORT) -> float:
    """The hidden cost for this route (see the module doc)."""
    return hidden_cost_from_spread(far_cosine_spread(route_z, gap), kappa, floor, ceil, short)
