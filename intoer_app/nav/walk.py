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


@dataclass
class WalkLog:
    """Everything a walk produced, in order."""

    steps: list[StepResult] = field(default_factory=list)
    cues: list[Cue] = field(default_factory=list)

    @property
    def matches(self) -> list[MatchResult | None]:
        return [s.match for s in self.steps]

    def predicted_indices(self) -> list[int]:
        """Route index per frame, -1 for off route or skipped (the eval format)."""
        return [-1 if s.match is None or s.match.route_index is None else s.match.route_index
                for s in self.steps]


def run_walk(frames: Iterable[Frame], core: NavigationCore,
             say: Callable[[Cue], None] | None = None,
             buttons: dict[int, list[str]] | None = None) -> WalkLog:
    """Feed every frame through ``core``; ``say`` receives each cue as it is issued.

    ``buttons`` maps a frame sequence number to button events pressed at that frame,
    so a recorded session replays its presses at the same moments.
    """
    log = WalkLog()

    def emit(cues: list[Cue]) -> None:
        for cue in cues:
            log.cues.append(cue)
            if say is not None:
                say(cue)

    t = 0.0
    started = False
    for frame in frames:
        t = frame.timestamp
        if not started:
            emit(core.start(t))
            started = True
        step = core.step(frame)
        log.steps.append(step)
        emit(step.cues)
        for event in (buttons or {}).get(frame.seq, []):
            emit(core.on_button(event, t))
    if started:
        emit(core.finish(t))
    return log
