"""The real embedder, remembered per image: evaluation re-runs never re-run the network.

Evaluation records a route file and walks it through the navigation core, and both call
``embedder.embed(image)`` exactly as the device does. Embedding is by far the slowest
part, and many runs see the same images (several routes cut from one traverse, a second
``intoer eval`` on the same folders, a study sweeping matcher settings). So the wrapper
keys each code by the image's own pixels (blake2b of bytes, shape and dtype): whatever
cut, order or folder a frame comes from, the same pixels give the same stored code, and
any change to the pixels misses. Codes live in memory and, with ``store``, on disk
(``descriptors.ImageCodeStore``, one small file per image and model), so the numbers a
cached run gives are the numbers the network gives.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from intoer_app.evaluation.descriptors import ImageCodeStore


def image_key(image: np.ndarray) -> str:
    """Hex digest of the pixels, their shape and type (the cache key of one image)."""
    h = hashlib.blake2b(digest_size=16)
    h.update(f"{image.shape}|{image.dtype}|".encode())
    h.update(np.ascontiguousarray(image).tobytes())
    return h.hexdigest()


class CachedEmbedder:
    """The real embedder with per-image memoization (identical outputs, computed once).

    Everything but ``embed`` (``decode``, ``dim``, ``manifest_sha256``...) is the inner
    embedder's. ``computed`` counts images the network actually ran on, so a caller can
    say whether a run came entirely from the cache.
    """

    def __init__(self, inner, store: Path | None = None) -> None:
        self._inner = inner
        self._memo: dict[str, np.ndarray] = {}
        self._store = ImageCodeStore(store, inner.manifest_sha256) if store is not None else None
        self.computed = 0

    @property
    def inner(self):
        return self._inner

    def embed(self, image: np.ndarray) -> np.ndarray:
        key = image_key(image)
        code = self._memo.get(key)
        if code is None and self._store is not None:
            code = self._store.get(key, self._inner.dim)
        if code is None:
            code = self._inner.embed(image)
            self.computed += 1
            if self._store is not None:
                self._store.put(key, code)
        self._memo[key] = code
        return code

    def __getattr__(self, name):
        return getattr(self._inner, name)
