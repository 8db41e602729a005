"""The live navigation loop: capture, embedding and matching in their own threads.

    capture thread --[slot of 1]--> embed thread --[slot of 1]--> match thread --> say(cue)

Each stage hands over through a one-item slot where, for a live camera, the newest item
wins: when embedding (or matching) falls behind, the waiting frame is overwritten, so a
stale frame is dropped, never queued, and cues always describe where the user is now
(a queue would add up to its length in match times to every answer). A session stores
only the frames that were localized (written from the match thread, after the JPEG round
trip the embedder saw). A replay (image folder, video, session) is never dropped from: the capture thread
waits for the embedder, so a replay through this loop gives exactly what the synchronous
``nav/walk.run_walk`` gives.

One clock end to end: live frames are stamped on ``time.monotonic`` (the loop's clock),
so the start cue, button presses and camera events share it; a replay's clock is its
frames' own timestamps, so the start cue is stamped with the first frame's time and a
press with the time of the last frame localized. The
match thread owns every call that changes navigation state (``localize``, button and
camera events), so the core needs no locks, and it logs to the session exactly the
order in which it applied them; ``intoer replay`` reproduces the same cues from that.
Per-stage latencies and drop counts are logged periodically and summarised at exit.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from intoer_app.capture.frame import Frame
from intoer_app.speak.cue import Cue

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RealtimeSettings:
    """TOML table ``[realtime]``: ``max_fps`` 0 = as fast as the camera and CPU allow;
    ``stats_every_s``: how often the latency line is logged."""

    max_fps: float = 0.0
    stats_every_s: float = 30.0


class LatestSlot:
    """A one-item mailbox: ``put`` replaces an unread item (counted as dropped)."""

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._item: Any = None
        self._has = False
        self._closed = False
        self.dropped = 0

    def put(self, item: Any, wait: bool = False) -> None:
        """Hand over ``item``; ``wait``: block until the reader took the previous one
        (replays) instead of replacing it (live). Returns at once once closed."""
        with self._cond:
            while wait and self._has and not self._closed:
                self._cond.wait()
            if self._has:
                self.dropped += 1
            self._item, self._has = item, True
            self._cond.notify_all()

    def take(self, timeout: float | None = None) -> Any:
        """The newest item; None on timeout or when closed and empty."""
        with self._cond:
            if not self._has and not self._closed:
                self._cond.wait(timeout)
            if not self._has:
                return None
            item, self._item, self._has = self._item, None, False
            self._cond.notify_all()
            return item

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    @property
    def finished(self) -> bool:
        with self._cond:
            return self._closed and not self._has


@dataclass
class LoopStats:
    """Counters and per-frame latencies (ms) of one run."""

    captured: int = 0
    dropped: int = 0
    embedded: int = 0
    unusable: int = 0
    localized: int = 0
    cues: int = 0
    camera_events: int = 0
    button_events: int = 0
    capture_to_embedded_ms: list[float] = field(default_factory=list)
    embed_ms: list[float] = field(default_factory=list)
    match_ms: list[float] = field(default_factory=list)
    end_to_end_ms: list[float] = field(default_factory=list)
    wall_s: float = 0.0

    def summary(self) -> dict[str, Any]:
        out: dict[str, Any] = {k: getattr(self, k) for k in (
            "captured", "dropped", "embedded", "unusable", "localized", "cues",
            "camera_events", "button_events")}
        out["wall_s"] = round(self.wall_s, 3)
        out["processed_fps"] = round(self.localized / self.wall_s, 2) if self.wall_s > 0 else 0.0
        for name in ("capture_to_embedded_ms", "embed_ms", "match_ms", "end_to_end_ms"):
            values = np.asarray(getattr(self, name), dtype=np.float64)
            if values.size:
                out[name] = {"median": round(float(np.median(values)), 2),
                             "p95": round(float(np.percentile(values, 95)), 2),
                             "max": round(float(values.max()), 2)}
        return out

    def line(self) -> str:
        s = self.summary()

        def med(k: str) -> str:
            return f"{s[k]['median']:.0f}/{s[k]['p95']:.0f}" if k in s else "-"
        return (f"frames {s['captured']} captured, {s['dropped']} dropped stale, "
                f"{s['localized']} localized ({s['unusable']} unusable), {s['processed_fps']} fps; "
                f"ms median/p95: capture->embedded {med('capture_to_embedded_ms')}, "
                f"embed {med('embed_ms')}, match {med('match_ms')}, "
                f"end-to-end {med('end_to_end_ms')}")


@dataclass
class _Embedded:
    frame: Frame
    code: np.ndarray | None
    t_captured: float
    t_embedded: float
    prepared: Any = None  # the session's PreparedFrame, stored once localized


class RealtimeLoop:
    """Run ``core`` live on ``camera`` until the source ends or ``stop()`` is called.

    ``say``: non-blocking audio (``AudioEngine.say``). ``buttons``: a started
    ``ButtonSource`` (gestures mapped with ``nav_action``). ``session``: a
    ``SessionWriter`` of kind navigate. ``on_camera_event(kind, t)``: an extra hook
    for the caller (the core already resets its matcher window on ``camera_back``).
    ``max_fps`` caps how often frames are taken from the camera, to save battery.
    ``drop_stale`` (default: the camera is live) lets a newer frame replace one the
    embedder has not taken yet. ``on_step(step)`` receives every localized frame's
    ``StepResult`` in the match thread (the positions file).
    """

    def __init__(self, camera, core, *, say: Callable[[Cue], None] | None = None,
                 buttons=None, session=None, max_fps: float | None = None,
                 on_camera_event: Callable[[str, float], None] | None = None,
                 stats_every_s: float = 30.0, clock: Callable[[], float] = time.monotonic,
                 drop_stale: bool | None = None,
                 on_step: Callable[[Any], None] | None = None) -> None:
        from intoer_app.capture.camera import is_live

        self.camera, self.core = camera, core
        self.live = is_live(camera)
        self.drop_stale = self.live if drop_stale is None else drop_stale
        self.on_step = on_step
        self.say, self.buttons, self.session = say, buttons, session
        self.max_fps = max_fps if max_fps and max_fps > 0 else None
        self.on_camera_event = on_camera_event
        self.stats_every_s = stats_every_s
        self.clock = clock
        self.stats = LoopStats()
        self.cues: list[Cue] = []
        self._slot = LatestSlot()  # capture -> embed
        self._matchslot = LatestSlot()  # embed -> match
        self._stop = threading.Event()
        self._errors: list[BaseException] = []
        self._last_seq = -1
        self._last_t = 0.0
        self._started = False
        self._t0 = 0.0

    @property
    def dropped(self) -> int:
        """Frames dropped as stale so far, before embedding or before matching (safe to
        read from any thread)."""
        return self._slot.dropped + self._matchslot.dropped

    def stop(self) -> None:
        """Ask the loop to finish (e.g. from a SIGTERM handler); safe from any thread."""
        self._stop.set()
        interrupt = getattr(self.camera, "stop", None)
        if interrupt is not None:
            interrupt()
        self._slot.close()
        self._matchslot.close()

    def run(self, max_frames: int | None = None) -> LoopStats:
        """Open the camera, run until done, close everything; returns the stats."""
        self.camera.open()
        t0 = self._t0 = self.clock()
        threads = [threading.Thread(target=self._guard, args=(self._capture, max_frames),
                                    name="capture", daemon=True),
                   threading.Thread(target=self._guard, args=(self._embed,), name="embed",
                                    daemon=True)]
        try:
            if self.live:
                self._start(t0)
            for th in threads:
                th.start()
            self._match_loop()
        finally:
            self.stop()
            for th in threads:
                th.join(timeout=5.0)
            self.camera.close()
            if self._started:
                t_end = self._last_t if self.stats.localized else t0
                self._emit(self.core.finish(t_end))
                self._log_event(t_end, "nav_finish", "")
            self._update_counts()
            log.info("realtime: %s", self.stats.line())
        if self._errors:
            raise self._errors[0]
        return self.stats

    def _start(self, t: float) -> None:
        self._started = True
        self._last_t = t
        self._emit(self.core.start(t))
        self._log_event(t, "nav_start", "")

    def _update_counts(self) -> None:
        self.stats.wall_s = self.clock() - self._t0
        self.stats.dropped = self.dropped

    def _stream_time(self, t: float) -> float:
        """A live input's monotonic time, on a replay the time of the last frame."""
        return t if self.live else self._last_t

    # --- threads --------------------------------------------------------------------
    def _guard(self, fn, *args) -> None:
        try:
            fn(*args)
        except BaseException as exc:  # noqa: BLE001 - surfaced by run()
            self._errors.append(exc)
            self._stop.set()
        finally:
            if fn == self._capture:
                self._slot.close()
            else:
                self._matchslot.close()  # the match loop ends once it took the last one

    def _capture(self, max_frames: int | None) -> None:
        period = 1.0 / self.max_fps if self.max_fps else 0.0
        next_at = 0.0
        n = 0
        while not self._stop.is_set() and (max_frames is None or n < max_frames):
            if period:
                wait = next_at - self.clock()
                if wait > 0 and self._stop.wait(wait):
                    break
            frame = self.camera.read()
            if frame is None:
                break
            t = self.clock()
            next_at = t + period
            self.stats.captured += 1
            n += 1
            self._slot.put((frame, t), wait=not self.drop_stale)

    def _embed(self) -> None:
        while True:
            item = self._slot.take(timeout=0.2)
            if item is None:
                if self._slot.finished or self._stop.is_set():
                    return
                continue
            frame, t_cap = item
            prepared = None
            if self.session is not None:
                prepared = self.session.prepare_frame(frame)
                frame = prepared.frame
            t_start = self.clock()
            code = self.core.embed(frame)
            t_done = self.clock()
            self.stats.embed_ms.append((t_done - t_start) * 1000.0)
            self.stats.capture_to_embedded_ms.append((t_done - t_cap) * 1000.0)
            if code is None:
                self.stats.unusable += 1
            else:
                self.stats.embedded += 1
            self._matchslot.put(_Embedded(frame, code, t_cap, t_done, prepared),
                                wait=not self.drop_stale)

    def _match_loop(self) -> None:
        next_stats = self.clock() + self.stats_every_s
        while True:
            item = self._matchslot.take(timeout=0.05)
            self._controls()
            if item is not None:
                self._localize(item)
            elif self._matchslot.finished:  # embed thread finished, nothing left
                break
            if self.clock() >= next_stats:
                next_stats = self.clock() + self.stats_every_s
                self._update_counts()
                log.info("realtime: %s", self.stats.line())
        self._controls()

    def _localize(self, item: _Embedded) -> None:
        if not self._started:
            self._start(item.frame.timestamp)
        if item.prepared is not None:
            self.session.store_frame(item.prepared)
        t0 = self.clock()
        step = self.core.localize(item.frame, item.code)
        t1 = self.clock()
        self.stats.match_ms.append((t1 - t0) * 1000.0)
        self._last_seq, self._last_t = item.frame.seq, item.frame.timestamp
        self.stats.localized += 1
        if self.session is not None:
            self.session.position(item.frame.seq, step.match)
        if self.on_step is not None:
            self.on_step(step)
        self._emit(step.cues)
        self.stats.end_to_end_ms.append((self.clock() - item.t_captured) * 1000.0)

    def _controls(self) -> None:
        """Apply button presses and camera events between frames (in the match thread)."""
        events = getattr(self.camera, "events", None)
        while events is not None:
            try:
                ev = events.get_nowait()
            except queue.Empty:
                break
            self.stats.camera_events += 1
            self._log_event(ev.time, ev.kind, ev.detail)
            if ev.kind in ("camera_lost", "camera_back"):
                self._emit(self.core.on_camera_event(ev.kind, ev.time))
                if self.on_camera_event is not None:
                    self.on_camera_event(ev.kind, ev.time)
        if self.buttons is not None:
            from intoer_app.inputs.buttons import nav_action
            for ev in self.buttons.poll():
                action = nav_action(ev)
                if action is None:
                    continue
                if not self._started:
                    continue  # nothing to repeat or locate before the walk started
                t = self._stream_time(ev.time)
                self.stats.button_events += 1
                self._log_event(t, "button", action)
                self._emit(self.core.on_button(action, t))

    def _emit(self, cues: list[Cue]) -> None:
        for cue in cues:
            self.cues.append(cue)
            self.stats.cues += 1
            if self.session is not None:
                self.session.cue(cue)
            if self.say is not None:
                self.say(cue)

    def _log_event(self, t: float, kind: str, value: str) -> None:
        if self.session is not None:
            self.session.event(t, kind, value, frame=self._last_seq)


NAV_MARKERS = ("nav_start", "nav_finish")


def replay_session(camera, core, say: Callable[[Cue], None] | None = None):
    """Re-run ``core`` over a ``SessionCamera`` exactly as ``RealtimeLoop`` ran it live.

    Every recorded frame is embedded and localized (the live run recorded only the frames
    it processed), and each recorded event is applied after the frame it followed live,
    with its recorded time, so the cues and positions come out identical. Returns the
    ``WalkLog`` of ``nav/walk.run_walk``, the one synchronous driver of the core.
    """
    from intoer_app.capture.camera import frames
    from intoer_app.nav.walk import run_walk

    events = camera.events_after()
    marks = {ev.kind: ev.time for evs in events.values() for ev in evs if ev.kind in NAV_MARKERS}
    return run_walk(frames(camera), core, say, events=events,
                    start_time=marks.get("nav_start"), finish_time=marks.get("nav_finish"))
