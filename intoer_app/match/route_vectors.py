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
The axes and the projections are held in 8 bits a value (one scale per axis) and the
query in 16, so that a frame reads N x 128 bytes, not floats; the compiled loops
(``kernel``) sum them as exact integers. Recall of the exact top 5 among the index's 20
is that of the floats (``benchmarks/route_index.py``, ``docs/performance.md``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from intoer_app.match import kernel
from intoer_app.match.hidden_cost import FAR_GAP_FRAMES, far_cosine_spread_vectors
from intoer_app.match.similarity import _EPS

_Q16 = 32767.0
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
        if norm.shape != (n,) or not all(np.isfinite(a).all() for a in (norm, axes, proj)):
            return None  # a damaged value would make the index search's ranking garbage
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
                 code_map: CodeMap | None = None, prepared: RouteIndex | None = None,
                 far_gap: int = FAR_GAP_FRAMES) -> None:
        self.rows = rows if rows.dtype == np.uint8 else np.asarray(rows, np.float32)
        d = self.rows.shape[1]
        lo = np.zeros(d, np.float32) if code_map is None else np.asarray(code_map.lo, np.float32)
        step = np.ones(d, np.float32) if code_map is None else np.asarray(code_map.step, np.float32)
        s = np.maximum(np.asarray(std, np.float32), _EPS)
        self.a = ((lo - np.asarray(mean, np.float32)) / s).astype(np.float32)
        self.b = (step / s).astype(np.float32)
        if prepared is not None and prepared.norm.shape == (len(self.rows),) \
                and prepared.axes.shape[0] == d:
            self.norm, self.spread = prepared.norm, prepared.spread
            self._set_index(prepared.axes, prepared.proj)
            return
        self.norm = np.empty(len(self.rows), np.float32)
        for i in range(0, len(self.rows), CHUNK):
            self.norm[i:i + CHUNK] = np.maximum(np.linalg.norm(self._x(slice(i, i + CHUNK)), axis=1), _EPS)
        axes = self._principal_axes()
        index = np.empty((len(self.rows), axes.shape[1]), np.float32)
        for i in range(0, len(self.rows), CHUNK):
            index[i:i + CHUNK] = self.z(np.arange(i, min(i + CHUNK, len(self.rows)))) @ axes
        # through the 8-bit form and back, as the route file will hold it, so that a
        # matcher on this object and one on the file it is stored in answer alike
        self._set_index(dequantize8(*quantize8(axes)), dequantize8(*quantize8(index)))
        self.spread = far_cosine_spread_vectors(self, far_gap)

    def _set_index(self, axes: np.ndarray, index: np.ndarray) -> None:
        """Keep the principal axes (transposed) and the index in 8 bits a value: a
        quarter of the floats' memory and of the bytes each frame reads."""
        axes8, self._axes_scale = quantize8(axes)
        self._axes8 = np.ascontiguousarray(axes8.T)
        self._index8, self._index_scale = quantize8(index)

    @property
    def index(self) -> np.ndarray:
        """(N, r) the index projections as floats (what the route file stores)."""
        return dequantize8(self._index8, self._index_scale)

    @property
    def index_bytes(self) -> int:
        """Memory the index holds: the 8-bit rows, the axes and their scales."""
        return self._index8.nbytes + self._axes8.nbytes + self._index_scale.nbytes + self._axes_scale.nbytes

    def prepared(self) -> RouteIndex:
        """What to store in the route file so the next load skips the work."""
        return RouteIndex(self.norm, dequantize8(self._axes8.T, self._axes_scale), self.index, self.spread)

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
        """Cosine of ``zq`` (standardized, unit) with route frames ``frames`` (all: None).

        On 8-bit codes the per-query vector ``b * zq`` is quantized to 16 bits
        (``quantize16``), so that the compiled loop multiplies 16-bit pairs (twice the
        speed of its float loop); the cosine moves by at most about 5e-6 (Gardens Point
        night on day, 200 frames x 200 route frames: 45 of 40,000 distances moved by one
        unit of ``FlowParams.scale``)."""
        at = None if frames is None else np.asarray(frames)
        norm = self.norm if at is None else self.norm[at]
        if self.rows.dtype != np.uint8:
            base = float(self.a @ zq)
            return (base + _float_dots(self.rows, at, (self.b * zq).astype(np.float32))) / norm
        wq, s, base = self.query_vector(zq)
        dots = kernel.dot_u8(self.rows, at, wq) if kernel.available() else _float_dots(self.rows, at, wq)
        return ((dots / s + base) / norm).astype(np.float32)

    def query_vector(self, zq: np.ndarray) -> tuple[np.ndarray, float, float]:
        """The query's side of ``cos`` on 8-bit codes: ``b * zq`` in 16 bits, its scale, and
        the affine part ``a . zq``: cos = (codes . q / s + base) / norm."""
        wq, s = quantize16(zq, self.b)
        return wq, s, float(self.a @ zq)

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
        """``zq`` on the route's principal axes, as the index rows are (from the axes and
        the query in 8 and 16 bits: 1 MB read a frame instead of 4)."""
        q, s = quantize16(zq)
        if kernel.available():
            p = kernel.dot_i8(self._axes8, q)
        else:
            p = self._axes_f32 @ q.astype(np.float32)
        return p * (self._axes_scale / s)

    def nearest(self, zq: np.ndarray, k: int) -> np.ndarray:
        """The ``k`` route frames the index finds most alike to ``zq``, ascending (of equal
        scores the earlier frames): one pass over the N x r bytes of the index."""
        wq, _ = quantize16(self.project(zq) * self._index_scale)
        if kernel.available():
            return kernel.top_i8(self._index8, wq, k)
        return _top(self._index_f32 @ wq.astype(np.float32), k)

    # Without the compiled loops, float copies of the 8-bit axes and index kept for BLAS
    # (the memory the floats took before they were held in 8 bits): converting the index
    # every frame made numpy's step 40 % slower on a 100k-frame route.
    @cached_property
    def _axes_f32(self) -> np.ndarray:
        return self._axes8.astype(np.float32)

    @cached_property
    def _index_f32(self) -> np.ndarray:
        return self._index8.astype(np.float32)


def quantize16(v: np.ndarray, scale: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """``v`` (times ``scale``, as a float32 product, when given) as int16 ``q`` and the
    scale ``s`` with ``v ~ q / s`` (the largest value at 32767: a step of 1 / 65534 of the
    range). Float32 vectors of the query's length go through one compiled pass
    (``kernel.quantize16``, the same integers) instead of six numpy passes."""
    if kernel.available() and isinstance(v, np.ndarray) and v.dtype == np.float32 and v.ndim == 1 \
            and (scale is None or (scale.dtype == np.float32 and scale.shape == v.shape)):
        return kernel.quantize16(v, scale)
    if scale is not None:
        v = scale * v
    v = np.asarray(v, np.float64)
    top = float(np.max(np.abs(v))) if v.size else 0.0
    s = _Q16 / top if np.isfinite(top) and top > 0 else 1.0
    return np.rint(v * s).astype(np.int16), s


def quantize8(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, r) floats as int8 with one scale per column (``x ~ q * scale``)."""
    x = np.asarray(x, np.float32)
    top = np.max(np.abs(x), axis=0) if x.shape[0] else np.zeros(x.shape[1], np.float32)
    scale = np.where(np.isfinite(top) & (top > 0), top / 127.0, 1.0).astype(np.float32)
    q = np.empty(x.shape, np.int8)
    for i in range(0, x.shape[0], 4096):  # no float temporary the size of the index
        q[i:i + 4096] = np.clip(np.rint(x[i:i + 4096] / scale), -127, 127)
    return q, scale


def dequantize8(q: np.ndarray, scale: np.ndarray) -> np.ndarray:
    return q.astype(np.float32) * scale


def _top(sims: np.ndarray, k: int) -> np.ndarray:
    """The ``k`` largest of ``sims``, ascending, of equal values the earlier (what
    ``kernel.top_i8`` keeps), in O(N): everything above the k-th value, then its ties."""
    k = min(k, sims.size)
    if k <= 0:
        return np.zeros(0, np.int64)
    kth = np.partition(sims, sims.size - k)[sims.size - k]
    above = np.flatnonzero(sims > kth)
    return np.sort(np.concatenate([above, np.flatnonzero(sims == kth)[:k - above.size]]))


def _float_dots(rows: np.ndarray, at: np.ndarray | None, w: np.ndarray) -> np.ndarray:
    """numpy's ``rows[at] @ w``: float32 BLAS over ``CHUNK`` rows at a time as floats,
    never the whole route. For 8-bit rows and an int16 ``w`` the products are exact in
    float32; the sums round in their last bits where the compiled loop's are exact
    integers (relative 1e-7, as BLAS's float sums always differed from the loop's)."""
    w32 = w.astype(np.float32, copy=False)
    count = rows.shape[0] if at is None else at.size
    out = np.empty(count, np.float32)
    for i in range(0, count, CHUNK):
        part = rows[i:i + CHUNK] if at is None else rows[at[i:i + CHUNK]]
        out[i:i + CHUNK] = part.astype(np.float32, copy=False) @ w32
    return out
