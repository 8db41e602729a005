"""Fields of a route file, read defensively: SQLite keeps any value in any column and a
file may come from a damaged card or an older app, so each malformed field is ONE
RouteFileError line naming the file and the field, never a traceback deep in matching.
"""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import numpy as np

from intoer_app.capture.frame import GnssFix
from intoer_app.errors import RouteFileError
from intoer_app.route.model import Landmark


def descriptor_dim(meta: dict, path: Path) -> int:
    """The descriptor length stored in meta ``dim``: a positive whole number."""
    value = meta.get("dim")
    if value is None:
        raise RouteFileError(f"{path}: meta 'dim' is missing (corrupt route file)")
    try:
        dim = int(value)
    except (TypeError, ValueError):
        dim = 0
    if dim <= 0:
        raise RouteFileError(f"{path}: meta 'dim' is {value!r}, not a positive whole number")
    return dim


def extra_meta(meta: dict, path: Path) -> dict:
    try:
        extra = json.loads(meta.get("extra", "{}"))
    except (TypeError, ValueError) as exc:
        raise RouteFileError(f"{path}: meta 'extra' is not JSON ({exc})") from None
    if not isinstance(extra, dict):
        raise RouteFileError(f"{path}: meta 'extra' is {type(extra).__name__}, not a JSON object")
    return extra


def _real(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)


def bad_timestamp(db: sqlite3.Connection, path: Path) -> None:
    """Refuse a frame whose timestamp is not a finite number (SQLite stores any text)."""
    row = db.execute("SELECT idx, timestamp FROM frames WHERE typeof(timestamp) NOT IN "
                     "('real', 'integer') OR abs(timestamp) > 1e300 "  # text, or infinite
                     "ORDER BY idx LIMIT 1").fetchone()
    if row is not None:
        raise RouteFileError(f"{path}: frames.timestamp of frame {row[0]} is {row[1]!r}, "
                             "not a number")


def stored_fix(row) -> GnssFix | None:
    """A stored fix; a malformed one (text, NaN) is treated like an impossible one."""
    _, lat, lon, q, sats, h = row
    if lat is None:
        return None
    if not (_real(lat) and _real(lon) and (h is None or _real(h))
            and all(v is None or (isinstance(v, int) and not isinstance(v, bool)) for v in (q, sats))):
        return GnssFix(float("nan"), float("nan"))  # refused by plausible_track
    return GnssFix(float(lat), float(lon), q or 0, sats or 0, None if h is None else float(h))


def landmarks(rows, n: int, path: Path) -> list[Landmark]:
    out = []
    for k, (i, kind, label) in enumerate(rows, start=1):
        if not (isinstance(i, int) and 0 <= i < n):
            raise RouteFileError(f"{path}: landmarks.frame_index {i!r} (landmark {k}) is not a "
                                 f"frame of this route (0..{n - 1})")
        if not (isinstance(kind, str) and isinstance(label, str) and label.strip()):
            raise RouteFileError(f"{path}: landmarks.kind/label of landmark {k} is not text")
        out.append(Landmark(i, kind, label))
    return out


def stored_stat(stats: dict, name: str, dim: int, path: Path) -> np.ndarray:
    blob = stats.get(name)
    if not isinstance(blob, bytes) or len(blob) != 4 * dim:
        raise RouteFileError(f"{path}: stats '{name}' is not {dim} float32 values (corrupt "
                             "file; run `intoer route finish` again)")
    return np.frombuffer(blob, dtype=np.float32).copy()
