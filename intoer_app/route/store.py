"""SQLite route files: one file per recorded route, written incrementally while walking.

Why SQLite: a walk must survive the device being switched off mid-recording. WAL mode
plus a commit at least once a second means a crash loses under a second of frames and
never corrupts what is already there. Reading the whole route back is one query.
"""

from __future__ import annotations

import contextlib
import json
import logging
import sqlite3
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from intoer_app.capture.frame import GnssFix
from intoer_app.errors import RouteFileError
from intoer_app.gnss.plausible import plausible_track
from intoer_app.private import open_private, private_dir
from intoer_app.route import fields
from intoer_app.route.model import Route

log = logging.getLogger(__name__)

SCHEMA_VERSION = 1

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS frames (
    idx INTEGER PRIMARY KEY,
    timestamp REAL NOT NULL,
    descriptor BLOB NOT NULL,
    thumbnail BLOB,
    lat REAL, lon REAL, fix_quality INTEGER, satellites INTEGER, hdop REAL
);
CREATE TABLE IF NOT EXISTS landmarks (
    frame_index INTEGER NOT NULL,
    kind TEXT NOT NULL,
    label TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS stats (name TEXT PRIMARY KEY, value BLOB NOT NULL);
"""


class RouteWriter:
    """Appends frames and landmarks to a new route file, committing at least every second.

    ``finish()`` computes the per-dimension statistics matching needs (route mean/std
    over the decoded descriptors) and marks the file complete; a file that was never
    finished (power cut) can still be completed later by ``finish_route``.
    """

    def __init__(self, path: Path, *, manifest_sha256: str, dim: int, camera: str = "",
                 name: str | None = None, commit_interval_s: float = 1.0,
                 extra_meta: dict | None = None) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise RouteFileError(f"{self.path}: route file already exists (choose another name)")
        try:
            private_dir(self.path.parent)
            # created 0600 before SQLite opens it: SQLite gives -wal and -shm the same mode
            open_private(self.path, "wb", exclusive=True).close()
        except FileExistsError:
            raise RouteFileError(f"{self.path}: route file already exists (choose another name)") from None
        except OSError as exc:
            raise RouteFileError(f"{self.path}: cannot create the route file ({exc.strerror})") from None
        self.dim = dim
        self._db = sqlite3.connect(self.path, check_same_thread=False)
        self._db.execute("PRAGMA journal_mode=WAL")
        # one transaction: a recording killed in its first instant leaves either no tables
        # or all of them (executescript alone commits each CREATE TABLE by itself, and a
        # file with only some of them is not recognizable as an empty recording, so its
        # name would stay taken)
        self._db.executescript(f"BEGIN;\n{_SCHEMA}\nCOMMIT;")
        meta = {
            "schema_version": str(SCHEMA_VERSION),
            "manifest_sha256": manifest_sha256,
            "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "camera": camera,
            "name": name or self.path.stem,
            "dim": str(dim),
            "complete": "0",
            "extra": json.dumps(extra_meta or {}),
        }
        self._db.executemany("INSERT OR REPLACE INTO meta VALUES (?, ?)", meta.items())
        self._db.commit()
        self._interval = commit_interval_s
        self._last_commit = time.monotonic()
        self.n_frames = 0
        self.n_committed = 0
        self._closed = False

    def add_frame(self, timestamp: float, code: np.ndarray, thumbnail_jpeg: bytes | None = None,
                  gnss: GnssFix | None = None) -> int:
        """Store one frame's uint8 descriptor; returns its route index."""
        code = np.ascontiguousarray(code, dtype=np.uint8)
        if code.shape != (self.dim,):
            raise ValueError(f"descriptor shape {code.shape} != ({self.dim},)")
        idx = self.n_frames
        g = gnss
        with self._storage_errors():
            self._db.execute(
                "INSERT INTO frames VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (idx, float(timestamp), code.tobytes(), thumbnail_jpeg,
                 g.lat if g else None, g.lon if g else None, g.quality if g else None,
                 g.satellites if g else None, g.hdop if g else None),
            )
            self.n_frames += 1
            self._maybe_commit()
        return idx

    def add_landmark(self, frame_index: int, kind: str, label: str) -> None:
        with self._storage_errors():
            self._db.execute("INSERT INTO landmarks VALUES (?, ?, ?)", (int(frame_index), kind, label))
            self._maybe_commit()

    def _maybe_commit(self) -> None:
        now = time.monotonic()
        if now - self._last_commit >= self._interval:
            self._db.commit()
            self._last_commit = now
            self.n_committed = self.n_frames

    @contextlib.contextmanager
    def _storage_errors(self):
        """A full disk (or a failing card) stops the recording with one clear line;
        every frame committed before it stays in the file."""
        try:
            yield
        except sqlite3.Error as exc:
            self.n_frames = self.n_committed
            self.abort()
            raise RouteFileError(
                f"{self.path}: cannot write the route ({exc}); recording stopped with "
                f"{self.n_committed} frames kept (finish it with `intoer route finish`)") from None

    def finish(self, decode) -> Path:
        """Commit, compute route statistics with ``decode`` (codes -> float), close."""
        with self._storage_errors():
            self._db.commit()
        self._db.close()
        self._closed = True
        finish_route(self.path, decode)
        return self.path

    def abort(self) -> None:
        """Commit what was recorded and close without statistics (file stays resumable)."""
        if self._closed:
            return
        self._closed = True
        try:
            self._db.commit()
        except sqlite3.Error:
            self._db.rollback()
        finally:
            self._db.close()


def route_file_paths(path: Path) -> tuple[Path, Path, Path, Path]:
    """A route file and the write-ahead log and shared-memory files SQLite keeps beside it,
    and the rollback journal a recording killed while SQLite was setting the file up
    leaves (left behind a removed file, it would be played into the next one)."""
    return Path(path), Path(f"{path}-wal"), Path(f"{path}-shm"), Path(f"{path}-journal")


def remove_route_file(path: Path) -> None:
    """Remove a route file with its SQLite side files (what is missing is skipped)."""
    for p in route_file_paths(path):
        p.unlink(missing_ok=True)


def route_statistics(route_desc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-dimension mean/std of a route's decoded descriptors (seed 004 Eq. 5).

    The one definition: route files store it, and evaluation computes it the same way.
    """
    return _two_pass_stats(len(route_desc), lambda a, b: np.asarray(route_desc[a:b], np.float64))


STATS_CHUNK = 512  # rows decoded at a time: a long route never exists as floats whole


def _two_pass_stats(n: int, rows) -> tuple[np.ndarray, np.ndarray]:
    """Mean and (population) std per dimension, two passes over ``rows(a, b)`` chunks."""
    total = None
    for a in range(0, n, STATS_CHUNK):
        x = rows(a, min(a + STATS_CHUNK, n))
        total = x.sum(axis=0) if total is None else total + x.sum(axis=0)
    mean = total / n
    sq = None
    for a in range(0, n, STATS_CHUNK):
        x = rows(a, min(a + STATS_CHUNK, n)) - mean
        sq = (x * x).sum(axis=0) if sq is None else sq + (x * x).sum(axis=0)
    return mean.astype(np.float32), np.sqrt(sq / n).astype(np.float32)


def finish_route(path: Path, decode, expected_manifest_sha256: str | None = None) -> None:
    """Compute and store what matching needs before its first frame -- the route's
    descriptor mean/std, and the matcher's index (``match.route_vectors.RouteIndex``) --
    and mark the route complete. Streams: nothing of the size of the route is held as
    floats. ``expected_manifest_sha256``: the model of ``decode``; a route recorded with
    another model is refused (its statistics would be computed with the wrong decoding)."""
    from intoer_app.match.hidden_cost import far_gap
    from intoer_app.match.route_vectors import CodeMap, RouteVectors

    with _connect(path) as db:
        meta = _meta(db, path)
        _check_model(path, meta, expected_manifest_sha256)
        dim = fields.descriptor_dim(meta, path)
        codes = _codes(db, dim, path)
        if len(codes) < 2:
            raise RouteFileError(f"{path}: route has {len(codes)} frames; at least 2 are needed")
        mean, std = _two_pass_stats(len(codes), lambda a, b: np.asarray(decode(codes[a:b]), np.float64))
        times = np.array([t for (t,) in db.execute("SELECT timestamp FROM frames ORDER BY idx")], np.float64)
        index = RouteVectors(codes, mean, std, CodeMap.of(decode, dim), far_gap=far_gap(times)).prepared()
        db.executemany("INSERT OR REPLACE INTO stats VALUES (?, ?)",
                       [("mean", mean.tobytes()), ("std", std.tobytes()), *index.blobs().items()])
        db.execute("INSERT OR REPLACE INTO meta VALUES ('complete', '1')")
        db.commit()


def _connect(path: Path) -> sqlite3.Connection:
    path = Path(path)
    if not path.is_file():
        raise RouteFileError(f"{path}: route file not found")
    try:
        db = sqlite3.connect(f"file:{path}?mode=rw", uri=True)
        db.execute("SELECT count(*) FROM sqlite_master").fetchone()
    except sqlite3.DatabaseError as exc:
        raise RouteFileError(f"{path}: not a route file or truncated ({exc})") from None
    return db


def _meta(db: sqlite3.Connection, path: Path) -> dict[str, str]:
    try:
        meta = dict(db.execute("SELECT key, value FROM meta").fetchall())
    except sqlite3.DatabaseError as exc:
        raise RouteFileError(f"{path}: not a route file or truncated ({exc})") from None
    if meta.get("schema_version") != str(SCHEMA_VERSION):
        raise RouteFileError(f"{path}: route schema version {meta.get('schema_version')!r}, "
                             f"this app reads {SCHEMA_VERSION}")
    if not isinstance(meta.get("manifest_sha256"), str) or not meta["manifest_sha256"]:
        raise RouteFileError(f"{path}: meta 'manifest_sha256' is missing (not a route file "
                             "written by intoer record)")
    return meta


def _check_model(path: Path, meta: dict, expected: str | None) -> None:
    if expected and meta["manifest_sha256"] != expected:
        raise RouteFileError(
            f"{path}: route was recorded with another model (manifest "
            f"{meta['manifest_sha256'][:12]}, this app uses {expected[:12]}); "
            "record the route again")


def _codes(db: sqlite3.Connection, dim: int, path: Path) -> np.ndarray:
    """Every frame's code, read row by row into one array: the route is in memory once
    (reading all rows first, then joining them, held it three times over at the peak)."""
    try:
        n = int(db.execute("SELECT COUNT(*) FROM frames").fetchone()[0])
        codes = np.empty((n, dim), np.uint8)
        i = -1
        for i, (blob,) in enumerate(db.execute("SELECT descriptor FROM frames ORDER BY idx")):
            if not isinstance(blob, bytes):
                raise RouteFileError(f"{path}: frames.descriptor of frame {i} is not binary (corrupt file)")
            if len(blob) != dim:
                raise RouteFileError(f"{path}: a stored descriptor is not {dim} bytes (corrupt file)")
            if i >= n:
                raise RouteFileError(f"{path}: frames changed while being read")
            codes[i] = np.frombuffer(blob, np.uint8)
    except sqlite3.DatabaseError as exc:
        raise RouteFileError(f"{path}: frames unreadable, file truncated or corrupt ({exc})") from None
    if i + 1 != n:
        raise RouteFileError(f"{path}: frames changed while being read")
    return codes


def load_route(path: Path, expected_manifest_sha256: str | None = None) -> Route:
    """Read a complete route file into plain data, refusing files from another model."""
    path = Path(path)
    with _connect(path) as db:
        meta = _meta(db, path)
        _check_model(path, meta, expected_manifest_sha256)
        if meta.get("complete") != "1":
            raise RouteFileError(f"{path}: route recording was not finished "
                                 "(run `intoer route finish` to complete it)")
        dim = fields.descriptor_dim(meta, path)
        extra = fields.extra_meta(meta, path)
        codes = _codes(db, dim, path)
        try:
            fields.bad_timestamp(db, path)
            rows = db.execute("SELECT timestamp, lat, lon, fix_quality, satellites, hdop "
                              "FROM frames ORDER BY idx").fetchall()
            lms = db.execute("SELECT frame_index, kind, label FROM landmarks "
                             "ORDER BY frame_index").fetchall()
            stats = dict(db.execute("SELECT name, value FROM stats").fetchall())
        except sqlite3.DatabaseError as exc:
            raise RouteFileError(f"{path}: file truncated or corrupt ({exc})") from None
    if len(codes) < 2 or "mean" not in stats:
        raise RouteFileError(f"{path}: route has no usable frames")
    # the route length and "in about N metres" come only from fixes that could be true
    gnss, dropped = plausible_track([fields.stored_fix(r) for r in rows], [r[0] for r in rows])
    if dropped:
        log.warning("%s: %d stored GNSS fix(es) malformed or impossible (out of range or an "
                    "impossible move); not used for distances", path, dropped)
    return Route(
        name=str(meta.get("name", path.stem)),
        manifest_sha256=meta["manifest_sha256"],
        codes=codes,
        timestamps=np.array([r[0] for r in rows], dtype=np.float64),
        landmarks=fields.landmarks(lms, len(codes), path),
        gnss=gnss,
        mean=fields.stored_stat(stats, "mean", dim, path),
        std=fields.stored_stat(stats, "std", dim, path),
        index=_index(stats, len(codes), dim),
        camera=str(meta.get("camera", "")),
        created=str(meta.get("created", "")),
        meta=extra,
    )


def _index(stats: dict[str, bytes], n: int, dim: int):
    """The stored matcher index, None for a file finished before it existed."""
    from intoer_app.match.route_vectors import RouteIndex

    try:
        return RouteIndex.from_blobs(stats, n, dim)
    except (AttributeError, TypeError, UnicodeDecodeError):  # a blob stored as text
        return None


def route_summary(path: Path) -> dict:
    """What `intoer route info` prints; works on unfinished files too."""
    with _connect(path) as db:
        meta = _meta(db, path)
        try:
            fields.bad_timestamp(db, path)
            n, t0, t1 = db.execute("SELECT count(*), min(timestamp), max(timestamp) FROM frames").fetchone()
            n_gnss = db.execute("SELECT count(*) FROM frames WHERE lat IS NOT NULL").fetchone()[0]
            lms = db.execute("SELECT frame_index, kind, label FROM landmarks ORDER BY frame_index").fetchall()
        except sqlite3.DatabaseError as exc:
            raise RouteFileError(f"{path}: file truncated or corrupt ({exc})") from None
    return {
        "file": str(path), "name": meta.get("name"), "created": meta.get("created"),
        "camera": meta.get("camera"), "model_manifest_sha256": meta.get("manifest_sha256"),
        "complete": meta.get("complete") == "1", "frames": n,
        "duration_s": round((t1 - t0), 2) if n else 0.0, "frames_with_gnss": n_gnss,
        "landmarks": [{"frame": lm.frame_index, "kind": lm.kind, "label": lm.label}
                      for lm in fields.landmarks(lms, n, path)],
    }
