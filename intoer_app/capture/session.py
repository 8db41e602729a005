"""Session folders: everything a live walk saw and said, so it can be replayed exactly.

Layout::

    manifest.json   schema, kind (record|navigate), camera, route file, model sha, settings
    frames/000000.jpg ...           (+ 000000_depth.png when the camera gave depth)
    frames.csv      seq,timestamp,file,depth_file,lat,lon,quality,sats,hdop,age_s,
                    accel_std,accel_samples,accel_window_s  (the IMU's summary; a session
                    written before these columns reads back without it)
    events.csv      time,frame,kind,value    (buttons, camera/gnss lost/back, nav start/finish)
    cues.csv        time,frame,kind,text,priority                       (navigate)
    positions.csv   frame,route_index,confidence                        (navigate)
    heard.csv       what the audio engine did with each cue: time, cue, text, played /
                    preempted / dropped and why (navigate; written once audio drained)

``events.csv``'s ``frame`` is the seq of the last frame localized before the event was
applied (-1: before any), which is where a replay injects it again. Floats are written
with ``repr`` so they read back bit-identical. Rows are line-buffered (on disk at once)
and fsync'ed at least once a second. A full disk stops further writes with ONE log line;
the walk goes on and what was written stays intact.
"""

from __future__ import annotations

import csv
import dataclasses
import errno
import json
import logging
import os
import threading
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, TextIO

import cv2
import numpy as np

from intoer_app.capture.frame import Frame, GnssFix, Motion
from intoer_app.errors import CaptureError
from intoer_app.private import DIR_MODE, open_private, private_dir

log = logging.getLogger(__name__)

SCHEMA_VERSION = 1
FRAMES_HEADER_NO_IMU = ["seq", "timestamp", "file", "depth_file", "lat", "lon", "quality", "sats",
                        "hdop", "age_s"]
FRAMES_HEADER = FRAMES_HEADER_NO_IMU + ["accel_std", "accel_samples", "accel_window_s"]
EVENTS_HEADER = ["time", "frame", "kind", "value"]
CUES_HEADER = ["time", "frame", "kind", "text", "priority"]
POSITIONS_HEADER = ["frame", "route_index", "confidence"]


def _f(x: float | None) -> str:
    return "" if x is None else repr(float(x))


@dataclass(frozen=True)
class PreparedFrame:
    """A frame after the session's JPEG round trip, before it is stored."""

    original: Frame
    frame: Frame  # as a replay will decode it
    jpeg: bytes | None  # None: the source could not decode the frame


class SessionWriter:
    """Write-through recorder of one session; use as a context manager or call close().

    ``write_frame`` returns the frame as a replay will decode it (JPEG round trip), so a
    live run that feeds that frame to the navigation core sees exactly the pixels the
    replay will see, and the replay reproduces its cues.
    """

    def __init__(self, folder: Path, *, kind: str = "navigate", camera: str = "",
                 route_file: str | None = None, model_sha256: str | None = None,
                 settings: dict[str, Any] | None = None, jpeg_quality: int = 90,
                 fsync_every_s: float = 1.0) -> None:
        if kind not in ("record", "navigate"):
            raise ValueError(f"session kind must be record or navigate, not {kind!r}")
        self.folder = Path(folder)
        if self.folder.exists() and any(self.folder.iterdir()):
            raise CaptureError(f"{self.folder}: session folder exists and is not empty")
        self.jpeg_quality = int(jpeg_quality)
        self.fsync_every_s = fsync_every_s
        self.frames_saved = 0
        self.frames_not_saved = 0
        self.disk_full = False
        self._frames_enabled = True
        self._failed_files: set[str] = set()
        self._said_failed = False
        self._lock = threading.Lock()  # rows come from the embed and the match thread
        self._last_sync = time.monotonic()
        try:
            private_dir(self.folder / "frames")
            os.chmod(self.folder, DIR_MODE)  # also when it was made (empty) beforehand
        except OSError as exc:
            raise CaptureError(f"{self.folder}: cannot create session folder ({exc})") from None
        self.manifest: dict[str, Any] = {
            "schema_version": SCHEMA_VERSION, "kind": kind, "camera": camera,
            **_route_paths(route_file, self.folder), "model_manifest_sha256": model_sha256,
            "started": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "settings": _jsonable(settings or {}),
        }
        self._write_manifest()
        self._files: dict[str, tuple[TextIO, Any]] = {}
        self._open_csv("frames.csv", FRAMES_HEADER)
        self._open_csv("events.csv", EVENTS_HEADER)
        if kind == "navigate":
            self._open_csv("cues.csv", CUES_HEADER)
            self._open_csv("positions.csv", POSITIONS_HEADER)

    # --- rows -----------------------------------------------------------------------
    def write_frame(self, frame: Frame) -> Frame:
        """Store ``frame`` now; returns it as a replay will decode it."""
        prepared = self.prepare_frame(frame)
        self.store_frame(prepared)
        return prepared.frame

    def prepare_frame(self, frame: Frame) -> "PreparedFrame":
        """The JPEG round trip, not yet stored: the live loop embeds ``.frame`` (the
        pixels a replay will see) and stores only the frames it then localizes, so a
        frame dropped as stale on the way is not in the session either."""
        if frame.image is None:
            return PreparedFrame(frame, frame, None)
        ok, buf = cv2.imencode(".jpg", frame.image, [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
        if not ok:
            raise CaptureError(f"{self.folder}: cannot JPEG-encode frame {frame.seq}")
        replayed = dataclasses.replace(frame, image=cv2.imdecode(buf, cv2.IMREAD_COLOR))
        return PreparedFrame(frame, replayed, buf.tobytes())

    def store_frame(self, prepared: "PreparedFrame") -> None:
        frame, name = prepared.original, f"{prepared.original.seq:06d}.jpg"
        # A frame the source could not decode is stored as a 0-byte file, so a replay meets
        # the same undecodable frame (and says "Camera images unreadable") where the live
        # run did.
        saved = self._write_bytes(self.folder / "frames" / name, prepared.jpeg or b"")
        depth_name = ""
        if saved and prepared.jpeg is not None and frame.depth is not None:
            depth_name = f"{frame.seq:06d}_depth.png"
            ok, dbuf = cv2.imencode(".png", frame.depth.astype(np.uint16))
            if not ok or not self._write_bytes(self.folder / "frames" / depth_name, dbuf.tobytes()):
                depth_name = ""
        self._frame_row(frame, name if saved else "", depth_name, saved)

    def _frame_row(self, frame: Frame, name: str, depth_name: str, saved: bool) -> None:
        if saved:
            self.frames_saved += 1
        else:
            self.frames_not_saved += 1
        g: GnssFix | None = frame.gnss
        m: Motion | None = frame.motion
        self._row("frames.csv", [frame.seq, _f(frame.timestamp), name, depth_name,
                                 _f(g.lat) if g else "", _f(g.lon) if g else "",
                                 g.quality if g else "", g.satellites if g else "",
                                 _f(g.hdop) if g else "", _f(g.age_s) if g else "",
                                 _f(m.accel_std) if m else "", m.samples if m else "",
                                 _f(m.window_s) if m else ""])

    def event(self, t: float, kind: str, value: str = "", frame: int = -1) -> None:
        self._row("events.csv", [_f(t), frame, kind, value])

    def cue(self, cue) -> None:
        self._row("cues.csv", cue_row(cue))

    def position(self, seq: int, match) -> None:
        self._row("positions.csv", position_row(seq, match))

    def close(self, summary: dict[str, Any] | None = None) -> None:
        with self._lock:
            self._close_locked(summary)

    def _close_locked(self, summary: dict[str, Any] | None) -> None:
        for name, (fh, _) in list(self._files.items()):
            try:
                fh.flush()
                os.fsync(fh.fileno())
                fh.close()
            except OSError as exc:
                self._failed(name, exc)
                try:
                    fh.close()
                except OSError:
                    pass
        self._files.clear()
        self.manifest.update({
            "finished": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "frames_saved": self.frames_saved, "frames_not_saved": self.frames_not_saved,
            "disk_full": self.disk_full, **_jsonable(summary or {})})
        try:
            self._write_manifest()
        except OSError as exc:
            self._failed("manifest.json", exc)

    def __enter__(self) -> "SessionWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --- internals ------------------------------------------------------------------
    def _open_csv(self, name: str, header: list[str]) -> None:
        fh = open_private(self.folder / name, "w", newline="", encoding="utf-8", buffering=1)
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(header)
        self._files[name] = (fh, writer)

    def _row(self, name: str, row: list) -> None:
        with self._lock:
            self._row_locked(name, row)

    def _row_locked(self, name: str, row: list) -> None:
        if name in self._failed_files or name not in self._files:
            return
        fh, writer = self._files[name]
        try:
            writer.writerow(row)
            now = time.monotonic()
            if now - self._last_sync >= self.fsync_every_s:
                self._last_sync = now
                for f, _ in self._files.values():
                    f.flush()
                    os.fsync(f.fileno())
        except OSError as exc:
            self._failed(name, exc)

    def _write_bytes(self, path: Path, data: bytes) -> bool:
        if not self._frames_enabled:
            return False
        try:
            with open_private(path, "wb") as fh:
                fh.write(data)
            return True
        except OSError as exc:
            self._frames_enabled = False
            try:
                if path.is_file() and not path.is_symlink():
                    path.unlink()  # a truncated JPEG would fail the replay later
            except OSError:
                pass
            self._failed(str(path.name), exc)
            return False

    def _failed(self, what: str, exc: OSError) -> None:
        self._failed_files.add(what)
        first = not self._said_failed
        if exc.errno in (errno.ENOSPC, errno.EDQUOT):
            self.disk_full = True
        if first:
            self._said_failed = True
            reason = "disk full" if self.disk_full else f"write error ({exc.strerror})"
            log.error("session %s: %s; no more frames will be saved, navigation continues "
                      "(%d frames saved so far)", self.folder, reason, self.frames_saved)

    def _write_manifest(self) -> None:
        tmp = self.folder / "manifest.json.tmp"
        with open_private(tmp, "w", encoding="utf-8") as fh:
            fh.write(json.dumps(self.manifest, indent=2, sort_keys=True) + "\n")
        os.replace(tmp, self.folder / "manifest.json")


def write_heard(folder: Path, timeline: list) -> None:
    """``heard.csv`` of a navigate session (the audio timeline), so ``intoer replay``
    can check what the user heard, not only what the policy issued."""
    from intoer_app.speak.sinks import write_timeline

    try:
        write_timeline(Path(folder) / "heard.csv", timeline)
    except OSError as exc:
        log.error("session %s: cannot write heard.csv (%s)", folder, exc.strerror)


def _route_paths(route_file: str | None, folder: Path) -> dict[str, str | None]:
    """The route as an absolute path, and relative to the session folder, so a replay
    finds it from any working folder, and after session and routes moved together."""
    if not route_file:
        return {"route_file": route_file}
    absolute = Path(route_file).resolve()
    return {"route_file": str(absolute),
            "route_file_relative": os.path.relpath(absolute, folder.resolve())}


def _jsonable(value: Any) -> Any:
    """Settings dataclasses/paths -> JSON types (the manifest must always serialise)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return _jsonable(dataclasses.asdict(value))
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return str(value)


# --- reading ------------------------------------------------------------------------

@dataclass(frozen=True)
class SessionEvent:
    time: float
    frame: int
    kind: str
    value: str = ""


@dataclass(frozen=True)
class FrameRow:
    seq: int
    timestamp: float
    file: str
    depth_file: str
    gnss: GnssFix | None
    motion: Motion | None = None


@dataclass
class SessionData:
    folder: Path
    manifest: dict[str, Any]
    frames: list[FrameRow]
    events: list[SessionEvent]
    cues: list[dict[str, str]]
    positions: list[tuple[int, int | None, float | None]]


def load_session(folder: Path) -> SessionData:
    """Parse a session folder; a missing or malformed file is one CaptureError line that
    names the file and the field (and the line of a CSV)."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise CaptureError(f"{folder}: is a file, not a session folder")
    mpath = folder / "manifest.json"
    try:
        manifest = json.loads(mpath.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CaptureError(f"{folder}: not a session folder (no manifest.json)") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise CaptureError(f"{mpath}: invalid JSON ({exc})") from None
    except OSError as exc:
        raise CaptureError(f"{mpath}: cannot read ({exc.strerror})") from None
    if not isinstance(manifest, dict):
        raise CaptureError(f"{mpath}: is a JSON {type(manifest).__name__}, not an object")
    if manifest.get("schema_version") != SCHEMA_VERSION:
        raise CaptureError(f"{mpath}: session schema {manifest.get('schema_version')!r} "
                           f"is not supported (expected {SCHEMA_VERSION})")
    for key, kind in (("settings", dict), ("route_file", str), ("model_manifest_sha256", str),
                      ("kind", str), ("camera", str)):
        if manifest.get(key) is not None and not isinstance(manifest[key], kind):
            raise CaptureError(f"{mpath}: field {key!r} is {type(manifest[key]).__name__}, "
                               f"not {'an object' if kind is dict else 'text'}")
    fpath, epath, ppath = folder / "frames.csv", folder / "events.csv", folder / "positions.csv"
    frames = [_frame_row(fpath, n, r) for n, r in _csv_rows(fpath, FRAMES_HEADER, also=FRAMES_HEADER_NO_IMU)]
    events = [SessionEvent(_num(epath, n, r, "time", float, finite=False), _num(epath, n, r, "frame", int),
                           r["kind"], r["value"])
              for n, r in _csv_rows(epath, EVENTS_HEADER, required=False)]
    cues = [r for _, r in _csv_rows(folder / "cues.csv", CUES_HEADER, required=False)]
    positions = [(_num(ppath, n, r, "frame", int), _num(ppath, n, r, "route_index", int, True),
                  _num(ppath, n, r, "confidence", float, True))
                 for n, r in _csv_rows(ppath, POSITIONS_HEADER, required=False)]
    return SessionData(folder, manifest, frames, events, cues, positions)


def _csv_rows(path: Path, header: list[str], required: bool = True,
              also: list[str] | None = None) -> list[tuple[int, dict[str, str]]]:
    """(line number, row) of every whole row of a session CSV (``also``: an older header
    that is read too)."""
    if not path.exists():
        if required:
            raise CaptureError(f"{path}: missing from session")
        return []
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            if reader.fieldnames != header and (also is None or reader.fieldnames != also):
                raise CaptureError(f"{path}: unexpected columns {reader.fieldnames} (want {header})")
            # A walk cut off by power loss may end in a half-written row: keep whole rows only.
            return [(reader.line_num, r) for r in reader if None not in r.values() and None not in r]
    except UnicodeDecodeError as exc:
        raise CaptureError(f"{path}: not UTF-8 text (byte {exc.start}); the file is damaged") from None
    except (OSError, csv.Error) as exc:
        raise CaptureError(f"{path}: cannot read ({exc})") from None


def _num(path: Path, line: int, row: dict[str, str], field: str, kind: type,
         optional: bool = False, finite: bool = True):
    """``row[field]`` as ``kind`` (None for an empty optional one), or one CaptureError line."""
    text = row[field]
    if optional and text == "":
        return None
    try:
        value = kind(text)
    except ValueError:
        value = None
    if value is None or (finite and kind is float and not np.isfinite(value)):
        raise CaptureError(f"{path}:{line}: field {field!r} is {text!r}, not "
                           f"{'a whole number' if kind is int else 'a number'}")
    return value


def _frame_row(path: Path, line: int, r: dict[str, str]) -> FrameRow:
    gnss = None
    if r["lat"]:
        gnss = GnssFix(_num(path, line, r, "lat", float), _num(path, line, r, "lon", float),
                       _num(path, line, r, "quality", int), _num(path, line, r, "sats", int),
                       _num(path, line, r, "hdop", float, True),
                       _num(path, line, r, "age_s", float, True) or 0.0)
    motion = None
    if r.get("accel_std"):
        motion = Motion(_num(path, line, r, "accel_std", float), _num(path, line, r, "accel_samples", int),
                        _num(path, line, r, "accel_window_s", float))
    return FrameRow(_num(path, line, r, "seq", int), _num(path, line, r, "timestamp", float),
                    r["file"], r["depth_file"], gnss, motion)


def cue_row(cue) -> list[str]:
    """A cue as the strings cues.csv holds (what a replay compares against)."""
    kind = getattr(cue.kind, "value", cue.kind)
    return [_f(cue.time), str(cue.frame), str(kind), cue.text, str(int(cue.priority))]


def position_row(seq: int, match) -> list[str]:
    if match is None:
        return [str(seq), "", ""]
    return [str(seq), "" if match.route_index is None else str(match.route_index),
            _f(match.confidence)]


def write_csv(path: Path, header: list[str], rows: list[list[str]]) -> None:
    with open_private(Path(path), "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(rows)


def read_csv_rows(path: Path) -> list[list[str]]:
    """Raw string rows (header dropped) for exact comparison; [] when absent."""
    if not Path(path).exists():
        return []
    with Path(path).open(newline="", encoding="utf-8") as fh:
        return list(csv.reader(fh))[1:]
