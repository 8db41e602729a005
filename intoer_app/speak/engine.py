"""The audio arbiter: the ONE owner of the output, so cues never talk over each other.

The navigation loop calls ``engine.say(cue)``, which only enqueues and returns; the
engine's own thread decides what is heard:

* a cue of priority >= ``preempt_min_priority`` that outranks the one playing cuts it
  (an URGENT "off route" stops a long progress sentence at once);
* otherwise cues wait, highest priority first, oldest first within a priority;
* waiting cues that became old news are dropped, not spoken late: older than
  ``max_age_s`` (``urgent_max_age_s`` for URGENT), or superseded by a newer cue of the
  same kind (or of the same pair: off/back on route, camera lost/back; "reached"
  supersedes a waiting "ahead");
* a cue with a ``deadline`` starts only if it can be heard out in full by then
  (dropped "too late" otherwise), so "door ahead" never runs into "reached door";
* if speech fails the earcon still plays.

Two clocks. Real time (live walks): ages and start times come from ``time.monotonic``,
the clock live frames are stamped with, so the timeline and the cues share one clock.
Virtual (replays, ``intoer demo``, tests): each cue is placed at its own ``cue.time`` and
playback takes exactly its audio duration, so rendering a replay is deterministic and
independent of CPU speed. Every decision is logged to the sink's timeline.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from dataclasses import dataclass

import numpy as np

from intoer_app.speak.cue import Cue, CueKind, Priority
from intoer_app.speak.earcons import make_all
from intoer_app.speak.sinks import Sink, TimelineEntry
from intoer_app.speak.settings import AudioSettings, TtsSettings
from intoer_app.speak.tts import SpeechWorker

__all__ = ["AudioEngine", "AudioSettings", "TtsSettings", "open_engine", "render_to_wav"]

log = logging.getLogger(__name__)

_GROUPS = {
    CueKind.OFF_ROUTE: "route", CueKind.BACK_ON_ROUTE: "route",
    CueKind.CAMERA_LOST: "camera", CueKind.CAMERA_BACK: "camera",
    CueKind.LANDMARK_AHEAD: "landmark_ahead", CueKind.LANDMARK_REACHED: "landmark_reached",
}
_NEVER_SUPERSEDED = {CueKind.STARTED, CueKind.WHERE_AM_I, CueKind.INFO}
# groups a cue supersedes besides its own: "reached" makes a waiting "ahead" old news
_ALSO_SUPERSEDES = {CueKind.LANDMARK_REACHED: {"landmark_ahead"}}


@dataclass
class _Item:
    cue: Cue
    arrived: float
    seq: int


@dataclass
class _Playing:
    item: _Item
    start: float
    duration: float  # audio length
    speech: str
    pause: float = 0.0

    @property
    def end(self) -> float:
        """When the next cue may start: after the audio and a short pause."""
        return self.start + self.duration + self.pause


_CLOSE = object()


class AudioEngine:
    """``AudioEngine(sink, settings).start(); .say(cue) ...; .close()``.

    ``tts``: by default a speech worker from ``settings`` (none if
    ``settings.speech`` is False); or a ``TtsSettings``, a ``SpeechWorker``, or ``None``
    for earcons only. ``virtual_clock=True`` places cues at ``cue.time``.
    """

    def __init__(self, sink: Sink, settings: AudioSettings | None = None,
                 tts: TtsSettings | SpeechWorker | None | str = "settings",
                 virtual_clock: bool = False, on_entry=None) -> None:
        self.sink = sink
        self.on_entry = on_entry  # called (engine thread) with each final TimelineEntry
        self.settings = settings or AudioSettings()
        if tts == "settings":
            tts = self.settings.tts_settings() if self.settings.speech else None
        if isinstance(tts, TtsSettings):
            tts = SpeechWorker(tts)
        self.speech = tts
        self.virtual = virtual_clock
        self.timeline: list[TimelineEntry] = []
        self._earcons = make_all(self.settings.sample_rate)
        self._inbox: queue.Queue = queue.Queue()
        self._queue: list[_Item] = []
        self._playing: _Playing | None = None
        self._seq = 0
        self._thread: threading.Thread | None = None
        self._drain = True
        self._vnow = 0.0

    # ------------------------------------------------------------------ public API
    def start(self) -> "AudioEngine":
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="intoer-audio", daemon=True)
            self._thread.start()
        return self

    def say(self, cue: Cue) -> None:
        """Enqueue ``cue`` and return at once (never blocks the navigation loop)."""
        self._inbox.put(cue)

    def say_all(self, cues) -> None:
        for c in cues:
            self.say(c)

    def now(self) -> float:
        """Engine clock in seconds: ``time.monotonic``, the live frames' clock (unused
        in virtual mode, where ``cue.time`` is the clock)."""
        return time.monotonic()

    def close(self, drain: bool = True, timeout_s: float = 60.0) -> list[TimelineEntry]:
        """Finish (``drain``) or cut what is pending, stop the worker, close the sink."""
        self._drain = drain
        if self._thread is not None:
            self._inbox.put(_CLOSE)
            self._thread.join(timeout_s)
            if self._thread.is_alive():
                log.warning("audio engine did not finish within %.0f s", timeout_s)
            self._thread = None
        if self.speech is not None:
            self.speech.close()
        self.sink.close()
        return self.timeline

    def __enter__(self) -> "AudioEngine":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ engine thread
    def _run(self) -> None:
        try:
            if self.speech is not None and self.speech.pid is None:
                self.speech.start()
            if self.virtual:
                self._run_virtual()
            else:
                self._run_realtime()
        except Exception:  # noqa: BLE001 - the loop must never die silently
            log.exception("audio engine stopped")

    def _run_virtual(self) -> None:
        while True:
            cue = self._inbox.get()
            if cue is _CLOSE:
                if self._drain:
                    self._advance(float("inf"))
                self._close_pending(self._vnow)
                return
            t = max(float(cue.time), self._vnow)
            self._advance(t)
            self._vnow = t
            self._offer(cue, t)

    def _run_realtime(self) -> None:
        closing = False
        while True:
            if self._playing is not None:
                timeout = max(0.0, self._playing.end - self.now())
            else:
                timeout = None if not self._queue and not closing else 0.0
            try:
                cue = self._inbox.get(timeout=timeout) if timeout != 0.0 else \
                    self._inbox.get_nowait()
            except queue.Empty:
                cue = None
            now = self.now()
            if cue is _CLOSE:
                closing = True
                if not self._drain:
                    self._close_pending(now)
                    return
            elif cue is not None:
                self._offer(cue, now)
            if self._playing is not None and now >= self._playing.end:
                self._finish_playing()
                self._start_next(now)
            elif self._playing is None:
                self._start_next(now)
            if closing and self._playing is None and not self._queue and self._inbox.empty():
                return

    # ------------------------------------------------------------------ decisions
    def _advance(self, t: float) -> None:
        """Virtual clock: let whatever ends before ``t`` end, starting queued cues."""
        while self._playing is not None and self._playing.end <= t:
            end = self._playing.end
            self._finish_playing()
            self._vnow = max(self._vnow, end)
            self._start_next(end)

    def _offer(self, cue: Cue, now: float) -> None:
        self._seq += 1
        item = _Item(cue, now, self._seq)
        group = _GROUPS.get(cue.kind, cue.kind.value)
        if cue.kind not in _NEVER_SUPERSEDED:
            groups = {group} | _ALSO_SUPERSEDES.get(cue.kind, set())
            for old in [q for q in self._queue if q.cue.kind not in _NEVER_SUPERSEDED
                        and _GROUPS.get(q.cue.kind, q.cue.kind.value) in groups]:
                self._queue.remove(old)
                self._log(old, now, 0.0, "dropped", "superseded")
        self._queue.append(item)
        p = self._playing
        if p is not None and now >= p.start + p.duration:
            self._finish_playing()  # only its pause was left: no need to wait
            p = None
        if p is not None and cue.priority > p.item.cue.priority \
                and cue.priority >= self.settings.preempt_min_priority:
            self.sink.stop(now)
            self._log(p.item, p.start, max(0.0, now - p.start), "preempted",
                      f"by {cue.kind.value}", p.speech)
            self._playing = None
        if self._playing is None:
            self._start_next(now)

    def _start_next(self, now: float) -> None:
        while self._queue:
            for old in [q for q in self._queue if now - q.arrived > self._max_age(q.cue)]:
                self._queue.remove(old)
                self._log(old, now, 0.0, "dropped", "stale")
            if not self._queue:
                return
            item = min(self._queue, key=lambda q: (-int(q.cue.priority), q.seq))
            self._queue.remove(item)
            samples, speech = self._render(item.cue, lambda: self._still_current(item))
            if not self.virtual:  # rendering may have waited for a restarted speech worker
                now = max(now, self.now())
            if not len(samples):
                self._log(item, now, 0.0, "dropped", "nothing to play", speech)
                continue
            duration = len(samples) / self.settings.sample_rate
            if item.cue.deadline is not None and \
                    now + duration > item.arrived + (item.cue.deadline - item.cue.time):
                # (the deadline is on the cue's clock: measured from when it arrived)
                self._log(item, now, 0.0, "dropped", "too late", speech)
                continue
            self.sink.play(samples, now)
            self._playing = _Playing(item, now, duration, speech, self.settings.pause_s)
            return

    def _finish_playing(self) -> None:
        p = self._playing
        self._playing = None
        if p is not None:
            self._log(p.item, p.start, p.duration, "played", "", p.speech)

    def _close_pending(self, now: float) -> None:
        if self._playing is not None:
            p = self._playing
            self.sink.stop(now)
            self._log(p.item, p.start, max(0.0, now - p.start), "preempted", "closing", p.speech)
            self._playing = None
        for item in self._queue:
            self._log(item, now, 0.0, "dropped", "closing")
        self._queue = []

    def _still_current(self, item: _Item) -> bool:
        """Worth saying now: not older than its max age (real time; a replay's cues
        are placed on the virtual clock and never wait for the worker)."""
        return self.virtual or self.now() - item.arrived <= self._max_age(item.cue)

    def _max_age(self, cue: Cue) -> float:
        s = self.settings
        return s.urgent_max_age_s if cue.priority >= Priority.URGENT else s.max_age_s

    # ------------------------------------------------------------------ audio
    def _render(self, cue: Cue, still_current=None) -> tuple[np.ndarray, str]:
        """Earcon, gap, words; ``speech`` says what produced the words. ``still_current``:
        may the speech worker render the words again after a restart?"""
        sr = self.settings.sample_rate
        parts: list[np.ndarray] = []
        if cue.earcon:
            parts.append(self._earcons.get(cue.earcon, np.zeros(0, np.int16)))
        speech = "none"
        if cue.text.strip():
            words = self.speech.render(cue.text, still_current) \
                if self.speech is not None else None
            if words is not None:
                if parts:
                    parts.append(np.zeros(int(self.settings.earcon_gap_s * sr), np.int16))
                parts.append(words.samples)
                speech = words.backend
            else:
                speech = "failed"
        if not parts or not any(len(p) for p in parts):
            return np.zeros(0, np.int16), speech
        return np.concatenate(parts), speech

    def _log(self, item: _Item, t: float, duration: float, status: str, reason: str = "",
             speech: str = "") -> None:
        e = TimelineEntry(time_s=round(t, 4), cue=item.cue.kind.value, text=item.cue.text,
                          duration_s=round(duration, 4), status=status, reason=reason,
                          priority=int(item.cue.priority), issued_s=round(item.arrived, 4),
                          speech=speech)
        self.timeline.append(e)
        self.sink.record(e)
        if self.on_entry is not None:
            self.on_entry(e)
        if status != "played":
            log.debug("cue %s %s (%s)", item.cue.kind.value, status, reason)


def wav_engine(directory, settings: AudioSettings | None = None,
               tts: TtsSettings | SpeechWorker | None | str = "settings") -> AudioEngine:
    """A started engine on the cues' own clock (each placed at its ``time``) into
    ``directory/cues.wav`` + ``directory/timeline.csv``: replays, ``intoer demo``, tests."""
    from intoer_app.speak.sinks import WavTimelineSink

    settings = settings or AudioSettings()
    return AudioEngine(WavTimelineSink.in_dir(directory, settings.sample_rate), settings, tts,
                       virtual_clock=True).start()


def render_to_wav(cues, directory, settings: AudioSettings | None = None,
                  tts: TtsSettings | SpeechWorker | None | str = "settings"
                  ) -> list[TimelineEntry]:
    """Offline rendering of ``cues`` in time order (``wav_engine``); returns the timeline."""
    engine = wav_engine(directory, settings, tts)
    engine.say_all(sorted(cues, key=lambda c: c.time))
    return engine.close()


def open_engine(settings: AudioSettings | None = None, wav_dir=None,
                fallback_dir=None, virtual_clock: bool = False) -> AudioEngine:
    """A started engine: into ``wav_dir`` (cues.wav + timeline.csv) when given, else the
    ALSA device via aplay (falling back, with one warning, to a WAV in ``fallback_dir``)."""
    from intoer_app.speak.sinks import DeviceSink, WavTimelineSink

    settings = settings or AudioSettings()
    if wav_dir is not None:
        sink = WavTimelineSink.in_dir(wav_dir, settings.sample_rate)
    else:
        sink = DeviceSink(fallback_dir=fallback_dir, device=settings.device,
                          sample_rate=settings.sample_rate)
    return AudioEngine(sink, settings, virtual_clock=virtual_clock).start()
