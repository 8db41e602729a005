"""Surviving a dropped USB link: the shared read-reconnect loop of every live camera.

A pulled cable or an X_LINK error must never end a walk. Each live backend implements
three small hooks (``_connect``, ``_grab``, ``_disconnect``) and says which exceptions
mean "the link is gone"; ``LiveCamera.read`` turns those into a ``camera_lost`` event,
retries with bounded exponential backoff, and emits ``camera_back`` once frames flow
again. The navigation loop turns the events into cues and re-acquires the position.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from dataclasses import dataclass
from typing import Callable, Iterator

from intoer_app.capture.frame import Frame
from intoer_app.errors import CaptureError

log = logging.getLogger(__name__)

CAMERA_LOST = "camera_lost"
CAMERA_BACK = "camera_back"


@dataclass(frozen=True)
class CameraEvent:
    """A change in the camera link, on the monotonic clock (same clock as live frames)."""

    time: float
    kind: str  # CAMERA_LOST | CAMERA_BACK
    detail: str = ""


@dataclass(frozen=True)
class Backoff:
    """Exponential retry delays, capped at ``max_s``; ``max_tries`` None = retry forever.

    A wearable keeps trying (the user may plug the cable back in minutes later), but the
    delay is bounded so recovery is heard within ``max_s`` of the link returning.
    """

    initial_s: float = 0.25
    factor: float = 2.0
    max_s: float = 4.0
    max_tries: int | None = None

    def delays(self) -> Iterator[float]:
        delay, n = self.initial_s, 0
        while self.max_tries is None or n < self.max_tries:
            yield delay
            delay = min(delay * self.factor, self.max_s)
            n += 1


class LinkLost(Exception):
    """Raised by a backend hook when the device stopped answering (e.g. a read stall)."""


class LiveCamera:
    """Base of the live backends: ``read`` never raises for a lost link, it reconnects.

    ``events`` is a queue of ``CameraEvent`` for whoever drives the camera;
    ``on_event`` (optional) is called from the reading thread as well.
    """

    name: str = "live"
    live: bool = True  # frames stamped on the monotonic clock as they are captured

    def __init__(self, backoff: Backoff | None = None,
                 on_event: Callable[[CameraEvent], None] | None = None,
                 clock: Callable[[], float] = time.monotonic, *, width: int = 640,
                 height: int = 480, fps: float = 10.0) -> None:
        self.width, self.height, self.fps = width, height, fps
        self.backoff = backoff or Backoff()
        self.on_event = on_event
        self.events: queue.Queue[CameraEvent] = queue.Queue()
        self.clock = clock
        self.reconnects = 0
        self._seq = 0
        self._opened = False
        self._stop = threading.Event()

    # --- hooks for subclasses -------------------------------------------------------
    def _connect(self) -> None:
        raise NotImplementedError

    def _grab(self) -> Frame | None:
        """Next frame; raise a link error when the device is gone; None = finite end."""
        raise NotImplementedError

    def _disconnect(self) -> None:
        raise NotImplementedError

    def _is_link_error(self, exc: BaseException) -> bool:
        return isinstance(exc, LinkLost)

    # --- Camera protocol ------------------------------------------------------------
    def open(self) -> None:
        """Connect once; failure here is a CaptureError (nothing to recover yet)."""
        self._stop.clear()
        try:
            self._connect()
        except CaptureError:
            raise
        except Exception as exc:  # noqa: BLE001 - SDKs raise plain RuntimeError
            self._safe_disconnect()
            raise CaptureError(f"{self.name}: cannot open camera ({_one_line(exc)})") from None
        self._opened = True

    def read(self) -> Frame | None:
        if not self._opened:
            raise CaptureError(f"{self.name}: read() before open()")
        while not self._stop.is_set():
            try:
                frame = self._grab()
            except Exception as exc:  # noqa: BLE001
                if not self._is_link_error(exc):
                    raise
                if not self._recover(exc):
                    return None
                continue
            if frame is not None:
                frame.seq = self._seq
                self._seq += 1
            return frame
        return None

    def close(self) -> None:
        self._stop.set()
        self._opened = False
        self._safe_disconnect()

    def stop(self) -> None:
        """Interrupt a reconnect wait from another thread (shutdown)."""
        self._stop.set()

    # --- internals ------------------------------------------------------------------
    def _emit(self, kind: str, detail: str) -> None:
        event = CameraEvent(self.clock(), kind, detail)
        self.events.put(event)
        if self.on_event is not None:
            self.on_event(event)

    def _recover(self, exc: BaseException) -> bool:
        """Reconnect with backoff; True when frames can be read again."""
        log.warning("%s: camera link lost: %s", self.name, _one_line(exc))
        self._emit(CAMERA_LOST, _one_line(exc))
        self._safe_disconnect()
        for attempt, delay in enumerate(self.backoff.delays(), start=1):
            if self._stop.wait(delay):
                return False
            try:
                self._connect()
            except Exception as err:  # noqa: BLE001
                log.info("%s: reconnect attempt %d failed: %s", self.name, attempt, _one_line(err))
                self._safe_disconnect()
                continue
            self.reconnects += 1
            log.warning("%s: camera back after %d attempt(s)", self.name, attempt)
            self._emit(CAMERA_BACK, f"attempt {attempt}")
            return True
        raise CaptureError(f"{self.name}: camera lost and not back after "
                           f"{self.backoff.max_tries} reconnect attempts")

    def _safe_disconnect(self) -> None:
        try:
            self._disconnect()
        except Exception as exc:  # noqa: BLE001 - a dead link often fails to close cleanly
            log.debug("%s: ignoring error while closing: %s", self.name, _one_line(exc))


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": ")
