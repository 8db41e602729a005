"""What a single button means, as pure functions of timed edges.

Gestures: ``short`` (released before ``long_s``, no second press within ``double_s``),
``long`` (held ``long_s``), ``double`` (two short presses within ``double_s``). While
navigating: short = repeat the last cue, long or double = "where am I". While recording,
a press marks a landmark and further presses choose its spoken label (``LandmarkMarker``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

SHORT, LONG, DOUBLE = "short", "long", "double"
DOWN, UP = "down", "up"

NAV_ACTIONS = {SHORT: "repeat", LONG: "where_am_i", DOUBLE: "where_am_i"}

DEFAULT_LABELS = ("door", "crossing", "turn left", "turn right", "stairs", "bus stop",
                  "shop", "obstacle")


@dataclass(frozen=True)
class ButtonEvent:
    """A decoded gesture (or, from a raw source, an edge) at ``time`` (monotonic s)."""

    time: float
    kind: str


def nav_action(event: ButtonEvent) -> str | None:
    """Gesture -> ``NavigationCore.on_button`` event name ("repeat" | "where_am_i")."""
    return NAV_ACTIONS.get(event.kind)


class PressDecoder:
    """Edges in, gestures out. Call ``tick(now)`` regularly so pending presses resolve."""

    def __init__(self, long_s: float = 0.8, double_s: float = 0.35) -> None:
        self.long_s, self.double_s = long_s, double_s
        self._down_at: float | None = None
        self._long_sent = False
        self._pending_short: float | None = None  # time of a short press awaiting a 2nd

    def edge(self, kind: str, t: float) -> list[ButtonEvent]:
        out = self.tick(t)
        if kind == DOWN:
            if self._down_at is None:
                self._down_at, self._long_sent = t, False
        elif kind == UP and self._down_at is not None:
            held = t - self._down_at
            self._down_at = None
            if self._long_sent:
                return out
            if held >= self.long_s:
                out.append(ButtonEvent(t, LONG))
            elif self._pending_short is not None:
                self._pending_short = None
                out.append(ButtonEvent(t, DOUBLE))
            else:
                self._pending_short = t
        return out

    def tick(self, now: float) -> list[ButtonEvent]:
        out = []
        if self._down_at is not None and not self._long_sent and now - self._down_at >= self.long_s:
            self._long_sent = True  # say "where am I" while still held: faster feedback
            self._pending_short = None
            out.append(ButtonEvent(self._down_at + self.long_s, LONG))
        if (self._pending_short is not None and self._down_at is None
                and now - self._pending_short >= self.double_s):
            out.append(ButtonEvent(self._pending_short, SHORT))
            self._pending_short = None
        return out


def decode_presses(edges: Iterable[tuple[float, str]], end_time: float | None = None,
                   long_s: float = 0.8, double_s: float = 0.35) -> list[ButtonEvent]:
    """Pure form of ``PressDecoder`` over a whole list of ``(time, "down"|"up")`` edges."""
    decoder = PressDecoder(long_s, double_s)
    out: list[ButtonEvent] = []
    last = 0.0
    for t, kind in edges:
        out += decoder.edge(kind, t)
        last = t
    out += decoder.tick(end_time if end_time is not None else last + long_s + double_s)
    return out


@dataclass(frozen=True)
class MarkerOutput:
    """``say``: speak ``label`` now (feedback); ``landmark``: store it at ``time``."""

    kind: str  # "say" | "landmark"
    time: float
    label: str


class LandmarkMarker:
    """Recording-time landmark marking with one button.

    First short press marks a landmark at that moment and says "landmark N". Each
    further short press within ``window_s`` steps through ``labels`` and speaks the
    current one; a long press or ``window_s`` of silence commits it. With no further
    presses the label is the number ("landmark 3").
    """

    def __init__(self, labels: Iterable[str] = DEFAULT_LABELS, window_s: float = 3.0) -> None:
        self.labels = tuple(labels)
        self.window_s = window_s
        self.count = 0
        self._mark_time: float | None = None
        self._choice = -1
        self._last_press = 0.0

    def on_gesture(self, event: ButtonEvent) -> list[MarkerOutput]:
        out = self.tick(event.time)
        if self._mark_time is None:
            if event.kind in (SHORT, DOUBLE):
                self.count += 1
                self._mark_time, self._choice, self._last_press = event.time, -1, event.time
                out.append(MarkerOutput("say", event.time, f"landmark {self.count}"))
                if event.kind == DOUBLE:
                    out += self._step(event.time)
            return out
        if event.kind == LONG:
            return out + self._commit()
        steps = 2 if event.kind == DOUBLE else 1
        for _ in range(steps):
            out += self._step(event.time)
        return out

    def tick(self, now: float) -> list[MarkerOutput]:
        if self._mark_time is not None and now - self._last_press >= self.window_s:
            return self._commit()
        return []

    def flush(self) -> list[MarkerOutput]:
        """Commit a pending landmark (end of recording)."""
        return self._commit() if self._mark_time is not None else []

    def _step(self, t: float) -> list[MarkerOutput]:
        if not self.labels:
            return []
        self._choice = (self._choice + 1) % len(self.labels)
        self._last_press = t
        return [MarkerOutput("say", t, self.labels[self._choice])]

    def _commit(self) -> list[MarkerOutput]:
        label = self.labels[self._choice] if self._choice >= 0 else f"landmark {self.count}"
        out = [MarkerOutput("landmark", self._mark_time, label)]
        self._mark_time, self._choice = None, -1
        return out
