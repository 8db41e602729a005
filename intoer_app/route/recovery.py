"""What a killed recording leaves behind, and putting it right at the next start.

A recording ended by SIGKILL or a power cut leaves a route file that was never
finished: frames committed up to a second before the end, no statistics. One killed in
its first second leaves a file with no frames at all. Neither may block the wearer:
``navigate`` finishes an interrupted route of its own model before loading it, and
``record`` clears a frameless file from the name it wants (nothing is lost: a route
needs at least 2 frames) or finishes one that holds frames and keeps it.
"""

from __future__ import annotations

import logging
import sqlite3
from pathlib import Path

from intoer_app.errors import RouteFileError
from intoer_app.route.store import finish_route, remove_route_file, route_summary

log = logging.getLogger(__name__)

MIN_FRAMES = 2  # finish_route's minimum: fewer frames cannot be navigated


def _frame_count(path: Path) -> int | None:
    """Frames in an unfinished (or empty) SQLite route file; None when the file is a
    finished route or anything other than an empty or unfinished route."""
    if path.stat().st_size == 0:
        return 0  # killed before SQLite wrote its first page
    if Path(f"{path}-journal").exists():
        # killed while SQLite was setting the file up (switching it to WAL, creating the
        # tables): a read-only connection cannot roll that back, so open it once for
        # writing, which is SQLite's own crash recovery
        try:
            rw = sqlite3.connect(path)
            try:
                rw.execute("SELECT count(*) FROM sqlite_master").fetchone()
            finally:
                rw.close()
        except sqlite3.Error:
            return None
    try:
        db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    except sqlite3.Error:
        return None
    try:
        tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if not tables:
            return 0  # SQLite header only
        if "frames" not in tables or "meta" not in tables:
            return None
        complete = db.execute("SELECT value FROM meta WHERE key='complete'").fetchone()
        if complete is not None and complete[0] == "1":
            return None
        return int(db.execute("SELECT count(*) FROM frames").fetchone()[0])
    except sqlite3.DatabaseError:
        return None  # not SQLite, or damaged: leave it for the user to look at
    finally:
        db.close()


def unfinished_frames(path: Path) -> int | None:
    """How many frames an unfinished route file at ``path`` holds (None: no such file,
    or it is finished, or it is not a route file)."""
    path = Path(path)
    return _frame_count(path) if path.is_file() else None


def finish_interrupted(path: Path, embedder) -> bool:
    """Finish ``path`` if it is an interrupted recording of ``embedder``'s model with
    enough frames; True when it was finished. Anything else is left as it is, for
    ``load_route`` to explain (another model, too few frames, corrupt)."""
    path = Path(path)
    n = unfinished_frames(path)
    if n is None or n < MIN_FRAMES:
        return False
    try:
        model = route_summary(path)["model_manifest_sha256"]
    except RouteFileError:
        return False
    if model != embedder.manifest_sha256:
        return False
    finish_route(path, embedder.decode)
    log.warning("%s: recording had been interrupted; finished it with its %d frames", path, n)
    return True


def clear_for_recording(path: Path, embedder) -> None:
    """Make ``path`` free for a new recording if what is there is worthless: an
    unfinished file with fewer than 2 frames is removed (with its WAL). One with frames
    is finished (when it is this model's) and kept: the name stays taken, and the
    error says so, because the frames are someone's walk."""
    path = Path(path)
    n = unfinished_frames(path)
    if n is None:
        return
    if n < MIN_FRAMES:
        remove_route_file(path)
        log.warning("%s: removed an interrupted recording with %d frames", path, n)
        return
    if finish_interrupted(path, embedder):
        raise RouteFileError(f"{path}: an interrupted recording of {n} frames was there; it is "
                             "now finished and kept (choose another name, or delete it)")
