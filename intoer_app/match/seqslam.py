"""SeqSLAM (Milford & Wyeth, ICRA 2012) as a baseline, on images rather than CNN descriptors.

Follows OpenSeqSLAM (Suenderhauf 2013) step by step so the baseline is the one the
field compares against, not a tuned variant:

1. each frame -> grey, resized to 64x32, patch-normalized (8x8 patches to zero mean and
   unit std; OpenSeqSLAM then rounds to uint8 around 127, which only quantizes, so the
   float values are kept);
2. difference matrix ``D[i, q]`` = mean absolute difference of route frame ``i`` and
   query frame ``q`` (sum of absolute differences / pixels);
3. local contrast enhancement along the route: ``DD[i, q] = (D[i, q] - mean) / std`` over
   route frames ``i - R/2 .. i + R/2`` (``R = 10``, sample std), then shifted so the
   minimum is 0;
4. straight trajectories over ``ds + 1`` query frames with route velocities
   ``moves / ds`` for integer moves ``vmin*ds .. vmax*ds`` (0.8 .. 1.2); a trajectory's
   score is the sum of ``DD`` along it; route frames past the end cost infinity;
5. best score and the uniqueness ratio ``best / best outside +-Rwindow/2`` of it
   (lower = more distinctive); a match is accepted when the ratio is below a threshold.

``seqslam_offline`` is the original, non-causal form (trajectory centred on the query).
``SeqSLAMMatcher`` is the causal form a walk can use: the trajectory *ends* at the current
query frame, and its end point is the reported route position. In the causal form the
global "minimum is 0" shift is not known in advance, so the shift is the minimum over
the columns in the current trajectory buffer (it does not change which trajectory wins).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import cv2
import numpy as np

from intoer_app.errors import ConfigError
from intoer_app.match.result import MatchResult


@dataclass(frozen=True)
class SeqSLAMParams:
    """OpenSeqSLAM's defaults; ``ratio`` = 1.0 accepts every match (sweep confidence instead)."""

    width: int = 64
    height: int = 32
    patch: int = 8
    ds: int = 10
    vmin: float = 0.8
    vmax: float = 1.2
    r_enhance: int = 10
    r_window: int = 10
    ratio: float = 1.0

    def __post_init__(self) -> None:
        if self.width % self.patch or self.height % self.patch:
            raise ConfigError(f"seqslam params: {self.width}x{self.height} is not a multiple of patch {self.patch}")
        if self.ds < 1 or not 0 < self.vmin <= self.vmax:
            raise ConfigError(f"seqslam params: need ds >= 1 and 0 < vmin <= vmax, got ds={self.ds} "
                              f"v={self.vmin}..{self.vmax}")
        if self.r_enhance < 2 or self.r_window < 0:
            raise ConfigError("seqslam params: r_enhance must be >= 2 and r_window >= 0")

    @property
    def moves(self) -> np.ndarray:
        """Integer route advances over ``ds`` query frames (OpenSeqSLAM's ``move``)."""
        lo = int(np.ceil(self.vmin * self.ds - 1e-9))
        hi = int(np.floor(self.vmax * self.ds + 1e-9))
        return np.arange(lo, hi + 1)


def preprocess(image_bgr: np.ndarray, params: SeqSLAMParams = SeqSLAMParams()) -> np.ndarray:
    """Frame -> float32 vector of the grey, downsampled, patch-normalized image."""
    img = np.asarray(image_bgr)
    grey = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY) if img.ndim == 3 else img
    small = cv2.resize(grey, (params.width, params.height), interpolation=cv2.INTER_AREA)
    p = params.patch
    blocks = small.astype(np.float64).reshape(params.height // p, p, params.width // p, p)
    mean = blocks.mean(axis=(1, 3), keepdims=True)
    std = blocks.std(axis=(1, 3), keepdims=True)
    norm = (blocks - mean) / np.where(std > 1e-6, std, 1.0)
    return norm.reshape(-1).astype(np.float32)


def difference_column(route: np.ndarray, query: np.ndarray) -> np.ndarray:
    """Mean absolute difference of one query vector against every route vector."""
    return np.abs(route - query[None, :]).mean(axis=1)


def enhance_column(d: np.ndarray, r: int) -> np.ndarray:
    """Local contrast enhancement of one difference column along the route (step 3)."""
    n = d.shape[0]
    i = np.arange(n)
    a = np.maximum(0, i - r // 2)
    b = np.minimum(n - 1, i + r // 2) + 1
    c1 = np.r_[0.0, np.cumsum(d, dtype=np.float64)]
    c2 = np.r_[0.0, np.cumsum(d.astype(np.float64) ** 2)]
    cnt = (b - a).astype(np.float64)
    mean = (c1[b] - c1[a]) / cnt
    var = np.maximum((c2[b] - c2[a]) - cnt * mean**2, 0.0) / np.maximum(cnt - 1, 1)
    std = np.sqrt(var)
    return (d - mean) / np.where(std > 1e-12, std, np.inf)


def _uniqueness(score: np.ndarray, r_window: int) -> tuple[int, float, float]:
    """Index of the best score, the score, and best / best-outside-the-window (step 5)."""
    best = int(np.argmin(score))
    s = float(score[best])
    outside = np.ones(score.shape[0], dtype=bool)
    outside[max(0, best - r_window // 2): best + r_window // 2 + 1] = False
    rest = score[outside & np.isfinite(score)]
    if rest.size == 0 or not np.isfinite(s):
        return best, s, 1.0
    second = float(rest.min())
    ratio = s / second if second > 0 else (0.0 if s < second else 1.0)
    return best, s, float(ratio)


class SeqSLAMMatcher:
    """Causal SeqSLAM over a recorded route: ``.push(vector, t) -> MatchResult``.

    ``route`` holds :func:`preprocess` vectors of the route frames, one per row. The
    reported ``confidence`` is ``1 - ratio`` clipped to [0, 1]; ``similarity`` is minus the
    best trajectory score (higher = better); ``best_index`` is the trajectory's end point
    before the ratio threshold.
    """

    name = "seqslam"

    def __init__(self, route: np.ndarray, params: SeqSLAMParams = SeqSLAMParams()) -> None:
        self.route = np.asarray(route, dtype=np.float32)
        if self.route.ndim != 2 or self.route.shape[0] < 2:
            raise ConfigError("seqslam: the route needs at least 2 preprocessed frames")
        self.params = params
        self._cols: deque[np.ndarray] = deque(maxlen=params.ds + 1)
        self._n = 0

    def reset(self) -> None:
        self._cols.clear()

    def push(self, vector: np.ndarray, timestamp: float = 0.0) -> MatchResult:
        p = self.params
        d = difference_column(self.route, np.asarray(vector, dtype=np.float32))
        self._cols.append(enhance_column(d, p.r_enhance))
        cols = np.stack(self._cols)  # (L, N), last row = current frame
        cols = cols - cols.min()
        length = cols.shape[0]
        n = cols.shape[1]
        ends = np.arange(n)
        score = np.full(n, np.inf)
        t = np.arange(length)
        for move in p.moves:
            v = move / p.ds
            # trajectory start s, positions s + floor(v t); indexed by its end e
            offs = np.floor(v * (length - 1) + 1e-9).astype(int) - np.floor(v * t + 1e-9).astype(int)
            idx = ends[:, None] - offs[None, :]  # (N, L)
            ok = idx >= 0
            vals = np.where(ok, cols[t[None, :], np.clip(idx, 0, n - 1)], np.inf)
            score = np.minimum(score, vals.sum(axis=1))
        best, s, ratio = _uniqueness(score, p.r_window)
        q = self._n
        self._n += 1
        accepted = ratio < p.ratio or p.ratio >= 1.0
        return MatchResult(query_index=q, route_index=best if accepted and np.isfinite(s) else None,
                           confidence=float(np.clip(1.0 - ratio, 0.0, 1.0)),
                           similarity=-s if np.isfinite(s) else 0.0, best_index=best,
                           timestamp=timestamp)

    def run(self, vectors: np.ndarray) -> list[MatchResult]:
        return [self.push(v, float(i)) for i, v in enumerate(vectors)]


def difference_matrix(route: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """``D[i, q]`` for all pairs (route rows, query columns)."""
    return np.stack([difference_column(route, q) for q in queries], axis=1)


def seqslam_offline(route: np.ndarray, queries: np.ndarray,
                    params: SeqSLAMParams = SeqSLAMParams()) -> tuple[np.ndarray, np.ndarray]:
    """The original non-causal SeqSLAM: per query, (route index, uniqueness ratio).

    The trajectory spans query frames ``q - ds/2 .. q + ds/2``; queries too close to either
    end of the sequence get index -1 and ratio 1 (as in OpenSeqSLAM).
    """
    p = params
    d = difference_matrix(np.asarray(route, np.float32), np.asarray(queries, np.float32))
    dd = np.stack([enhance_column(d[:, q], p.r_enhance) for q in range(d.shape[1])], axis=1)
    dd = dd - dd.min()
    n, m = dd.shape
    ddp = np.vstack([dd, np.full((1, m), np.inf)])
    half = p.ds // 2
    t = np.arange(p.ds + 1)
    starts = np.arange(n)
    out_idx = np.full(m, -1, dtype=np.int64)
    out_ratio = np.ones(m)
    for q in range(half, m - (p.ds - half)):
        x = q - half + t
        score = np.full(n, np.inf)
        for move in p.moves:
            y = np.minimum(starts[:, None] + np.floor(move / p.ds * t + 1e-9).astype(int)[None, :], n)
            score = np.minimum(score, ddp[y, x[None, :]].sum(axis=1))
        best, s, ratio = _uniqueness(score, p.r_window)
        # OpenSeqSLAM reports the trajectory start + ds/2, i.e. its position at query q
        out_idx[q] = min(best + half, n - 1)
        out_ratio[q] = ratio
    return out_idx, out_ratio
