"""The per-frame navigation core shared by replays, tests and the live device.

Everything here is deterministic given its inputs: a frame (or its descriptor) goes in,
a route position and the cues to speak come out. Threads, cameras and audio devices
live outside (``nav/realtime.py``, ``speak/engine.py``), so a replayed session produces
exactly the cues the live walk produced.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from intoer_app.capture.frame import Frame
from intoer_app.capture.replay import UNREADABLE
from intoer_app.embed.quality import frame_problem
from intoer_app.match.result import MatchResult
from intoer_app.speak.cue import Cue, CueKind, Priority

log = logging.getLogger(__name__)

# Undecodable frames in a row before the wearer hears it once (half a second at 10 fps):
# one bad file is only logged, a camera source that keeps failing is said.
UNREADABLE_SAY_AFTER = 5


@dataclass
class StepResult:
    """What one frame produced: its match (None when the frame was unusable) and cues."""

    seq: int
    timestamp: float
    match: MatchResult | None
    cues: list[Cue] = field(default_factory=list)
    skipped: str | None = None


class NavigationCore:
    """Joins embedder, matcher and cue policy; holds no I/O.

    ``embed`` and ``localize`` are separate so the real-time loop can run embedding in
    its own thread and drop stale frames between the two.
    """

    def __init__(self, route, embedder, matcher, policy) -> None:
        self.route = route
        self.embedder = embedder
        self.matcher = matcher
        self.policy = policy
        self.last_skip_reason: str | None = None
        self._n_skipped = 0
        self.unreadable = 0  # frames the source could not decode (skipped)
        self._unreadable_run = 0

    def start(self, t: float) -> list[Cue]:
        return list(self.policy.start(t))

    def embed(self, frame: Frame) -> np.ndarray | None:
        """uint8 descriptor of ``frame``, or None (reason in ``last_skip_reason``)."""
        problem = frame.extra.get(UNREADABLE) or frame_problem(frame.image)
        if problem is not None:
            self.last_skip_reason = f"frame {frame.seq}: {problem}"
            self._n_skipped += 1
            if self._n_skipped == 1 or self._n_skipped % 50 == 0:
                log.warning("skipping unusable frame (%d so far): %s", self._n_skipped,
                            self.last_skip_reason)
            return None
        self.last_skip_reason = None
        return self.embedder.embed(frame.image)

    def localize(self, frame: Frame, code: np.ndarray | None) -> StepResult:
        """Match one embedded frame and run the cue policy on the result."""
        cues = self._unreadable_cues(frame)
        if code is None:
            return StepResult(frame.seq, frame.timestamp, None, cues, self.last_skip_reason)
        desc = self.embedder.decode(code)
        match = self.matcher.push(desc, frame.timestamp, frame.motion)
        cues += list(self.policy.update(match, frame.gnss))
        return StepResult(frame.seq, frame.timestamp, match, cues)

    def _unreadable_cues(self, frame: Frame) -> list[Cue]:
        """Said once per run of ``UNREADABLE_SAY_AFTER`` undecodable frames in a row."""
        if UNREADABLE not in frame.extra:
            self._unreadable_run = 0
            return []
        self.unreadable += 1
        self._unreadable_run += 1
        if self._unreadable_run != UNREADABLE_SAY_AFTER:
            return []
        return [Cue(CueKind.CAMERA_LOST, "Camera images unreadable.", Priority.HIGH,
                    earcon="camera_lost", time=frame.timestamp, frame=frame.seq)]

    def step(self, frame: Frame) -> StepResult:
        return self.localize(frame, self.embed(frame))

    def on_button(self, event: str, t: float) -> list[Cue]:
        if event == "where_am_i":
            return list(self.policy.where_am_i(t))
        if event == "repeat":
            return list(self.policy.repeat_last(t))
        raise ValueError(f"unknown button event {event!r}")

    def on_camera_event(self, kind: str, t: float) -> list[Cue]:
        """Camera lost/back: tell the user, and re-acquire position from scratch after."""
        if kind == "camera_lost":
            return list(self.policy.camera_lost(t))
        if kind == "camera_back":
            reset = getattr(self.matcher, "reset", None)
            if reset is not None:
                reset()
            return list(self.policy.camera_back(t))
        raise ValueError(f"unknown camera event {kind!r}")

    def finish(self, t: float) -> list[Cue]:
        return list(self.policy.finish(t))
