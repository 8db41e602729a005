"""The route's descriptors as the matcher needs them, kept in their stored 8-bit form.

Every similarity the matcher uses is the cosine of two standardized, L2-normalized
descriptors (``similarity.standardize``). For a route frame stored as 8-bit code ``q``
with the model's affine code (``x = lo + q * step`` per dimension) and the route's
statistics (``mean``, ``std``):

    z = ((x - mean) / std) / |.| = (a + q * b) / n      a = (lo - mean) / std, b = step / std

so ``cos(z, zq) = (a . zq + q . (b * zq)) / n``: one dot product of the uint8 row with a
per-query vector, and a per-row norm ``n`` computed once. The route never has to be held
as floats (4x its stored size), and a step that needs only some route frames computes
only those rows.

The route's standardized rows projected on their own ``INDEX_DIMS`` principal axes give
approximate cosines for the whole route at a small fraction of the cost: the index
that proposes where a lost walker may be. (A Gaussian random projection, as seed 001
uses, found only 40 % of the exact top 5 among its top 10 on Gardens Point at 128
dimensions: standardized cosines are small, 0.1-0.3, and its error is 1 / sqrt(dims).)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from intoer_app.match import kernel
from intoer_app.match.hidden_cost import far_cosine_spread_vectors
from intoer_app.match.similarity import _EPS

CHUNK = 128  # rows converted to float at a time (4 MB of floats at 8192 dimensions; 128-512 run alike)
INDEX_DIMS = 128
PCA_ROWS = 2048


@dataclass(frozen=True)
class RouteIndex:
    """What a route needs before its first match, computed once when the recording
    finishes and stored in the route file: per-frame norms, the principal axes and the
    index projections, and the far-frame cosine spread behind the automatic hidden cost.
    """

    norm: np.ndarray  # (N,) float32
    axes: np.ndarray  # (D, r) float32
    proj: np.ndarray  # (N, r) float32
    spread: float | None

    def blobs(self) -> dict[str, bytes]:
        r = self.axes.shape[1]
        return {"index_norm": self.norm.astype(np.float32).tobytes(),
                "index_axes": self.axes.astype(np.float32).tobytes(),
                "index_proj": self.proj.astype(np.float32).tobytes(),
                "index_meta": f"{r} {'' if self.spread is None else repr(self.spread)}".encode()}

    @classmethod
    def from_blobs(cls, blobs: dict[str, bytes], n: int, d: int) -> "RouteIndex | None":
        """None when the file has no (or a damaged) index: it is then computed again."""
        try:
            r_text, spread_text = blobs["index_meta"].decode().split(" ")
            r = int(r_text)
            norm = np.frombuffer(blobs["index_norm"], np.float32)
            axes = np.frombuffer(blobs["index_axes"], np.float32).reshape(d, r)
            proj = np.frombuffer(blobs["index_proj"], np.float32).reshape(n, r)
        except (KeyError, ValueError):
            return None
        if norm.shape != (n,):
            return None
        return cls(norm, axes, proj, float(spread_text) if spread_text else None)


@dataclass(frozen=True)
class CodeMap:
    """The affine 8-bit code of the model: ``x = lo + code * step`` per dimension."""

    lo: np.ndarray  # (D,) float32
    step: np.ndarray  # (D,) float32

    @classmethod
    def of(cls, decode, dim: int) -> "CodeMap":
        """The map of a ``decode`` (codes -> floats) that is affine per dimension, as both
        of the model's codes are; the one derivation the route file's index and the
        matcher share."""
        lo = np.asarray(decode(np.zeros((1, dim), np.uint8)), np.float32)[0]
        step = np.asarray(decode(np.ones((1, dim), np.uint8)), np.float32)[0] - lo
        return cls(lo, step)


class RouteVectors:
    """Cosines between a standardized query and the route's frames (see the module doc).

    ``rows``: (N, D) uint8 codes with ``code_map``, or (N, D) float descriptors
    (``code_map`` None: lo 0, step 1)."""

    def __init__(self, rows: np.ndarray, mean: np.ndarray, std: np.ndarray,
                 code_map: CodeMap | None = None, prepared: RouteIndex | None = None) -> None:
        self.rows = rows if rows.dtype == np.uint8 else np.asarray(rows, np.float32)
        d = self.rows.shape[1]
        lo = np.zeros(d, np.float32) if code_map is None else np.asarray(code_map.lo, np.float32)
        step = np.ones(d, np.float32) if code_map is None else np.asarray(code_map.step, np.float32)
        s = np.maximum(np.asarray(std, np.float32), _EPS)
        self.a = ((lo - np.asarray(mean, np.float32)) / s).astype(np.float32)
        self.b = (step / s).astype(np.float32)
        if prepared is not None and prepared.norm.shape == (len(self.rows),) \
                and prepared.axes.shape[0] == d:
            self.norm, self._proj, self.index = prepared.norm, prepared.axes, prepared.proj
            self.spread = prepared.spread
            return
        self.norm = np.empty(len(self.rows), np.float32)
        for i in range(0, len(self.rows), CHUNK):
            self.norm[i:i + CHUNK] = np.maximum(np.linalg.norm(self._x(slice(i, i + CHUNK)), axis=1), _EPS)
        self._proj = self._principal_axes()
        self.index = np.empty((len(self.rows), self._proj.shape[1]), np.float32)
        for i in range(0, len(self.rows), CHUNK):
            self.index[i:i + CHUNK] = self.z(np.arange(i, min(i + CHUNK, len(self.rows)))) @ self._proj
        self.spread = far_cosine_spread_vectors(self)

    def prepared(self) -> RouteIndex:
        """What to store in the route file so the next load skips the work."""
        return RouteIndex(self.norm, self._proj, self.index, self.spread)

    def _principal_axes(self) -> np.ndarray:
        """(D, r) the route's own principal directions (SVD of up to ``PCA_ROWS`` evenly
        spaced standardized rows): a query whose place is on the route lies mostly in
        them, so the index's cosines rank like the exact ones."""
        n = len(self.rows)
        sample = np.unique(np.linspace(0, n - 1, min(n, PCA_ROWS)).astype(int))
        z = self.z(sample)
        r = min(INDEX_DIMS, z.shape[0])
        if z.shape[0] <= 2 * INDEX_DIMS:
            _, _, vt = np.linalg.svd(z, full_matrices=False)
            return np.ascontiguousarray(vt[:r].T.astype(np.float32))
        # randomized range finder with two power iterations (Halko et al. 2011): the
        # leading axes of a 2048 x 8192 sample in a few seconds on one core, once per
        # route (when the recording finishes)
        omega = np.random.default_rng(0).standard_normal((z.shape[1], r + 16)).astype(np.float32)
        q, _ = np.linalg.qr(z @ omega)
        for _ in range(2):
            q, _ = np.linalg.qr(z @ (z.T @ q))
        _, _, vt = np.linalg.svd(q.T @ z, full_matrices=False)
        return np.ascontiguousarray(vt[:r].T.astype(np.float32))

    def __len__(self) -> int:
        return int(self.rows.shape[0])

    @property
    def dim(self) -> int:
        return int(self.rows.shape[1])

    def cos(self, zq: np.ndarray, frames: np.ndarray | None = None) -> np.ndarray:
        """Cosine of ``zq`` (standardized, unit) with route frames ``frames`` (all: None)."""
        w = (self.b * zq).astype(np.float32)
        base = float(self.a @ zq)
        at = None if frames is None else np.asarray(frames)
        if self.rows.dtype == np.uint8 and kernel.available():
            out = kernel.dot_u8(self.rows, at, w)
            out += base
            return out / (self.norm if at is None else self.norm[at])
        out = np.empty(len(self) if at is None else at.size, np.float32)
        for i in range(0, out.size, CHUNK):  # a chunk of rows as floats at a time, never the route
            rows = self.rows[i:i + CHUNK] if at is None else self.rows[at[i:i + CHUNK]]
            out[i:i + CHUNK] = base + rows.astype(np.float32, copy=False) @ w
        return out / (self.norm if at is None else self.norm[at])

    def _x(self, frames) -> np.ndarray:
        """Standardized rows of ``frames`` as floats, built in place (one float array)."""
        x = self.rows[frames].astype(np.float32)
        x *= self.b
        x += self.a
        return x

    def z(self, frames: np.ndarray) -> np.ndarray:
        """Standardized unit rows of ``frames`` as floats (for a sample, never the route)."""
        x = self._x(frames)
        x /= self.norm[frames, None]
        return x

    def project(self, zq: np.ndarray) -> np.ndarray:
        """``zq`` on the route's principal axes, as the index rows are."""
        return zq @ self._proj

    def nearest(self, zq: np.ndarray, k: int) -> np.ndarray:
        """The ``k`` route frames the index finds most alike to ``zq`` (unordered)."""
        sims = self.index @ self.project(zq)
        k = min(k, len(sims))
        return np.argpartition(-sims, k - 1)[:k]
