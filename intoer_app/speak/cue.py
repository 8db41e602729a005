"""A cue: one thing the user should hear, as plain data produced by the cue policy."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


class CueKind(str, Enum):
    STARTED = "started"
    PROGRESS = "progress"
    LANDMARK_AHEAD = "landmark_ahead"
    LANDMARK_REACHED = "landmark_reached"
    OFF_ROUTE = "off_route"
    BACK_ON_ROUTE = "back_on_route"
    ARRIVED = "arrived"
    CAMERA_LOST = "camera_lost"
    CAMERA_BACK = "camera_back"
    WHERE_AM_I = "where_am_i"
    INFO = "info"
    TICK = "tick"  # earcon only: "still confidently on route" (detailed verbosity)


class Priority(int, Enum):
    """Higher pre-empts lower. URGENT cues interrupt whatever is playing."""

    LOW = 0
    NORMAL = 1
    HIGH = 2
    URGENT = 3


@dataclass(frozen=True)
class Cue:
    """``text`` is spoken; ``earcon`` names a short generated sound played before it.

    ``time`` is the stream time (seconds) at which the policy issued the cue, so a
    queue can drop cues that have become stale before they were spoken. ``deadline``
    (same clock, optional) is when the cue must have been heard out in full: "door
    ahead" is useless once the walker is at the door, so the audio engine drops a cue
    it cannot finish by then (it knows the real length of the words) instead of
    starting it late or having it cut by "reached".
    """

    kind: CueKind
    text: str
    priority: Priority = Priority.NORMAL
    earcon: str | None = None
    time: float = 0.0
    frame: int = -1
    deadline: float | None = None
