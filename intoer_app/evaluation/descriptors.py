"""Descriptor caches, so a second evaluation on the same data does not re-run the network.

Two kinds. ``ImageCodeStore`` keeps the shipped model's uint8 code of each *image*
(keyed by its pixels, see ``embed_cache.CachedEmbedder``): the product path
(``product_walk``) embeds frames one at a time inside ``record_route`` and the
navigation core, and any cut or order of a folder reuses the same entries.
``folder_rows`` keeps whole folders of rows for the paths that are not the product's
(SeqSLAM's preprocessed vectors, the studies' pre-code floats).

The folder cache's key is a sha256 of the folder's resolved path,
each image's name, mtime and size, and a model identity string (the manifest's sha256 for
the ConvNet, the preprocessing parameters for SeqSLAM), so any change to the images or the
model misses the cache. Two ``.npy`` files per entry: the rows and a ``valid`` mask for
frames the navigation core would skip (their rows are zero). Writes are atomic
(temp file + rename), so an interrupted run never leaves a half entry.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from intoer_app.capture.replay import list_images, read_image
from intoer_app.errors import ConfigError
from intoer_app.evaluation.progress import ProgressBar


def cache_dir() -> Path:
    """``$INTOER_CACHE_DIR`` or ``~/.cache/intoer/descriptors``."""
    env = os.environ.get("INTOER_CACHE_DIR")
    return Path(env) if env else Path.home() / ".cache" / "intoer" / "descriptors"


class ImageCodeStore:
    """One file of raw code bytes per image and model: ``ROOT/images/MODEL/ab/KEY.u8``.

    A file of the wrong length (another model's dimension, a torn copy) is ignored and
    recomputed; writes are atomic, so concurrent runs at worst compute an entry twice.
    """

    def __init__(self, root: Path | None, model_id: str) -> None:
        self.root = Path(root or cache_dir()) / "images" / model_id[:16]

    def _path(self, key: str) -> Path:
        return self.root / key[:2] / f"{key}.u8"

    def get(self, key: str, dim: int) -> np.ndarray | None:
        try:
            data = self._path(key).read_bytes()
        except OSError:
            return None
        return np.frombuffer(data, np.uint8).copy() if len(data) == dim else None

    def put(self, key: str, code: np.ndarray) -> None:
        path = self._path(key)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        except OSError as exc:
            raise ConfigError(f"{path.parent}: cannot write the descriptor cache ({exc.strerror}); "
                              "choose another with --cache-dir or pass --no-cache") from None
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(np.ascontiguousarray(code, np.uint8).tobytes())
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise


def folder_key(folder: Path, files: list[Path], model_id: str) -> str:
    h = hashlib.sha256()
    h.update(str(Path(folder).resolve()).encode())
    for f in files:
        st = f.stat()
        h.update(f"\0{f.name}\0{st.st_mtime_ns}\0{st.st_size}".encode())
    h.update(b"\0model\0" + model_id.encode())
    return h.hexdigest()[:32]


@dataclass(frozen=True)
class FolderRows:
    """One row per image of a folder (sorted order); ``valid[i]`` False = frame skipped."""

    rows: np.ndarray
    valid: np.ndarray
    files: list[Path]
    cached: bool


def _save(path: Path, arr: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            np.save(f, arr, allow_pickle=False)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def folder_rows(folder: Path | str, model_id: str, row_of: Callable[[np.ndarray], np.ndarray | None],
                label: str = "embed", cache: Path | None = None, use_cache: bool = True) -> FolderRows:
    """Rows for every image of ``folder`` from ``row_of(image_bgr)`` (None = skipped frame).

    Cached under ``cache`` (default :func:`cache_dir`) by :func:`folder_key`.
    """
    folder = Path(folder)
    files = list_images(folder)
    key = folder_key(folder, files, model_id)
    base = (cache or cache_dir()) / key
    rows_p, valid_p = base.with_suffix(".rows.npy"), base.with_suffix(".valid.npy")
    if use_cache and rows_p.is_file() and valid_p.is_file():
        try:
            rows, valid = np.load(rows_p), np.load(valid_p)
            if rows.shape[0] == len(files) == valid.shape[0]:
                return FolderRows(rows, valid.astype(bool), files, cached=True)
        except (OSError, ValueError):
            pass  # unreadable entry: recompute and overwrite
    out: list[np.ndarray | None] = []
    with ProgressBar(f"{label} {folder.name}", len(files)) as bar:
        for f in files:
            out.append(row_of(read_image(f)))
            bar.update()
    first = next((r for r in out if r is not None), None)
    if first is None:
        rows = np.zeros((len(files), 0), np.uint8)
    else:
        rows = np.stack([r if r is not None else np.zeros_like(first) for r in out])
    valid = np.array([r is not None for r in out], dtype=bool)
    if use_cache:
        _save(rows_p, rows)
        _save(valid_p, valid)
    return FolderRows(rows, valid, files, cached=False)
