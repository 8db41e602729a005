"""Landmark marking during `intoer record`: button gestures -> spoken feedback + landmarks.

Plugs into ``record_route(..., on_frame=marks.on_frame, landmarks=marks.landmarks)``:
``on_frame`` is called for every stored frame, polls the button and remembers which
frame was current at each press, so a landmark lands on the frame where the user
pressed, not on the frame where its label was confirmed seconds later.
"""

from __future__ import annotations

from typing import Callable

from intoer_app.inputs.buttons import LandmarkMarker, MarkerOutput
from intoer_app.route.model import Landmark
from intoer_app.speak.cue import Cue, CueKind, Priority


class RecordingButtons:
    def __init__(self, buttons, marker: LandmarkMarker | None = None,
                 say: Callable[[Cue], None] | None = None, session=None) -> None:
        self.buttons, self.say, self.session = buttons, say, session
        self.marker = marker or LandmarkMarker()
        self.landmarks: list[Landmark] = []
        self._history: list[tuple[float, int]] = []  # (poll time, frame seq)

    def on_frame(self, frame, idx=None, now: float | None = None) -> tuple:
        """``record_route`` hook; returns no landmark (they go in via ``landmarks``)."""
        import time

        t = time.monotonic() if now is None else now
        self._history.append((t, frame.seq))
        for ev in self.buttons.poll(t):
            self._handle(self.marker.on_gesture(ev), frame.seq)
        self._handle(self.marker.tick(t), frame.seq)
        return ()

    def finish(self) -> list[Landmark]:
        self._handle(self.marker.flush(), self._history[-1][1] if self._history else 0)
        return self.landmarks

    def _frame_at(self, t: float, default: int) -> int:
        seq = default
        for ht, hseq in self._history:
            if ht > t:
                break
            seq = hseq
        return seq

    def _handle(self, outputs: list[MarkerOutput], current_seq: int) -> None:
        for out in outputs:
            if out.kind == "say":
                if self.say is not None:
                    self.say(Cue(CueKind.INFO, out.label, Priority.HIGH, time=out.time))
                continue
            seq = self._frame_at(out.time, current_seq)
            kind = "landmark" if out.label.startswith("landmark ") else out.label.replace(" ", "_")
            self.landmarks.append(Landmark(seq, kind, out.label))
            if self.session is not None:
                self.session.event(out.time, "landmark", out.label, frame=seq)
            if self.say is not None:
                self.say(Cue(CueKind.INFO, f"{out.label} saved", Priority.HIGH, time=out.time))
