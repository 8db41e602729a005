"""Replay a recorded session through the Camera interface, with its own timestamps.

Unlike a folder replay, frames keep their recorded ``timestamp`` and GNSS fix, and the
recorded events (button presses, camera lost/back) are exposed so a replay injects
them after the same frames the live run applied them after.
"""

from __future__ import annotations

import logging
from pathlib import Path

import cv2

from intoer_app.capture.frame import Frame
from intoer_app.capture.replay import _Pacer, decoded_frame
from intoer_app.capture.session import SessionData, SessionEvent, load_session
from intoer_app.errors import CaptureError

log = logging.getLogger(__name__)


class SessionCamera:
    """Frames of a session folder in recorded order; ``paced`` sleeps to recorded rate."""

    def __init__(self, folder: Path, paced: bool = False) -> None:
        self.folder = Path(folder)
        self.name = f"replay:{self.folder}"
        self.paced = paced
        self._pacer = _Pacer(paced)
        self._data: SessionData | None = None
        self._i = 0

    @property
    def data(self) -> SessionData:
        if self._data is None:
            self._data = load_session(self.folder)
        return self._data

    @property
    def manifest(self) -> dict:
        return self.data.manifest

    @property
    def recorded_events(self) -> list[SessionEvent]:
        return list(self.data.events)

    def events_after(self) -> dict[int, list[SessionEvent]]:
        """Recorded events keyed by the frame seq they were applied after (-1 = first)."""
        out: dict[int, list[SessionEvent]] = {}
        for ev in self.data.events:
            out.setdefault(ev.frame, []).append(ev)
        return out

    def open(self) -> None:
        data = self.data
        missing = sum(1 for r in data.frames if not r.file)
        if missing:
            log.warning("%s: %d frame(s) were not saved (disk full?); they are skipped",
                        self.folder, missing)
        if not any(r.file for r in data.frames):
            raise CaptureError(f"{self.folder}: session has no saved frames")
        self._i = 0

    def __len__(self) -> int:
        return sum(1 for r in self.data.frames if r.file)

    def read(self) -> Frame | None:
        rows = self.data.frames
        while self._i < len(rows) and not rows[self._i].file:
            self._i += 1
        if self._i >= len(rows):
            return None
        row = rows[self._i]
        self._i += 1
        self._pacer.wait(row.timestamp)
        depth = None
        if row.depth_file:
            depth = cv2.imread(str(self.folder / "frames" / row.depth_file), cv2.IMREAD_UNCHANGED)
        return decoded_frame(row.seq, row.timestamp, self.folder / "frames" / row.file,
                             depth=depth, gnss=row.gnss, motion=row.motion)

    def close(self) -> None:
        self._i = 0
