"""The 8-bit descriptor code: pure functions, no model, no I/O.

Two codes are implemented:

* ``minmax`` - the paper's Eq. 4: each image's selected values are stretched to 0..255
  by that image's own min and max. Decoding can only give ``code / 255``, so the
  per-image offset and scale are lost; MODELS.md measured that this costs a lot of
  recall with cosine matching.
* ``affine`` - a fixed per-dimension affine map calibrated once on real frames at build
  time (``lo``/``hi`` are robust percentiles of each selected dimension). Every image
  uses the same map, so decoding restores the float values up to a half step.
"""

from __future__ import annotations

import numpy as np

CODE_KINDS = ("affine", "minmax")


def minmax_encode(values: np.ndarray) -> np.ndarray:
    """Eq. 4 per row: (x - min) * 255 / (max - min), rounded; a constant row codes to 0."""
    x = np.asarray(values, dtype=np.float32)
    lo = x.min(axis=-1, keepdims=True)
    span = x.max(axis=-1, keepdims=True) - lo
    scaled = np.where(span > 0, (x - lo) * (255.0 / np.where(span > 0, span, 1.0)), 0.0)
    return np.clip(np.rint(scaled), 0, 255).astype(np.uint8)


def minmax_decode(codes: np.ndarray) -> np.ndarray:
    """The only inverse Eq. 4 allows: code / 255."""
    return np.asarray(codes, dtype=np.float32) / np.float32(255.0)


def affine_fit(values: np.ndarray, lo_pct: float = 0.5, hi_pct: float = 99.5) -> tuple[np.ndarray, np.ndarray]:
    """Per-dimension lo/hi from percentiles of calibration values (rows = frames).

    A dimension that barely varies gets a minimal span so encoding never divides by
    zero; such a dimension carries no information either way.
    """
    x = np.asarray(values, dtype=np.float64)
    lo = np.percentile(x, lo_pct, axis=0).astype(np.float32)
    hi = np.percentile(x, hi_pct, axis=0).astype(np.float32)
    min_span = np.float32(max(1e-3 * float(np.median(hi - lo)), 1e-4))
    hi = np.maximum(hi, lo + np.maximum(min_span, np.abs(lo) * np.float32(1e-5)))
    return lo, hi


def affine_encode(values: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """round(255 * (x - lo) / (hi - lo)), clipped to 0..255."""
    x = np.asarray(values, dtype=np.float32)
    scaled = (x - lo) * (np.float32(255.0) / (hi - lo))
    return np.clip(np.rint(scaled), 0, 255).astype(np.uint8)


def affine_decode(codes: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """lo + code * (hi - lo) / 255: the float value at the centre of the code's bin."""
    c = np.asarray(codes, dtype=np.float32)
    return (lo + c * ((hi - lo) / np.float32(255.0))).astype(np.float32)


def draw_selection(total: int, count: int, seed: int) -> np.ndarray:
    """A sorted random subset of output indices; drawn once per model and then stored."""
    if count > total:
        raise ValueError(f"cannot select {count} of {total} values")
    rng = np.random.default_rng(seed)
    return np.sort(rng.choice(total, size=count, replace=False)).astype(np.int64)
