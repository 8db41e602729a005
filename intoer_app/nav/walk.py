"""Run the navigation core over a finite frame source, synchronously.

Used for replays, the demo, tests and evaluation: the same ``NavigationCore`` as the
live loop, with no threads, so the result depends only on the frames.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Iterable

from intoer_app.capture.frame import Frame
from intoer_app.match.result import MatchResult
from intoer_app.nav.core import NavigationCore, StepResult
from intoer_app.speak.cue import Cue


@dataclass(frozen=True)
class WalkEvent:
    """Something that happened between frames: a button press or a camera link change."""

    time: float
    kind: str  # "button" | "camera_lost" | "camera_back"
    value: str = ""  # for buttons: "repeat" | "where_am_i"


@dataclass
class WalkLog:
    """Everything a walk produced, in order."""

    steps: list[StepResult] = field(default_factory=list)
    cues: list[Cue] = field(default_factory=list)

    @property
    def matches(self) -> list[MatchResult | None]:
        return [s.match for s in self.steps]

    @property
    def positions(self) -> list[tuple[int, MatchResult | None]]:
        return [(s.seq, s.match) for s in self.steps]

    @property
    def frames(self) -> int:
        return len(self.steps)

    def predicted_indices(self) -> list[int]:
        """Route index per frame, -1 for off route or skipped (the eval format)."""
        return [-1 if s.match is None or s.match.route_index is None else s.match.route_index
                for s in self.steps]


def run_walk(frames: Iterable[Frame], core: NavigationCore,
             say: Callable[[Cue], None] | None = None,
             buttons: dict[int, list[str]] | None = None,
             events: dict[int, list] | None = None,
             start_time: float | None = None, finish_time: float | None = None,
             on_step: Callable[[StepResult], None] | None = None) -> WalkLog:
    """Feed every frame through ``core``; ``say`` receives each cue as it is issued.

    ``events`` maps a frame sequence number to the events (``WalkEvent``-like: time,
    kind, value) that happened right after that frame (-1: right after the start), so a
    recorded session replays its presses and camera drops at the same moments and with
    their recorded times. ``buttons`` is the shorthand for button presses only, timed at
    their frame. ``start_time``/``finish_time`` default to the first/last frame's time.
    ``on_step`` receives each frame's ``StepResult`` as soon as it is localized.
    """
    log = WalkLog()
    pending = {seq: list(evs) for seq, evs in (events or {}).items()}
    for seq, presses in (buttons or {}).items():
        pending.setdefault(seq, []).extend(WalkEvent(float("nan"), "button", p) for p in presses)

    def emit(cues: list[Cue]) -> None:
        for cue in cues:
            log.cues.append(cue)
            if say is not None:
                say(cue)

    def apply(seq: int, t: float) -> None:
        for ev in pending.get(seq, []):
            at = t if ev.time != ev.time else ev.time  # NaN: at the frame's time
            if ev.kind == "button":
                emit(core.on_button(ev.value, at))
            elif ev.kind in ("camera_lost", "camera_back"):
                emit(core.on_camera_event(ev.kind, at))

    t = 0.0
    started = False
    for frame in frames:
        if not started:
            t = frame.timestamp if start_time is None else start_time
            emit(core.start(t))
            apply(-1, t)
            started = True
        t = frame.timestamp
        step = core.step(frame)
        log.steps.append(step)
        if on_step is not None:
            on_step(step)
        emit(step.cues)
        apply(frame.seq, t)
    if started:
        emit(core.finish(t if finish_time is None else finish_time))
    return log
